# Parameters of the executive node.
executive:
  ros__parameters:
    template: hat              # a name in config/templates or a path
    user_id: default
    auto_start: false          # true: start once the person is seen (ros2 launch)
    frame_id: base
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
    watchdog_timeout: 0.5      # s without body parts before the arm halts
    respond_within: 10.0       # s to start moving after a request
    request_timeout: 60.0      # s to finish it
    seed: 0
