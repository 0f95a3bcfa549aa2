# SPDX-License-Identifier: Apache-2.0
"""The backpack's strap loops: threaded by the hand, dragged up the arm, on the shoulder."""

import math

from baxter_dressing.core.body import JOINT_INDEX
from baxter_dressing.sim.backpack import Backpack, LOOP_DROP
from baxter_dressing.sim.human_model import local_skeleton, skeleton_in_base
import numpy as np
import pytest


def person():
    """Return a 1.62 m person with hips at (1.2, 0), facing the robot."""
    return skeleton_in_base(local_skeleton(1.62), (1.2, 0.0), math.pi)


def tip_over(point):
    """Return the gripper tip that hangs the loop centred on ``point``."""
    return np.asarray(point) + (0.0, 0.0, LOOP_DROP)


def test_both_straps_on_the_shoulders_is_worn():
    """Hand into the loop, loop to the shoulder, let go: twice, and the backpack is worn."""
    joints = person()
    backpack = Backpack()
    for side in ('right', 'left'):
        hand = joints[JOINT_INDEX[f'{side}_hand']]
        backpack.update(tip_over(hand + (-0.25, 0.0, 0.0)), joints)
        assert backpack.states[side] == 'held'
        backpack.update(tip_over(hand + (-0.03, 0.0, 0.0)), joints)  # the hand goes in
        assert backpack.states[side] == 'threaded'
        shoulder = joints[JOINT_INDEX[f'{side}_shoulder']]
        for fraction in np.linspace(0.0, 1.0, 10):
            backpack.update(tip_over(hand + fraction * (shoulder - hand)), joints)
        backpack.let_go(joints)
        assert backpack.states[side] == 'on_shoulder'
        assert backpack.shoulder_distance[side] == pytest.approx(0.0, abs=1e-9)
    assert backpack.worn


def test_a_strap_left_at_the_elbow_slides_off():
    """Let go half way up the arm: the strap is loose and the backpack is not worn."""
    joints = person()
    backpack = Backpack()
    hand = joints[JOINT_INDEX['right_hand']]
    backpack.update(tip_over(hand), joints)
    backpack.update(tip_over(joints[JOINT_INDEX['right_elbow']]), joints)
    backpack.let_go(joints)
    assert backpack.states == {'right': 'loose', 'left': 'held'}
    elbow, shoulder = (joints[JOINT_INDEX[f'right_{name}']] for name in ('elbow', 'shoulder'))
    assert backpack.shoulder_distance['right'] == pytest.approx(
        float(np.linalg.norm(elbow - shoulder)))
    assert not backpack.worn


def test_a_hand_that_never_goes_in_leaves_the_strap_unthreaded():
    """The gripper at the shoulder without the hand through: loose."""
    joints = person()
    backpack = Backpack()
    backpack.update(tip_over(joints[JOINT_INDEX['right_shoulder']] + (-0.3, 0, 0)), joints)
    backpack.update(tip_over(joints[JOINT_INDEX['right_shoulder']]), joints)
    backpack.let_go(joints)
    assert backpack.states['right'] == 'loose'
