# SPDX-License-Identifier: Apache-2.0
"""
Motion actions, their expectations and verify_expectation (Klee et al., section 3.4).

Directions are the person's own, facing the robot: forwards is toward the robot (-x in
``base``), left is the person's left (-y in ``base``), up is +z, and turn_left is a turn
to the person's left (+yaw about z). Translations are in metres, turns in degrees.

Asking the head or the torso to move asks the whole person to move (walk, roll or shift the
wheelchair), so every body part is expected to move; asking an arm moves only that arm.
Turns are whole-body turns about the torso.
"""

from dataclasses import dataclass
import math

from baxter_dressing.core.body import BODY_PARTS, check_body_part, heading
from baxter_dressing.core.geometry import (
    matrix_from_quaternion, quaternion_from_yaw, quaternion_multiply, wrap_angle)
from baxter_dressing.core.poses import Pose, PoseGoal
import numpy as np

# action: (dimension, sign of the change in base coordinates)
ACTIONS = {
    'forwards': ('x', -1.0),
    'backwards': ('x', 1.0),
    'left': ('y', -1.0),
    'right': ('y', 1.0),
    'up': ('z', 1.0),
    'down': ('z', -1.0),
    'turn_left': ('yaw', 1.0),
    'turn_right': ('yaw', -1.0),
}
ROTATIONS = ('turn_left', 'turn_right')
WHOLE_BODY_PARTS = ('head', 'torso')
AXIS_INDEX = {'x': 0, 'y': 1, 'z': 2}

# An arm's orientation changes when it is lifted, so arm expectations check position only.
UNCHECKED_ORIENTATION = 2.0
# An arm is a rigid lever about the shoulder: moving its centre 0.15 m along one axis swings
# it by up to about 0.1 m along another, so across the request's axis the check is loose.
ARM_ACROSS_TOLERANCE = 0.12


def check_action(name):
    """Return ``name`` if it is a known motion action, else raise ValueError."""
    if name not in ACTIONS:
        raise ValueError(f'unknown motion action {name!r}; expected one of {", ".join(ACTIONS)}')
    return name


def moved_parts(action, body_part):
    """Return the body parts that a request of ``action`` on ``body_part`` moves."""
    check_action(action)
    check_body_part(body_part)
    if body_part in WHOLE_BODY_PARTS:
        return BODY_PARTS
    if action in ROTATIONS:
        raise ValueError(f'{action} turns the whole person; ask it of the head or torso, '
                         f'not {body_part}')
    return (body_part,)


@dataclass(frozen=True)
class MotionRequest:
    """A repositioning request: an action on a body part by an amount (m or degrees)."""

    action: str
    body_part: str
    amount: float

    def __post_init__(self):
        check_action(self.action)
        check_body_part(self.body_part)
        if not math.isfinite(self.amount) or self.amount <= 0.0:
            raise ValueError(f'request amount must be a positive number, got {self.amount}')
        moved_parts(self.action, self.body_part)

    @property
    def dimension(self):
        """Return the dimension the request changes: x, y, z or yaw."""
        return ACTIONS[self.action][0]

    @property
    def sign(self):
        """Return +1 if the request increases its dimension in ``base``, -1 if it decreases it."""
        return ACTIONS[self.action][1]

    def displacement(self):
        """Return the change asked for in ``base``: metres for x, y, z; radians for yaw."""
        amount = math.radians(self.amount) if self.dimension == 'yaw' else self.amount
        return self.sign * amount


@dataclass(frozen=True)
class Expectation:
    """e = <b, L, TOL>: where body part b is expected to be, with tolerances."""

    body_part: str
    goal: PoseGoal

    def __post_init__(self):
        check_body_part(self.body_part)


def expected_parts(request, parts):
    """Return {body part: expected Pose} for the parts that ``request`` moves."""
    expected = {}
    change = request.displacement()
    if request.dimension == 'yaw':
        centre = np.asarray(parts['torso'].position)
        turn = quaternion_from_yaw(change)
        rotation = matrix_from_quaternion(turn)
        for part in moved_parts(request.action, request.body_part):
            pose = parts[part]
            position = centre + rotation @ (np.asarray(pose.position) - centre)
            orientation = quaternion_multiply(turn, pose.orientation)
            expected[part] = Pose(tuple(position), tuple(orientation))
        return expected
    offset = np.zeros(3)
    offset[AXIS_INDEX[request.dimension]] = change
    for part in moved_parts(request.action, request.body_part):
        expected[part] = parts[part].translated(offset)
    return expected


def expectations_for(request, parts, position_tolerance, orientation_tolerance):
    """
    Return the expectations of ``request`` given the person's current ``parts``.

    Whole-body requests check each part's position and orientation; arm requests check
    position only, and across the request's axis within ARM_ACROSS_TOLERANCE.
    """
    expectations = []
    for part, pose in expected_parts(request, parts).items():
        if part in WHOLE_BODY_PARTS:
            tolerance = (position_tolerance,) * 3 + (orientation_tolerance,) * 4
        else:
            across = max(position_tolerance, ARM_ACROSS_TOLERANCE)
            position = [position_tolerance if axis == request.dimension else across
                        for axis in 'xyz']
            tolerance = tuple(position) + (UNCHECKED_ORIENTATION,) * 4
        expectations.append(Expectation(part, PoseGoal(pose, tolerance, name=part)))
    return expectations


@dataclass(frozen=True)
class ExpectationResult:
    """The outcome of verify_expectation for one or more parts."""

    complied: bool
    misses: dict  # {body part: {dimension: signed error actual - expected}}


def verify_expectation(expectations, actual_parts):
    """
    Return whether every expected part is where it was expected, dimension by dimension.

    This is the paper's verify_expectation(expected_pose, actual_pose): True if each
    dimension matches up to its tolerance.
    """
    misses = {}
    for expectation in expectations:
        if expectation.body_part not in actual_parts:
            raise ValueError(f'no observed pose for body part {expectation.body_part!r}')
        part_misses = expectation.goal.misses(actual_parts[expectation.body_part])
        if part_misses:
            misses[expectation.body_part] = part_misses
    return ExpectationResult(not misses, misses)


def dimension_value(pose, dimension):
    """Return a body-part pose's coordinate in ``dimension`` (x, y, z in m; yaw in rad)."""
    if dimension == 'yaw':
        return heading(pose)
    return pose.position[AXIS_INDEX[dimension]]


def progress(request, start_pose, actual_pose):
    """Return how far the person went the way asked (m or rad; negative: the other way)."""
    achieved = dimension_value(actual_pose, request.dimension) - dimension_value(
        start_pose, request.dimension)
    if request.dimension == 'yaw':
        achieved = wrap_angle(achieved)
    return request.sign * achieved


def misunderstanding(request, start_parts, actual_parts, threshold):
    """
    Return how the person misunderstood ``request``, or '' when they did not.

    Going the other way by more than ``threshold``, or leaving the part asked for still
    while another one moved by more than twice that, is not a limitation: it is a request
    that was not understood, and teaches nothing about the person. Stopping short (little
    or no progress, a visible attempt) is what reveals a limitation.
    """
    asked = 'torso' if request.body_part in WHOLE_BODY_PARTS else request.body_part
    went = progress(request, start_parts[asked], actual_parts[asked])
    if went < -threshold:
        return f'the person moved the other way ({-went:.2f} {_unit(request)})'
    if request.dimension == 'yaw':
        return ''
    moved = {part: float(np.linalg.norm(np.subtract(actual_parts[part].position,
                                                    start_parts[part].position)))
             for part in BODY_PARTS if part in start_parts and part in actual_parts}
    others = [part for part in moved if part != asked
              and (asked != 'torso' or part not in WHOLE_BODY_PARTS)]
    if moved.get(asked, 0.0) < threshold:
        wrong = [part for part in others if moved[part] > 2.0 * threshold]
        if wrong:
            return (f'the person moved the {wrong[0].replace("_", " ")} instead '
                    f'({moved[wrong[0]]:.2f} m)')
    return ''


def _unit(request):
    return 'rad' if request.dimension == 'yaw' else 'm'


def how_missed(request, start_parts, actual_parts, misses):
    """
    Return (how, words) for a request not complied with; how is 'short', 'past' or 'off'.

    ``words`` say how far the part asked for went of what was asked (``progress``) and, for
    a miss across the request, where: what tells a stop short (which may be a limit) from
    a step too far or off to the side (which are not), in the transcript.
    """
    asked = 'torso' if request.body_part in WHOLE_BODY_PARTS else request.body_part
    went = progress(request, start_parts[asked], actual_parts[asked])
    part = asked.replace('_', ' ')
    if request.dimension == 'yaw':
        words = f'the {part} turned {math.degrees(went):.0f} of {request.amount:g} degrees'
        return ('short' if went < math.radians(request.amount) else 'past'), words
    words = f'the {part} went {went:.2f} of {request.amount:.2f} m'
    misses = dict(misses or {})
    errors = misses.get(asked, {})
    if request.dimension in errors:
        return ('short' if went < request.amount else 'past'), words
    across = [(abs(error), name, dimension) for name, part_errors in misses.items()
              for dimension, error in part_errors.items() if dimension in AXIS_INDEX]
    if not across:
        return 'off', f'{words}, turned from where expected'
    error, name, dimension = max(across)
    return 'off', f'{words}; the {name.replace("_", " ")} is {error:.2f} m off in {dimension}'


def shortfall(request, start_pose, actual_pose):
    """
    Signed progress still missing along the request's direction (<= 0 means reached).

    Returns expected change minus achieved change, measured along the request's sign, in m
    or radians.
    """
    achieved = dimension_value(actual_pose, request.dimension) - dimension_value(
        start_pose, request.dimension)
    if request.dimension == 'yaw':
        achieved = wrap_angle(achieved)
    return abs(request.displacement()) - request.sign * achieved
