# SPDX-License-Identifier: Apache-2.0
"""The planning scene, the planner and the reachability map, without ROS."""

import math

from baxter_dressing.core.body import arm_points, body_parts_from_skeleton
from baxter_dressing.core.occupancy import occupancy_voxels
from baxter_dressing.core.poses import PoseGoal
from baxter_dressing.core.repositioning import FeasibleSet
from baxter_dressing.core.templates import instantiate, load_template
from baxter_dressing.planning.planner import plan, PlannerConfig, seed_ompl
from baxter_dressing.planning.reachability import (
    build_map, cache_key, goal_points, Grid, load_cached, person_signature, save_cached,
    signature_distance)
from baxter_dressing.planning.scene import HEAD_RADIUS, merge_columns, PlanningScene
from baxter_dressing.resources import config_path, urdf_path
from baxter_dressing.sim.arm_world import ArmWorld
from baxter_dressing.sim.baxter_urdf import NEUTRAL_POSITIONS
from baxter_dressing.sim.human_model import local_skeleton, skeleton_in_base
from helpers import HELD_AT_THE_HAND, PUSHING_PERSON
import numpy as np
import pybullet
import pytest

HAT = load_template(config_path('templates', 'hat.yaml'))


@pytest.fixture(scope='module')
def scene():
    """One planning scene for the module."""
    seed_ompl(3)
    planning_scene = PlanningScene(urdf_path())
    yield planning_scene
    planning_scene.close()


def person(x, y=0.0, height=1.62, posture='standing'):
    """Joints of a person facing the robot."""
    return skeleton_in_base(local_skeleton(height, posture), (x, y), math.pi)


def test_merged_columns_cover_exactly_the_voxels():
    """Boxes merged along z cover the same cells as the voxels."""
    voxels = occupancy_voxels(person(0.9), 0.05)
    boxes = merge_columns(voxels, 0.05)
    assert len(boxes) < len(voxels) / 3
    volume = sum(8 * hx * hy * hz for _, (hx, hy, hz) in boxes)
    assert volume == pytest.approx(len(voxels) * 0.05 ** 3)


def test_validity_sees_the_person_and_the_robot(scene):
    """The neutral pose is valid; a pose through the person or the torso is not."""
    scene.set_person_joints(person(0.9))
    scene.set_endpoints(None, None)
    assert scene.valid(NEUTRAL_POSITIONS)
    scene.set_person_joints(person(0.55))
    reach_forward = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    scene.set_arm(reach_forward)
    assert not scene.valid([0.8, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert not scene.valid([0.0, 0.8, 0.0, 2.6, 0.0, 2.0, 0.0])
    assert not scene.valid([5.0] * 7)


@pytest.mark.parametrize('height', [1.62, 1.83])
def test_hat_goal_solved_within_tolerance_and_clear_of_the_person(scene, height):
    """A reachable hat goal: the path ends in tolerance and every state is valid."""
    joints = person(0.9, height=height)
    scene.set_person_joints(joints)
    (goal,) = instantiate(HAT, body_parts_from_skeleton(joints))
    outcome = plan(scene, NEUTRAL_POSITIONS, goal, PlannerConfig(time_budget=2.0),
                   np.random.default_rng(1))
    assert outcome.feasible, outcome.reason
    assert goal.satisfied_by(scene.tip_pose(outcome.positions[-1]))
    scene.set_endpoints(outcome.positions[0], goal.pose.position)
    assert all(scene.valid(state) for state in outcome.positions)
    assert outcome.times == sorted(outcome.times)
    tips = [np.asarray(scene.tip_pose(p).position) for p in outcome.positions]
    speeds = [np.linalg.norm(b - a) / (t1 - t0) for a, b, t0, t1 in zip(
        tips[:-1], tips[1:], outcome.times[:-1], outcome.times[1:])]
    assert max(speeds) <= 0.25 + 1e-6
    # The links behind the hand keep head_clearance from the head, even at the goal.
    head = body_parts_from_skeleton(joints)['head'].position
    scene.set_arm(outcome.positions[-1])
    behind_hand = [scene.link_index[f'right_{name}'] for name in (
        'upper_elbow', 'lower_elbow', 'upper_forearm', 'lower_forearm', 'wrist')]
    probe = scene._sphere(head, HEAD_RADIUS)
    try:
        gaps = [point[8] for link in behind_hand for point in pybullet.getClosestPoints(
            scene.robot, probe, 1.0, linkIndexA=link, physicsClientId=scene.client)]
    finally:
        pybullet.removeBody(probe, physicsClientId=scene.client)
    assert min(gaps) >= scene.head_clearance - 1e-3


def test_moving_the_person_equals_setting_them_there(scene):
    """move_person shifts the bodies; the same person again reuses them."""
    joints = person(0.9)
    voxels = occupancy_voxels(joints, 0.04)
    head = body_parts_from_skeleton(joints)['head'].position
    offset = np.array([-0.25, 0.1, 0.0])
    states = np.random.default_rng(4).uniform(scene.lower, scene.upper, size=(300, 7))
    scene.set_endpoints(None, None)
    scene.set_person_voxels(voxels + offset, 0.04, head=np.asarray(head) + offset)
    expected = [scene.valid(state) for state in states]
    scene.set_person_voxels(voxels, 0.04, head=head)
    bodies = set(scene.exact_bodies)
    scene.set_person_voxels(voxels.copy(), 0.04, head=head)
    assert scene.exact_bodies == bodies
    scene.move_person(offset)
    assert [scene.valid(state) for state in states] == expected
    assert 0 < sum(expected) < len(expected)
    scene.move_person((0.0, 0.0, 0.0))


def test_ik_is_seeded_by_solutions_of_nearby_goals(scene):
    """Goals 1-3 cm from a solved one are solved by the first attempt, next to its solution."""
    joints = person(0.9)
    scene.set_person_joints(joints)
    (goal,) = instantiate(HAT, body_parts_from_skeleton(joints))
    scene.set_endpoints(None, goal.pose.position)
    scene.remembered.clear()
    rng = np.random.default_rng(5)
    (first,) = scene.solve_ik(goal, rng, attempts=60, wanted=1)
    assert len(scene.remembered) == 1
    for dy in (-0.02, -0.01, 0.01, 0.02, 0.03):
        scene.remembered.clear()
        scene.remembered.append((scene.tip_pose(first), first))
        nearby = type(goal)(goal.pose.translated((0.0, dy, 0.0)), goal.tolerance)
        # A random seed succeeds in one attempt about a third of the time, and far away.
        (solution,) = scene.solve_ik(nearby, rng, attempts=1, wanted=1)
        assert np.max(np.abs(solution - first)) < 0.5


def test_out_of_reach_and_blocked_starts_are_named(scene):
    """No IK beyond reach; a start inside the person is start_invalid."""
    joints = person(1.6)
    scene.set_person_joints(joints)
    (goal,) = instantiate(HAT, body_parts_from_skeleton(joints))
    outcome = plan(scene, NEUTRAL_POSITIONS, goal, PlannerConfig(), np.random.default_rng(0))
    assert (outcome.feasible, outcome.reason) == (False, 'no_ik')
    assert outcome.planning_time < 1.0
    outcome = plan(scene, [0.0, 0.8, 0.0, 2.6, 0.0, 2.0, 0.0], goal, PlannerConfig(),
                   np.random.default_rng(0))
    assert outcome.reason == 'start_invalid'


def test_reachability_map_and_its_cache(scene, tmp_path):
    """The map holds reachable head positions only, and is cached under its key."""
    joints = person(1.3)
    parts = body_parts_from_skeleton(joints)
    voxels = occupancy_voxels(joints, 0.05)
    grid = Grid(0.6, 1.2, -0.2, 0.2, 0.1)
    feasible, statistics = build_map(scene, HAT, parts, voxels, 0.05, grid,
                                     np.random.default_rng(0))
    assert statistics['cells'] == 35 and 0 < statistics['feasible'] < 35
    xs = feasible.positions[:, 0]
    # Too close is out (the arm folds into the person), too far is out of reach.
    assert xs.min() > 0.6 and xs.max() < 1.3
    assert any(np.allclose(p[:2], (0.9, 0.0)) for p in feasible.positions)
    assert np.allclose(feasible.positions[:, 2], parts['head'].position[2])
    key = cache_key('urdf', 'template', grid)
    assert key != cache_key('urdf2', 'template', grid)
    assert key != cache_key('urdf', 'template', grid, {'head_clearance': 0.02})
    signature = person_signature(parts, voxels, 'head')
    save_cached(tmp_path, key, signature, feasible, statistics, {'template': 'hat'})
    loaded = load_cached(tmp_path, key, signature)
    assert np.allclose(loaded.positions, feasible.positions)
    assert load_cached(tmp_path, 'missing', signature) is None


def test_a_map_is_abandoned_when_asked_to_stop(scene):
    """stop() true before a cell: no map (None), at once, for a node shutting down."""
    joints = person(1.3)
    parts = body_parts_from_skeleton(joints)
    grid = Grid(0.6, 1.2, -0.2, 0.2, 0.1)
    asked = []

    def stop():
        asked.append(True)
        return len(asked) > 3
    feasible, statistics = build_map(scene, HAT, parts, occupancy_voxels(joints, 0.05), 0.05,
                                     grid, np.random.default_rng(0), stop=stop)
    assert feasible is None and statistics['stopped'] and len(asked) == 4
    assert statistics['cells'] == 35


def shape(anchor_z=0.585, extent=(-0.2, -0.3, -1.5, 0.2, 0.3, 0.1), **points):
    """Return a person's signature in the form person_signature gives it."""
    signature = {'anchor_z': anchor_z, 'extent': list(extent)}
    if points:
        signature['points'] = {name: list(point) for name, point in points.items()}
    return signature


def test_a_cached_map_serves_the_same_person_seen_with_noise(tmp_path):
    """
    A map is found again for its person seen a centimetre off, whatever the rounding.

    The 1.62 m person's head is at 0.585 m, a centimetre from where 0.05 m rounding flips:
    with the camera's noise the map used to be missed every other run, and built again.
    """
    feasible = FeasibleSet('head', np.array([[0.9, 0.0, 0.585]]), 0.05)
    hands = {'right_hand': (-0.162, 0.21, -0.771), 'left_hand': (-0.162, -0.21, -0.771)}
    built_for = shape(**hands)
    save_cached(tmp_path, 'k', built_for, feasible, {})
    for seen in (shape(0.574, **hands), shape(0.597, **hands),
                 shape(0.585, (-0.16, -0.28, -1.44, 0.24, 0.3, 0.1), **hands),
                 shape(**{**hands, 'right_hand': (-0.14, 0.25, -0.74)})):
        assert signature_distance(built_for, seen) <= 1.0
        assert load_cached(tmp_path, 'k', seen) is not None, seen
    # Another person: taller, arms raised, a hand elsewhere, or other points seen.
    for seen in (shape(0.64, **hands), shape(0.585, (-0.2, -0.3, -1.5, 0.2, 0.3, 0.5), **hands),
                 shape(**{**hands, 'right_hand': (0.1, 0.21, -0.771)}),
                 shape(right_hand=hands['right_hand'])):
        assert load_cached(tmp_path, 'k', seen) is None, seen
    assert signature_distance(built_for, shape()) is None  # no points against points
    assert load_cached(tmp_path, 'other key', built_for) is None


def test_the_nearest_cached_map_is_the_one_used(tmp_path):
    """Of two maps within tolerance the nearer person's serves; bad files are passed over."""
    near = FeasibleSet('head', np.array([[0.9, 0.0, 0.60]]), 0.05)
    far = FeasibleSet('head', np.array([[1.0, 0.0, 0.57]]), 0.05)
    save_cached(tmp_path, 'k', shape(0.57), far, {})
    save_cached(tmp_path, 'k', shape(0.60), near, {})
    (tmp_path / 'reachability-k-broken.json').write_text('{not json')
    (tmp_path / 'reachability-k-old.json').write_text('{"version": 5, "positions": []}')
    assert np.allclose(load_cached(tmp_path, 'k', shape(0.592)).positions, near.positions)
    assert np.allclose(load_cached(tmp_path, 'k', shape(0.575)).positions, far.positions)
    assert len(list(tmp_path.glob('reachability-k-*.json'))) == 4


def test_a_still_arm_pushed_by_the_person_is_held_where_it_was_pushed_to():
    """A push moves the held arm; hold_where_it_is keeps it there, clear of the person."""
    world = ArmWorld(urdf_path(), with_hat=False)
    try:
        world.set_arm(HELD_AT_THE_HAND)
        world.set_person(np.array(PUSHING_PERSON))
        assert world.arm_body_distance() < -0.04  # the forearm through the wrist
        for _ in range(int(1.0 / world.time_step)):
            world.step()
        pushed = world.arm_positions()
        assert np.max(np.abs(pushed - HELD_AT_THE_HAND)) > 0.05
        assert world.arm_body_distance() > -0.005
        assert np.allclose(world.hold_where_it_is(), pushed, atol=1e-9)
        for _ in range(int(0.5 / world.time_step)):
            world.step()
        assert np.allclose(world.arm_positions(), pushed, atol=0.03)  # settling on the arm
        assert world.arm_body_distance() > -0.005
        world.set_arm(HELD_AT_THE_HAND)  # where a motion used to start from: in the person
        assert world.arm_body_distance() < -0.04
    finally:
        world.close()


def test_the_released_hat_lands_on_the_head_or_falls():
    """Released over the head the hat rests on it; released far away it does not."""
    world = ArmWorld(urdf_path())
    try:
        joints = person(0.9)
        world.set_person(joints)
        head = joints[0]
        world.release_hat()
        import pybullet
        pybullet.resetBasePositionAndOrientation(world.hat, [head[0], head[1], head[2] + 0.12],
                                                 [0, 0, 0, 1], physicsClientId=world.client)
        now = 0.0
        for _ in range(int(3.0 / world.time_step)):
            world.step()
            now += world.time_step
            state, position = world.hat_state(now)
        assert state == 'on_head' and abs(position[0] - head[0]) < 0.03
        pybullet.resetBasePositionAndOrientation(world.hat, [head[0] - 0.4, 0.0, head[2]],
                                                 [0, 0, 0, 1], physicsClientId=world.client)
        for _ in range(int(3.0 / world.time_step)):
            world.step()
            now += world.time_step
            state, _ = world.hat_state(now)
        assert state == 'off_head'
    finally:
        world.close()


def test_a_start_a_hair_past_a_limit_is_planned_from_the_limit(scene):
    """An arm stopped at a limit reads a little past it: clamped; far past: start_invalid."""
    from baxter_dressing.planning.planner import START_LIMIT_SLACK, within_limits
    upper = np.asarray(scene.upper, dtype=float)
    start = np.asarray(NEUTRAL_POSITIONS, dtype=float)
    start[1] = upper[1] + START_LIMIT_SLACK / 2
    assert within_limits(scene, start)[1] == upper[1]
    assert np.all(within_limits(scene, start) <= upper)
    start[1] = upper[1] + 0.1
    assert within_limits(scene, start)[1] == upper[1] + 0.1
    joints = person(0.95)
    scene.set_person_joints(joints)
    (goal,) = instantiate(HAT, body_parts_from_skeleton(joints))
    outcome = plan(scene, start, goal, PlannerConfig(), np.random.default_rng(0))
    assert outcome.reason == 'start_invalid'


def test_of_several_valid_paths_the_one_blocking_the_camera_least_is_taken(scene):
    """With a camera given, each valid path's blocked share is measured; the least is kept."""
    from baxter_dressing.planning.line_of_sight import occluded_fraction
    joints = person(0.9)
    scene.set_person_joints(joints)
    parts = body_parts_from_skeleton(joints)
    (goal,) = instantiate(HAT, parts)
    camera = np.array([0.10, 0.0, 0.80])
    targets = np.array([parts['head'].position, parts['torso'].position])
    config = PlannerConfig(sight_paths=4, sight_budget=30.0)
    outcomes = [plan(scene, NEUTRAL_POSITIONS, goal, config, np.random.default_rng(seed),
                     (camera, targets)) for seed in range(3)]
    for outcome in outcomes:
        assert outcome.feasible, outcome.reason
        fractions = outcome.sight_fractions
        assert 1 <= outcome.paths_tried == len(fractions) <= 4
        assert outcome.occluded_fraction == min(fractions)
        # More paths only while the best still blocks the view.
        assert len(fractions) == 4 or min(fractions) == 0.0
        assert outcome.occluded_fraction == pytest.approx(
            occluded_fraction(outcome.positions, camera, targets))
    first_only = plan(scene, NEUTRAL_POSITIONS, goal, PlannerConfig(sight_paths=1),
                      np.random.default_rng(0), (camera, targets))
    assert first_only.paths_tried == 1
    without = plan(scene, NEUTRAL_POSITIONS, goal, config, np.random.default_rng(0))
    assert without.paths_tried == 1 and without.occluded_fraction == -1.0
    assert outcomes[0].stages.get('line_of_sight', 0.0) > 0.0


def test_a_start_touching_the_person_only_is_left_and_nothing_else_is_relaxed(scene):
    """The person stepped into the arm at the goal: plan out of the contact, not start_invalid."""
    joints = person(0.9)
    scene.set_person_joints(joints)
    (goal,) = instantiate(HAT, body_parts_from_skeleton(joints))
    there = plan(scene, NEUTRAL_POSITIONS, goal, PlannerConfig(), np.random.default_rng(2))
    assert there.feasible, there.reason
    at_head = np.asarray(there.positions[-1])
    # The person leans 4 cm toward the robot and rises 4 cm into the hat: the arm at the
    # head now touches the person.
    scene.set_person_joints(person(0.9) + (-0.04, 0.0, 0.04))
    back = PoseGoal(scene.tip_pose(NEUTRAL_POSITIONS), (0.03,) * 3 + (0.3,) * 4)
    scene.set_endpoints(at_head, back.pose.position)
    assert not scene.valid(at_head) and scene.valid_without_person(at_head)
    refused = plan(scene, at_head, back, PlannerConfig(escape_radius=0.0),
                   np.random.default_rng(0))
    assert not refused.feasible and refused.reason == 'start_invalid'
    left = plan(scene, at_head, back, PlannerConfig(), np.random.default_rng(0))
    assert left.feasible and left.escaped_start, left.reason
    assert scene.escape is None  # the relaxation ends with the plan
    scene.set_endpoints(at_head, back.pose.position)
    start_depths = scene._contact_depths(at_head)
    assert start_depths[1] > 0.0  # a link behind the gripper is in the person's body
    for state in left.positions:
        if np.max(np.abs(np.asarray(state) - at_head)) > 0.1:
            assert scene.valid(state)  # beyond the escape, every check as usual
        else:  # near the start: along or out of the contact, never deeper into the person
            depths = scene._contact_depths(state)
            assert all(d <= limit + 0.001 for d, limit in zip(depths, start_depths))


def test_an_arm_pushed_against_the_pedestal_is_planned_out_not_refused(scene):
    """
    The person's hand swung into the compliant arm and pushed it onto the pedestal.

    Measured in a backpack episode (the upper forearm 3.2 cm into the pedestal's capsule):
    refusing that start as start_invalid made the executive ask the person, strap on the
    arm, to move again and again. It is left as a contact with the person is, never deeper;
    a start deep in the robot's own body (wrong joint states) is still refused.
    """
    scene.set_person_voxels(np.empty((0, 3)), 0.04)
    pushed = np.array([0.729, 0.823, -0.14, -0.048, 0.105, -1.235, 0.061])
    back = PoseGoal(scene.tip_pose(NEUTRAL_POSITIONS), (0.03,) * 3 + (0.3,) * 4)
    scene.set_endpoints(pushed, back.pose.position)
    start_depths = scene._contact_depths(pushed)
    assert 0.02 < start_depths[2] < 0.05 and not scene.valid(pushed)
    refused = plan(scene, pushed, back, PlannerConfig(escape_radius=0.0),
                   np.random.default_rng(0))
    assert refused.reason == 'start_invalid'
    left = plan(scene, pushed, back, PlannerConfig(), np.random.default_rng(0))
    assert left.feasible and left.escaped_start, left.reason
    scene.set_endpoints(pushed, back.pose.position)
    for state in left.positions:
        if np.max(np.abs(np.asarray(state) - pushed)) > 0.1:
            assert scene.valid(state)
        else:
            assert scene._contact_depths(state)[2] <= start_depths[2] + 0.001
    folded = [0.0, 0.8, 0.0, 2.6, 0.0, 2.0, 0.0]  # 0.21 m into itself
    assert plan(scene, folded, back, PlannerConfig(),
                np.random.default_rng(0)).reason == 'start_invalid'


def test_the_shape_of_a_map_holds_the_points_its_goals_are_at():
    """
    The backpack's map is of the hands and shoulders as held; the hat's of no arm point.

    The map tool builds from the profile's exact skeleton, arm_planner from vision's view with
    the hands it matched: a hat map keyed by the hands was missed (doc example, CI of b22021a).
    """
    backpack = load_template(config_path('templates', 'backpack.yaml'))
    assert goal_points(HAT) == []
    assert goal_points(backpack) == ['left_hand', 'left_shoulder', 'right_hand',
                                     'right_shoulder']
    joints = person(0.9)
    parts = {**body_parts_from_skeleton(joints), **arm_points(joints)}
    voxels = occupancy_voxels(joints, 0.04)
    assert 'points' not in person_signature(parts, voxels, 'head', goal_points(HAT))
    seen_without_hands = body_parts_from_skeleton(joints)
    assert signature_distance(person_signature(parts, voxels, 'head'), person_signature(
        seen_without_hands, voxels, 'head')) == 0.0
    shape = person_signature(parts, voxels, 'torso', goal_points(backpack))
    assert sorted(shape['points']) == goal_points(backpack)


def test_a_free_straight_line_is_the_path_and_no_tree_is_grown():
    """With the spheres, a goal the straight line reaches is planned without RRT-Connect."""
    spheres = PlanningScene(urdf_path(), collision_backend='spheres')
    try:
        if not getattr(spheres.batch, 'compiled', False):
            pytest.skip('numba missing')
        spheres.set_person_joints(person(1.45))  # out of the way
        rng = np.random.default_rng(9)
        target = np.array(NEUTRAL_POSITIONS) + (0.3, -0.2, 0.2, 0.3, 0.0, 0.2, 0.0)
        goal = PoseGoal(spheres.tip_pose(target), (0.01, 0.01, 0.01, 0.05, 0.05, 0.05, 0.05))
        outcome = plan(spheres, NEUTRAL_POSITIONS, goal, PlannerConfig(approach_distance=0.0),
                       rng)
        assert outcome.feasible, outcome.reason
        assert 'rrt' not in outcome.stages and 'shorten' in outcome.stages
        path = np.array(outcome.positions)
        direction = (path[-1] - path[0]) / np.linalg.norm(path[-1] - path[0])
        offsets = path - path[0]
        assert np.allclose(offsets - np.outer(offsets @ direction, direction), 0.0, atol=1e-9)
        assert goal.satisfied_by(spheres.tip_pose(path[-1]))
    finally:
        spheres.close()


def test_interpolate_inserts_states_no_joint_step_beyond_the_limit():
    """Dense paths: the waypoints kept, every joint step at most max_step, evenly spaced."""
    from baxter_dressing.planning.scene import interpolate
    rng = np.random.default_rng(10)
    path = [np.zeros(7), rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7)]
    path[2] = path[1].copy()  # a repeated waypoint adds one state
    dense = np.array(interpolate(path, 0.05))
    steps = np.abs(np.diff(dense, axis=0)).max(axis=1)
    assert steps.max() <= 0.05 + 1e-12
    for waypoint in path:
        assert np.min(np.abs(dense - waypoint).max(axis=1)) < 1e-12
    expected = 1 + sum(max(1, int(math.ceil(np.max(np.abs(b - a)) / 0.05)))
                       for a, b in zip(path[:-1], path[1:]))
    assert len(dense) == expected
    assert len(interpolate([path[1]], 0.05)) == 1
