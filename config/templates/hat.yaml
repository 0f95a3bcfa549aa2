# The paper's hat task (Klee et al., section 4): one goal, Baxter's right gripper pointing
# straight out (its z axis along base +x), 10 cm above the head body part.
name: hat
description: Put a hat on the person's head.
anchor_part: head
goals:
  - name: above_head
    body_part: head
    frame: base
    # 10 cm above the head joint (the paper's), and no lower: the tolerance box is 10-12 cm
    # above and -1 to +3 cm forward, because with the gripper pointing straight out the wrist
    # is 12-23 cm behind the tip and a lower or further back tip puts it against the head.
    offset: [0.01, 0.0, 0.11]
    # Gripper z along base +x: a quarter turn about y.
    orientation: [0.0, 0.7071068, 0.0, 0.7071068]
    # x, y, z (m), qx, qy, qz, qw
    tolerance: [0.02, 0.03, 0.01, 0.15, 0.15, 0.15, 0.15]
    release: true
