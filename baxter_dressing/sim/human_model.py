# SPDX-License-Identifier: Apache-2.0
"""
A person's 15 skeleton joints from stature and posture (Drillis and Contini via Winter).

The person's local frame has x out of their chest, y to their left and z up, with its
origin on the floor below the centre of the hips. ``skeleton_in_base`` places that frame
in Baxter's ``base`` (whose origin is ``BASE_HEIGHT`` above the floor) at a hip position
and heading. A person facing the robot has heading pi.
"""

import math

from baxter_dressing.core.body import SKELETON_JOINTS
import numpy as np

BASE_HEIGHT = 0.93  # Baxter's base frame above the floor, metres (pedestal top)
POSTURES = ('standing', 'seated')
WHEELCHAIR_SEAT_HEIGHT = 0.485

# Fractions of stature H
SHOULDER_HEIGHT = 0.818
HIP_HEIGHT = 0.530
HEAD_LENGTH = 0.130
SHOULDER_WIDTH = 0.259
HIP_WIDTH = 0.191
UPPER_ARM = 0.186
FOREARM = 0.146
HAND = 0.108
THIGH = 0.245
SHANK = 0.246
SITTING_HEIGHT = 0.52
NECK_HEIGHT = 0.845  # base of the neck, between the shoulders and the chin (0.870)
ANKLE_HEIGHT = 0.039


def local_skeleton(height, posture='standing', seat_height=WHEELCHAIR_SEAT_HEIGHT,
                   forearm_angle=None):
    """
    Return the (15, 3) joints in the person's own frame (see the module docstring).

    ``forearm_angle`` (radians) is how far the forearms are raised forward from hanging
    straight down: by default 30 degrees standing and 90 (resting on armrests) seated.
    """
    if posture not in POSTURES:
        raise ValueError(f'posture must be one of {POSTURES}, got {posture!r}')
    if not 0.5 <= height <= 2.5:
        raise ValueError(f'stature {height} m is not a person')
    h = height
    if posture == 'standing':
        hip_z = HIP_HEIGHT * h
        default_forearm = math.radians(30.0)
    else:
        hip_z = seat_height + (SITTING_HEIGHT - (1.0 - HIP_HEIGHT)) * h
        default_forearm = math.radians(90.0)
    forearm_from_vertical = default_forearm if forearm_angle is None else forearm_angle
    lift = hip_z - HIP_HEIGHT * h  # how far the upper body sits above its standing height
    head_z = (1.0 - HEAD_LENGTH / 2.0) * h + lift
    neck_z = NECK_HEIGHT * h + lift
    shoulder_z = SHOULDER_HEIGHT * h + lift
    torso_z = (NECK_HEIGHT + HIP_HEIGHT) / 2.0 * h + lift
    half_shoulder = SHOULDER_WIDTH * h / 2.0
    half_hip = HIP_WIDTH * h / 2.0
    joints = {
        'head': (0.0, 0.0, head_z),
        'neck': (0.0, 0.0, neck_z),
        'torso': (0.0, 0.0, torso_z),
        'left_hip': (0.0, half_hip, hip_z),
        'right_hip': (0.0, -half_hip, hip_z),
    }
    reach = (FOREARM + HAND / 2.0) * h
    for side, sign in (('left', 1.0), ('right', -1.0)):
        shoulder = np.array([0.0, sign * half_shoulder, shoulder_z])
        elbow = shoulder - np.array([0.0, 0.0, UPPER_ARM * h])
        hand = elbow + reach * np.array(
            [math.sin(forearm_from_vertical), 0.0, -math.cos(forearm_from_vertical)])
        joints[f'{side}_shoulder'] = tuple(shoulder)
        joints[f'{side}_elbow'] = tuple(elbow)
        joints[f'{side}_hand'] = tuple(hand)
        if posture == 'standing':
            knee = (0.0, sign * half_hip, hip_z - THIGH * h)
            foot = (0.0, sign * half_hip, ANKLE_HEIGHT * h)
        else:
            knee = (THIGH * h, sign * half_hip, hip_z)
            foot = (THIGH * h, sign * half_hip, ANKLE_HEIGHT * h)
        joints[f'{side}_knee'] = knee
        joints[f'{side}_foot'] = foot
    return np.array([joints[name] for name in SKELETON_JOINTS])


def skeleton_in_base(local_joints, hip_position, heading):
    """Place local joints in ``base``: hip centre at (x, y) on the floor, facing ``heading``."""
    c, s = math.cos(heading), math.sin(heading)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    origin = np.array([hip_position[0], hip_position[1], -BASE_HEIGHT])
    return np.asarray(local_joints) @ rotation.T + origin


ARM_SHAPES = ('bent', 'hanging', 'raised', 'crossed', 'forward')


def shape_arms(local_joints, shape):
    """
    Return local joints with both arms in ``shape``, limb lengths kept.

    ``bent``: as ``local_skeleton`` makes them (forearms 30 degrees forward standing, on
    the armrests seated); ``hanging``: straight down; ``raised``: straight up; ``crossed``:
    forearms across the belly; ``forward``: straight out in front.
    """
    if shape not in ARM_SHAPES:
        raise ValueError(f'arms must be one of {ARM_SHAPES}, got {shape!r}')
    joints = np.array(local_joints, dtype=float)
    if shape == 'bent':
        return joints
    index = {name: i for i, name in enumerate(SKELETON_JOINTS)}
    for side, sign in (('left', 1.0), ('right', -1.0)):
        shoulder = joints[index[f'{side}_shoulder']]
        elbow, hand = joints[index[f'{side}_elbow']], joints[index[f'{side}_hand']]
        upper, fore = np.linalg.norm(elbow - shoulder), np.linalg.norm(hand - elbow)
        if shape == 'hanging':
            directions = ((0.0, 0.0, -1.0), (0.0, 0.0, -1.0))
        elif shape == 'raised':
            directions = ((0.0, 0.0, 1.0), (0.0, 0.0, 1.0))
        elif shape == 'forward':
            directions = ((1.0, 0.0, 0.0), (1.0, 0.0, 0.0))
        else:  # crossed: upper arm down, forearm across toward the other side
            directions = ((0.15, 0.0, -1.0), (0.6, -sign * 0.8, 0.1))
        upper_direction, fore_direction = (np.asarray(d) / np.linalg.norm(d)
                                           for d in directions)
        joints[index[f'{side}_elbow']] = shoulder + upper * upper_direction
        joints[index[f'{side}_hand']] = (joints[index[f'{side}_elbow']]
                                         + fore * fore_direction)
    return joints


def place_arm(shoulder, elbow, hand, hand_target):
    """
    Return (elbow, hand) of a rigid two-link arm whose hand goes to ``hand_target``.

    The upper arm and forearm keep their lengths; a target out of reach is brought within
    it along the shoulder's line to it. The elbow bends on the side where it was.
    """
    shoulder, elbow, hand = (np.asarray(p, dtype=float) for p in (shoulder, elbow, hand))
    upper, fore = np.linalg.norm(elbow - shoulder), np.linalg.norm(hand - elbow)
    reach = np.asarray(hand_target, dtype=float) - shoulder
    distance = float(np.linalg.norm(reach))
    low, high = abs(upper - fore) + 1e-3, upper + fore - 1e-3
    if distance < 1e-9:
        reach, distance = elbow - shoulder, upper
    clamped = min(max(distance, low), high)
    axis = reach / distance
    along = (upper ** 2 - fore ** 2 + clamped ** 2) / (2.0 * clamped)
    across = math.sqrt(max(0.0, upper ** 2 - along ** 2))
    hint = (elbow - shoulder) - ((elbow - shoulder) @ axis) * axis
    if np.linalg.norm(hint) < 1e-6:  # a straight arm: bend the elbow backwards and down
        hint = np.cross(axis, (0.0, 1.0, 0.0))
        if np.linalg.norm(hint) < 1e-6:
            hint = np.array([-1.0, 0.0, 0.0])
    hint = hint / np.linalg.norm(hint)
    new_elbow = shoulder + along * axis + across * hint
    return new_elbow, shoulder + clamped * axis
