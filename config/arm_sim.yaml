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
    halt_on_motion: true
    hat: true
    snapshot_path: ''
    goal_tolerance: 0.01     # rad
