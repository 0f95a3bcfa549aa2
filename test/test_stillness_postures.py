# SPDX-License-Identifier: Apache-2.0
"""
A still person is stopped whatever their posture, and real motion is still seen in time.

Each posture is held for a minute at 30 Hz, seen through the simulated Kinect's noise (depth
noise from the facts plus tracker jitter), and fed to vision's motion monitor as vision does
(issue 13: straight, hanging arms have no defined roll and used to be never stopped).
"""

import math

from baxter_dressing.core.body import (
    body_parts_from_skeleton, JOINT_INDEX, transform_joints)
from baxter_dressing.core.geometry import quaternion_from_matrix
from baxter_dressing.core.motion import (
    DepthNoise, joint_epsilons, MotionMonitor, MOVING, STOPPED)
from baxter_dressing.nodes.vision import rotation_from_rpy
from baxter_dressing.sim.human_model import local_skeleton, skeleton_in_base
from baxter_dressing.sim.simulated_user import kinect_observation
import numpy as np
import pytest

TRANSLATION = np.array([0.10, 0.0, 0.80])
ROTATION = rotation_from_rpy(0.0, 0.25, 0.0)
FRAME = 1.0 / 30.0
GAMMA, EPSILON = 0.5, 0.04


def arms(joints, shape):
    """Return ``joints`` with both arms put in a posture (the person's own frame)."""
    joints = np.array(joints, dtype=float)
    for side, sign in (('left', 1.0), ('right', -1.0)):
        shoulder = joints[JOINT_INDEX[f'{side}_shoulder']]
        upper = np.linalg.norm(joints[JOINT_INDEX[f'{side}_elbow']] - shoulder)
        fore = np.linalg.norm(joints[JOINT_INDEX[f'{side}_hand']]
                              - joints[JOINT_INDEX[f'{side}_elbow']])
        if shape == 'raised':  # straight up over the head
            elbow = shoulder + (0.0, 0.0, upper)
            hand = elbow + (0.0, 0.0, fore)
        elif shape == 'crossed':  # forearms across the chest, hands at the other elbow
            elbow = shoulder + (0.05, 0.0, -upper * 0.95)
            hand = elbow + (0.1, -sign * fore * 0.95, 0.05)
        elif shape == 'forward':  # straight out toward the robot
            elbow = shoulder + (upper, 0.0, 0.0)
            hand = elbow + (fore, 0.0, 0.0)
        else:
            continue
        joints[JOINT_INDEX[f'{side}_elbow']] = elbow
        joints[JOINT_INDEX[f'{side}_hand']] = hand
    return joints


POSTURES = {
    'arms hanging straight': {'forearm_angle': 0.0},
    'arms bent 5 degrees': {'forearm_angle': math.radians(5)},
    'arms bent 30 degrees': {},
    'arms raised': {'shape': 'raised'},
    'arms crossed': {'shape': 'crossed'},
    'arms straight forward': {'shape': 'forward'},
    'seated, arms on the armrests': {'posture': 'seated'},
    'seated, arms hanging': {'posture': 'seated', 'forearm_angle': 0.0},
    'turned 40 degrees, arms hanging': {'forearm_angle': 0.0, 'heading': math.pi - 0.7},
    '1.95 m, arms hanging': {'height': 1.95, 'forearm_angle': 0.0},
    '1.50 m, arms hanging': {'height': 1.50, 'forearm_angle': 0.0},
}


def person(height=1.62, posture='standing', forearm_angle=None, shape=None, heading=math.pi,
           x=1.2):
    """Return the person's joints in base."""
    local = local_skeleton(height, posture, forearm_angle=forearm_angle)
    if shape is not None:
        local = arms(local, shape)
    return skeleton_in_base(local, (x, 0.0), heading)


def seen(joints, rng, jitter):
    """Return the joints as vision has them: through the Kinect and back into base."""
    observed = kinect_observation(joints, TRANSLATION, ROTATION, rng, jitter)
    return transform_joints(TRANSLATION, quaternion_from_matrix(ROTATION), observed)


@pytest.mark.parametrize('jitter', [0.003, 0.005], ids=['jitter 3 mm', 'jitter 5 mm'])
@pytest.mark.parametrize('name', list(POSTURES))
def test_a_still_person_is_stopped_in_every_posture(name, jitter):
    """Still for a minute: stopped after gamma, and never again anything else."""
    rng = np.random.default_rng(7)
    joints = person(**POSTURES[name])
    monitor = MotionMonitor(GAMMA, EPSILON, lost_after_frames=5, lost_timeout=0.15)
    states = []
    for frame in range(60 * 30):
        observed = seen(joints, rng, jitter)
        states.append(monitor.update(frame * FRAME, body_parts_from_skeleton(observed),
                                     observed).state)
    settled = states[int(GAMMA / FRAME) + 1:]
    assert settled.count(STOPPED) == len(settled), (name, settled.count(MOVING))


@pytest.mark.parametrize('name', ['arms hanging straight', 'seated, arms on the armrests'])
@pytest.mark.parametrize('motion', ['walk 0.5 m/s', 'raise an arm 0.5 m/s', 'lean 0.3 m/s'])
def test_real_motion_is_seen_within_two_frames(name, motion):
    """From still, a motion is 'moving' within two frames of exceeding epsilon."""
    rng = np.random.default_rng(3)
    start = person(**POSTURES[name])
    monitor = MotionMonitor(GAMMA, EPSILON, lost_after_frames=5, lost_timeout=0.15)
    for frame in range(30):
        observed = seen(start, rng, 0.003)
        monitor.update(frame * FRAME, body_parts_from_skeleton(observed), observed)
    assert monitor.state == STOPPED
    speed = float(motion.split()[-2])
    for step in range(1, 30):
        moved = np.array(start)
        shift = speed * FRAME * step
        if motion.startswith('walk'):
            moved[:, 0] -= shift
        elif motion.startswith('raise'):
            for joint in ('right_elbow', 'right_hand'):
                moved[JOINT_INDEX[joint], 2] += shift * (0.5 if joint == 'right_elbow' else 1)
        else:
            for joint in ('head', 'neck', 'left_shoulder', 'right_shoulder'):
                moved[JOINT_INDEX[joint], 0] -= shift
        observed = seen(moved, rng, 0.003)
        state = monitor.update((30 + step) * FRAME, body_parts_from_skeleton(observed),
                               observed).state
        if state == MOVING:
            break
    exceeded = next(k for k in range(1, 30) if speed * FRAME * k >= EPSILON)
    assert state == MOVING and step <= exceeded + 2, (step, exceeded)


def watch(joints_of_frame, frames, noise, rng):
    """Feed ``frames`` Kinect frames of joints_of_frame(k) to a monitor; return the states."""
    monitor = MotionMonitor(GAMMA, EPSILON, lost_after_frames=5, lost_timeout=0.15)
    states = []
    for frame in range(frames):
        observed = seen(joints_of_frame(frame), rng, 0.003)
        epsilons = joint_epsilons(observed, TRANSLATION, ROTATION[:, 0], EPSILON, noise)
        states.append(monitor.update(frame * FRAME, body_parts_from_skeleton(observed),
                                     observed, (), epsilons).state)
    return states[int(GAMMA / FRAME) + 1:]


def test_within_the_arms_reach_every_joint_keeps_epsilon():
    """The thresholds rise only where the arm cannot reach; never below epsilon."""
    noise = DepthNoise()
    near = joint_epsilons(person(x=1.2), TRANSLATION, ROTATION[:, 0], EPSILON, noise)
    assert np.allclose(near, EPSILON)
    far = joint_epsilons(person(x=2.6), TRANSLATION, ROTATION[:, 0], EPSILON, noise)
    assert far.min() > EPSILON and far.max() < 0.12
    off = joint_epsilons(person(x=2.6), TRANSLATION, ROTATION[:, 0], EPSILON,
                         DepthNoise(sigmas=0.0))
    assert np.allclose(off, EPSILON)
    with pytest.raises(ValueError):
        DepthNoise(growth=-1.0)


@pytest.mark.parametrize('x', [2.6, 3.5])
def test_a_still_person_far_away_is_stopped(x):
    """Beyond 2 m the Kinect's noise alone exceeded 4 cm: a still person was 'moving'."""
    joints = person(x=x, forearm_angle=0.0)
    settled = watch(lambda frame: joints, 60 * 30, DepthNoise(), np.random.default_rng(5))
    assert settled.count(STOPPED) == len(settled), settled.count(MOVING)
    fixed = watch(lambda frame: joints, 10 * 30, None, np.random.default_rng(5))
    assert fixed.count(MOVING) > len(fixed) // 4  # what the fixed threshold did


def test_a_person_walking_far_away_is_moving():
    """At 2.6 m a person walking toward the robot at 0.3 m/s is moving all the way."""
    joints = person(x=2.6)

    def walking(frame):
        moved = np.array(joints)
        moved[:, 0] -= 0.3 * FRAME * max(0, frame - 30)
        return moved
    settled = watch(walking, 30 + 60, DepthNoise(), np.random.default_rng(9))
    assert settled[:15].count(STOPPED) == 15  # still before setting off
    assert settled[-50:].count(MOVING) == 50
