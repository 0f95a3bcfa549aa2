# SPDX-License-Identifier: Apache-2.0
"""
The Baxter robot model in one place: joints, limits, kinematics, collision geometry.

Numbers are those of the public baxter_description URDF (release 1.2.0) as listed in the
project's facts. The URDF writer (``sim/baxter_urdf.py``), the planner, the simulated arm,
the ros2_control bridge and the driver checker all read them from here, so no layer
reaches into another for the robot. ``tip_position`` is the right gripper tip's forward
kinematics in plain numpy (the same chain the URDF describes; a test compares the two), and
``arm_frames_batch`` the same for many joint vectors of either arm at once.
"""

import math

import numpy as np

HALF_PI = math.pi / 2.0
ARM_JOINTS = ('s0', 's1', 'e0', 'e1', 'w0', 'w1', 'w2')
NEUTRAL_POSITIONS = (0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0)
GRIPPER_TIP_OFFSET = 0.120  # right_gripper beyond right_hand along z

# name, child link, xyz, rpy, lower, upper, velocity, effort, child mass
ARM_CHAIN = (
    ('s0', 'upper_shoulder', (0.055695, 0.0, 0.011038), (0.0, 0.0, 0.0),
     -1.70167993878, 1.70167993878, 1.5, 50.0, 5.70044),
    ('s1', 'lower_shoulder', (0.069, 0.0, 0.27035), (-HALF_PI, 0.0, 0.0),
     -2.147, 1.047, 1.5, 50.0, 3.22698),
    ('e0', 'upper_elbow', (0.102, 0.0, 0.0), (HALF_PI, 0.0, HALF_PI),
     -3.05417993878, 3.05417993878, 1.5, 50.0, 4.31272),
    ('e1', 'lower_elbow', (0.069, 0.0, 0.26242), (-HALF_PI, -HALF_PI, 0.0),
     -0.05, 2.618, 1.5, 50.0, 2.07206),
    ('w0', 'upper_forearm', (0.10359, 0.0, 0.0), (HALF_PI, 0.0, HALF_PI),
     -3.059, 3.059, 4.0, 15.0, 2.24665),
    ('w1', 'lower_forearm', (0.01, 0.0, 0.2707), (-HALF_PI, -HALF_PI, 0.0),
     -HALF_PI, 2.094, 4.0, 15.0, 1.60979),
    ('w2', 'wrist', (0.115975, 0.0, 0.0), (HALF_PI, 0.0, HALF_PI),
     -3.059, 3.059, 4.0, 15.0, 0.35093),
)
HAND_OFFSET = (0.0, 0.0, 0.11355)
HAND_MASS = 0.19125
# The hand is a cylinder on the wrist's mounting plate; the gripper base (its fingers) a box
# on top of it, each along the hand's z axis from its own frame's origin.
HAND_RADIUS, HAND_LENGTH = 0.045, 0.025
FINGERS_SIZE = (0.04, 0.11, 0.095)
# Capsule radius of each link, from its joint to the next joint's origin.
CAPSULE_RADIUS = {
    'upper_shoulder': 0.08, 'lower_shoulder': 0.08, 'upper_elbow': 0.08,
    'lower_elbow': 0.075, 'upper_forearm': 0.075, 'lower_forearm': 0.075, 'wrist': 0.06,
}
MOUNT_XYZ = (0.024645, 0.219645, 0.118588)
MOUNT_YAW = 0.7854

# The torso box is the envelope of the whole torso, shoulders included, so the links that
# sit inside it are never checked against it (as an SRDF's disabled collision pairs).
LINKS_INSIDE_TORSO = ('upper_shoulder', 'lower_shoulder', 'upper_elbow')
# Links this many joints apart or fewer touch by construction and are not checked.
ADJACENT_HOPS = 2

TORSO_BOX = ((-0.218, 0.200), (-0.336, 0.336), (-0.062, 0.875))
PEDESTAL_BOX = ((-0.502, 0.417), (-0.416, 0.416), (-0.924, -0.062))
HEAD_SPHERES = ((0.04, 0.04, 0.75), (0.04, -0.04, 0.75))
HEAD_RADIUS = 0.22
TORSO_MASS, PEDESTAL_MASS, HEAD_MASS = 35.336, 60.864, 0.548
SCREEN_SIZE = (0.02, 0.24, 0.16)  # the head's display, facing +x
SCREEN_XYZ = (0.26, 0.0, 0.74)

# The dressing arm's joints as ROS names them, and their limits, in ARM_JOINTS order.
RIGHT_ARM_JOINTS = tuple(f'right_{name}' for name in ARM_JOINTS)
ALL_JOINTS = tuple(f'{side}_{name}' for side in ('left', 'right') for name in ARM_JOINTS)
LOWER_LIMITS = tuple(entry[4] for entry in ARM_CHAIN)
UPPER_LIMITS = tuple(entry[5] for entry in ARM_CHAIN)
VELOCITY_LIMITS = tuple(entry[6] for entry in ARM_CHAIN)
MAX_TIP_SPEED = 0.25  # m/s at the gripper: ISO 10218-1 reduced speed
# m: how far these kinematics' tip may stand from the URDF's, whose angles have six digits
# (1.5708 for a right angle), as pybullet reads it.
TIP_DISAGREEMENT = 3e-5


def _transform(xyz, rpy):
    """Return the 4x4 transform of a URDF origin (fixed-axis roll, pitch, yaw)."""
    roll, pitch, yaw = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch),
                              math.sin(pitch), math.cos(yaw), math.sin(yaw))
    matrix = np.eye(4)
    matrix[:3, :3] = [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                      [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                      [-sp, cp * sr, cp * cr]]
    matrix[:3, 3] = xyz
    return matrix


_MOUNT = _transform((MOUNT_XYZ[0], -MOUNT_XYZ[1], MOUNT_XYZ[2]), (0.0, 0.0, -MOUNT_YAW))
_ORIGINS = [_transform(entry[2], entry[3]) for entry in ARM_CHAIN]
_TIP = _transform((HAND_OFFSET[0], HAND_OFFSET[1], HAND_OFFSET[2] + GRIPPER_TIP_OFFSET),
                  (0.0, 0.0, 0.0))


def right_arm_frames(positions):
    """Return the 4x4 transforms in ``base`` of each right-arm joint and of the tip."""
    frame = _MOUNT.copy()
    frames = []
    for origin, angle in zip(_ORIGINS, positions):
        frame = frame @ origin
        turn = np.eye(4)
        cosine, sine = math.cos(angle), math.sin(angle)
        turn[:2, :2] = [[cosine, -sine], [sine, cosine]]
        frame = frame @ turn
        frames.append(frame)
    frames.append(frame @ _TIP)
    return frames


def tip_position(positions):
    """Return the right gripper tip (``right_gripper``) in ``base`` for 7 joint positions."""
    return right_arm_frames(positions)[-1][:3, 3].copy()


# The gripper and the garment it holds, from the wrist to the tip.
GRIPPER_RADIUS = 0.05


def right_arm_capsules(positions):
    """Return [(start, end, radius)] in ``base``: the right arm's links for 7 joint positions."""
    origins = [frame[:3, 3] for frame in right_arm_frames(positions)]
    radii = [CAPSULE_RADIUS[entry[1]] for entry in ARM_CHAIN] + [GRIPPER_RADIUS]
    return [(origins[i], origins[i + 1], radii[i]) for i in range(len(origins) - 1)
            if np.linalg.norm(origins[i + 1] - origins[i]) > 1e-6]


def _mount(side):
    sign = -1.0 if side == 'right' else 1.0
    return _transform((MOUNT_XYZ[0], sign * MOUNT_XYZ[1], MOUNT_XYZ[2]),
                      (0.0, 0.0, sign * MOUNT_YAW))


def chain_transforms(side='right'):
    """Return (mount (4, 4), joint origins (7, 4, 4)): the fixed transforms of an arm's chain."""
    return _mount(side), np.array(_ORIGINS)


def _signed_columns(rotation):
    """
    Return [(source column, sign)] for each column of ``rotation``, or None.

    The URDF's fixed joint rotations are right angles: each column of R @ O is then a
    column of R, signed, and the batched kinematics take it without a product.
    """
    picked = []
    for column in range(3):
        nonzero = np.flatnonzero(np.abs(rotation[:, column]) > 1e-9)
        if len(nonzero) != 1 or abs(abs(rotation[nonzero[0], column]) - 1.0) > 1e-9:
            return None
        picked.append((int(nonzero[0]), float(np.sign(rotation[nonzero[0], column]))))
    return picked


_FIXED_COLUMNS = [_signed_columns(origin[:3, :3]) for origin in _ORIGINS]
_OFFSET_AXES = [tuple(np.flatnonzero(origin[:3, 3] != 0.0)) for origin in _ORIGINS]


def arm_chain_batch(positions, side='right', dtype=float, axes=False):
    """
    Return (origins, hand) of the arm's frames for (N, 7) joint positions, by component.

    ``origins`` is (9, 3, N): each joint's link (ARM_CHAIN order), the hand (on the wrist's
    mounting plate) and the gripper tip; ``hand`` is (3, 3, N): the hand's rotation, its
    axes first (``hand[k]`` is column k). Components last, so each step of the chain is a
    few products on contiguous rows: numpy's stacked 3 x 3 products cost more than the
    arithmetic. ``dtype`` float32 halves the cost. With ``axes`` a third array (7, 3, N)
    holds each joint's axis (its link's z axis), for Jacobians.
    """
    positions = np.asarray(positions, dtype=dtype).reshape(-1, 7)
    count = len(positions)
    cosines, sines = np.cos(positions.T), np.sin(positions.T)
    mount = _mount(side).astype(dtype)
    columns = [np.repeat(mount[:3, k, None], count, axis=1) for k in range(3)]
    translation = np.repeat(mount[:3, 3, None], count, axis=1)
    origins = np.empty((9, 3, count), dtype=dtype)
    joint_axes = np.empty((7, 3, count), dtype=dtype) if axes else None
    for index, origin in enumerate(_ORIGINS):
        for axis in _OFFSET_AXES[index]:
            translation = translation + columns[axis] * dtype(origin[axis, 3])
        picked = _FIXED_COLUMNS[index]
        if picked is None:
            fixed = [sum(columns[j] * dtype(origin[j, k]) for j in range(3)) for k in range(3)]
            signs = (1.0, 1.0, 1.0)
        else:
            fixed = [columns[j] for j, _ in picked]
            signs = [sign for _, sign in picked]
        cosine, sine = cosines[index], sines[index]
        # The joint turns about its own z: columns x and y mix, z stays.
        if signs[0] < 0.0:
            fixed[0] = -fixed[0]
        if signs[1] < 0.0:
            fixed[1] = -fixed[1]
        columns = [fixed[0] * cosine + fixed[1] * sine, fixed[1] * cosine - fixed[0] * sine,
                   fixed[2] if signs[2] > 0.0 else -fixed[2]]
        origins[index] = translation
        if axes:
            joint_axes[index] = columns[2]
    origins[7] = translation
    for axis in np.flatnonzero(np.asarray(HAND_OFFSET) != 0.0):
        origins[7] = origins[7] + columns[axis] * dtype(HAND_OFFSET[axis])
    origins[8] = origins[7] + columns[2] * dtype(GRIPPER_TIP_OFFSET)
    if axes:
        return origins, np.array(columns), joint_axes
    return origins, np.array(columns)


def arm_frames_batch(positions, side='right'):
    """
    Return the (N, 8, 4, 4) transforms in ``base`` of each joint's link and of the hand.

    ``positions`` is (N, 7): one joint vector a row. Frame i is the link of ARM_CHAIN[i]
    (the joint turned), frame 7 the hand (``<side>_hand``, on the wrist's mounting plate).
    """
    positions = np.asarray(positions, dtype=float).reshape(-1, 7)
    count = len(positions)
    cosines, sines = np.cos(positions), np.sin(positions)
    frames = np.empty((count, 8, 4, 4))
    rotation = np.broadcast_to(_mount(side)[:3, :3], (count, 3, 3))
    translation = np.broadcast_to(_mount(side)[:3, 3], (count, 3))
    for index, origin in enumerate(_ORIGINS):
        translation = translation + rotation @ origin[:3, 3]
        fixed = rotation @ origin[:3, :3]
        cosine, sine = cosines[:, index, None], sines[:, index, None]
        # The joint turns about its own z: columns x and y mix, z stays.
        rotation = frames[:, index, :3, :3]
        rotation[:, :, 0] = fixed[:, :, 0] * cosine + fixed[:, :, 1] * sine
        rotation[:, :, 1] = fixed[:, :, 1] * cosine - fixed[:, :, 0] * sine
        rotation[:, :, 2] = fixed[:, :, 2]
        frames[:, index, :3, 3] = translation
    frames[:, 7, :3, :3] = rotation
    frames[:, 7, :3, 3] = translation + rotation @ np.asarray(HAND_OFFSET)
    frames[:, :, 3, :3] = 0.0
    frames[:, :, 3, 3] = 1.0
    return frames


def tip_positions_batch(positions, side='right'):
    """Return the (N, 3) gripper tips (``<side>_gripper``) in ``base`` for (N, 7) positions."""
    hands = arm_frames_batch(positions, side)[:, 7]
    return hands[:, :3, 3] + hands[:, :3, 2] * GRIPPER_TIP_OFFSET


# m: the longest the chain from the s1 joint to the gripper tip can stretch (each offset at
# full length, in a line), so the tip never stands further than this from the s1 joint.
REACH_FROM_S1 = (sum(float(np.linalg.norm(entry[2])) for entry in ARM_CHAIN[2:])
                 + HAND_OFFSET[2] + GRIPPER_TIP_OFFSET)


def tip_can_reach(position, slack=0.0, side='right'):
    """
    Return False when no joint positions put the gripper tip within ``slack`` of ``position``.

    The s1 joint turns with s0 on a circle about s0's axis; the tip stands within
    REACH_FROM_S1 of it. A necessary condition, not a sufficient one (joint limits and
    orientation are not considered): IK is spared goals plainly out of reach.
    """
    mount = _mount(side)
    local = mount[:3, :3].T @ (np.asarray(position, dtype=float) - mount[:3, 3])
    s0_origin, s1_offset = np.asarray(ARM_CHAIN[0][2]), np.asarray(ARM_CHAIN[1][2])
    relative = local - s0_origin
    circle_radius = math.hypot(s1_offset[0], s1_offset[1])
    radial = math.hypot(relative[0], relative[1])
    to_circle = math.hypot(radial - circle_radius, relative[2] - s1_offset[2])
    return to_circle <= REACH_FROM_S1 + slack
