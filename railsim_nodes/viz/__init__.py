"""Rerun visualisation of railsim runs: the shared layout (entity paths, display scales, blueprint,
columnar senders), the offline converter of MCAP recordings (``railsim view``) and the helpers
that start the Rerun viewer (native or web, on 127.0.0.1). The live side is the ``rerun_bridge``
node (railsim_nodes/nodes/rerun_bridge.py)."""
