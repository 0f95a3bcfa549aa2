# SPDX-License-Identifier: Apache-2.0
"""
The camera's line of sight to the person, and which arm states block it.

The paper's main vision problem was the robot's arm occluding the Kinect's view (Klee et
al., section 4.1), and it suggests planning around it. The arm is the capsules of
robot_model (one per link, and the gripper with the garment); the person is seen along
the segments from the camera to the points that vision needs (the head and the torso). A
state occludes when a capsule comes within its radius of such a segment, in front of the
point (nearer the camera than the point by more than the radius), as the simulated
Kinect (sim/occlusion.py) decides for each joint.

Plain numpy, many states at once, without pybullet or ROS.
"""

from baxter_dressing.robot_model import (
    ARM_CHAIN, arm_frames_batch, CAPSULE_RADIUS, GRIPPER_RADIUS, GRIPPER_TIP_OFFSET)
import numpy as np

EPSILON = 1e-12
# The radius of each capsule from point i to point i + 1: the seven links, then the gripper.
CAPSULE_RADII = np.array([CAPSULE_RADIUS[entry[1]] for entry in ARM_CHAIN] + [GRIPPER_RADIUS],
                         dtype=float)
CAPSULE_RADII.setflags(write=False)


def arm_capsules_batch(positions, side='right'):
    """
    Return (points, radii) of the arm's capsules for (N, 7) joint positions.

    ``points`` is (N, 9, 3): the seven joints' origins, the hand, and the gripper tip;
    capsule i runs from point i to point i + 1 with radius ``radii[i]`` (8 capsules).
    """
    frames = arm_frames_batch(positions, side)
    origins = frames[:, :, :3, 3]
    tips = frames[:, 7, :3, 3] + frames[:, 7, :3, 2] * GRIPPER_TIP_OFFSET
    points = np.concatenate([origins, tips[:, None, :]], axis=1)
    return points, CAPSULE_RADII


def closest_between_segments(p0, p1, q0, q1):
    """
    Return (distance, s): the closest approach of segments p0-p1 and q0-q1, broadcast.

    ``s`` in [0, 1] is where on p0-p1 the closest point lies. Arrays of shape (..., 3);
    degenerate segments (a point) are handled.
    """
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.einsum('...i,...i->...', d1, d1)
    e = np.einsum('...i,...i->...', d2, d2)
    f = np.einsum('...i,...i->...', d2, r)
    c = np.einsum('...i,...i->...', d1, r)
    b = np.einsum('...i,...i->...', d1, d2)
    a_safe, e_safe = np.maximum(a, EPSILON), np.maximum(e, EPSILON)
    denominator = a * e - b * b
    s = np.where(denominator > EPSILON,
                 np.clip((b * f - c * e) / np.maximum(denominator, EPSILON), 0.0, 1.0), 0.0)
    t = (b * s + f) / e_safe
    # t outside [0, 1]: clamp it and take s again for the clamped end.
    below, above = t < 0.0, t > 1.0
    s = np.where(below, np.clip(-c / a_safe, 0.0, 1.0), s)
    s = np.where(above, np.clip((b - c) / a_safe, 0.0, 1.0), s)
    t = np.clip(t, 0.0, 1.0)
    s = np.where(a <= EPSILON, 0.0, s)
    t = np.where(a <= EPSILON, np.clip(f / e_safe, 0.0, 1.0), t)
    t = np.where(e <= EPSILON, 0.0, t)
    s = np.where(e <= EPSILON, np.where(a > EPSILON, np.clip(-c / a_safe, 0.0, 1.0), 0.0),
                 s)
    gap = (p0 + s[..., None] * d1) - (q0 + t[..., None] * d2)
    return np.linalg.norm(gap, axis=-1), s


def occluding_states(positions, camera, targets, side='right', points=None):
    """
    Return an (N,) bool array: True where the arm blocks the camera's view of a target.

    ``positions`` (N, 7) joint vectors, ``camera`` (3,) and ``targets`` (T, 3) in ``base``;
    ``points`` the capsules' (N, 9, 3) points when the caller has them (arm_capsules_batch's,
    or compiled_ik.chain_points').
    """
    positions = np.asarray(positions, dtype=float).reshape(-1, 7)
    targets = np.asarray(targets, dtype=float).reshape(-1, 3)
    camera = np.asarray(camera, dtype=float)
    if not len(positions) or not len(targets):
        return np.zeros(len(positions), dtype=bool)
    if points is None:
        points, radii = arm_capsules_batch(positions, side)
    else:
        points, radii = np.asarray(points, dtype=float), CAPSULE_RADII
    starts = points[:, None, :-1, :]        # (N, 1, K, 3)
    ends = points[:, None, 1:, :]
    sight_ends = targets[None, :, None, :]  # (1, T, 1, 3)
    distance, s = closest_between_segments(camera, sight_ends, starts, ends)
    lengths = np.linalg.norm(targets - camera, axis=1)[None, :, None]
    blocked = (distance < radii) & (s * lengths < lengths - radii)
    return blocked.any(axis=(1, 2))


def occluded_fraction(positions, camera, targets, side='right', points=None):
    """Return the share (0 to 1) of the states that block the view of any target."""
    blocked = occluding_states(positions, camera, targets, side, points)
    return float(blocked.mean()) if len(blocked) else 0.0
