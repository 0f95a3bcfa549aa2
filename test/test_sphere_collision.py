# SPDX-License-Identifier: Apache-2.0
"""The spheres backend (spheres and distance grids) against pybullet, its reference."""

import math

from baxter_dressing.core.occupancy import occupancy_voxels
from baxter_dressing.planning.batch_collision import (
    MARGIN, person_columns, segment_distances)
from baxter_dressing.planning.scene import PlanningScene
from baxter_dressing.planning.sphere_collision import (
    capsule_spheres, DistanceGrid, person_grid, SphereCollision)
from baxter_dressing.resources import urdf_path
from baxter_dressing.robot_model import (
    arm_chain_batch, arm_frames_batch, LOWER_LIMITS, NEUTRAL_POSITIONS, tip_positions_batch,
    UPPER_LIMITS)
from helpers import compare_with_pybullet, facing_joints, pybullet_gap, set_scene_person
import numpy as np
import pybullet
import pytest

# The most a rejected state may be from breaking a rule by pybullet's measure: the person's
# grid (nodes 2 cm apart: up to 17.3 mm from a node), the spheres' cover of the capsules
# (at most 3.5 mm outside them) and of the fingers' box, and MARGIN.
SLACK = 0.03


@pytest.fixture(scope='module')
def scene():
    """Yield a planning scene with the spheres backend (pybullet loaded beside it)."""
    planning_scene = PlanningScene(urdf_path(), collision_backend='spheres')
    yield planning_scene
    planning_scene.close()


@pytest.mark.parametrize('x', [0.6, 0.9])
@pytest.mark.parametrize('near_goal', [False, True])
def test_never_less_safe_than_pybullet_and_close_to_it(scene, x, near_goal):
    """
    On 1,500 random states the spheres never pass a state pybullet rejects.

    They reject at most 10 % of the states pybullet passes (5-8 % measured), each within
    SLACK of breaking a rule by pybullet's measure.
    """
    passed, stricter = compare_with_pybullet(scene, x, near_goal)
    assert len(stricter) < 0.1 * passed
    for state in stricter:
        assert pybullet_gap(scene, state) < SLACK


def test_the_robot_alone_is_clear_at_rest_and_blocked_in_itself(scene):
    """Neutral is valid with no person; the arm folded into the torso or pedestal is not."""
    scene.set_person_voxels(np.zeros((0, 3)), 0.04)
    scene.set_endpoints(None, None)
    into_pedestal = [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    states = [NEUTRAL_POSITIONS, into_pedestal]
    assert [scene.valid_reference(state) for state in states] == [True, False]
    assert scene.valid_batch(states).tolist() == [True, False]


# Joint states in which pybullet finds the dressing arm in contact with itself only (its
# hand or wrist against its upper arm; found among 40,000 random states with the elbow bent).
SELF_CONTACTS = (
    (-1.343, -0.848, -0.274, 2.575, 0.481, 2.072, -1.669),
    (0.426, -0.441, -0.333, 2.167, -0.214, 1.847, -1.977),
    (-1.47, -0.225, 0.877, 2.013, -0.376, 1.774, -1.893),
    (-1.002, -0.649, 0.063, 2.071, -0.139, 1.748, -1.318),
    (-0.96, -0.198, 0.123, 2.59, -1.227, -1.412, -1.125),
    (-0.041, -1.087, -0.993, 2.348, 0.201, 1.509, -0.885),
    (-0.407, -1.051, -1.379, 2.482, -2.755, -1.369, 0.908),
    (-1.302, -0.673, -0.488, 2.605, 0.637, 1.934, 0.535),
)


def test_the_arm_against_itself(scene):
    """Every state where pybullet sees the arm touch only itself is rejected, by its pairs."""
    scene.set_person_voxels(np.zeros((0, 3)), 0.04)
    scene.set_endpoints(None, None)
    for state in SELF_CONTACTS:
        scene.set_arm(state)
        pybullet.performCollisionDetection(physicsClientId=scene.client)
        contacts = [contact for contact in pybullet.getContactPoints(
            bodyA=scene.robot, physicsClientId=scene.client) if contact[8] < 0.0]
        assert contacts and all(contact[3] in scene.arm_links and contact[4] in scene.arm_links
                                for contact in contacts)
    assert not scene.valid_batch(SELF_CONTACTS).any()
    batch = scene.batch
    assert len(batch.own_capsule_pairs) == 10 and len(batch.own_sphere_pairs) == 11
    origins, hand = arm_chain_batch(SELF_CONTACTS, batch.arm, np.float32)
    points = np.concatenate([origins, origins[7] + hand]).reshape(12, -1)
    centres = (batch.sphere_weights @ points).reshape(-1, 3, len(SELF_CONTACTS))
    assert batch._own_collision(points, centres, len(SELF_CONTACTS)).all()


def test_spheres_cover_a_capsule():
    """Every point of a capsule lies in one of its spheres; the spheres stay close to it."""
    length, radius = 0.27, 0.075
    fractions, sphere_radius = capsule_spheres(length, radius)
    assert sphere_radius - radius < 0.004
    rng = np.random.default_rng(0)
    axis_points = rng.uniform(-radius, length + radius, 20000)
    directions = rng.normal(size=(20000, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    points = np.zeros((20000, 3))
    points[:, 2] = axis_points
    points += directions * rng.uniform(0.0, radius, (20000, 1))
    on_axis = np.clip(points[:, 2], 0.0, length)
    inside = np.hypot(np.hypot(points[:, 0], points[:, 1]), points[:, 2] - on_axis) <= radius
    centres = fractions * length
    nearest = np.min(np.hypot(np.hypot(points[:, 0, None], points[:, 1, None]),
                              points[:, 2, None] - centres), axis=1)
    assert inside.sum() > 10000
    assert np.all(nearest[inside] <= sphere_radius + 1e-12)


def test_a_grid_lookup_never_exceeds_the_distance():
    """A grid of a ball's distances gives lower bounds: never above, close below."""
    step, cap, centre, radius = 0.02, 0.3, np.array([0.1, -0.2, 0.3]), 0.15
    low = centre - radius - cap
    shape = np.full(3, int(math.ceil(2 * (radius + cap) / step)) + 1)
    axes = [low[d] + step * np.arange(shape[d]) for d in range(3)]
    nodes = np.stack(np.meshgrid(*axes, indexing='ij'), axis=-1)
    values = np.minimum(np.linalg.norm(nodes - centre, axis=-1) - radius, cap)
    for exact in (True, False):
        grid = DistanceGrid(low, step, values[None], exact=exact)
        points = np.random.default_rng(1).uniform(low - 0.2, low + shape * step + 0.2,
                                                  (4000, 3))
        true = np.linalg.norm(points - centre, axis=1) - radius
        bound = grid.lower_bounds(points.T[None].astype(np.float32))[0]
        inside = np.all((points >= low) & (points <= low + (shape - 1) * step), axis=1)
        # Beyond the cap a lookup says only "at least the cap".
        assert np.all(np.minimum(bound, cap) <= true + 1e-5)
        close = inside & (true < cap - step)
        # Off by at most twice a point's distance to its node: a cell's diagonal.
        assert np.all(true[close] - bound[close] <= math.sqrt(3) * step + 1e-5)
        beyond = np.any((points < low - step) | (points > low + shape * step), axis=1)
        assert beyond.sum() > 100 and np.all(bound[beyond] > 100.0)  # outside: clear


def test_the_person_grid_is_a_lower_bound_of_the_columns(scene):
    """Distances to the person's column axes: never above the exact ones, within the grid."""
    joints = facing_joints(0.9)
    boxes, _ = person_columns(occupancy_voxels(joints, 0.04), 0.04)
    grid = person_grid(boxes, 0.04, 0.2)
    bottoms = np.array([[c[0], c[1], c[2] - h[2]] for c, h in boxes])
    tops = np.array([[c[0], c[1], c[2] + h[2]] for c, h in boxes])
    points = np.random.default_rng(2).uniform((0.3, -0.6, -1.0), (1.5, 0.6, 1.2), (3000, 3))
    exact = np.min(segment_distances(points[:, None], points[:, None], bottoms[None],
                                     tops[None]), axis=1)
    bound = grid.lower_bounds(points.T[None].astype(np.float32))[0]
    assert np.all(np.minimum(bound, 0.2) <= exact + 1e-5)
    near = exact < 0.15
    assert near.sum() > 100
    assert np.all(exact[near] - bound[near] <= math.sqrt(3) * 0.02 + 1e-5)


@pytest.mark.parametrize('backend', ['spheres', 'pybullet'])
def test_valid_at_equals_moving_the_person_for_each_state(backend):
    """valid_at (the map's check of every cell at once) is valid() with move_person."""
    scene = PlanningScene(urdf_path(), collision_backend=backend)
    try:
        head = set_scene_person(scene, facing_joints(0.9))
        rng = np.random.default_rng(5)
        states = rng.uniform(scene.lower, scene.upper, size=(150, 7))
        # A few cells, as a map's answers come: several states for each.
        cells = np.round(rng.uniform(-0.3, 0.3, size=(12, 3)) / 0.04) * 0.04
        cells[:, 2] = 0.0
        offsets = cells[rng.integers(0, len(cells), size=150)]
        goals = head + offsets + (0.0, 0.0, 0.1)
        together = scene.valid_at(states, offsets, goals)
        one_by_one = []
        for state, offset, goal in zip(states, offsets, goals):
            scene.move_person(offset)
            scene.set_endpoints(None, goal)
            one_by_one.append(bool(scene.valid_batch([state])[0]))
        scene.move_person((0.0, 0.0, 0.0))
        assert together.tolist() == one_by_one
        assert 0 < together.sum() < len(together)
        clear = scene.persons_clear_of_robot(cells * 3)
        for offset, answer in zip(cells * 3, clear):
            scene.move_person(offset)
            assert answer == scene.person_clear_of_robot()
            assert scene.person_clear_of_robot_reference() or not answer
        scene.move_person((0.0, 0.0, 0.0))
    finally:
        scene.close()


@pytest.mark.parametrize('side', ['right', 'left'])
def test_the_chain_by_component_matches_the_frames(side):
    """arm_chain_batch's origins, hand axes and joint axes are arm_frames_batch's."""
    states = np.random.default_rng(3).uniform(LOWER_LIMITS, UPPER_LIMITS, size=(50, 7))
    frames = arm_frames_batch(states, side)
    origins, hand, axes = arm_chain_batch(states, side, axes=True)
    assert np.allclose(origins[:8].transpose(2, 0, 1), frames[:, :, :3, 3], atol=1e-12)
    assert np.allclose(origins[8].T, tip_positions_batch(states, side), atol=1e-12)
    assert np.allclose(hand.transpose(2, 1, 0), frames[:, 7, :3, :3], atol=1e-12)
    assert np.allclose(axes.transpose(2, 0, 1), frames[:, :7, :3, 2], atol=1e-12)
    single, _ = arm_chain_batch(states, side, np.float32)
    assert single.dtype == np.float32
    assert np.allclose(single, origins, atol=1e-5)


def test_bad_settings_are_refused():
    """A grid step of zero is an error."""
    with pytest.raises(ValueError):
        SphereCollision(grid_step=0.0)
    assert MARGIN > 0.0


@pytest.mark.parametrize('backend', ['spheres', 'numpy', 'pybullet'])
def test_a_state_with_a_nan_or_infinite_angle_is_never_valid(backend):
    """A NaN compares false with every threshold: each backend refuses it, limits or not."""
    planning_scene = PlanningScene(urdf_path(), collision_backend=backend)
    try:
        planning_scene.set_endpoints(None, None)
        states = np.array([NEUTRAL_POSITIONS] * 3)
        states[1, 0], states[2, 2] = np.nan, np.inf
        for check_limits in (True, False):
            assert planning_scene.valid_batch(states, check_limits).tolist() == [
                True, False, False]
            assert [planning_scene.valid(state, check_limits) for state in states] == [
                True, False, False]
        assert planning_scene.first_invalid(states) == 1
    finally:
        planning_scene.close()


def test_a_cloud_wider_than_a_person_gets_a_coarser_grid_or_a_clear_error():
    """Voxels over 3 m: nodes a voxel apart, still lower bounds; over 10 m: a ValueError."""
    rng = np.random.default_rng(8)
    wide = np.round(rng.uniform(-1.5, 1.5, size=(3000, 3)) / 0.04) * 0.04 + 0.02
    boxes, _ = person_columns(wide, 0.04)
    grid = person_grid(boxes, 0.04, 0.2)
    assert grid.step == pytest.approx(0.04)
    bottoms = np.array([[c[0], c[1], c[2] - h[2]] for c, h in boxes])
    tops = np.array([[c[0], c[1], c[2] + h[2]] for c, h in boxes])
    points = rng.uniform(-1.7, 1.7, size=(2000, 3))
    exact = np.min(segment_distances(points[:, None], points[:, None], bottoms[None],
                                     tops[None]), axis=1)
    bound = grid.lower_bounds(points.T[None].astype(np.float32))[0]
    assert np.all(np.minimum(bound, 0.2) <= exact + 1e-5)
    spread = np.round(rng.uniform(-5.0, 5.0, size=(3000, 3)) / 0.04) * 0.04 + 0.02
    with pytest.raises(ValueError, match='span'):
        person_grid(person_columns(spread, 0.04)[0], 0.04, 0.2)


def test_clear_of_robot_in_chunks_gives_the_same_answers(scene, monkeypatch):
    """persons_clear_of_robot a chunk of offsets at a time answers as all at once."""
    set_scene_person(scene, facing_joints(0.6))
    offsets = np.zeros((60, 3))
    offsets[:, 0] = np.linspace(-0.6, 0.4, 60)
    together = scene.persons_clear_of_robot(offsets)
    monkeypatch.setattr('baxter_dressing.planning.batch_collision.OVERLAP_ENTRIES', 1)
    assert scene.persons_clear_of_robot(offsets).tolist() == together.tolist()
    assert 0 < together.sum() < len(together)
