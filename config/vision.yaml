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
    # A joint's threshold is raised to noise_sigmas standard deviations of its own noise
    # where that is more than epsilon: the camera's axial noise a + b (Z - z0)^2 at the
    # joint's depth Z (depth_noise: a, b, z0; the Kinect's, Nguyen et al. 2012) and the
    # tracker's jitter. With these, only beyond about 1.7 m from the camera, out of the
    # arm's reach (2.6 m: 8 cm); a fixed 4 cm called a still person at 2.6 m moving in half
    # of all half-second windows. noise_sigmas: 0 keeps epsilon everywhere.
    depth_noise: [0.0012, 0.0019, 0.4]
    tracker_jitter: 0.003
    noise_sigmas: 6.0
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
    # Knees and feet never seen (a tracker in a seated or upper-body mode, feet below the
    # camera's view) are placed from the hips standing on the floor, floor_z in base_frame
    # (Baxter's base is 0.93 m above the floor), and reported estimated on /user/occlusion.
    # false: a frame with a joint never seen is rejected (the person stays lost).
    estimate_unseen_legs: true
    floor_z: -0.93
