# SPDX-License-Identifier: Apache-2.0
"""The numpy collision backend against pybullet, its reference, on random states."""

import math

from baxter_dressing.core.body import body_parts_from_skeleton
from baxter_dressing.core.occupancy import occupancy_voxels
from baxter_dressing.core.templates import instantiate, load_template
from baxter_dressing.planning.batch_collision import (
    BatchCollision, link_pairs, MARGIN, segment_distances)
from baxter_dressing.planning.planner import plan, PlannerConfig
from baxter_dressing.planning.scene import PlanningScene
from baxter_dressing.resources import config_path, urdf_path
from baxter_dressing.robot_model import (
    arm_frames_batch, LOWER_LIMITS, NEUTRAL_POSITIONS, tip_can_reach, TIP_DISAGREEMENT,
    tip_positions_batch, UPPER_LIMITS)
from baxter_dressing.sim.collision_pairs import link_names, self_collision_pairs
from helpers import compare_with_pybullet, facing_joints, pybullet_gap, set_scene_person
import numpy as np
import pybullet
import pytest

# What a disagreement may amount to when no pair measured with the hand's cover is involved:
# the margin and what the zoom along a 1.6 m column may miss (1.6 m / 1024).
EXACT_SLACK = MARGIN + 0.002


@pytest.fixture(scope='module')
def scene():
    """Yield a planning scene with the numpy backend (pybullet loaded beside it)."""
    planning_scene = PlanningScene(urdf_path(), collision_backend='numpy')
    yield planning_scene
    planning_scene.close()


def test_the_link_pairs_are_those_of_collision_pairs(scene):
    """The pairs derived from the link tree equal pybullet's, by name."""
    names = link_names(scene.robot, scene.client)
    expected = sorted(tuple(sorted((names[a], names[b])))
                      for a, b in self_collision_pairs(scene.robot, scene.client))
    assert link_pairs() == expected
    assert not scene.batch.static_collision()


@pytest.mark.parametrize('side', ['right', 'left'])
def test_batched_kinematics_match_pybullet(side):
    """
    Each link frame of the batch equals pybullet's, for both arms.

    To 1e-5 m and 1e-4 in rotation: the URDF gives pybullet its right angles to six digits
    (1.5708), seven times along the arm.
    """
    planning_scene = PlanningScene(urdf_path(), arm=side)
    try:
        states = np.random.default_rng(2).uniform(LOWER_LIMITS, UPPER_LIMITS, size=(20, 7))
        frames = arm_frames_batch(states, side)
        links = [planning_scene.link_index[f'{side}_{name}'] for name in (
            'upper_shoulder', 'lower_shoulder', 'upper_elbow', 'lower_elbow', 'upper_forearm',
            'lower_forearm', 'wrist', 'hand')]
        for state, frame in zip(states, frames):
            planning_scene.set_arm(state)
            for link, expected in zip(links, frame):
                position, orientation = pybullet.getLinkState(
                    planning_scene.robot, link, computeForwardKinematics=True,
                    physicsClientId=planning_scene.client)[4:6]
                rotation = np.reshape(pybullet.getMatrixFromQuaternion(orientation), (3, 3))
                assert np.allclose(expected[:3, 3], position, atol=1e-5)
                assert np.allclose(expected[:3, :3], rotation, atol=1e-4)
            tip = planning_scene.tip_pose(state).position
            assert np.linalg.norm(tip_positions_batch([state], side)[0] - tip) < TIP_DISAGREEMENT
    finally:
        planning_scene.close()


def test_segment_distances_in_closed_form():
    """Crossing, parallel, point and end-to-end segments have their known distances."""
    zero = np.zeros(3)
    x, y, z = np.eye(3)
    assert segment_distances(-x, x, -y + z, y + z) == pytest.approx(1.0)
    assert segment_distances(zero, x, 0.5 * y, x + 0.5 * y) == pytest.approx(0.5)
    assert segment_distances(zero, zero, 2 * x + y, 2 * x - y) == pytest.approx(2.0)
    assert segment_distances(zero, x, 2 * x + y, 3 * x + y) == pytest.approx(math.sqrt(2))


@pytest.mark.parametrize('x', [0.6, 0.9])
@pytest.mark.parametrize('near_goal', [False, True])
def test_never_less_safe_than_pybullet_and_close_to_it(scene, x, near_goal):
    """
    On 1,500 random states the numpy check never passes a state pybullet rejects.

    Where it rejects a state pybullet passes, pybullet's own distance to breaking a rule is
    within EXACT_SLACK, or within the hand's cover slack (its radius and the margin) when
    the state is rejected for a self-collision (the cover stands for the hand and fingers
    against the torso, pedestal and the other hand).
    """
    _, stricter = compare_with_pybullet(scene, x, near_goal)
    assert len(stricter) < 0.03 * 1500
    batch = scene.batch
    starts, ends, hand, fingers, _ = batch._arm_shapes(arm_frames_batch(stricter))
    self_hit = batch._self_collision(starts, ends, hand, fingers)
    for state, by_self in zip(stricter, self_hit):
        slack = batch.cover_radius + MARGIN if by_self else EXACT_SLACK
        assert pybullet_gap(scene, state) < slack


def test_states_out_of_the_limits_are_invalid(scene):
    """Joint limits are honoured as pybullet's scene honours them."""
    set_scene_person(scene, facing_joints(1.2))
    scene.set_endpoints(None, None)
    inside = np.array([0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0])
    outside = inside.copy()
    outside[0] = scene.lower[0] - 1e-6
    assert scene.valid_batch([inside, outside]).tolist() == [True, False]
    assert [scene.valid_reference(inside), scene.valid_reference(outside)] == [True, False]
    assert scene.valid_batch([outside], check_limits=False).tolist() == [True]


def test_the_first_invalid_state_of_a_motion(scene):
    """first_invalid names the first state in collision along a sequence."""
    set_scene_person(scene, facing_joints(0.55))
    scene.set_endpoints(None, None)
    free = np.array([0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0])
    blocked = np.array([0.8, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    motion = free + (blocked - free) * np.linspace(0.0, 1.0, 150)[:, None]
    reference = [scene.valid_reference(state) for state in motion]
    expected = reference.index(False)
    index = scene.first_invalid(motion)
    assert 0 < index <= expected
    assert not scene.valid_batch(motion[index:index + 1])[0]
    assert scene.first_invalid(motion[:index]) == -1


def test_moving_the_person_and_clear_of_the_robot(scene):
    """move_person shifts the numpy person; clear-of-robot never differs unsafely."""
    joints = facing_joints(0.9)
    voxels = occupancy_voxels(joints, 0.04)
    head = body_parts_from_skeleton(joints)['head'].position
    states = np.random.default_rng(4).uniform(scene.lower, scene.upper, size=(300, 7))
    scene.set_endpoints(None, None)
    offset = np.array([-0.24, 0.08, 0.0])  # whole voxels: columns snap to the voxel grid
    scene.set_person_voxels(voxels, 0.04, head=head)
    scene.move_person(offset)
    moved = scene.valid_batch(states)
    scene.set_person_voxels(voxels + offset, 0.04, head=np.asarray(head) + offset)
    assert np.array_equal(scene.valid_batch(states), moved)
    assert 0 < moved.sum() < len(moved)
    scene.set_person_voxels(voxels, 0.04, head=head)
    answers = []
    for dx in np.arange(-0.6, 0.51, 0.1):
        for dy in np.arange(-0.6, 0.61, 0.2):
            scene.move_person((dx, dy, 0.0))
            answers.append((scene.person_clear_of_robot(),
                            scene.person_clear_of_robot_reference()))
    scene.move_person((0.0, 0.0, 0.0))
    assert all(reference or not fast for fast, reference in answers)
    assert sum(fast == reference for fast, reference in answers) >= len(answers) - 2
    assert any(not reference for _, reference in answers)


def test_bad_settings_are_refused():
    """Negative margins and unknown backends are errors."""
    with pytest.raises(ValueError):
        BatchCollision(clearance=-0.1)
    with pytest.raises(ValueError):
        PlanningScene(urdf_path(), collision_backend='fcl')


@pytest.mark.parametrize('backend', ['numpy', 'spheres'])
def test_a_plan_with_a_batched_backend_is_valid_for_pybullet(backend):
    """The hat goal planned on batched checks: every timed state passes pybullet's too."""
    scene = PlanningScene(urdf_path(), collision_backend=backend)
    try:
        joints = facing_joints(0.9)
        set_scene_person(scene, joints)
        (goal,) = instantiate(load_template(config_path('templates', 'hat.yaml')),
                              body_parts_from_skeleton(joints))
        outcome = plan(scene, NEUTRAL_POSITIONS, goal, PlannerConfig(time_budget=2.0),
                       np.random.default_rng(1))
        assert outcome.feasible, outcome.reason
        assert 'reference_recheck' in outcome.stages
        assert goal.satisfied_by(scene.tip_pose(outcome.positions[-1]))
        scene.set_endpoints(outcome.positions[0], goal.pose.position)
        assert all(scene.valid_reference(state) for state in outcome.positions)
        assert scene.first_invalid(outcome.positions) == -1
    finally:
        scene.close()


@pytest.mark.parametrize('side', ['right', 'left'])
def test_reach_bound_holds_for_every_tip(side):
    """Every tip of 20,000 random joint vectors is within reach; a point 1.5 m out is not."""
    states = np.random.default_rng(6).uniform(LOWER_LIMITS, UPPER_LIMITS, size=(20000, 7))
    tips = tip_positions_batch(states, side)
    assert all(tip_can_reach(tip, 0.0, side) for tip in tips)
    sign = -1.0 if side == 'right' else 1.0
    assert not tip_can_reach((1.5, sign * 0.2, 0.6), 0.05, side)
    assert tip_can_reach((0.8, sign * 0.2, 0.6), 0.0, side)
