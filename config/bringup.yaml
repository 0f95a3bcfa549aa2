# Which nodes an episode runs, with which parameter files, and which arguments set which
# parameters. Read by the pip-route bringup (dressing_episode, scripts/run_episode.sh) and
# by launch/dressing.launch.py, so the two cannot drift apart.
nodes:
  - name: arm_sim            # the world and, with publish_clock, the episode's clock
    parameters: [arm_sim.yaml]
    clock_source: true
    simulation: true         # left out on real hardware (sim:=false, --hardware)
  - name: skeleton_publisher
    parameters: [skeleton_publisher.yaml, kinect.yaml]
    simulation: true
  - name: vision
    parameters: [vision.yaml, kinect.yaml]   # kinect.yaml: the camera pose, in one place
  - name: constraint_kb
    parameters: [constraint_kb.yaml]
  - name: arm_planner
    parameters: [arm_planner.yaml, kinect.yaml]   # the camera: paths keep its view clear
  - name: executive
    parameters: [executive.yaml]
  - name: caregiver_web      # the caregiver's page: http://127.0.0.1:8080/
    parameters: [caregiver_web.yaml]
    switch: web
  - name: speech             # every request and announcement spoken (or written as WAVs)
    parameters: [speech.yaml]
    switch: speech

# Nodes behind a switch: [default, what it is for]. dressing_episode leaves one out with
# --no-<switch>, the launch file with <switch>:=false.
switches:
  web: [true, 'the caregiver web page (caregiver_web)']
  speech: [true, 'speak every request and announcement with espeak-ng (speech)']

# Started on real hardware when asked (bridge:=true, --bridge): the driver contract in front
# of a ros2_control joint_trajectory_controller.
bridge:
  name: ros2_control_bridge
  parameters: [ros2_control_bridge.yaml]

# argument: [[node, parameter], ...]; an empty value leaves the parameter file's value.
arguments:
  profile: [[skeleton_publisher, profile]]
  start: [[skeleton_publisher, start_override]]
  limits: [[skeleton_publisher, limits_override]]
  template: [[executive, template], [arm_planner, template], [arm_sim, garment]]
  user_id: [[executive, user_id], [constraint_kb, user_id]]
  database: [[constraint_kb, database_path]]
  outbox: [[executive, outbox_path]]
  real_time_factor: [[arm_sim, real_time_factor]]
  strategy: [[executive, selection_strategy]]
  seed: [[skeleton_publisher, seed], [executive, seed], [arm_planner, seed]]
  reachability_cache: [[arm_planner, reachability_cache]]
  tracking_loss_after_motion: [[skeleton_publisher, tracking_loss_after_motion]]
  occlusion: [[skeleton_publisher, occlusion]]
  untracked_joints: [[skeleton_publisher, untracked_joints]]
  auto_start: [[executive, auto_start]]   # ros2 launch: start once the person is seen
  web_port: [[caregiver_web, port]]
  web_host: [[caregiver_web, host]]
  web_token: [[caregiver_web, token]]
  language: [[speech, language], [executive, language], [caregiver_web, language]]
  speech_output: [[speech, output_directory]]
  snapshot_path: [[arm_sim, snapshot_path], [caregiver_web, snapshot_path]]
  scene_directory: [[caregiver_web, scene_directory]]

# The type of each argument (string, integer, double, bool) and what it is for. Launch
# arguments are text; they are converted to these types, never guessed from the text, so
# user_id:=42 stays the string "42". Each argument's default is the value in the parameter
# file of its first node.
argument_types:
  profile: [string, 'simulated person: a name in config/users or a YAML path']
  start: [string, 'hips of the simulated person at "x,y" in base; empty: the profile start']
  limits: [string, 'hidden limits instead of the profile ones, or "none"']
  template: [string, 'dressing template: a name in config/templates or a YAML path']
  user_id: [string, 'the person being dressed (the knowledge base key)']
  database: [string, 'SQLite file of the knowledge base']
  outbox: [string, 'file of records the knowledge base has not acknowledged']
  real_time_factor: [double, 'simulated seconds per wall second']
  strategy: [string, 'pose selection: nearest or uniform']
  seed: [integer, 'seed of the person, the executive and the planner']
  reachability_cache: [string, 'folder of cached reachability maps']
  tracking_loss_after_motion: [double, 'lose tracking this long after the arm first moves']
  occlusion: [bool, 'the simulated Kinect loses the joints behind the arm and the garment']
  untracked_joints: [string, 'joints the simulated tracker never reports, comma-separated']
  auto_start: [bool, 'start an episode as soon as the person is seen']
  web_port: [integer, 'TCP port of the caregiver page']
  web_host: [string, 'address of the caregiver page (not localhost: needs web_token)']
  web_token: [string, 'secret the caregiver page asks for (required off localhost)']
  language: [string, 'espeak-ng voice of the person (en, de, fr, ...)']
  speech_output: [string, 'folder for the WAVs when there is no audio device']
  snapshot_path: [string, "PNG of arm_sim's snapshot service, the caregiver page's scene source"]
  scene_directory: [string, "folder of each person's last scene picture (the caregiver page)"]
