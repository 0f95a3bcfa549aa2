# SPDX-License-Identifier: Apache-2.0
"""The hands beside the body parts: /user/joints decoded, checked and matched by stamp."""

import math

from baxter_dressing.core.body import hand_points, JOINT_INDEX
from baxter_dressing.nodes.conversions import (
    HandMatcher, joints_to_pose_array, pose_array_to_tracked_joints)
from builtin_interfaces.msg import Time
from helpers import person_parts
import numpy as np
import pytest


def joints(x=0.9):
    """Return 15 distinct joints in base."""
    return np.column_stack([np.full(15, x), np.linspace(-0.3, 0.3, 15), np.linspace(0, 1.7, 15)])


def message(points, seconds):
    """Return /user/joints as vision publishes it."""
    stamp = Time(sec=int(seconds), nanosec=int(round((seconds % 1) * 1e9)))
    return joints_to_pose_array(points, 'base', stamp)


def test_hands_are_the_hand_joints_and_an_untracked_hand_is_left_out():
    """hand_points takes the two hand joints; a NaN hand or one not tracked is not there."""
    points = joints()
    hands = hand_points(points)
    assert hands['left_hand'].position == pytest.approx(points[JOINT_INDEX['left_hand']])
    assert hands['right_hand'].position == pytest.approx(points[JOINT_INDEX['right_hand']])
    points[JOINT_INDEX['left_hand']] = math.nan
    assert set(hand_points(points)) == {'right_hand'}
    tracked = np.ones(15, dtype=bool)
    tracked[JOINT_INDEX['right_hand']] = False
    assert set(hand_points(joints(), tracked)) == {'left_hand'}


@pytest.mark.parametrize('points, reason', [
    (joints()[:14], 'expected 15 joints, got 14'),
    (np.vstack([joints()[:14], [[math.nan] * 3]]), 'not finite'),
    (np.vstack([joints()[:14], [[1e6, 0, 0]]]), 'm from the origin'),
])
def test_malformed_joints_are_refused_with_the_reason(points, reason):
    """A short array, a NaN or a far joint on /user/joints is refused, saying which."""
    with pytest.raises(ValueError, match=reason):
        pose_array_to_tracked_joints(message(points, 1.0))


def test_hands_join_the_parts_of_their_own_moment_only():
    """Hands and shoulders within 0.1 s of the parts' stamp are added; older ones, none."""
    matcher = HandMatcher()
    parts = person_parts()
    assert matcher.with_hands(parts, 5.0) is parts
    points = joints()
    matcher.joints(message(points, 5.0))
    joined = matcher.with_hands(parts, 5.033)
    assert set(joined) == set(parts) | {'left_hand', 'right_hand', 'left_shoulder',
                                        'right_shoulder'}
    for name in ('right_hand', 'left_shoulder'):
        assert joined[name].position == pytest.approx(points[JOINT_INDEX[name]])
    assert set(matcher.with_hands(parts, 5.2)) == set(parts)  # the tracker stopped sending
    with pytest.raises(ValueError):
        matcher.joints(message(points[:3], 6.0))
    assert set(matcher.with_hands(parts, 5.0)) == set(joined)  # a bad message changes nothing
