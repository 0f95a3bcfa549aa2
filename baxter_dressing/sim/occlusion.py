# SPDX-License-Identifier: Apache-2.0
"""
What the simulated Kinect cannot see: joints behind the robot's arm and the garment it holds.

A depth camera sees a joint only if nothing lies on the line from the lens to it. The arm
is a chain of capsules (robot_model.right_arm_capsules: each link from its joint to the
next, with the link's radius); the garment in the gripper is a few more (garment_capsules:
the hat's crown and rim, or the strap and its loop hanging under the gripper). A joint is
hidden when that line passes through a capsule in front of the joint.
"""

import math

from baxter_dressing.core.geometry import matrix_from_quaternion
from baxter_dressing.sim.backpack import LOOP_DROP, LOOP_RADIUS
from baxter_dressing.sim.hat_shape import HAT_HEIGHT, HAT_RADIUS
import numpy as np

# The hat hangs level (crown up) when the gripper has this orientation, as arm_world holds it.
HAT_LEVEL_TIP = (0.0, 0.7071068, 0.0, 0.7071068)
STRAP_HALF_WIDTH = 0.02  # m: half a strap's width, the radius of its capsules
LOOP_SEGMENTS = 8
HELD_KINDS = ('hat', 'strap')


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


def garment_capsules(kind, tip_frame):
    """
    Return [(start, end, radius)] in ``base``: the garment held at the gripper tip.

    ``kind`` is ``hat``, ``strap`` or None (the gripper is empty); ``tip_frame`` the tip's
    4x4 transform in ``base`` (robot_model.right_arm_frames(...)[-1]). The hat is a
    cylinder of HAT_RADIUS and HAT_HEIGHT, rim centred on the tip, level when the tip has
    HAT_LEVEL_TIP: two crossed capsules of half its height fill it. The strap runs from
    the tip down to its loop, LOOP_RADIUS across, centred LOOP_DROP under the tip, in the
    vertical plane across the robot's x axis (the hand passes through toward the robot).
    """
    if kind is None:
        return []
    if kind not in HELD_KINDS:
        raise ValueError(f'unknown held garment {kind!r}; expected one of {HELD_KINDS}')
    tip_frame = np.asarray(tip_frame, dtype=float)
    tip = tip_frame[:3, 3]
    if kind == 'hat':
        rotation = tip_frame[:3, :3] @ matrix_from_quaternion(HAT_LEVEL_TIP).T
        radius = HAT_HEIGHT / 2.0
        centre = tip + rotation @ (0.0, 0.0, radius)
        reach = HAT_RADIUS - radius
        return [(centre - reach * rotation[:, axis], centre + reach * rotation[:, axis], radius)
                for axis in (0, 1)]
    loop_centre = tip - (0.0, 0.0, LOOP_DROP)
    angles = [2.0 * math.pi * k / LOOP_SEGMENTS for k in range(LOOP_SEGMENTS + 1)]
    ring = [loop_centre + LOOP_RADIUS * np.array((0.0, math.cos(a), math.sin(a)))
            for a in angles]
    strap = [(tip, loop_centre + (0.0, 0.0, LOOP_RADIUS), STRAP_HALF_WIDTH)]
    return strap + [(a, b, STRAP_HALF_WIDTH) for a, b in zip(ring[:-1], ring[1:])]


def held_garment(record):
    """
    Return what the gripper holds by a /sim/garment record: ``hat``, ``strap`` or None.

    The hat while its state is ``held``; a backpack's strap while one is ``held`` (waiting
    for the hand) or ``threaded`` (being pulled up the arm).
    """
    if record.garment == 'hat':
        return 'hat' if record.state == 'held' else None
    if record.garment == 'backpack':
        states = [part.rsplit(' ', 1)[-1] for part in record.state.split(',')]
        return 'strap' if any(state in ('held', 'threaded') for state in states) else None
    return None
