# Which nodes a dressing episode runs, with which parameter files, and which arguments set
# which parameters. Read by the pip-route bringup (dressing_episode, scripts/run_episode.sh)
# and by launch/dressing.launch.py, so the two cannot drift apart.
nodes:
  - name: arm_sim            # the world and, with publish_clock, the episode's clock
    parameters: [arm_sim.yaml]
    clock_source: true
  - name: skeleton_publisher
    parameters: [skeleton_publisher.yaml]
  - name: vision
    parameters: [vision.yaml]
  - name: constraint_kb
    parameters: [constraint_kb.yaml]
  - name: arm_planner
    parameters: [arm_planner.yaml]
  - name: executive
    parameters: [executive.yaml]

# argument: [[node, parameter], ...]; an empty value leaves the parameter file's value.
arguments:
  profile: [[skeleton_publisher, profile]]
  start: [[skeleton_publisher, start_override]]
  limits: [[skeleton_publisher, limits_override]]
  template: [[executive, template], [arm_planner, template]]
  user_id: [[executive, user_id], [constraint_kb, user_id]]
  database: [[constraint_kb, database_path]]
  outbox: [[executive, outbox_path]]
  real_time_factor: [[arm_sim, real_time_factor]]
  strategy: [[executive, selection_strategy]]
  seed: [[skeleton_publisher, seed], [executive, seed], [arm_planner, seed]]
  reachability_cache: [[arm_planner, reachability_cache]]
  tracking_loss_after_motion: [[skeleton_publisher, tracking_loss_after_motion]]
  auto_start: [[executive, auto_start]]   # ros2 launch: start once the person is seen
