# SPDX-License-Identifier: Apache-2.0
"""The camera's view of the person and the arm states that block it (planning/line_of_sight)."""

from baxter_dressing.planning.line_of_sight import (
    arm_capsules_batch, closest_between_segments, occluded_fraction, occluding_states)
from baxter_dressing.robot_model import (
    ARM_CHAIN, NEUTRAL_POSITIONS, right_arm_frames, tip_position)
from baxter_dressing.sim.occlusion import hidden_joints
import numpy as np
import pytest

CAMERA = np.array([0.10, 0.0, 0.80])


def random_states(count, seed=0):
    """Return (count, 7) joint vectors within Baxter's limits."""
    rng = np.random.default_rng(seed)
    low = np.array([entry[4] for entry in ARM_CHAIN])
    high = np.array([entry[5] for entry in ARM_CHAIN])
    return rng.uniform(low, high, size=(count, 7))


def brute_force_distance(p0, p1, q0, q1, samples=2001):
    """Return the closest approach of two segments by dense sampling of both."""
    s = np.linspace(0.0, 1.0, samples)[:, None]
    first = p0 + s * (p1 - p0)
    best = np.inf
    for point in first[::20]:
        second = q0 + s * (q1 - q0)
        best = min(best, float(np.min(np.linalg.norm(second - point, axis=1))))
    return best


def test_closest_between_segments_matches_sampling_and_handles_points():
    """The closed form agrees with dense sampling, parallel and degenerate segments too."""
    rng = np.random.default_rng(3)
    for _ in range(40):
        p0, p1, q0, q1 = rng.normal(size=(4, 3))
        distance, s = closest_between_segments(p0, p1, q0, q1)
        assert float(distance) <= brute_force_distance(p0, p1, q0, q1) + 1e-9
        assert float(distance) == pytest.approx(brute_force_distance(p0, p1, q0, q1),
                                                abs=2e-3)
        assert 0.0 <= float(s) <= 1.0
    parallel = closest_between_segments(np.zeros(3), np.array([1.0, 0, 0]),
                                        np.array([0.5, 0.2, 0]), np.array([2.0, 0.2, 0]))
    assert float(parallel[0]) == pytest.approx(0.2)
    point = closest_between_segments(np.array([0.5, 1.0, 0]), np.array([0.5, 1.0, 0]),
                                     np.zeros(3), np.array([1.0, 0, 0]))
    assert float(point[0]) == pytest.approx(1.0)


def test_the_batched_capsules_are_the_arm_of_the_robot_model():
    """Joint origins and the tip of the batch agree with robot_model's single-state chain."""
    states = random_states(20)
    points, radii = arm_capsules_batch(states)
    assert points.shape == (20, 9, 3) and radii.shape == (8,)
    for state, row in zip(states, points):
        origins = [frame[:3, 3] for frame in right_arm_frames(state)[:7]]
        assert np.allclose(row[:7], origins, atol=1e-9)
        assert np.allclose(row[8], tip_position(state), atol=1e-9)


def test_blocking_states_are_those_the_simulated_kinect_would_lose_the_joint_behind():
    """For 500 states, batched occlusion equals sim/occlusion's per-joint test, both ways."""
    targets = np.array([[0.95, -0.05, 0.55], [0.95, -0.05, 0.20]])  # a head and a torso
    states = random_states(500, seed=1)
    blocked = occluding_states(states, CAMERA, targets)
    points, radii = arm_capsules_batch(states)
    expected = []
    for row in points:
        capsules = [(row[i], row[i + 1], radii[i]) for i in range(len(radii))]
        expected.append(bool(hidden_joints(targets, CAMERA, capsules).any()))
    assert blocked.tolist() == expected
    assert 0 < blocked.sum() < len(states)  # some block the view, some do not


def test_an_arm_held_up_and_away_does_not_block_but_one_across_the_view_does():
    """The neutral arm, out to the side, leaves the view clear; a target behind the gripper not."""
    head = np.array([1.0, 0.0, 0.6])
    assert not occluding_states([NEUTRAL_POSITIONS], CAMERA, [head])[0]
    tip = tip_position(NEUTRAL_POSITIONS)
    behind = CAMERA + 2.0 * (tip - CAMERA)  # the gripper tip on the line to it
    assert occluding_states([NEUTRAL_POSITIONS], CAMERA, [behind])[0]
    assert occluded_fraction([NEUTRAL_POSITIONS] * 3, CAMERA, [behind]) == 1.0
    assert occluded_fraction(np.zeros((0, 7)), CAMERA, [head]) == 0.0


def test_the_compiled_chain_points_give_the_same_capsules_and_verdicts():
    """compiled_ik.chain_points are arm_capsules_batch's points; the verdicts are the same."""
    from baxter_dressing.planning import compiled_ik
    if not compiled_ik.available():
        pytest.skip('numba missing')
    states = random_states(400, seed=5)
    points, _ = arm_capsules_batch(states)
    compiled = compiled_ik.chain_points(states)
    assert np.allclose(compiled, points, atol=1e-9)
    targets = np.array([[0.9, 0.0, 0.55], [0.9, 0.0, 0.15]])
    blocked = occluding_states(states, CAMERA, targets)
    assert 10 < blocked.sum() < 390
    assert np.array_equal(occluding_states(states, CAMERA, targets, points=compiled), blocked)
    assert occluded_fraction(states, CAMERA, targets, points=compiled) == blocked.mean()


def test_the_compiled_line_of_sight_gives_the_same_verdicts():
    """compiled_ik.occluding is occluding_states, on thousands of states and degenerate ones."""
    from baxter_dressing.planning import compiled_ik
    if not compiled_ik.available():
        pytest.skip('numba missing')
    states = random_states(3000, seed=11)
    targets = np.array([[0.9, 0.0, 0.55], [0.9, 0.0, 0.15], [0.7, -0.3, 0.3]])
    blocked = occluding_states(states, CAMERA, targets)
    assert 100 < blocked.sum() < 2900
    points = compiled_ik.chain_points(states)
    assert np.array_equal(compiled_ik.occluding(points, CAMERA, targets), blocked)
    # A capsule of no length (two chain points at one place), a target at the camera.
    points[:, 8] = points[:, 7]
    degenerate = np.vstack([targets, CAMERA])
    assert np.array_equal(compiled_ik.occluding(points, CAMERA, degenerate),
                          occluding_states(states, CAMERA, degenerate, points=points))
    assert compiled_ik.occluding(points, CAMERA, np.zeros((0, 3))).sum() == 0
