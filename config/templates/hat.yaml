# The paper's hat task (Klee et al., section 4): one goal, Baxter's right gripper pointing
# straight out (its z axis along base +x), 10 cm above the head body part.
name: hat
description: Put a hat on the person's head.
anchor_part: head
goals:
  - name: above_head
    body_part: head
    frame: base
    offset: [0.0, 0.0, 0.10]
    # Gripper z along base +x: a quarter turn about y.
    orientation: [0.0, 0.7071068, 0.0, 0.7071068]
    # x, y, z (m), qx, qy, qz, qw
    tolerance: [0.03, 0.03, 0.02, 0.15, 0.15, 0.15, 0.15]
    release: true
