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
    # With /clock: the world runs at most sync_allowance (sim s) ahead of the slowest live
    # node's clock. A stream's period (1/30 s, or a tick's step when longer: 0.05 s at a
    # factor of 5) plus it must stay under the executive's 0.12 s supervision_timeout, or
    # supervision sees false silences (at 0.08, 22 in 180 episodes at 5). A node heard but
    # not catching up is waited for at most sync_wait wall s at a time.
    sync_allowance: 0.05
    sync_wait: 0.5
    garment: hat             # hat, backpack or none (the bringup sets the episode's template)
    snapshot_path: ''
    goal_tolerance: 0.01     # rad
