# Parameters of the arm_planner node.
arm_planner:
  ros__parameters:
    urdf_path: ''            # empty: urdf/baxter.urdf of the package
    arm: right
    clearance: 0.05          # m kept from the person away from the goal
    approach_radius: 0.2     # m around the goal (and start) where the margin is off
    head_clearance: 0.015    # m the links behind the hand keep from the head, even there
    collision_backend: spheres  # compiled with numba; pybullet (the reference) or numpy: the same rules
    reference_recheck: true  # numpy or spheres: pybullet checks the final path once more (spheres: where near)
    time_budget: 1.0         # s to find a path
    ik_attempts: 60
    tip_speed: 0.25          # m/s, ISO 10218-1 reduced speed
    velocity_scale: 0.8      # of each joint's velocity limit
    sight_paths: 3           # paths planned at most to keep the camera's view clearest
    sight_budget: 0.1        # s of planning after which no further path is tried for it
    escape_radius: 0.1       # rad: from a start touching the person, no deeper this far
    voxel_size: 0.04         # as vision's
    reachability_cache: ''   # empty: $ROS_HOME/baxter_dressing/reachability
    reachability_resolution: 0.05
    reachability_ik_attempts: 10
    seed: 0
