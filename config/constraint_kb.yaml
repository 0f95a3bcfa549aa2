# Parameters of the constraint_kb node (ros2 run baxter_dressing constraint_kb
#   --ros-args --params-file config/constraint_kb.yaml)
constraint_kb:
  ros__parameters:
    # SQLite file; empty: $ROS_HOME/baxter_dressing/constraints.db (ROS_HOME: ~/.ros)
    database_path: ''
    # The person being dressed; set it at run time to switch users.
    user_id: default
    # Confidence of a newly inferred constraint (the paper starts at 1).
    initial_confidence: 1.0
    frame_id: base
    # Where ~/export writes JSON files; empty: beside the database.
    export_directory: ''
