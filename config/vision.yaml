# Parameters of the vision node.
vision:
  ros__parameters:
    # The Kinect's pose (kinect_translation, kinect_rpy, kinect_frame): config/kinect.yaml.
    base_frame: base
    # Stopped (section 3.1): every joint that places a body part stays, over the last gamma
    # seconds, within epsilon of where it is now (the mean of the two newest frames). Joints
    # jitter by about 6 mm between frames (tracker jitter plus depth noise at 1.5 m); at
    # 4 cm no posture flickers in a minute at 3 or 5 mm of tracker jitter (straight, raised,
    # crossed arms, seated, turned: test_stillness_postures.py).
    gamma: 0.5
    epsilon: 0.04
    # Lost: this many frames without a valid person, or no valid frame for lost_timeout s.
    # 0.15 s (by arrival): a tracker that dies mid-motion stops the arm within 5 cm at
    # 0.25 m/s, with the motion stream's own delay.
    lost_after_frames: 5
    lost_timeout: 0.15
    voxel_size: 0.04
    occupancy_every_n_frames: 3
    # Hz of the /user/motion stream and of the lost-tracking and expectation checks.
    watchdog_rate: 30.0
    # Skeleton stamps: at most this far ahead of / behind the ROS clock (s); a step back of
    # more than clock_jump is a restarted source, and the history is cleared.
    future_tolerance: 0.5
    max_age: 1.0
    clock_jump: 1.0
    # A joint the tracker does not see (NaN) is held where it was last seen; hidden longer
    # than this (s) it is reported stale. A part with none of its joints seen is judged on
    # the rest of the body while at least 5 of the 15 joints are seen (core/occlusion.py).
    occlusion_hold: 1.0
