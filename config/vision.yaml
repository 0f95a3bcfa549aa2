# Parameters of the vision node.
vision:
  ros__parameters:
    # The Kinect's pose in base: on Baxter's head, looking 0.25 rad down.
    kinect_translation: [0.10, 0.0, 0.80]
    kinect_rpy: [0.0, 0.25, 0.0]
    kinect_frame: kinect
    base_frame: base
    # Stopped: every sample over the last gamma seconds within epsilon of the newest
    # (section 3.1). A single joint (head, torso) jitters by about 6 mm between frames here
    # (tracker jitter plus depth noise at 1.5 m); 4 cm never flickers, 3 cm does about once
    # a minute.
    gamma: 0.5
    epsilon: 0.04
    # Arm orientations come from joints 0.15-0.3 m apart: 5 mm of joint noise turns them by
    # up to 0.3 rad, so 0.5 rad (29 degrees) is the smallest that does not flicker.
    angular_epsilon: 0.5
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
