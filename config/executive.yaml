# Parameters of the executive node.
executive:
  ros__parameters:
    template: hat              # a name in config/templates or a path
    user_id: default
    auto_start: false          # true: start once the person is seen (ros2 launch)
    frame_id: base
    language: en               # Baxter's screen shows requests in it (en, de, fr, es)
    position_tolerance: 0.06   # m, how near the expected pose counts as complied
    orientation_tolerance: 0.35
    shortfall_threshold: 0.04  # m short of a request that reveals a limitation
    relax_margin: 0.03         # m past a constraint that relaxes it
    initial_confidence: 1.0
    selection_strategy: nearest   # or uniform (the paper's sampling)
    min_move: 0.08             # m; smaller moves are within the tolerance anyway
    max_requests: 12
    max_unanswered: 2
    max_replans: 20
    max_selection_attempts: 5
    watchdog_timeout: 0.3      # s without body parts before the arm halts
    # s without /user/motion or a supervised node's heartbeat before the arm halts
    supervision_timeout: 0.12
    respond_within: 10.0       # s to start moving after a request
    request_timeout: 60.0      # s to finish it
    # Every wait has a bound; when it runs out the arm halts and the episode tries again
    # or ends naming what did not answer.
    still_timeout: 60.0        # s for the person to hold still (and be seen)
    plan_timeout: 10.0         # s for the planner to answer a plan request
    plan_attempts: 3           # unanswered plan requests in a row before giving up
    accept_timeout: 2.0        # s for the arm driver to report "executing"
    execution_margin: 5.0      # s past a trajectory's duration for its end
    driver_attempts: 2         # failed trajectories in a row before giving up
    release_timeout: 5.0       # s for the gripper to confirm a release
    verdict_margin: 5.0        # s past request_timeout for vision's verdict
    clock_jump: 1.0            # s the clock may step back before the episode ends
    retry_delay: 0.5           # s before a trajectory the arm refused or stopped is replanned
    # A goal out of reach with a body part or arm point moved since the reachability map
    # was made (an arm held forward) asks arm_planner for the map again, for the person as
    # now seen, before the arm first reaches a goal.
    map_point_tolerance: 0.05  # m on an axis, relative to the anchor (as arm_planner's maps)
    max_map_requests: 2        # maps asked again in one episode, at most (0: never)
    map_timeout: 30.0          # s for such a map
    # The arm moves only while these nodes' /dressing/alive heartbeats are fresh.
    supervised_nodes: [arm_planner, constraint_kb]
    outbox_path: ''            # empty: $ROS_HOME/baxter_dressing/executive_outbox.json
    seed: 0
