# bag_recorder's parameters, in generate_parameter_library's layout; `include` names the
# groups of groups.yaml it also takes. twolink_dynamics/parameter_schema.py reads it. Every
# other parameter the recorder is given goes into the bag's custom_data.
include: [executor]
bag_recorder:
  topics:
    type: string_array
    default_value: [joint_setpoints, joint_setpoint_trajectory, feedforward_effort,
                    feedforward_effort/acc, feedforward_effort/cent, feedforward_effort/cor,
                    feedforward_effort/grv, /diagnostics]
    description: topics to record (their types are discovered from the graph)
    validation:
      not_empty<>: null
  output:
    type: string
    default_value: ''
    description: >-
      bag directory to write (required); set while recording: the bag ~/split_bag starts
      next
    validation:
      not_empty<>: null
  storage:
    type: string
    default_value: mcap
    description: >-
      storage of the bag: mcap, Jazzy's default (sqlite3 bags are read, not
      written)
    validation:
      one_of<>: [[mcap]]
  overwrite:
    type: bool
    default_value: false
    description: replace a bag already at output
  flush_period:
    type: double
    default_value: 0.5
    description: write to disk at least this often [s]
    validation:
      bounds<>: [0.001, 10.0]
  discovery_period:
    type: double
    default_value: 0.1
    description: look for new topics this often [s]
    validation:
      bounds<>: [0.001, 60.0]
  expected_samples:
    type: int
    default_value: 0
    description: >-
      messages every recorded topic except /diagnostics must hold for the bag to be marked
      complete (0: unknown); set while recording: for the bag ~/split_bag starts next
    validation:
      bounds<>: [0, 2147483647]
