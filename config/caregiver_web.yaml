# caregiver_web: the caregiver's page (baxter_dressing/nodes/caregiver_web.py).
caregiver_web:
  ros__parameters:
    host: 127.0.0.1   # anything but 127.0.0.1, ::1 or localhost needs a token
    port: 8080        # 0: any free port (the log line says which)
    token: ''         # required of every request when set; required off localhost
    host_names: ['']  # further Host header names (the machine's name when bound elsewhere)
    scene_directory: ''  # people's last scene pictures; empty: $ROS_HOME/baxter_dressing/scenes
    snapshot_path: ''    # arm_sim's snapshot_path: the only file a scene is taken from
    language: en      # the person's: the page shows the current request as the voice says it
