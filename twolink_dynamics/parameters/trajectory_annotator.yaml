# trajectory_annotator's parameters, in generate_parameter_library's layout; `include` names
# the groups of groups.yaml it also takes. twolink_dynamics/parameter_schema.py reads it.
include: [robot_model, diagnostics, error_log, executor]
trajectory_annotator:
  input_topic:
    type: string
    default_value: planned_trajectory
    description: JointTrajectory topic to annotate (e.g. from a planner)
    validation:
      not_empty<>: null
  output_topic:
    type: string
    default_value: /joint_trajectory_controller/joint_trajectory
    description: 'where the annotated trajectory (effort = TOTAL) goes: the JTC topic'
    validation:
      not_empty<>: null
  resample_period:
    type: double
    default_value: 0.0
    description: >-
      publish JTC's path of the input sampled every this many seconds from the first point
      (and the last point) [s]; 0: keep the input's points; else at least 0.1 ms
    validation:
      bounds<>: [0.0, 3600.0]
  max_effort_error:
    type: double
    default_value: 0.0
    description: >-
      refuse a trajectory whose linear effort between points is further than this from the
      exact feedforward on JTC's path [N m]; 0: no limit
    validation:
      bounds<>: [0.0, 1.0e9]
