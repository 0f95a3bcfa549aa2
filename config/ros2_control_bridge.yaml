# Parameters of the ros2_control_bridge node: the driver contract (docs/driver_contract.md)
# in front of a ros2_control joint_trajectory_controller.
ros2_control_bridge:
  ros__parameters:
    controller_topic: /joint_trajectory_controller/joint_trajectory
    joint_states_topic: /joint_states   # what the joint_state_broadcaster publishes
    gripper_service: ''      # a std_srvs/Trigger that opens the gripper; empty: none
    supervision_timeout: 0.15
    require_heartbeat: true
    max_tip_speed: 0.25      # m/s: trajectories are re-timed to keep it
    goal_tolerance: 0.02     # rad at the end of a success
    goal_time: 2.0           # s past the end for the controller to get there
    control_rate: 100.0
