# SPDX-License-Identifier: Apache-2.0
"""Pose selection, interaction planning (3.4) and templates (3.2)."""

import math
import pathlib
import random

from baxter_dressing.core.constraints import Constraint
from baxter_dressing.core.repositioning import FeasibleSet, plan_interactions, select_pose
from baxter_dressing.core.templates import (
    instantiate, instantiate_goal, load_template, MissingPointError, parse_template, TemplateError)
from baxter_dressing.sim.backpack import LOOP_DROP, SHOULDER_REACH
from helpers import person_parts, person_points
import numpy as np
import pytest
import yaml

CONFIG = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'templates'


def grid(x_range, y_range, z, step=0.05):
    """Return a feasible set of head positions on a grid at height z."""
    xs = np.arange(x_range[0], x_range[1] + 1e-9, step)
    ys = np.arange(y_range[0], y_range[1] + 1e-9, step)
    return FeasibleSet('head', [(x, y, z) for x in xs for y in ys], step)


def test_select_pose_satisfies_active_constraints_and_prefers_near():
    """The nearest interior feasible pose that the person, moved there, can take."""
    parts = person_parts(x=1.4)
    z = parts['head'].position[2]
    feasible = grid((0.6, 1.0), (-0.4, 0.4), z)
    target = select_pose(feasible, parts, [], random.Random(0))
    assert target[0] == pytest.approx(0.95) and target[1] == pytest.approx(0.0)
    head_x = Constraint('head', 'x', '>', 1.01)
    assert select_pose(feasible, parts, [head_x], random.Random(0)) is None
    # Only the edge row x = 1.0 qualifies: no interior pose, so an edge pose is taken.
    edge = select_pose(feasible, parts, [Constraint('head', 'x', '>', 0.97)], random.Random(0))
    assert edge[0] == pytest.approx(1.0)
    head_y = Constraint('head', 'y', '>', 0.1)
    target = select_pose(feasible, parts, [head_y], random.Random(0))
    assert target[1] >= 0.1 - 1e-9


def test_select_pose_checks_every_moved_part():
    """A constraint on the torso limits where the head may be asked to go."""
    parts = person_parts(x=1.4)
    feasible = grid((0.6, 1.0), (-0.4, 0.4), parts['head'].position[2])
    torso_x = Constraint('torso', 'x', '>', 0.9)
    target = select_pose(feasible, parts, [torso_x], random.Random(0))
    offset = parts['torso'].position[0] - parts['head'].position[0]
    assert target[0] + offset > 0.9


def test_select_pose_excludes_failed_poses_and_tiny_moves():
    """Poses that failed, and moves below min_move, are never chosen."""
    parts = person_parts(x=0.9)
    head = parts['head'].position
    feasible = FeasibleSet('head', [head, (head[0] - 0.2, head[1], head[2])], 0.05)
    assert select_pose(feasible, parts, [], random.Random(0)) == pytest.approx(
        (head[0] - 0.2, head[1], head[2]))
    assert select_pose(feasible, parts, [], random.Random(0),
                       excluded=[(head[0] - 0.2, head[1], head[2])]) is None


def test_select_pose_keeps_the_person_clear_of_a_held_gripper():
    """
    A garment held on the person: no pose that walks a part nearer the gripper than allowed.

    The gripper is 0.10 m in front of the head (toward the robot, -x): the nearest pose,
    0.05 m forwards, would bring the head to 0.05 m of it, so one no nearer is taken.
    """
    parts = person_parts(x=1.2)
    head = np.asarray(parts['head'].position)
    feasible = grid((0.9, 1.4), (0.0, 0.0), head[2])
    tip = head - (0.10, 0.0, 0.0)
    free = select_pose(feasible, parts, [], random.Random(0), min_move=0.04)
    assert free[0] == pytest.approx(head[0] - 0.05)
    held = select_pose(feasible, parts, [], random.Random(0), min_move=0.04,
                       keep_clear=(tip, 0.12))
    assert held[0] >= head[0] - 1e-9
    # Already nearer than the clearance (0.05 m): moves that keep the nearest part as far.
    near_tip = head - (0.05, 0.0, 0.0)
    for seed in range(5):
        target = select_pose(feasible, parts, [], random.Random(seed), strategy='uniform',
                             min_move=0.04, keep_clear=(near_tip, 0.12))
        assert target[0] >= head[0] - 1e-9
    # Nothing but poses toward the gripper or past it (the head would go through it): none.
    toward = grid((0.9, 1.1), (0.0, 0.0), head[2])
    assert select_pose(toward, parts, [], random.Random(0), min_move=0.04,
                       keep_clear=(tip, 0.12)) is None


def test_uniform_strategy_samples_all_qualifying_poses():
    """The paper's uniform sampling reaches many poses and is repeatable with a seed."""
    parts = person_parts(x=1.4)
    feasible = grid((0.6, 1.0), (-0.4, 0.4), parts['head'].position[2])
    rng = random.Random(3)
    picks = {select_pose(feasible, parts, [], rng, strategy='uniform') for _ in range(50)}
    assert len(picks) > 20
    with pytest.raises(ValueError):
        select_pose(feasible, parts, [], rng, strategy='closest')


def test_plan_interactions_orders_x_y_z_then_rotation():
    """Requests come x first, then y, then z, then the turn, skipping tiny moves."""
    parts = person_parts(x=1.4, y=0.2)
    head = parts['head']
    target = (head.position[0] - 0.5, head.position[1] - 0.3, head.position[2] + 0.01)
    requests = plan_interactions(head, target, target_yaw=math.pi - math.radians(40))
    assert [(r.action, r.amount) for r in requests] == [
        ('forwards', 0.5), ('left', 0.3), ('turn_right', 40.0)]
    assert plan_interactions(head, head.position) == []


def test_shipped_templates_load_and_instantiate():
    """The hat goal is 10-12 cm above the head, pointing straight out, for any person."""
    hat = load_template(CONFIG / 'hat.yaml')
    for height in (1.62, 1.83):
        parts = person_parts(height=height)
        (goal,) = instantiate(hat, parts)
        assert np.allclose(goal.pose.position,
                           np.asarray(parts['head'].position) + (0.01, 0, 0.11))
        assert goal.tolerance[2] == pytest.approx(0.01)
        assert goal.pose.orientation == pytest.approx((0, math.sqrt(0.5), 0, math.sqrt(0.5)))
    backpack = load_template(CONFIG / 'backpack.yaml')
    assert len(backpack.goals) == 4
    assert backpack.goals[0].user_step.action == 'forwards'


def test_heading_frame_goals_turn_with_the_person():
    """A heading-frame goal above the shoulder stays there when the person turns."""
    backpack = load_template(CONFIG / 'backpack.yaml')
    shoulder_goal = backpack.goals[1]
    assert (shoulder_goal.frame, shoulder_goal.body_part, shoulder_goal.at) == (
        'heading', 'right_arm', 'shoulder')
    facing_points = person_points()
    facing = instantiate_goal(shoulder_goal, facing_points)
    turned_points = person_points(heading_angle=math.pi / 2)
    turned = instantiate_goal(shoulder_goal, turned_points)
    shoulder = np.asarray(turned_points['right_shoulder'].position)
    # Facing +y now: "in front" is +y of the shoulder.
    assert np.allclose(turned.pose.position - shoulder, (0.0, 0.05, 0.15), atol=1e-6)
    facing_shoulder = np.asarray(facing_points['right_shoulder'].position)
    assert np.allclose(facing.pose.position - facing_shoulder, (-0.05, 0.0, 0.15), atol=1e-6)
    # For the 1.62 m person it is where the goal placed from the torso was.
    torso = np.asarray(facing_points['torso'].position)
    assert np.allclose(facing.pose.position - torso, (-0.05, 0.21, 0.36), atol=0.002)


@pytest.mark.parametrize('height', [1.45, 1.62, 1.83, 2.0])
@pytest.mark.parametrize('posture', ['standing', 'seated'])
def test_the_straps_are_let_go_on_the_shoulders_of_any_size(height, posture):
    """The shoulder goals follow the shoulder joints: each loop is let go 5 cm in front."""
    backpack = load_template(CONFIG / 'backpack.yaml')
    points = person_points(height=height, posture=posture)
    for goal, side in ((backpack.goals[1], 'right'), (backpack.goals[3], 'left')):
        placed = instantiate_goal(goal, points)
        loop = np.asarray(placed.pose.position) - (0.0, 0.0, LOOP_DROP)
        shoulder = np.asarray(points[f'{side}_shoulder'].position)
        assert np.linalg.norm(loop - shoulder) == pytest.approx(0.05, abs=1e-6)
        assert np.linalg.norm(loop - shoulder) < SHOULDER_REACH


def test_a_goal_at_the_hand_follows_the_hand_and_needs_it_seen():
    """``at: hand`` starts the offset at the arm's hand; without the hand it says so."""
    backpack = load_template(CONFIG / 'backpack.yaml')
    assert [goal.at for goal in backpack.goals] == ['hand', 'shoulder', 'hand', 'shoulder']
    for heading_angle in (math.pi, math.pi * 0.8):
        points = person_points(heading_angle=heading_angle)
        for goal, side in ((backpack.goals[0], 'right'), (backpack.goals[2], 'left')):
            placed = instantiate_goal(goal, points)
            hand = np.asarray(points[f'{side}_hand'].position)
            # In the robot's axes, turned or not: toward the robot (-x) from the hand, where
            # a step "forwards" (toward the robot) takes the hand.
            assert np.allclose(placed.pose.position, hand + (-0.18, 0.0, 0.19))
    parts = person_parts()
    with pytest.raises(MissingPointError, match='right hand, which vision does not see'):
        instantiate_goal(backpack.goals[0], parts)
    with pytest.raises(MissingPointError, match='right shoulder, which vision does not see'):
        instantiate_goal(backpack.goals[1], parts)
    shoulders = {name: pose for name, pose in person_points().items() if 'hand' not in name}
    instantiate_goal(backpack.goals[1], shoulders)  # the shoulder goals need no hand


@pytest.mark.parametrize('change, message', [
    (lambda t: t.pop('goals'), "missing required key 'goals'"),
    (lambda t: t['goals'][0].update(body_part='tail'), 'unknown body part'),
    (lambda t: t['goals'][0].update(tolerance=[0.1] * 6), 'list of 7 numbers'),
    (lambda t: t['goals'][0].update(orientation=[0, 0, 0, 0]), 'not a rotation'),
    (lambda t: t['goals'][0].update(frame='world'), 'frame must be'),
    (lambda t: t['goals'][0].update(at='elbow'), 'at must be one of'),
    (lambda t: t['goals'][0].update(body_part='head', at='hand'), 'at: hand needs an arm'),
    (lambda t: t['goals'][0].update(body_part='torso', at='shoulder'),
     'at: shoulder needs an arm'),
    (lambda t: t['goals'][0].update(colour='red'), 'unknown keys'),
    (lambda t: t['goals'][0].update(offset=[0, 0, float('nan')]), 'finite'),
    (lambda t: t['goals'][0].update(user_step={'action': 'fly', 'body_part': 'torso',
                                               'amount': 1}), 'unknown motion action'),
    (lambda t: t['goals'][0].update(user_step={
        'action': 'forwards', 'body_part': 'torso', 'amount': 0.1,
        'through': {'below_gripper': 0.15, 'within': 0.1}}), 'only a step of an arm'),
    (lambda t: t['goals'][0].update(user_step={
        'action': 'forwards', 'body_part': 'left_arm', 'amount': 0.1,
        'through': {'below_gripper': 0.15}}), "missing required key 'within'"),
    (lambda t: t['goals'][0].update(user_step={
        'action': 'forwards', 'body_part': 'left_arm', 'amount': 0.1,
        'through': {'below_gripper': 0.15, 'within': 0.0}}), 'within 0-0.5 m'),
    (lambda t: t['goals'][0].update(user_step={
        'action': 'forwards', 'body_part': 'left_arm', 'amount': 0.1,
        'through': [0.15, 0.1]}), 'through: expected a mapping'),
])
def test_invalid_templates_are_refused_with_the_reason(change, message):
    """Every malformed template names what is wrong."""
    data = yaml.safe_load((CONFIG / 'hat.yaml').read_text())
    change(data)
    with pytest.raises(TemplateError, match=message):
        parse_template(data)


def test_unreadable_template_file(tmp_path):
    """A missing file or bad YAML is a TemplateError naming the file."""
    with pytest.raises(TemplateError, match='cannot read'):
        load_template(tmp_path / 'nothing.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('goals: [\n')
    with pytest.raises(TemplateError, match='invalid YAML'):
        load_template(bad)
