# SPDX-License-Identifier: Apache-2.0
"""Batched IK (damped least squares in numpy) against pybullet's kinematics."""

from baxter_dressing.core.geometry import quaternion_from_matrix
from baxter_dressing.core.poses import Pose, PoseGoal
from baxter_dressing.planning import batch_ik, compiled_ik
from baxter_dressing.planning.scene import PlanningScene
from baxter_dressing.resources import urdf_path
from baxter_dressing.robot_model import arm_chain_batch, LOWER_LIMITS, UPPER_LIMITS
import numpy as np
import pytest

TOLERANCE = (0.02, 0.02, 0.02, 0.1, 0.1, 0.1, 0.1)


def test_quaternions_match_the_single_conversion():
    """Batched matrix-to-quaternion equals geometry.quaternion_from_matrix, w >= 0."""
    states = np.random.default_rng(0).uniform(LOWER_LIMITS, UPPER_LIMITS, size=(400, 7))
    _, hand = arm_chain_batch(states)
    rotations = hand.transpose(2, 1, 0)
    batch = batch_ik.quaternions_from_matrices(rotations)
    single = np.array([quaternion_from_matrix(rotation) for rotation in rotations])
    assert np.allclose(batch, single, atol=1e-9)
    assert np.all(batch[:, 3] >= 0.0)


@pytest.mark.parametrize('side', ['right', 'left'])
def test_reachable_poses_are_solved_from_nearby_and_random_seeds(side):
    """
    Tip poses of random joint states are found again.

    From seeds 0.3 rad away nearly always, from random seeds about half the time, and
    pybullet's tip agrees with each answer.
    """
    rng = np.random.default_rng(1)
    truth = rng.uniform(LOWER_LIMITS, UPPER_LIMITS, size=(300, 7))
    positions, quaternions = batch_ik.tip_poses(truth, side)
    goals = [PoseGoal(Pose(tuple(p), tuple(q)), TOLERANCE)
             for p, q in zip(positions, quaternions)]
    near = np.clip(truth + rng.uniform(-0.3, 0.3, size=truth.shape), LOWER_LIMITS,
                   UPPER_LIMITS)
    answers = batch_ik.solve(positions, quaternions, near, side)
    assert batch_ik.satisfied(answers, goals, side).mean() > 0.95
    random = rng.uniform(LOWER_LIMITS, UPPER_LIMITS, size=truth.shape)
    answers = batch_ik.solve(positions, quaternions, random, side)
    solved = batch_ik.satisfied(answers, goals, side)
    assert 0.35 < solved.mean() < 0.9
    assert np.all((answers >= np.array(LOWER_LIMITS) - 1e-12)
                  & (answers <= np.array(UPPER_LIMITS) + 1e-12))
    scene = PlanningScene(urdf_path(), arm=side)
    try:
        for answer, goal in list(zip(answers[solved], np.array(goals)[solved]))[:40]:
            assert goal.satisfied_by(scene.tip_pose(answer))
    finally:
        scene.close()


def test_satisfied_is_the_goals_own_rule():
    """satisfied() agrees with PoseGoal.satisfied_by, quaternion sign included."""
    rng = np.random.default_rng(2)
    states = rng.uniform(LOWER_LIMITS, UPPER_LIMITS, size=(200, 7))
    positions, quaternions = batch_ik.tip_poses(states)
    shifted = positions + rng.uniform(-0.03, 0.03, size=positions.shape)
    signs = rng.choice([-1.0, 1.0], size=(200, 1))
    goals = [PoseGoal(Pose(tuple(p), tuple(q)), TOLERANCE)
             for p, q in zip(shifted, quaternions * signs)]
    batch = batch_ik.satisfied(states, goals)
    single = [goal.satisfied_by(Pose(tuple(p), tuple(q)))
              for goal, p, q in zip(goals, positions, quaternions)]
    # The batch keeps 0.1 mm to spare at each position bound.
    near_edge = np.any(np.abs(np.abs(positions - shifted) - 0.02) < 2e-4, axis=1)
    assert np.array_equal(batch[~near_edge], np.array(single)[~near_edge])
    assert 20 < batch.sum() < 180


@pytest.mark.skipif(not compiled_ik.available(), reason='numba missing')
@pytest.mark.parametrize('side', ['right', 'left'])
def test_the_compiled_solver_solves_what_the_numpy_one_does(side):
    """compiled_ik.solve: as many poses solved as batch_ik.solve, from the same seeds."""
    rng = np.random.default_rng(3)
    truth = rng.uniform(LOWER_LIMITS, UPPER_LIMITS, size=(300, 7))
    positions, quaternions = batch_ik.tip_poses(truth, side)
    goals = [PoseGoal(Pose(tuple(p), tuple(q)), TOLERANCE)
             for p, q in zip(positions, quaternions)]
    for spread in (0.3, None):
        seeds = (rng.uniform(LOWER_LIMITS, UPPER_LIMITS, size=truth.shape) if spread is None
                 else np.clip(truth + rng.uniform(-spread, spread, size=truth.shape),
                              LOWER_LIMITS, UPPER_LIMITS))
        compiled = compiled_ik.solve(positions, quaternions, seeds, side)
        reference = batch_ik.solve(positions, quaternions, seeds, side)
        solved = batch_ik.satisfied(compiled, goals, side)
        assert abs(solved.mean() - batch_ik.satisfied(reference, goals, side).mean()) < 0.05
        assert np.all((compiled >= np.array(LOWER_LIMITS) - 1e-12)
                      & (compiled <= np.array(UPPER_LIMITS) + 1e-12))
    assert 0.35 < solved.mean() < 0.9


def test_the_compiled_spheres_scene_solves_ik_compiled_and_pybullet_agrees():
    """With spheres, solve_ik is compiled and its answers satisfy the goal on pybullet's tip."""
    scene = PlanningScene(urdf_path(), collision_backend='spheres')
    try:
        if scene._compiled_ik is None:
            pytest.skip('numba missing')
        rng = np.random.default_rng(4)
        truth = rng.uniform(LOWER_LIMITS, UPPER_LIMITS, size=(30, 7))
        truth = truth[scene.valid_batch(truth)][:10]
        positions, quaternions = batch_ik.tip_poses(truth)
        found = 0
        for position, quaternion in zip(positions, quaternions):
            goal = PoseGoal(Pose(tuple(position), tuple(quaternion)), TOLERANCE)
            solutions = scene.solve_ik(goal, rng, attempts=24, wanted=2)
            found += bool(solutions)
            for solution in solutions:
                assert goal.satisfied_by(scene.tip_pose(solution)) and scene.valid(solution)
        assert found >= 8
    finally:
        scene.close()


def test_the_compiled_solver_gives_the_tip_poses_of_its_answers():
    """compiled_ik.solve_with_tips: its tips are batch_ik.tip_poses of its answers."""
    if not compiled_ik.available():
        pytest.skip('numba missing')
    rng = np.random.default_rng(8)
    truth = rng.uniform(LOWER_LIMITS, UPPER_LIMITS, size=(50, 7))
    positions, quaternions = batch_ik.tip_poses(truth)
    seeds = rng.uniform(LOWER_LIMITS, UPPER_LIMITS, size=truth.shape)
    answers, tips, tip_quaternions = compiled_ik.solve_with_tips(positions, quaternions, seeds)
    expected_positions, expected_quaternions = batch_ik.tip_poses(answers)
    assert np.allclose(tips, expected_positions, atol=1e-9)
    assert np.allclose(tip_quaternions, expected_quaternions, atol=1e-9)
    assert np.array_equal(answers, compiled_ik.solve(positions, quaternions, seeds))
    goal = PoseGoal(Pose(tuple(positions[0]), tuple(quaternions[0])), TOLERANCE)
    assert np.array_equal(batch_ik.satisfied(answers, [goal], poses=(tips, tip_quaternions)),
                          batch_ik.satisfied(answers, [goal] * len(answers)))


def test_the_compiled_goal_test_is_batch_ik_satisfied():
    """compiled_ik.solve_for_goal's ``within`` is batch_ik.satisfied of its answers."""
    if not compiled_ik.available():
        pytest.skip('numba missing')
    rng = np.random.default_rng(9)
    truth = rng.uniform(LOWER_LIMITS, UPPER_LIMITS, size=(1, 7))
    positions, quaternions = batch_ik.tip_poses(truth)
    goal = PoseGoal(Pose(tuple(positions[0]), tuple(quaternions[0])), TOLERANCE)
    seeds = rng.uniform(LOWER_LIMITS, UPPER_LIMITS, size=(400, 7))
    positions = np.repeat(positions, 400, axis=0)
    quaternions = np.repeat(quaternions, 400, axis=0)
    answers, _, _, within = compiled_ik.solve_for_goal(positions, quaternions, seeds, goal)
    expected = batch_ik.satisfied(answers, [goal])
    assert np.array_equal(within, expected)
    assert 10 < expected.sum() < 390  # both kinds of answer are there
    _, _, _, none = compiled_ik.solve_for_goal(positions, quaternions, seeds, None)
    assert not none.any()


@pytest.mark.parametrize('backend', ['pybullet', 'spheres'])
def test_ik_near_each_seed_stays_near_it(backend):
    """solve_ik_near: an answer for each seed that has one, valid, near it, on the goal."""
    scene = PlanningScene(urdf_path(), collision_backend=backend)
    try:
        rng = np.random.default_rng(5)
        truth = rng.uniform(LOWER_LIMITS, UPPER_LIMITS, size=(60, 7))
        truth = truth[scene.valid_batch(truth)][:6]
        positions, quaternions = batch_ik.tip_poses(truth)
        for position, quaternion, seed in zip(positions, quaternions, truth):
            goal = PoseGoal(Pose(tuple(np.asarray(position) + (0.0, 0.0, 0.03)),
                                 tuple(quaternion)), TOLERANCE)
            far = scene.lower + 0.01
            found = scene.solve_ik_near(goal, rng, [seed, far])
            assert len(found) == 2
            assert found[0] is not None
            assert np.linalg.norm(found[0] - seed) < 1.2
            assert goal.satisfied_by(scene.tip_pose(found[0])) and scene.valid(found[0])
        unreachable = PoseGoal(Pose((5.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)), TOLERANCE)
        assert scene.solve_ik_near(unreachable, rng, [truth[0]]) == [None]
    finally:
        scene.close()
