"""railsim: railway sleeper dynamics. ``railsim_nodes.physics`` is the ROS-free core."""
__version__ = "0.1.0"
