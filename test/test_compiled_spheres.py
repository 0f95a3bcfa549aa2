# SPDX-License-Identifier: Apache-2.0
"""The spheres backend compiled (compiled_spheres.py) against its numpy path."""

import contextlib

from baxter_dressing.core.body import body_parts_from_skeleton
from baxter_dressing.core.occupancy import occupancy_voxels
from baxter_dressing.planning import compiled_spheres
from baxter_dressing.planning.scene import PlanningScene, RECHECK_BAND
from baxter_dressing.planning.sphere_collision import SphereCollision
from baxter_dressing.resources import urdf_path
from baxter_dressing.robot_model import NEUTRAL_POSITIONS
from helpers import facing_joints
import numpy as np
import pytest

pytestmark = pytest.mark.skipif(not compiled_spheres.available(), reason='numba missing')


def checker_with_person(x, near_goal):
    """Return a SphereCollision with a person at x, and the goal above their head if asked."""
    checker = SphereCollision()
    joints = facing_joints(x)
    head = body_parts_from_skeleton(joints)['head'].position
    checker.set_person_voxels(occupancy_voxels(joints, 0.04), 0.04, head=head)
    goal = np.asarray(head) + (0.0, 0.0, 0.1) if near_goal else None
    checker.set_endpoints(None, goal)
    return checker


def both(checker, method, *args):
    """Return the method's answers compiled and through numpy."""
    checker.compiled = True
    compiled = getattr(checker, method)(*args)
    checker.compiled = False
    reference = getattr(checker, method)(*args)
    checker.compiled = True
    return compiled, reference


def agree_but_for_round_off(compiled, reference, most=2):
    """Assert that the two differ on at most ``most`` states (float64 against float32)."""
    assert int(np.sum(compiled != reference)) <= most, np.flatnonzero(compiled != reference)


@pytest.mark.parametrize('x', [0.6, 0.9, 1.3])
@pytest.mark.parametrize('near_goal', [False, True])
def test_the_same_verdicts_on_random_states(x, near_goal):
    """On 4,000 random states (a tenth out of the limits) compiled and numpy agree."""
    checker = checker_with_person(x, near_goal)
    rng = np.random.default_rng(int(x * 10) + near_goal)
    span = checker.upper - checker.lower
    states = rng.uniform(checker.lower - 0.05 * span, checker.upper + 0.05 * span,
                         size=(4000, 7))
    compiled, reference = both(checker, 'valid', states)
    assert 300 < reference.sum() < 3700  # both kinds of state are there
    agree_but_for_round_off(compiled, reference)
    inside = np.all((states >= checker.lower) & (states <= checker.upper), axis=1)
    unlimited, _ = both(checker, 'valid', states, False)
    assert unlimited[~inside].any()  # out of the limits but clear: only the limits refuse
    agree_but_for_round_off(unlimited[inside], reference[inside])


def test_the_person_moved_and_the_start_set():
    """move_person and a start tip change the compiled verdicts as they change numpy's."""
    checker = checker_with_person(0.9, True)
    checker.set_endpoints((0.6, -0.3, 0.4), checker.goal_position)
    states = np.random.default_rng(5).uniform(checker.lower, checker.upper, size=(3000, 7))
    before, _ = both(checker, 'valid', states)
    checker.move_person((-0.25, 0.1, 0.0))
    compiled, reference = both(checker, 'valid', states)
    agree_but_for_round_off(compiled, reference)
    assert (compiled != before).sum() > 20


def test_first_invalid_and_valid_at():
    """first_invalid finds the same state; valid_at moves the person for each state."""
    checker = checker_with_person(0.8, False)
    rng = np.random.default_rng(2)
    for _ in range(20):
        path = np.linspace(NEUTRAL_POSITIONS, rng.uniform(checker.lower, checker.upper), 50)
        compiled, reference = both(checker, 'first_invalid', path)
        assert compiled == reference
    states = rng.uniform(checker.lower, checker.upper, size=(2000, 7))
    offsets = rng.uniform(-0.3, 0.3, size=(2000, 3))
    goals = rng.uniform(0.3, 1.0, size=(2000, 3))
    compiled, reference = both(checker, 'valid_at', states, offsets, goals)
    agree_but_for_round_off(compiled, reference)


def test_a_motion_checks_the_states_the_planner_would_and_stops_at_the_first_invalid():
    """motion_valid: first_invalid's verdict on the same states, every one checked if valid."""
    checker = checker_with_person(0.8, True)
    rng = np.random.default_rng(12)
    step = 0.0746
    verdicts = []
    saved = 0  # states the bisection order spared, against checking in order
    for _ in range(60):
        a = rng.uniform(checker.lower, checker.upper)
        b = a + rng.uniform(-0.8, 0.8, 7)
        change = b - a
        count = max(1, int(np.ceil(np.linalg.norm(change) / step)))
        states = a + change * (np.arange(count + 1.0)[:, None] / count)
        checker.compiled = False
        expected = checker.first_invalid(states)
        checker.compiled = True
        before = checker.checks
        valid = checker.motion_valid(a, b, step)
        assert valid == (expected < 0)
        checked = checker.checks - before
        assert checked == count + 1 if valid else 1 <= checked <= count + 1
        saved += (expected + 1) - checked if not valid else 0
        verdicts.append(valid)
    assert 5 < sum(verdicts) < 55  # both kinds of motion are there
    assert saved > 0
    nan = np.array(NEUTRAL_POSITIONS, dtype=float)
    nan[3] = np.nan
    assert not checker.motion_valid(NEUTRAL_POSITIONS, nan, step)


def test_one_state_alone_gets_the_verdict_it_gets_in_a_batch():
    """state_valid: valid's verdict for each of 2,000 random states, with and without limits."""
    checker = checker_with_person(0.9, True)
    rng = np.random.default_rng(13)
    span = checker.upper - checker.lower
    states = rng.uniform(checker.lower - 0.05 * span, checker.upper + 0.05 * span,
                         size=(2000, 7))
    for limits in (True, False):
        batch = checker.valid(states, limits)
        alone = np.array([checker.state_valid(state, limits) for state in states])
        assert np.array_equal(alone, batch)
        assert 100 < batch.sum() < 1900


def test_no_person_and_non_finite_angles():
    """With nobody set, neutral is valid; NaN and infinite angles never are."""
    checker = SphereCollision()
    bad = [list(NEUTRAL_POSITIONS) for _ in range(3)]
    bad[1][2], bad[2][4] = float('nan'), float('inf')
    assert checker.valid(bad).tolist() == [True, False, False]
    assert checker.valid(bad, False).tolist() == [True, False, False]
    assert checker.first_invalid(bad) == 1


def test_clear_by_a_band_is_valid_with_room_to_spare():
    """
    clear_by(0) is valid; a wider band clears fewer states, each of them valid.

    The grids measure 1 cm beyond what a sphere must keep: a band past that clears nothing,
    which is the safe side (pybullet is asked about every state).
    """
    checker = checker_with_person(0.8, True)
    states = np.random.default_rng(6).uniform(checker.lower, checker.upper, size=(4000, 7))
    valid = checker.valid(states)
    agree_but_for_round_off(checker.clear_by(states, 0.0), valid)
    previous = valid
    for band in (0.002, 0.005, 0.01):
        clear = checker.clear_by(states, band)
        assert not np.any(clear & ~previous)  # a wider band never clears more
        previous = clear
    assert valid.sum() - 200 < checker.clear_by(states, 0.005).sum() < valid.sum() - 10
    assert not checker.clear_by(states, 0.02).any()


@contextlib.contextmanager
def scene_facing(x):
    """Yield a spheres PlanningScene with a person at ``x`` and the goal above their head."""
    scene = PlanningScene(urdf_path(), collision_backend='spheres')
    try:
        joints = facing_joints(x)
        scene.set_person_joints(joints)
        head = body_parts_from_skeleton(joints)['head'].position
        scene.set_endpoints(NEUTRAL_POSITIONS, np.asarray(head) + (0.0, 0.0, 0.12))
        yield scene
    finally:
        scene.close()


def test_clear_by_with_the_band_is_clear_in_pybullet():
    """Every state the spheres clear by RECHECK_BAND is valid in pybullet: no re-check lost."""
    with scene_facing(0.75) as scene:
        rng = np.random.default_rng(7)
        states = rng.uniform(scene.lower, scene.upper, size=(3000, 7))
        clear = scene.batch.clear_by(states, RECHECK_BAND)
        assert clear.sum() > 300
        assert all(scene.valid_reference(state) for state in states[clear])
        # A path: the states near something are the ones pybullet is asked about.
        path = np.linspace(NEUTRAL_POSITIONS, states[np.flatnonzero(clear)[0]], 60)
        if scene.first_invalid(path) < 0:
            before = scene.reference_checked
            assert scene.valid_reference_path(path)
            asked = scene.reference_checked - before
            assert asked == int((~scene.batch.clear_by(path, RECHECK_BAND)).sum())
        # A state in collision is never spared.
        bad = states[~scene.valid_batch(states)][:20]
        assert not scene.valid_reference_path(bad[:1])
        assert not np.any(scene.batch.clear_by(bad, RECHECK_BAND))


def test_a_group_of_spheres_far_from_the_person_is_passed_only_when_every_sphere_is():
    """
    A link's spheres judged by its centre never pass a state pybullet finds in contact.

    Far from the person's box and head; the verdicts are the sphere-by-sphere ones but for
    states within the grids' round-off.
    """
    from baxter_dressing.planning import sphere_collision
    (weights, _, owners), _ = sphere_collision._arm_spheres()
    first, _, offsets = sphere_collision._sphere_groups(weights, owners, 'right')
    assert np.all(np.isfinite(offsets)) and len(first) == 10  # seven links, hand, fingers
    with scene_facing(0.8) as scene:
        states = np.random.default_rng(14).uniform(scene.lower, scene.upper, size=(20000, 7))
        grouped = scene.valid_batch(states)
        checker = scene.batch
        checker._groups = (checker._groups[0], checker._groups[1],
                           np.full(len(offsets), np.inf))  # no group is ever far enough
        checker._kernel_arguments = None
        alone = scene.valid_batch(states)
        assert 2000 < alone.sum() < 18000
        assert np.sum(grouped != alone) <= 4
        assert all(scene.valid_reference(state) for state in states[grouped & ~alone])
