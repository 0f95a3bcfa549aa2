# Parameters of the skeleton_publisher node (the simulated person and Kinect).
skeleton_publisher:
  ros__parameters:
    # A name in config/users/ (standing_162, standing_183, wheelchair_175) or a YAML path.
    profile: standing_162
    # "x,y" of the hips in base instead of the profile's start; empty: the profile's.
    start_override: ''
    # Hidden limits instead of the profile's ("head.x > 0.9; head.y > -0.2"), or "none".
    limits_override: ''
    seed: 0
    rate: 30.0
    # The Kinect's pose (kinect_translation, kinect_rpy, kinect_frame): config/kinect.yaml.
    base_frame: base
    joint_jitter: 0.003
    dropout_rate: 0.0
    # Tracking lost from this many seconds after start, for tracking_loss_duration; < 0: never.
    tracking_loss_start: -1.0
    tracking_loss_duration: 2.0
    # Tracking lost this long after the first arm motion starts (occlusion); < 0: never.
    tracking_loss_after_motion: -1.0
    # Hide the joints behind the robot's arm (sent NaN), as a depth camera would. Off by
    # default: from the head-mounted camera the arm, halted in front of the person, hides up
    # to 11 of the 15 joints, and the episode then waits until it times out (docs/interfaces.md).
    occlusion: false
    # Joints never reported (NaN), comma-separated, as from a tracker in a seated or
    # upper-body mode: "left_knee,left_foot,right_knee,right_foot"; vision places legs never
    # seen (vision's estimate_unseen_legs).
    untracked_joints: ''
