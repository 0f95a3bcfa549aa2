# SPDX-License-Identifier: Apache-2.0
"""
Dressing templates T = <P_1, ..., P_n> and their instantiation (Klee et al., section 3.2).

A template is a sequence of gripper pose goals relative to the person's body parts. It is
instantiated with the body parts that vision sees, which turns each goal into the robot's
``base`` frame, so one template fits people of every size and wherever they are.

Each goal's ``offset`` and ``orientation`` are given in one of two frames:

- ``base``: the robot's axes, centred on the body part (the hat: 10 cm above the head with
  the gripper pointing straight out along +x, whichever way the person faces);
- ``heading``: the person's heading frame (the torso's: x out of the chest, y to the
  person's left, z up), centred on the body part, so the goal turns with the person.

A goal sits at its body part's centre, or with ``at: hand`` or ``at: shoulder`` (an arm
only) at that arm's hand or shoulder joint, which vision publishes beside the parts: a strap
is held near the hand whichever way the arm is held (hanging, bent, crossed), and let go on
the shoulder wherever a short or tall person has it.

A goal may name a ``user_step``: a request the person is asked to do once the arm is there
(put an arm through a strap), before the next goal. A step of an arm may say what it is
for with ``through``: the arm's hand must pass within ``within`` m of the point
``below_gripper`` m under the gripper tip (a strap's loop), as vision sees the hand while
the step is done; a step that vision judges done but whose hand never came that near is
not done (StepThrough).
"""

from dataclasses import dataclass
import math
import re

from baxter_dressing.core.actions import MotionRequest
from baxter_dressing.core.body import ARM_POINTS, BODY_PARTS, HAND_POINTS, heading
from baxter_dressing.core.geometry import (
    matrix_from_quaternion, normalize, quaternion_from_yaw, quaternion_multiply)
from baxter_dressing.core.poses import Pose, POSE_DIMENSIONS, PoseGoal
import numpy as np
import yaml

GOAL_FRAMES = ('base', 'heading')
GOAL_POINTS = ('centre', 'hand', 'shoulder')  # where on its body part a goal's offset starts


class TemplateError(ValueError):
    """A template file that does not describe a valid dressing task."""


@dataclass(frozen=True)
class StepThrough:
    """What a user step's hand must pass through: a point under the gripper tip."""

    below_gripper: float  # m under the tip (a strap's loop hangs there)
    within: float  # m: the hand counts as through within this of the point

    def point(self, tip_position):
        """Return where the hand must pass (base), for the gripper tip at ``tip_position``."""
        return np.asarray(tip_position, dtype=float) - (0.0, 0.0, self.below_gripper)


@dataclass(frozen=True)
class TemplateGoal:
    """One goal of a template, relative to a body part."""

    name: str
    body_part: str
    offset: tuple
    orientation: tuple
    tolerance: tuple
    frame: str = 'base'
    release: bool = False
    user_step: MotionRequest = None
    user_step_text: str = ''
    at: str = 'centre'
    user_step_through: StepThrough = None

    @property
    def point(self):
        """Return the key in the parts of the point the offset starts from."""
        return ARM_POINTS[self.at][self.body_part] if self.at in ARM_POINTS else self.body_part


class MissingPointError(ValueError):
    """The body point a goal is placed at is not seen (a hand vision does not track)."""


@dataclass(frozen=True)
class Template:
    """A dressing task: a name, the body part repositioning is planned for, and its goals."""

    name: str
    description: str
    anchor_part: str
    goals: tuple


def _require(mapping, key, where):
    if key not in mapping:
        raise TemplateError(f'{where}: missing required key {key!r}')
    return mapping[key]


def _numbers(value, length, where):
    if (not isinstance(value, (list, tuple)) or len(value) != length
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        raise TemplateError(f'{where}: expected a list of {length} numbers, got {value!r}')
    if not all(math.isfinite(v) for v in value):
        raise TemplateError(f'{where}: numbers must be finite, got {value!r}')
    return tuple(float(v) for v in value)


def _check_keys(mapping, allowed, where):
    unknown = sorted(set(mapping) - set(allowed))
    if unknown:
        raise TemplateError(f'{where}: unknown keys {unknown}; allowed: {sorted(allowed)}')


def _parse_goal(data, index):
    where = f'goal {index}'
    if not isinstance(data, dict):
        raise TemplateError(f'{where}: expected a mapping')
    _check_keys(data, ('name', 'body_part', 'offset', 'orientation', 'tolerance', 'frame',
                       'release', 'user_step', 'at'), where)
    name = str(_require(data, 'name', where))
    where = f'goal {index} ({name})'
    body_part = _require(data, 'body_part', where)
    if body_part not in BODY_PARTS:
        raise TemplateError(f'{where}: unknown body part {body_part!r}; expected one of '
                            f'{", ".join(BODY_PARTS)}')
    frame = data.get('frame', 'base')
    if frame not in GOAL_FRAMES:
        raise TemplateError(f'{where}: frame must be one of {GOAL_FRAMES}, got {frame!r}')
    at = data.get('at', 'centre')
    if at not in GOAL_POINTS:
        raise TemplateError(f'{where}: at must be one of {GOAL_POINTS}, got {at!r}')
    if at in ARM_POINTS and body_part not in HAND_POINTS:
        raise TemplateError(f'{where}: at: {at} needs an arm, not {body_part!r}')
    orientation = _numbers(_require(data, 'orientation', where), 4, f'{where} orientation')
    try:
        orientation = tuple(normalize(orientation))
    except ValueError:
        raise TemplateError(f'{where}: orientation is not a rotation') from None
    tolerance = _numbers(_require(data, 'tolerance', where), len(POSE_DIMENSIONS),
                         f'{where} tolerance ({", ".join(POSE_DIMENSIONS)})')
    if any(t <= 0.0 for t in tolerance):
        raise TemplateError(f'{where}: tolerances must be positive')
    step, step_text, through = None, '', None
    if data.get('user_step') is not None:
        step_data = data['user_step']
        if not isinstance(step_data, dict):
            raise TemplateError(f'{where} user_step: expected a mapping')
        _check_keys(step_data, ('action', 'body_part', 'amount', 'text', 'through'),
                    f'{where} user_step')
        try:
            step = MotionRequest(str(_require(step_data, 'action', f'{where} user_step')),
                                 str(_require(step_data, 'body_part', f'{where} user_step')),
                                 float(_require(step_data, 'amount', f'{where} user_step')))
        except (TypeError, ValueError) as error:
            raise TemplateError(f'{where} user_step: {error}') from None
        step_text = str(step_data.get('text', ''))
        through = _parse_through(step_data.get('through'), step, f'{where} user_step')
    release = data.get('release', False)
    if not isinstance(release, bool):
        raise TemplateError(f'{where}: release must be true or false')
    return TemplateGoal(name, body_part,
                        _numbers(_require(data, 'offset', where), 3, f'{where} offset'),
                        orientation, tolerance, frame, release, step, step_text, at, through)


def _parse_through(data, step, where):
    """Return the StepThrough of a user step's ``through`` mapping, or None without one."""
    if data is None:
        return None
    where = f'{where} through'
    if not isinstance(data, dict):
        raise TemplateError(f'{where}: expected a mapping with below_gripper and within')
    _check_keys(data, ('below_gripper', 'within'), where)
    if step.body_part not in HAND_POINTS:
        raise TemplateError(f'{where}: only a step of an arm has a hand to pass through '
                            f'(the step moves {step.body_part})')
    below, within = _numbers([_require(data, 'below_gripper', where),
                              _require(data, 'within', where)], 2, where)
    if not 0.0 <= below <= 1.0 or not 0.0 < within <= 0.5:
        raise TemplateError(f'{where}: below_gripper must be 0-1 m and within 0-0.5 m, got '
                            f'{below} and {within}')
    return StepThrough(below, within)


def parse_template(data, source='template'):
    """Return a Template from parsed YAML data, or raise TemplateError saying what is wrong."""
    if not isinstance(data, dict):
        raise TemplateError(f'{source}: expected a mapping at the top level')
    try:
        _check_keys(data, ('name', 'description', 'anchor_part', 'goals'), source)
        name = str(_require(data, 'name', source))
        if not re.fullmatch(r'[A-Za-z0-9][A-Za-z0-9_-]{0,63}', name):
            raise TemplateError(f'name: {name[:40]!r} must be 1-64 letters, digits, _ and -')
        anchor = _require(data, 'anchor_part', source)
        if anchor not in BODY_PARTS:
            raise TemplateError(f'anchor_part: unknown body part {anchor!r}')
        goals = _require(data, 'goals', source)
        if not isinstance(goals, list) or not goals:
            raise TemplateError('goals: expected a non-empty list')
        parsed = tuple(_parse_goal(goal, index) for index, goal in enumerate(goals))
    except TemplateError as error:
        raise TemplateError(f'{source}: {error}') from None
    return Template(name, str(data.get('description', '')), anchor, parsed)


def load_template(path):
    """Load and validate a template YAML file."""
    try:
        with open(path, encoding='utf-8') as stream:
            data = yaml.safe_load(stream)
    except (OSError, UnicodeDecodeError) as error:
        raise TemplateError(f'cannot read template {path}: {error}') from None
    except yaml.YAMLError as error:
        raise TemplateError(f'{path}: invalid YAML: {error}') from None
    return parse_template(data, str(path))


def instantiate_goal(goal, parts):
    """
    Return the PoseGoal in ``base`` of one template goal for the observed body parts.

    ``parts`` holds the body parts and, for goals ``at: hand`` or ``at: shoulder``, those
    joints (ARM_POINTS) as vision sees them; a goal whose point is not there raises
    MissingPointError.
    """
    point = parts.get(goal.point)
    if point is None:
        where = goal.point.replace('_', ' ')
        raise MissingPointError(f'goal {goal.name} is placed at the {where}, which vision '
                                f'does not see')
    centre = np.asarray(point.position)
    if goal.frame == 'heading':
        yaw_quaternion = quaternion_from_yaw(heading(parts['torso']))
        position = centre + matrix_from_quaternion(yaw_quaternion) @ np.asarray(goal.offset)
        orientation = quaternion_multiply(yaw_quaternion, goal.orientation)
    else:
        position = centre + np.asarray(goal.offset)
        orientation = goal.orientation
    return PoseGoal(Pose(tuple(position), tuple(orientation)), goal.tolerance, name=goal.name)


def instantiate(template, parts):
    """Return every goal of ``template`` as a PoseGoal in ``base``: vision.instantiate."""
    return [instantiate_goal(goal, parts) for goal in template.goals]
