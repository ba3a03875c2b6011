# bag_player's parameters, in generate_parameter_library's layout; `include` names the
# groups of groups.yaml it also takes. twolink_dynamics/parameter_schema.py reads it.
include: [executor]
bag_player:
  bag:
    type: string
    default_value: ''
    description: bag directory (or .mcap/.db3 file) to play
    validation:
      not_empty<>: null
  rate:
    type: double
    default_value: 1.0
    description: playback speed factor
    validation:
      bounds<>: [0.001, 1000.0]
  loop:
    type: bool
    default_value: false
    description: start over at the end, until stopped
  start_offset:
    type: double
    default_value: 0.0
    description: "skip this much of the bag's start [s]"
    validation:
      bounds<>: [0.0, 1.0e9]
  topics:
    type: string_array
    default_value: ['']
    description: "topics to play; [''] (default): all"
  clock:
    type: bool
    default_value: false
    description: "publish /clock with the bag's time (for use_sim_time)"
  wait_for_subscribers:
    type: int
    default_value: 0
    description: start once every played topic has this many matched subscriptions
    validation:
      bounds<>: [0, 1000]
  subscriber_timeout:
    type: double
    default_value: 30.0
    description: give up waiting for subscribers after [s]
    validation:
      bounds<>: [0.0, 3600.0]
