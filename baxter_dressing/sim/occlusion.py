# SPDX-License-Identifier: Apache-2.0
"""
What the simulated Kinect cannot see: joints behind the robot's arm.

A depth camera sees a joint only if nothing lies on the line from the lens to it. The arm
is a chain of capsules (robot_model.right_arm_capsules: each link from its joint to the
next, with the link's radius); a joint is hidden when that line passes through a capsule
in front of the joint.
"""

import numpy as np


def _closest_parameters(p0, p1, q0, q1):
    """Return (s, t) in [0, 1] of the closest points of segments p0-p1 and q0-q1."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f = d1 @ d1, d2 @ d2, d2 @ r
    if a <= 1e-12 and e <= 1e-12:
        return 0.0, 0.0
    if a <= 1e-12:
        return 0.0, float(np.clip(f / e, 0.0, 1.0))
    c = d1 @ r
    if e <= 1e-12:
        return float(np.clip(-c / a, 0.0, 1.0)), 0.0
    b = d1 @ d2
    denominator = a * e - b * b
    s = float(np.clip((b * f - c * e) / denominator, 0.0, 1.0)) if denominator > 1e-12 else 0.0
    t = (b * s + f) / e
    if t < 0.0:
        return float(np.clip(-c / a, 0.0, 1.0)), 0.0
    if t > 1.0:
        return float(np.clip((b - c) / a, 0.0, 1.0)), 1.0
    return s, t


def hidden_joints(joints, camera, capsules):
    """
    Return a (N,) bool array: True where the line of sight to a joint passes through a capsule.

    ``joints`` (N, 3) and ``camera`` (3,) in the capsules' frame. A capsule counts only in
    front of the joint (nearer the camera by more than its radius): a hand touching the
    gripper is still seen.
    """
    joints = np.asarray(joints, dtype=float)
    camera = np.asarray(camera, dtype=float)
    hidden = np.zeros(len(joints), dtype=bool)
    for index, joint in enumerate(joints):
        length = float(np.linalg.norm(joint - camera))
        for start, end, radius in capsules:
            s, t = _closest_parameters(camera, joint, start, end)
            on_ray = camera + s * (joint - camera)
            on_capsule = start + t * (end - start)
            if (np.linalg.norm(on_ray - on_capsule) < radius
                    and s * length < length - radius):
                hidden[index] = True
                break
    return hidden
