# Parameters of the vision node.
vision:
  ros__parameters:
    # The Kinect's pose in base: on Baxter's head, looking 0.25 rad down.
    kinect_translation: [0.10, 0.0, 0.80]
    kinect_rpy: [0.0, 0.25, 0.0]
    kinect_frame: kinect
    base_frame: base
    # Stopped: every sample over the last gamma seconds within epsilon of the newest
    # (section 3.1). Skeleton joints jitter by centimetres; 3 cm absorbs it.
    gamma: 0.5
    epsilon: 0.03
    angular_epsilon: 0.25
    # Lost: this many frames without a valid person, or no valid frame for lost_timeout s.
    lost_after_frames: 5
    lost_timeout: 0.3
    voxel_size: 0.05
    occupancy_every_n_frames: 3
    watchdog_rate: 20.0
