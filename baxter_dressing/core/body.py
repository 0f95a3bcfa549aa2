# SPDX-License-Identifier: Apache-2.0
"""
Body parts from the 15 OpenNI skeleton joints (Klee et al., section 3.1).

The vision module models a person as B = {head, torso, left_arm, right_arm}, each with a
position (x, y, z) and an orientation computed from consecutive joints. Left and right are
the person's own.

Body-part frames: z runs along the part (neck to head for the head, torso to neck for the
torso, shoulder to elbow for an arm); y points toward the person's left (for the arms:
toward the forearm's bend); x completes a right-handed frame, so for head and torso it points
out of the person's face and chest.
"""

from baxter_dressing.core.geometry import (
    frame_from_axes, matrix_from_quaternion, quaternion_from_matrix, yaw_of_quaternion)
from baxter_dressing.core.poses import Pose
import numpy as np

SKELETON_JOINTS = (
    'head', 'neck', 'torso',
    'left_shoulder', 'left_elbow', 'left_hand',
    'right_shoulder', 'right_elbow', 'right_hand',
    'left_hip', 'left_knee', 'left_foot',
    'right_hip', 'right_knee', 'right_foot',
)
JOINT_INDEX = {name: index for index, name in enumerate(SKELETON_JOINTS)}

BODY_PARTS = ('head', 'torso', 'left_arm', 'right_arm')
# The joints that place each part: a part is still when all of them are (core/motion.py).
PART_JOINTS = {
    'head': ('head', 'neck'),
    'torso': ('neck', 'torso', 'left_shoulder', 'right_shoulder', 'left_hip', 'right_hip'),
    'left_arm': ('left_shoulder', 'left_elbow', 'left_hand'),
    'right_arm': ('right_shoulder', 'right_elbow', 'right_hand'),
}

# Points of the body a template goal may be placed at besides a part's centre, by arm: the
# hand (a strap held in front of it) and the shoulder (a strap let go on it, wherever a
# person of any size has it). Kept beside the parts under these keys.
HAND_POINTS = {'left_arm': 'left_hand', 'right_arm': 'right_hand'}
SHOULDER_POINTS = {'left_arm': 'left_shoulder', 'right_arm': 'right_shoulder'}
ARM_POINTS = {'hand': HAND_POINTS, 'shoulder': SHOULDER_POINTS}

# Further than this from the torso joint no joint of an adult can be.
MAX_JOINT_DISTANCE_FROM_TORSO = 1.5


class SkeletonError(ValueError):
    """A skeleton that cannot be a tracked person; the message says why."""


def check_body_part(name):
    """Return ``name`` if it is a known body part, else raise ValueError naming the choices."""
    if name not in BODY_PARTS:
        raise ValueError(f'unknown body part {name!r}; expected one of {", ".join(BODY_PARTS)}')
    return name


# Joints joined by a bone; two of them closer than MIN_BONE is no person.
BONES = (('head', 'neck'), ('neck', 'torso'), ('left_shoulder', 'left_elbow'),
         ('left_elbow', 'left_hand'), ('right_shoulder', 'right_elbow'),
         ('right_elbow', 'right_hand'), ('left_hip', 'left_knee'), ('left_knee', 'left_foot'),
         ('right_hip', 'right_knee'), ('right_knee', 'right_foot'))
MIN_BONE = 0.001  # m
_BONE_STARTS = [JOINT_INDEX[start] for start, _ in BONES]
_BONE_ENDS = [JOINT_INDEX[end] for _, end in BONES]


def _joint_array(joints):
    """Return the joints as a (15, 3) float array, or raise SkeletonError for another shape."""
    try:
        array = np.asarray(joints, dtype=float)
    except (TypeError, ValueError) as error:
        raise SkeletonError(f'joints are not numbers: {error}') from None
    if array.shape != (len(SKELETON_JOINTS), 3):
        raise SkeletonError(
            f'expected {len(SKELETON_JOINTS)} joints of 3 coordinates, got shape {array.shape}')
    return array


def validate_skeleton(joints):
    """Return the joints as a (15, 3) float array, or raise SkeletonError saying what is wrong."""
    array = _joint_array(joints)
    finite = np.isfinite(array).all(axis=1)
    if not finite.all():
        bad = [SKELETON_JOINTS[i] for i in np.flatnonzero(~finite)]
        raise SkeletonError(f'NaN or infinite coordinates in joints: {", ".join(bad)}')
    bones = np.linalg.norm(array[_BONE_STARTS] - array[_BONE_ENDS], axis=1)
    if (bones < MIN_BONE).any():
        start, end = BONES[int(np.argmax(bones < MIN_BONE))]
        raise SkeletonError(f'degenerate skeleton: {start} and {end} coincide (closer than '
                            f'{MIN_BONE * 1000:g} mm)')
    distances = np.linalg.norm(array - array[JOINT_INDEX['torso']], axis=1)
    far = [SKELETON_JOINTS[i] for i in np.flatnonzero(distances > MAX_JOINT_DISTANCE_FROM_TORSO)]
    if far:
        raise SkeletonError(
            f'joints further than {MAX_JOINT_DISTANCE_FROM_TORSO} m from the torso: '
            f'{", ".join(far)}')
    return array


# Joints a tracker may never see without the person being lost: the legs (a tracker in a
# seated or upper-body mode, feet below the camera's view). The rest must be seen once.
LEG_JOINTS = ('left_knee', 'left_foot', 'right_knee', 'right_foot')
# Stature fractions (Drillis and Contini via Winter; ../facts): the base of the neck and
# the hip joints above the floor standing, the thigh, the shank and the ankle's height.
_NECK_HEIGHT, _HIP_HEIGHT, _THIGH, _SHANK, _ANKLE_HEIGHT = 0.845, 0.530, 0.245, 0.246, 0.039
# A foot below a knee drops to the floor by at most this many shanks: a seated person's
# footrest or floor is at most about 1.3 shanks below the knee (a wheelchair's seat height).
_LONGEST_SHANK = 1.5


def _horizontal_unit(vector):
    flat = np.array([vector[0], vector[1], 0.0])
    norm = np.linalg.norm(flat)
    return flat / norm if norm > 1e-6 else None


def estimate_legs(joints, names, floor_z):
    """
    Return a copy of ``joints`` (15, 3) with the leg joints in ``names`` placed from the rest.

    For joints a tracker has never seen (``LEG_JOINTS`` only): the lengths come from the
    neck-to-hips distance (stature fractions), the person faces where their hips do, and the
    floor is at ``floor_z`` (in the joints' frame, z up). How high the hips are over the
    ankles, against a leg's length, says how the person stands: at 90 % of it or more
    (standing) the thigh hangs straight down; at 80 % or less (seated: a wheelchair's seat
    puts the hips at 53-75 % of a leg above the floor) it is horizontal, forward; between, it
    turns from one to the other. A foot is placed below its knee on the floor (below a
    seated person's knees the shank and the footrest down to it). A seen knee or foot is kept
    and the other joint of the leg placed from it. Raises ValueError for a name that is not
    a leg joint.
    """
    unknown = [name for name in names if name not in LEG_JOINTS]
    if unknown:
        raise ValueError(f'only leg joints are estimated, not {", ".join(unknown)}')
    j = np.array(joints, dtype=float)
    left_hip, right_hip = j[JOINT_INDEX['left_hip']], j[JOINT_INDEX['right_hip']]
    hips = (left_hip + right_hip) / 2.0
    stature = max(float(np.linalg.norm(j[JOINT_INDEX['neck']] - hips)), 0.05) / (
        _NECK_HEIGHT - _HIP_HEIGHT)
    thigh, shank = _THIGH * stature, _SHANK * stature
    ankle_z = floor_z + _ANKLE_HEIGHT * stature
    forward = _horizontal_unit(np.cross(left_hip - right_hip, (0.0, 0.0, 1.0)))
    if forward is None:  # hips one above the other: face the robot's base
        forward = _horizontal_unit(-hips)
    if forward is None:
        forward = np.array([-1.0, 0.0, 0.0])
    up = np.array([0.0, 0.0, 1.0])
    standing = (hips[2] - ankle_z) / (thigh + shank)
    thigh_angle = 0.5 * np.pi * float(np.clip((0.9 - standing) / 0.1, 0.0, 1.0))
    for side in ('left', 'right'):
        hip = j[JOINT_INDEX[f'{side}_hip']]
        knee_index, foot_index = JOINT_INDEX[f'{side}_knee'], JOINT_INDEX[f'{side}_foot']
        knee_unseen, foot_unseen = f'{side}_knee' in names, f'{side}_foot' in names
        if knee_unseen and foot_unseen:
            j[knee_index] = hip + thigh * (np.sin(thigh_angle) * forward
                                           - np.cos(thigh_angle) * up)
        if foot_unseen:
            knee = j[knee_index]
            # Down to the floor, but never more than a long shank: a floor_z set wrong must
            # not put a foot metres away (a joint 1.5 m from the torso rejects the frame).
            drop = float(np.clip(knee[2] - ankle_z, 0.02, _LONGEST_SHANK * shank))
            j[foot_index] = knee - drop * up
        elif knee_unseen:
            j[knee_index] = _bent_knee(hip, j[foot_index], thigh, shank, forward)
    return j


def _bent_knee(hip, foot, thigh, shank, forward):
    """Return the knee between a hip and a foot, bent forward (two-link, lengths kept)."""
    along = foot - hip
    reach = float(np.linalg.norm(along))
    if reach < 1e-6:
        return hip + forward * thigh
    unit = along / reach
    if reach >= thigh + shank or reach <= abs(thigh - shank):
        return hip + unit * reach * thigh / (thigh + shank)
    to_knee = (thigh ** 2 - shank ** 2 + reach ** 2) / (2.0 * reach)
    height = np.sqrt(max(thigh ** 2 - to_knee ** 2, 0.0))
    bend = forward - (forward @ unit) * unit
    if np.linalg.norm(bend) < 1e-6:
        bend = np.cross(unit, (0.0, 1.0, 0.0)) if abs(unit[1]) < 0.9 else np.cross(
            unit, (1.0, 0.0, 0.0))
    bend = bend / np.linalg.norm(bend)
    return hip + to_knee * unit + height * bend


def split_tracked(joints):
    """
    Return ((15, 3) array, tracked mask) of a frame in which hidden joints are all NaN.

    A joint the tracker does not see (occluded, low confidence) has all three coordinates
    NaN; any other non-finite coordinate is a malformed frame (SkeletonError).
    """
    array = _joint_array(joints)
    finite = np.isfinite(array)
    untracked = np.all(np.isnan(array), axis=1)
    bad = [SKELETON_JOINTS[i] for i in range(len(array))
           if not untracked[i] and not np.all(finite[i])]
    if bad:
        raise SkeletonError(f'NaN or infinite coordinates in joints: {", ".join(bad)} (a '
                            f'joint not tracked has all three coordinates NaN)')
    return array, ~untracked


def _part_frame(primary_z, *secondary_ys):
    """Return the frame with z along ``primary_z`` and y from the first usable secondary."""
    for secondary_y in secondary_ys:
        try:
            return tuple(quaternion_from_matrix(frame_from_axes(primary_z, secondary_y)))
        except ValueError:
            continue
    raise SkeletonError('degenerate skeleton: consecutive joints coincide')


def body_parts_from_skeleton(joints):
    """
    Return {body part: Pose} from 15 joints, all in the frame the joints are given in.

    Raises SkeletonError for a skeleton that fails ``validate_skeleton`` or is degenerate.
    """
    j = validate_skeleton(joints)

    def joint(name):
        return j[JOINT_INDEX[name]]

    across = joint('left_shoulder') - joint('right_shoulder')
    up = joint('neck') - joint('torso')
    parts = {
        'head': Pose(tuple(joint('head')),
                     _part_frame(joint('head') - joint('neck'), across, -up)),
        'torso': Pose(tuple(joint('torso')), _part_frame(up, across, -up)),
    }
    for side in ('left', 'right'):
        shoulder, elbow, hand = (joint(f'{side}_{name}') for name in ('shoulder', 'elbow', 'hand'))
        centre = (shoulder + elbow + hand) / 3.0
        # A straight arm (hanging, raised) has no bend to point y at: then y is the body's
        # up, or for an arm along that, the line across the shoulders.
        parts[f'{side}_arm'] = Pose(tuple(centre), _part_frame(elbow - shoulder, hand - elbow,
                                                               up, across))
    return parts


def hand_points(joints, tracked=None):
    """
    Return {'left_hand': Pose, 'right_hand': Pose} of the hands that are tracked.

    ``joints`` are the 15 joints (N, 3); a hand with a NaN coordinate, or one ``tracked``
    (a boolean per joint) says is not, is left out. The orientation is the identity.
    """
    return _joint_points(joints, tracked, HAND_POINTS.values())


def arm_points(joints, tracked=None):
    """Return the hands and shoulders that are tracked, as hand_points does the hands."""
    return _joint_points(joints, tracked, [name for points in ARM_POINTS.values()
                                           for name in points.values()])


def _joint_points(joints, tracked, names):
    array = np.asarray(joints, dtype=float)
    points = {}
    for name in names:
        index = JOINT_INDEX[name]
        if (tracked is None or tracked[index]) and np.all(np.isfinite(array[index])):
            points[name] = Pose(tuple(float(v) for v in array[index]), (0.0, 0.0, 0.0, 1.0))
    return points


def transform_pose(translation, quaternion, pose):
    """Express ``pose`` in a parent frame, given the child frame's pose in that parent."""
    rotation = matrix_from_quaternion(quaternion)
    position = np.asarray(translation, dtype=float) + rotation @ np.asarray(pose.position)
    orientation = quaternion_from_matrix(rotation @ matrix_from_quaternion(pose.orientation))
    return Pose(tuple(position), tuple(orientation))


def transform_joints(translation, quaternion, joints):
    """Express an (N, 3) array of points in a parent frame."""
    rotation = matrix_from_quaternion(quaternion)
    return np.asarray(joints, dtype=float) @ rotation.T + np.asarray(translation, dtype=float)


def heading(pose):
    """Return the heading of a body part (yaw of its x axis, radians, in its frame)."""
    return yaw_of_quaternion(pose.orientation)
