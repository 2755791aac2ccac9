# ROS 2 parameters of the default graph, standard format:
#   axle_load_source --ros-args --params-file config/params/graph.yaml
/axle_load_source:
  ros__parameters:
    scenario: default
    stages: [rail, sleepers]
    window: 16
    stage_timeout: 30.0
    rate_factor: 0.0
/rail_beam_solver:
  ros__parameters:
    scenario: default
    method: static
    stage: rail
    publish_rail_state: true
/sleeper_solver:
  ros__parameters:
    scenario: default
    sleeper_type: standard
    sleeper_ids: [24, 25]
    method: dynamic
    stage: sleepers
