# SPDX-License-Identifier: Apache-2.0
"""
The JSON records that no standard ROS message fits, defined once, validated strictly.

Each record travels in a ``std_msgs/String`` as a JSON object whose ``schema`` field names
the record kind and version, e.g. ``"baxter_dressing/request/1"``. ``decode`` checks the
schema, rejects unknown and missing fields and values of the wrong type or range, and
raises ``RecordError`` with a message saying exactly what is wrong, so a node can log it and
drop the message.

Poses are ``{"position": [x, y, z], "orientation": [qx, qy, qz, qw]}`` in ``base``.
"""

from dataclasses import asdict, dataclass, field, fields, MISSING
import json
import math

from baxter_dressing.core.actions import ACTIONS, MotionRequest
from baxter_dressing.core.body import BODY_PARTS
from baxter_dressing.core.constraints import (
    Constraint, CONSTRAINT_DIMENSIONS, Evidence, EVIDENCE_KINDS, RELATIONS)
from baxter_dressing.core.poses import Pose, POSE_DIMENSIONS

SCHEMA_PREFIX = 'baxter_dressing'
VERDICT_OUTCOMES = ('complied', 'missed', 'timeout', 'cancelled')
MAX_RECORD_BYTES = 1 << 20


class RecordError(ValueError):
    """A record that fails validation; the message says which field and why."""


# Validators take (value, where) and return the cleaned value or raise RecordError.

def _string(value, where):
    if not isinstance(value, str):
        raise RecordError(f'{where}: expected a string, got {type(value).__name__}')
    return value


def _number(value, where):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise RecordError(f'{where}: expected a number, got {type(value).__name__}')
    if not math.isfinite(value):
        raise RecordError(f'{where}: must be finite, got {value}')
    return float(value)


def _non_negative(value, where):
    value = _number(value, where)
    if value < 0.0:
        raise RecordError(f'{where}: must be >= 0, got {value}')
    return value


def _count(value, where):
    if isinstance(value, bool) or not isinstance(value, int):
        raise RecordError(f'{where}: expected an integer, got {type(value).__name__}')
    if value < 0:
        raise RecordError(f'{where}: must be >= 0, got {value}')
    return value


def _boolean(value, where):
    if not isinstance(value, bool):
        raise RecordError(f'{where}: expected true or false, got {value!r}')
    return value


def _choice(*choices):
    def check(value, where):
        if value not in choices:
            raise RecordError(f'{where}: {value!r} is not one of {", ".join(choices)}')
        return value
    return check


def _optional(validator):
    def check(value, where):
        return None if value is None else validator(value, where)
    return check


def _list_of(validator):
    def check(value, where):
        if not isinstance(value, list):
            raise RecordError(f'{where}: expected a list, got {type(value).__name__}')
        return [validator(item, f'{where}[{index}]') for index, item in enumerate(value)]
    return check


def _vector(length):
    def check(value, where):
        if not isinstance(value, list) or len(value) != length:
            raise RecordError(f'{where}: expected a list of {length} numbers')
        return [_number(item, f'{where}[{index}]') for index, item in enumerate(value)]
    return check


def _pose(value, where):
    _object(value, where, ('position', 'orientation'))
    position = _vector(3)(value['position'], f'{where}.position')
    orientation = _vector(4)(value['orientation'], f'{where}.orientation')
    try:
        return Pose(tuple(position), tuple(orientation))
    except ValueError as error:
        raise RecordError(f'{where}: {error}') from None


def _parts(value, where):
    if not isinstance(value, dict):
        raise RecordError(f'{where}: expected an object of body parts')
    for name in value:
        _choice(*BODY_PARTS)(name, f'{where} key')
    return {name: _pose(pose, f'{where}.{name}') for name, pose in value.items()}


def _object(value, where, required, optional=()):
    if not isinstance(value, dict):
        raise RecordError(f'{where}: expected an object, got {type(value).__name__}')
    missing = [key for key in required if key not in value]
    if missing:
        raise RecordError(f'{where}: missing fields {", ".join(missing)}')
    unknown = sorted(set(value) - set(required) - set(optional))
    if unknown:
        raise RecordError(f'{where}: unknown fields {", ".join(unknown)}')
    return value


def _pose_to_json(pose):
    return {'position': list(pose.position), 'orientation': list(pose.orientation)}


def _expected_part(value, where):
    _object(value, where, ('body_part', 'pose', 'tolerance'))
    tolerance = _vector(len(POSE_DIMENSIONS))(value['tolerance'], f'{where}.tolerance')
    if any(t < 0.0 for t in tolerance):
        raise RecordError(f'{where}.tolerance: must be >= 0')
    return {'body_part': _choice(*BODY_PARTS)(value['body_part'], f'{where}.body_part'),
            'pose': _pose(value['pose'], f'{where}.pose'), 'tolerance': tolerance}


def _misses(value, where):
    if not isinstance(value, dict):
        raise RecordError(f'{where}: expected an object')
    result = {}
    for part, dims in value.items():
        _choice(*BODY_PARTS)(part, f'{where} key')
        if not isinstance(dims, dict):
            raise RecordError(f'{where}.{part}: expected an object')
        result[part] = {_choice(*POSE_DIMENSIONS)(dim, f'{where}.{part} key'):
                        _number(error, f'{where}.{part}.{dim}') for dim, error in dims.items()}
    return result


def _constraint(value, where):
    _object(value, where, ('body_part', 'dimension', 'relation', 'value', 'n_satisfied',
                           'n_failed', 'initial_confidence'), ('confidence',))
    try:
        return Constraint(
            _choice(*BODY_PARTS)(value['body_part'], f'{where}.body_part'),
            _choice(*CONSTRAINT_DIMENSIONS)(value['dimension'], f'{where}.dimension'),
            _choice(*RELATIONS)(value['relation'], f'{where}.relation'),
            _number(value['value'], f'{where}.value'),
            _count(value['n_satisfied'], f'{where}.n_satisfied'),
            _count(value['n_failed'], f'{where}.n_failed'),
            _number(value['initial_confidence'], f'{where}.initial_confidence'))
    except ValueError as error:
        if isinstance(error, RecordError):
            raise
        raise RecordError(f'{where}: {error}') from None


def constraint_to_json(constraint):
    """Return the JSON form of a Constraint (confidence included for readers)."""
    data = asdict(constraint)
    data['confidence'] = constraint.confidence
    return data


def _evidence(value, where):
    _object(value, where, ('kind', 'body_part', 'dimension', 'relation', 'value'))
    return Evidence(_choice(*EVIDENCE_KINDS)(value['kind'], f'{where}.kind'),
                    _choice(*BODY_PARTS)(value['body_part'], f'{where}.body_part'),
                    _choice(*CONSTRAINT_DIMENSIONS)(value['dimension'], f'{where}.dimension'),
                    _choice(*RELATIONS)(value['relation'], f'{where}.relation'),
                    _number(value['value'], f'{where}.value'))


@dataclass
class RequestRecord:
    """A repositioning request to the person (topic /user/request)."""

    KIND = 'request'
    FIELDS = {'id': _string, 'action': _choice(*ACTIONS), 'body_part': _choice(*BODY_PARTS),
              'amount': _number, 'text': _string, 'reason': _string}
    id: str  # noqa: A003 (the wire field is "id")
    action: str
    body_part: str
    amount: float
    text: str = ''
    reason: str = ''

    def motion_request(self):
        """Return the core MotionRequest this record carries."""
        return MotionRequest(self.action, self.body_part, self.amount)


@dataclass
class ExpectationRecord:
    """Where body parts are expected after a request (topic /vision/expectation)."""

    KIND = 'expectation'
    FIELDS = {'id': _string, 'expected': _list_of(_expected_part),
              'respond_within': _non_negative, 'timeout': _non_negative}
    id: str  # noqa: A003 (the wire field is "id")
    expected: list
    respond_within: float = 10.0
    timeout: float = 60.0


@dataclass
class VerdictRecord:
    """Vision's answer to an expectation (topic /vision/verdict)."""

    KIND = 'verdict'
    FIELDS = {'id': _string, 'outcome': _choice(*VERDICT_OUTCOMES), 'actual': _parts,
              'misses': _misses, 'stamp': _number, 'detail': _string}
    id: str  # noqa: A003 (the wire field is "id")
    outcome: str
    actual: dict = field(default_factory=dict)
    misses: dict = field(default_factory=dict)
    stamp: float = 0.0
    detail: str = ''

    @property
    def complied(self):
        """Return True when the person reached every expected pose."""
        return self.outcome == 'complied'


@dataclass
class ConstraintSetRecord:
    """A user's constraints (topic /constraints, latched)."""

    KIND = 'constraints'
    FIELDS = {'user_id': _string, 'constraints': _list_of(_constraint)}
    user_id: str
    constraints: list


@dataclass
class EvidenceRecord:
    """Observations about a user's constraints (topic /constraints/evidence)."""

    KIND = 'evidence'
    FIELDS = {'id': _string, 'user_id': _string, 'evidence': _list_of(_evidence)}
    id: str  # noqa: A003 (the wire field is "id")
    user_id: str
    evidence: list


@dataclass
class EpisodeReportRecord:
    """The summary of one dressing episode (topic /dressing/episode)."""

    KIND = 'episode_report'
    FIELDS = {
        'episode_id': _string, 'user_id': _string, 'template': _string, 'success': _boolean,
        'reason': _string, 'duration': _non_negative, 'interactions': _count,
        'failed_requests': _count, 'unanswered_requests': _count, 'pauses': _count,
        'replans': _count, 'goals_done': _count, 'goals_total': _count,
        'planning_time': _non_negative, 'constraints_learned': _list_of(_string),
        'min_arm_body_distance': _optional(_number), 'hat_on_head': _optional(_boolean),
        'transcript': _list_of(_string)}
    episode_id: str
    user_id: str
    template: str
    success: bool
    reason: str
    duration: float
    interactions: int
    failed_requests: int
    unanswered_requests: int
    pauses: int
    replans: int
    goals_done: int
    goals_total: int
    planning_time: float
    constraints_learned: list = field(default_factory=list)
    min_arm_body_distance: float = None
    hat_on_head: bool = None
    transcript: list = field(default_factory=list)


def _goal(value, where):
    _object(value, where, ('pose', 'tolerance'))
    tolerance = _vector(len(POSE_DIMENSIONS))(value['tolerance'], f'{where}.tolerance')
    if any(t < 0.0 for t in tolerance):
        raise RecordError(f'{where}.tolerance: must be >= 0')
    return {'pose': _pose(value['pose'], f'{where}.pose'), 'tolerance': tolerance}


def _trajectory_point(value, where):
    _object(value, where, ('positions', 'time'))
    positions = _list_of(_number)(value['positions'], f'{where}.positions')
    return {'positions': positions, 'time': _non_negative(value['time'], f'{where}.time')}


@dataclass
class PlanRequestRecord:
    """Plan the arm to a pose goal (topic /arm_planner/request)."""

    KIND = 'plan_request'
    FIELDS = {'id': _string, 'goal': _goal, 'start': _list_of(_number),
              'time_budget': _non_negative}
    id: str  # noqa: A003 (the wire field is "id")
    goal: dict
    start: list = field(default_factory=list)  # empty: from /robot/joint_states
    time_budget: float = 0.0  # 0: the planner's own


@dataclass
class PlanResultRecord:
    """The planner's answer (topic /arm_planner/result)."""

    KIND = 'plan_result'
    FIELDS = {'id': _string, 'feasible': _boolean, 'reason': _string,
              'planning_time': _non_negative, 'joint_names': _list_of(_string),
              'points': _list_of(_trajectory_point), 'length': _non_negative,
              'checks': _count}
    id: str  # noqa: A003 (the wire field is "id")
    feasible: bool
    reason: str = ''
    planning_time: float = 0.0
    joint_names: list = field(default_factory=list)
    points: list = field(default_factory=list)
    length: float = 0.0
    checks: int = 0


@dataclass
class ReachabilityRequestRecord:
    """Build (or load) the reachability map of a template for the person now seen."""

    KIND = 'reachability_request'
    FIELDS = {'id': _string, 'template': _string}
    id: str  # noqa: A003 (the wire field is "id")
    template: str


@dataclass
class ReachabilityRecord:
    """Known feasible positions of a template's anchor part (topic /arm_planner/reachability)."""

    KIND = 'reachability'
    FIELDS = {'id': _string, 'anchor_part': _choice(*BODY_PARTS), 'resolution': _number,
              'positions': _list_of(_vector(3)), 'build_seconds': _non_negative,
              'cached': _boolean, 'detail': _string}
    id: str  # noqa: A003 (the wire field is "id")
    anchor_part: str
    resolution: float
    positions: list
    build_seconds: float = 0.0
    cached: bool = False
    detail: str = ''


TRAJECTORY_STATES = ('executing', 'succeeded', 'halted', 'rejected')


@dataclass
class TrajectoryStatusRecord:
    """
    The arm's progress on a trajectory (topic /robot/limb/right/trajectory_status).

    ``trajectory_id`` is the trajectory's header stamp as "sec.nanosec".
    """

    KIND = 'trajectory_status'
    FIELDS = {'trajectory_id': _string, 'status': _choice(*TRAJECTORY_STATES),
              'reason': _string, 'stamp': _number, 'error': _non_negative}
    trajectory_id: str
    status: str
    reason: str = ''
    stamp: float = 0.0
    error: float = 0.0


@dataclass
class SafetyRecord:
    """Arm-person distance and contacts over one motion (topic /sim/safety)."""

    KIND = 'safety'
    FIELDS = {'trajectory_id': _string, 'min_distance': _number,
              'contacts': _list_of(_string), 'stamp': _number}
    trajectory_id: str
    min_distance: float
    contacts: list = field(default_factory=list)
    stamp: float = 0.0


@dataclass
class HatRecord:
    """Where the hat is (topic /sim/hat): held, falling, on_head or off_head."""

    KIND = 'hat'
    FIELDS = {'state': _choice('held', 'falling', 'on_head', 'off_head'),
              'position': _vector(3), 'stamp': _number}
    state: str
    position: list
    stamp: float = 0.0


RECORD_TYPES = {cls.KIND: cls for cls in (
    RequestRecord, ExpectationRecord, VerdictRecord, ConstraintSetRecord, EvidenceRecord,
    EpisodeReportRecord, PlanRequestRecord, PlanResultRecord, ReachabilityRequestRecord,
    ReachabilityRecord, TrajectoryStatusRecord, SafetyRecord, HatRecord)}
SCHEMA_VERSION = 1


def schema_of(record_type):
    """Return the schema string of a record type, e.g. ``baxter_dressing/request/1``."""
    return f'{SCHEMA_PREFIX}/{record_type.KIND}/{SCHEMA_VERSION}'


def _to_json_value(value):
    if isinstance(value, Pose):
        return _pose_to_json(value)
    if isinstance(value, Constraint):
        return constraint_to_json(value)
    if isinstance(value, Evidence):
        return asdict(value)
    if isinstance(value, dict):
        return {key: _to_json_value(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_to_json_value(item) for item in value]
    return value


def encode(record):
    """Return the JSON text of a record, with its schema."""
    data = {'schema': schema_of(type(record))}
    for item in fields(record):
        data[item.name] = _to_json_value(getattr(record, item.name))
    return json.dumps(data, allow_nan=False, separators=(',', ':'))


def decode(text, expected_type=None):
    """
    Parse and validate one record; raise RecordError saying what is wrong.

    With ``expected_type`` the record must be of that type.
    """
    if len(text) > MAX_RECORD_BYTES:
        raise RecordError(f'record is {len(text)} bytes, more than {MAX_RECORD_BYTES}')
    try:
        data = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as error:
        raise RecordError(f'invalid JSON: {error}') from None
    if not isinstance(data, dict):
        raise RecordError('a record must be a JSON object')
    schema = data.get('schema')
    if not isinstance(schema, str):
        raise RecordError('missing schema field')
    parts = schema.split('/')
    if len(parts) != 3 or parts[0] != SCHEMA_PREFIX or parts[1] not in RECORD_TYPES:
        raise RecordError(f'unknown schema {schema!r}')
    record_type = RECORD_TYPES[parts[1]]
    if parts[2] != str(SCHEMA_VERSION):
        raise RecordError(f'schema {schema!r}: version {parts[2]} is not supported '
                          f'(this build reads version {SCHEMA_VERSION})')
    if expected_type is not None and record_type is not expected_type:
        raise RecordError(f'expected a {expected_type.KIND} record, got {parts[1]}')
    required = [item.name for item in fields(record_type)
                if item.default is MISSING and item.default_factory is MISSING]
    optional = [item.name for item in fields(record_type) if item.name not in required]
    body = {key: value for key, value in data.items() if key != 'schema'}
    _object(body, parts[1], required, optional)
    values = {key: record_type.FIELDS[key](value, f'{parts[1]}.{key}')
              for key, value in body.items()}
    return record_type(**values)


def _reject_constant(name):
    raise RecordError(f'invalid JSON: {name} is not a number')


USER_EXPORT_SCHEMA = f'{SCHEMA_PREFIX}/user_export/1'


def validate_user_export(data):
    """Return (user id, constraints) from a user export dict; raise RecordError if invalid."""
    _object(data, 'user_export', ('schema', 'user_id', 'constraints'), ('episodes',))
    if data['schema'] != USER_EXPORT_SCHEMA:
        raise RecordError(f'user_export: schema must be {USER_EXPORT_SCHEMA!r}')
    user_id = _string(data['user_id'], 'user_export.user_id')
    if not user_id:
        raise RecordError('user_export.user_id: must not be empty')
    return user_id, _list_of(_constraint)(data['constraints'], 'user_export.constraints')
