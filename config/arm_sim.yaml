# Parameters of the arm_sim node (the simulated Baxter and the clock).
arm_sim:
  ros__parameters:
    urdf_path: ''
    publish_clock: true      # the world is the time source; other nodes use_sim_time
    real_time_factor: 1.0
    physics_rate: 240.0
    tick_rate: 100.0         # world updates per wall second
    joint_state_rate: 100.0
    safety_rate: 10.0
    # Supervision (the driver contract): move only while /user/motion says stopped and
    # /executive/heartbeat is fresh; halt within a control step when either is older than
    # supervision_timeout. halt_on_motion false turns all of it off (arm-only tests).
    halt_on_motion: true
    require_heartbeat: true
    supervision_timeout: 0.15
    max_tip_speed: 0.25      # m/s at the gripper, whatever timing a trajectory asks for
    max_step: 0.05           # s: the most one tick advances the world
    # With /clock: wait (at most sync_wait wall s) while a live node's clock lags the
    # world's by more than sync_allowance (s), so supervision never sees false silences.
    sync_allowance: 0.05
    sync_wait: 0.5
    garment: hat             # hat, backpack or none (the bringup sets the episode's template)
    snapshot_path: ''
    goal_tolerance: 0.01     # rad
