# A backpack worn on the front: the robot holds each strap loop near a hand, the
# person puts that hand through, the robot slides the strap up the arm to the shoulder and
# lets go of it there. The shoulder goals are in the person's heading frame (x out of the
# chest, y to the person's left, z up), so they turn with the person. The strap goals sit
# at the hand (at: hand), wherever the arm is held: hanging, bent, crossed or raised, the loop
# (0.15 m under the gripper) hangs 0.18 m from the hand toward the robot and 0.04 m above
# it, where the hand's swing takes it: about 0.15 m (bent) to 0.25 m (hanging) for the
# arm's centre to move 0.10 m, and the loop's radius is 0.10 m. The gripper points down at
# 45 degrees, so its wrist and forearm are above and behind the loop, out of the way of a
# hand that swings on past it (measured on the simulated people: 5 cm or more between the
# hand and any link behind the gripper at the asked step, 1 cm at a 40 % overshoot;
# formerly held level 0.14 m away, a hanging arm's hand swung into the wrist and pushed it).
# The strap's loop hangs 0.15 m under the gripper (sim/backpack.py): at the shoulder goals
# the gripper is 0.15 m above the shoulder joint and 0.05 m in front of it (at: shoulder),
# whatever the person's size. (Placed from the torso, as it once was, the 1.62 m person's
# 0.21 m to the side and 0.21 m up left the loop 4-5 cm short of a 1.9-2.0 m person's
# shoulder before the goal's tolerance, and a strap loose: the population run of issue 16.)
name: backpack
description: Help the person put both arms through a backpack's straps.
anchor_part: torso
goals:
  - name: right_strap_at_hand
    body_part: right_arm
    at: hand
    # In the robot's axes: the hand goes through toward the robot (a "forwards" step is
    # toward it, along -x, whichever way the person is turned), so the loop waits there.
    frame: base
    offset: [-0.18, 0.0, 0.19]
    # Gripper z pointing at the person and down (+x and -z, 45 degrees): 135 degrees about y.
    orientation: [0.0, 0.9238795, 0.0, 0.3826834]
    tolerance: [0.04, 0.04, 0.04, 0.25, 0.25, 0.25, 0.25]
    user_step:
      action: forwards
      body_part: right_arm
      amount: 0.10  # the arm's centre; the hand swings about twice as far, into the loop
      text: Please put your right hand through the strap I am holding.
      # The hand must come within 0.09 m of the loop's centre, 0.15 m under the gripper as
      # the driver measures it (the loop's radius is 0.10 m; 1 cm for vision), whatever
      # the arm's centre did: not, the strap is held where the hand is now and the step
      # asked again; stopped short, the robot brings the loop over the hand (once). A hand
      # seen in fewer than 3 frames: vision's verdict on the arm decides. A driver that does
      # not publish the gripper's pose: the goal reached, and 0.04 m more (docs/interfaces.md).
      through: {below_gripper: 0.15, within: 0.09}
  - name: right_strap_at_shoulder
    body_part: right_arm
    at: shoulder
    frame: heading
    offset: [0.05, 0.0, 0.15]
    orientation: [0.0, -0.7071068, 0.0, 0.7071068]
    tolerance: [0.04, 0.04, 0.04, 0.25, 0.25, 0.25, 0.25]
    release: true  # let go of the right strap: it stays on the shoulder
  - name: left_strap_at_hand
    body_part: left_arm
    at: hand
    frame: base
    offset: [-0.18, 0.0, 0.19]
    orientation: [0.0, 0.9238795, 0.0, 0.3826834]
    tolerance: [0.04, 0.04, 0.04, 0.25, 0.25, 0.25, 0.25]
    user_step:
      action: forwards
      body_part: left_arm
      amount: 0.10  # the arm's centre; the hand swings about twice as far, into the loop
      text: Please put your left hand through the strap I am holding.
      # The hand must come within 0.09 m of the loop's centre, 0.15 m under the gripper as
      # the driver measures it (the loop's radius is 0.10 m; 1 cm for vision), whatever
      # the arm's centre did: not, the strap is held where the hand is now and the step
      # asked again; stopped short, the robot brings the loop over the hand (once). A hand
      # seen in fewer than 3 frames: vision's verdict on the arm decides. A driver that does
      # not publish the gripper's pose: the goal reached, and 0.04 m more (docs/interfaces.md).
      through: {below_gripper: 0.15, within: 0.09}
  - name: left_strap_at_shoulder
    body_part: left_arm
    at: shoulder
    frame: heading
    offset: [0.05, 0.0, 0.15]
    orientation: [0.0, -0.7071068, 0.0, 0.7071068]
    tolerance: [0.04, 0.04, 0.04, 0.25, 0.25, 0.25, 0.25]
    release: true
