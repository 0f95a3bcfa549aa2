# SPDX-License-Identifier: Apache-2.0
"""Quaternions, frames and the pose-goal rule of section 3.2."""

import math

from baxter_dressing.core.geometry import (
    frame_from_axes, matrix_from_quaternion, quaternion_from_matrix, quaternion_from_yaw,
    quaternion_multiply, wrap_angle, yaw_of_quaternion)
from baxter_dressing.core.poses import Pose, PoseGoal
import numpy as np
import pytest


def test_quaternion_matrix_round_trip():
    """Matrix and quaternion conversions invert each other for many rotations."""
    rng = np.random.default_rng(1)
    for _ in range(200):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        back = quaternion_from_matrix(matrix_from_quaternion(q))
        assert min(np.abs(back - q).max(), np.abs(back + q).max()) < 1e-9


def test_yaw_helpers():
    """Yaw quaternions compose by adding angles; wrap_angle keeps [-pi, pi)."""
    combined = quaternion_multiply(quaternion_from_yaw(0.4), quaternion_from_yaw(0.5))
    assert yaw_of_quaternion(combined) == pytest.approx(0.9)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)


def test_frame_from_axes_is_right_handed():
    """The frame's z is the primary axis and y lies toward the secondary one."""
    rotation = frame_from_axes([0, 0, 2], [1, 1, 0.5])
    assert np.allclose(rotation[:, 2], [0, 0, 1])
    assert np.allclose(rotation[:, 1], np.array([1, 1, 0]) / math.sqrt(2))
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        frame_from_axes([0, 0, 1], [0, 0, 3])


def test_pose_rejects_bad_numbers():
    """NaN, infinite or wrong-length poses are refused with a reason."""
    with pytest.raises(ValueError, match='NaN'):
        Pose((0.0, float('nan'), 0.0))
    with pytest.raises(ValueError, match='3 numbers'):
        Pose((0.0, 1.0))
    with pytest.raises(ValueError):
        Pose((0, 0, 0), (0, 0, 0, 0))


def test_goal_satisfied_exactly_within_each_tolerance():
    """P* satisfies P_i iff |P_i,d - P*_d| <= TOL_d for every dimension d."""
    goal = PoseGoal(Pose((1.0, 0.0, 0.5)), (0.02, 0.03, 0.01, 0.1, 0.1, 0.1, 0.1))
    assert goal.satisfied_by(Pose((1.02, -0.03, 0.51)))
    assert not goal.satisfied_by(Pose((1.021, 0.0, 0.5)))
    assert goal.misses(Pose((1.0, 0.05, 0.5))) == {'y': pytest.approx(0.05)}
    # A 0.5 rad turn moves qz by 0.25 and qw by only 0.03.
    assert set(goal.misses(Pose((1.0, 0.0, 0.5), tuple(quaternion_from_yaw(0.5))))) == {'qz'}


def test_goal_treats_q_and_minus_q_alike():
    """Quaternions q and -q are one rotation, so both satisfy the goal."""
    q = quaternion_from_yaw(0.3)
    goal = PoseGoal(Pose((0, 0, 0), tuple(q)))
    assert goal.satisfied_by(Pose((0, 0, 0), tuple(-q)))


def test_goal_rejects_negative_tolerance():
    """A tolerance below zero is an error."""
    with pytest.raises(ValueError):
        PoseGoal(Pose((0, 0, 0)), (-0.1,) + (0.1,) * 6)
