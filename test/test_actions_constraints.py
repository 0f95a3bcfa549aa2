# SPDX-License-Identifier: Apache-2.0
"""Motion actions, expectations, verify_expectation and constraint learning (3.4, 3.5)."""

import math
import random

from baxter_dressing.core.actions import (
    expectations_for, MotionRequest, moved_parts, shortfall, verify_expectation)
from baxter_dressing.core.body import BODY_PARTS, heading
from baxter_dressing.core.constraints import (
    active_constraints, apply_evidence, Constraint, Evidence, evidence_from_verdict,
    parse_constraint, parts_satisfy, relation_blocking)
from helpers import person_parts
import pytest


@pytest.mark.parametrize('action, axis, sign', [
    ('forwards', 0, -1), ('backwards', 0, 1), ('left', 1, -1), ('right', 1, 1),
    ('up', 2, 1), ('down', 2, -1)])
def test_translation_expectations_move_every_part(action, axis, sign):
    """A whole-body request expects every part moved by the amount along its axis."""
    parts = person_parts()
    expectations = expectations_for(MotionRequest(action, 'torso', 0.3), parts, 0.05, 0.3)
    assert {e.body_part for e in expectations} == set(BODY_PARTS)
    for expectation in expectations:
        start = parts[expectation.body_part].position
        assert expectation.goal.pose.position[axis] == pytest.approx(start[axis] + sign * 0.3)


def test_arm_request_moves_only_that_arm():
    """up(0.2) on the left arm expects only the left arm 0.2 m higher."""
    parts = person_parts()
    request = MotionRequest('up', 'left_arm', 0.2)
    assert moved_parts(request.action, request.body_part) == ('left_arm',)
    (expectation,) = expectations_for(request, parts, 0.05, 0.3)
    assert expectation.goal.pose.position[2] == pytest.approx(parts['left_arm'].position[2] + 0.2)
    with pytest.raises(ValueError, match='whole person'):
        MotionRequest('turn_left', 'left_arm', 30)


def test_turn_expectation_rotates_about_the_torso():
    """turn_left(90) turns every part a quarter turn counter-clockwise about the torso."""
    parts = person_parts()
    expectations = expectations_for(MotionRequest('turn_left', 'torso', 90), parts, 0.05, 0.3)
    by_part = {e.body_part: e.goal.pose for e in expectations}
    assert heading(by_part['head']) == pytest.approx(-math.pi / 2)
    torso = parts['torso'].position
    left = parts['left_arm'].position
    # The left arm was at -y of the torso; after a left turn it is at +x of the torso.
    assert by_part['left_arm'].position[0] - torso[0] == pytest.approx(torso[1] - left[1])


def test_unknown_names_and_bad_amounts_are_refused():
    """Unknown actions or body parts and non-positive amounts raise ValueError."""
    with pytest.raises(ValueError, match='unknown motion action'):
        MotionRequest('jump', 'torso', 0.1)
    with pytest.raises(ValueError, match='unknown body part'):
        MotionRequest('up', 'tail', 0.1)
    with pytest.raises(ValueError, match='positive'):
        MotionRequest('up', 'torso', float('nan'))


def test_verify_expectation_reports_each_missed_dimension():
    """verify_expectation is True when all parts match, else names the missed dimensions."""
    parts = person_parts(x=1.2)
    request = MotionRequest('forwards', 'torso', 0.3)
    expectations = expectations_for(request, parts, 0.05, 0.3)
    assert verify_expectation(expectations, person_parts(x=0.92)).complied
    result = verify_expectation(expectations, person_parts(x=1.0))
    assert not result.complied
    assert set(result.misses) == set(BODY_PARTS)
    assert result.misses['head'] == {'x': pytest.approx(0.1)}
    assert shortfall(request, parts['head'], person_parts(x=1.0)['head']) == pytest.approx(0.1)


def test_shortfall_infers_a_constraint_for_each_moved_part():
    """forwards(x) not complied: c_b = <b, b.x > vision.b.x, conf> for every part."""
    start, stopped = person_parts(x=1.3), person_parts(x=1.05)
    request = MotionRequest('forwards', 'torso', 0.4)
    evidence = evidence_from_verdict(request, start, stopped, False, [], 0.04, 0.03)
    assert {(e.kind, e.body_part, e.dimension, e.relation) for e in evidence} == {
        ('shortfall', part, 'x', '>') for part in BODY_PARTS}
    head = next(e for e in evidence if e.body_part == 'head')
    assert head.value == pytest.approx(stopped['head'].position[0])
    constraints = []
    for item in evidence:
        constraints = apply_evidence(constraints, item, initial_confidence=0.8)
    head_constraint = next(c for c in constraints if c.body_part == 'head')
    assert head_constraint.describe() == 'head.x > 1.050 m'
    assert head_constraint.confidence == pytest.approx(0.8)


def test_relation_of_each_action():
    """Blocked decreases reveal '>' and blocked increases '<'."""
    assert relation_blocking(MotionRequest('forwards', 'torso', 1)) == '>'
    assert relation_blocking(MotionRequest('left', 'torso', 1)) == '>'
    assert relation_blocking(MotionRequest('right', 'torso', 1)) == '<'
    assert relation_blocking(MotionRequest('up', 'left_arm', 1)) == '<'
    assert relation_blocking(MotionRequest('turn_right', 'torso', 10)) == '>'


def test_complied_request_gives_no_shortfall():
    """A person who complied gives no shortfall evidence."""
    start = person_parts(x=1.3)
    request = MotionRequest('forwards', 'torso', 0.3)
    assert evidence_from_verdict(request, start, person_parts(x=1.0), True, [], 0.04, 0.03) == []


def test_tightening_updates_value_and_counts_a_success():
    """A new shortfall on a known constraint moves it and counts N_s."""
    constraint = Constraint('head', 'x', '>', 0.95, n_satisfied=1, n_failed=1)
    updated = apply_evidence([constraint], Evidence('shortfall', 'head', 'x', '>', 0.9), 1.0)
    assert updated[0].value == 0.9
    assert (updated[0].n_satisfied, updated[0].n_failed) == (2, 1)
    assert updated[0].confidence == pytest.approx(2 / 3)


def test_entering_constrained_space_relaxes_and_counts_a_failure():
    """The person beyond a boundary: the value becomes theirs, N_f grows."""
    constraint = Constraint('head', 'x', '>', 0.9, n_satisfied=3, n_failed=0)
    at = person_parts(x=0.75)
    request = MotionRequest('forwards', 'torso', 0.2)
    evidence = evidence_from_verdict(request, person_parts(x=0.95), at, True, [constraint],
                                     0.04, 0.03)
    assert [(e.kind, e.body_part) for e in evidence] == [('passed', 'head')]
    (relaxed,) = apply_evidence([constraint], evidence[0], 1.0)
    assert relaxed.value == pytest.approx(at['head'].position[0])
    assert relaxed.confidence == pytest.approx(3 / 4)


def test_noise_near_the_boundary_is_not_a_pass():
    """Within relax_margin of the boundary nothing is relaxed."""
    constraint = Constraint('head', 'x', '>', 0.9)
    parts = person_parts(x=0.88)
    assert constraint.allows_pose(parts['head'], slack=0.03)
    assert evidence_from_verdict(MotionRequest('forwards', 'torso', 0.2), person_parts(x=1.1),
                                 parts, True, [constraint], 0.04, 0.03) == []


def test_confidence_is_successes_over_trials():
    """Confidence is N_s / (N_s + N_f); the initial value before any count."""
    assert Constraint('head', 'y', '>', -0.2, initial_confidence=0.7).confidence == 0.7
    assert Constraint('head', 'y', '>', -0.2, 3, 1).confidence == 0.75
    assert Constraint('head', 'y', '>', -0.2, 0, 2).confidence == 0.0


def test_activation_probability_equals_confidence():
    """Over many draws a constraint is active in about conf of them; seeded, repeatable."""
    constraints = [Constraint('head', 'x', '>', 0.9, 3, 1), Constraint('head', 'y', '>', -0.2)]
    rng = random.Random(7)
    draws = [active_constraints(constraints, rng) for _ in range(4000)]
    share = sum(constraints[0] in draw for draw in draws) / len(draws)
    assert share == pytest.approx(0.75, abs=0.03)
    assert all(constraints[1] in draw for draw in draws)
    again = random.Random(7)
    assert [active_constraints(constraints, again) for _ in range(4000)] == draws


def test_yaw_constraints_wrap():
    """Headings near +-pi compare by their wrapped difference."""
    constraint = Constraint('torso', 'yaw', '<', math.pi - 0.1)
    assert constraint.allows(math.pi - 0.2)
    assert not constraint.allows(-math.pi + 0.05)
    assert parts_satisfy([constraint], person_parts(heading_angle=math.pi - 0.3))


def test_constraint_validation():
    """Unknown dimensions, relations and parts are refused."""
    with pytest.raises(ValueError, match='dimension'):
        Constraint('head', 'w', '>', 0.0)
    with pytest.raises(ValueError, match='relation'):
        Constraint('head', 'x', '>=', 0.0)
    with pytest.raises(ValueError, match='body part'):
        Constraint('foot', 'x', '>', 0.0)
    with pytest.raises(ValueError, match='evidence kind'):
        Evidence('maybe', 'head', 'x', '>', 0.0)


def test_parse_constraint_text():
    """Constraints read from text as the paper writes them."""
    assert parse_constraint('head.x > 0.9') == Constraint('head', 'x', '>', 0.9)
    assert parse_constraint('torso.yaw < -1.5').relation == '<'
    for bad in ('head.x >', 'head x > 0.9', 'head.x >= 0.9', 'head.x > far', 'tail.x > 1'):
        with pytest.raises(ValueError):
            parse_constraint(bad)
