# SPDX-License-Identifier: Apache-2.0
"""
The JSON records that no standard ROS message fits, defined once, validated strictly.

Each record travels in a ``std_msgs/String`` as a JSON object whose ``schema`` field names
the record kind and version, e.g. ``"baxter_dressing/request/1"``. ``decode`` checks the
schema, rejects unknown and missing fields and values of the wrong type or range, and
raises ``RecordError`` with a message saying exactly what is wrong, so a node can log it and
drop the message.

Poses are ``{"position": [x, y, z], "orientation": [qx, qy, qz, qw]}`` in ``base``.

Every record is bounded, because any peer on the ROS graph can publish one: the text is
at most ``MAX_RECORD_BYTES`` and nests at most ``MAX_NESTING`` deep; numbers are finite
and within physical bounds (positions within ``MAX_COORDINATE`` of the base, tolerances,
amounts, times and counts within sane ranges); strings are short and free of control
characters; ids and user ids are short names of a safe character set, never paths.
``decode`` raises nothing but ``RecordError``, whatever the text.
"""

from dataclasses import asdict, dataclass, field, fields, MISSING
import json
import math
import re

from baxter_dressing.core.actions import ACTIONS, MotionRequest
from baxter_dressing.core.body import BODY_PARTS, LEG_JOINTS, SKELETON_JOINTS
from baxter_dressing.core.constraints import (
    Constraint, CONSTRAINT_DIMENSIONS, Evidence, EVIDENCE_KINDS, MAX_COORDINATE, MAX_COUNT,
    RELATIONS, USER_ID_PATTERN)
from baxter_dressing.core.poses import Pose, POSE_DIMENSIONS

SCHEMA_PREFIX = 'baxter_dressing'
VERDICT_OUTCOMES = ('complied', 'missed', 'timeout', 'cancelled')
REQUEST_WORDINGS = ('first', 'again', 'plain', 'step')
MAX_RECORD_BYTES = 512 * 1024
MAX_NESTING = 8            # the deepest record (a reachability map) nests 4 levels
MAX_ID_LENGTH = 128
MAX_TEXT_LENGTH = 1000     # a sentence, a reason, a detail
MAX_TRANSCRIPT_LINES = 500
MAX_LIST_ITEMS = 10000     # trajectory points, map cells
MAX_EVIDENCE_ITEMS = 32    # one verdict yields at most a few per body part
MAX_POSITION_TOLERANCE = 1.0   # m
MAX_QUATERNION_TOLERANCE = 2.0  # a quaternion component differs by at most 2
MAX_TRANSLATION_AMOUNT = 3.0   # m a person is asked to move at once
MAX_TURN_AMOUNT = 180.0        # degrees
MAX_SECONDS = 24 * 3600.0      # durations, timeouts, trajectory times
MAX_STAMP = 1e10               # s since the epoch (year 2286), or simulated time
MAX_JOINT_ANGLE = 2 * math.pi
ID_PATTERN = re.compile(r'[A-Za-z0-9][A-Za-z0-9_.:-]*')
_CONTROL_CHARACTERS = re.compile(r'[\x00-\x1f\x7f-\x9f]')


class RecordError(ValueError):
    """A record that fails validation; the message says which field and why."""


# Validators take (value, where) and return the cleaned value or raise RecordError.

def _shown(value):
    """Return a short, safe rendering of a rejected value for an error message."""
    if isinstance(value, (dict, list)):
        return f'a {type(value).__name__}'
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + '...'


def _text(max_length=MAX_TEXT_LENGTH):
    def check(value, where):
        if not isinstance(value, str):
            raise RecordError(f'{where}: expected a string, got {type(value).__name__}')
        if len(value) > max_length:
            raise RecordError(f'{where}: {len(value)} characters, more than {max_length}')
        if _CONTROL_CHARACTERS.search(value):
            raise RecordError(f'{where}: control characters are not allowed')
        return value
    return check


_string = _text()


def _identifier(value, where):
    """Check an id: a short name of letters, digits and _ . : - (never a path)."""
    if not isinstance(value, str):
        raise RecordError(f'{where}: expected a string, got {type(value).__name__}')
    if not 0 < len(value) <= MAX_ID_LENGTH or not ID_PATTERN.fullmatch(value):
        raise RecordError(f'{where}: {_shown(value)} is not an id (1-{MAX_ID_LENGTH} letters, '
                          f'digits and _ . : -, starting with a letter or digit)')
    return value


def check_user_id(value, where='user_id'):
    """Return ``value`` if it is a valid user id, else raise RecordError saying why."""
    if not isinstance(value, str):
        raise RecordError(f'{where}: expected a string, got {type(value).__name__}')
    if not USER_ID_PATTERN.fullmatch(value):
        raise RecordError(f'{where}: {_shown(value)} is not a user id (1-64 letters, digits '
                          f'and _ . -, starting with a letter or digit)')
    return value


def _number(value, where):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise RecordError(f'{where}: expected a number, got {type(value).__name__}')
    try:
        value = float(value)
    except OverflowError:
        raise RecordError(f'{where}: {_shown(value)} is out of range') from None
    if not math.isfinite(value):
        raise RecordError(f'{where}: must be finite, got {value}')
    return value


def _bounded(low, high):
    def check(value, where):
        value = _number(value, where)
        if not low <= value <= high:
            raise RecordError(f'{where}: {value:g} is outside [{low:g}, {high:g}]')
        return value
    return check


_non_negative = _bounded(0.0, MAX_SECONDS)
_coordinate = _bounded(-MAX_COORDINATE, MAX_COORDINATE)
_stamp = _bounded(0.0, MAX_STAMP)
_seconds = _bounded(0.0, MAX_SECONDS)
_distance = _bounded(-MAX_COORDINATE, 10 * MAX_COORDINATE)


def _count(value, where):
    if isinstance(value, bool) or not isinstance(value, int):
        raise RecordError(f'{where}: expected an integer, got {type(value).__name__}')
    if value < 0:
        raise RecordError(f'{where}: must be >= 0, got {value}')
    if value > MAX_COUNT:
        raise RecordError(f'{where}: must be at most {MAX_COUNT}, got {_shown(value)}')
    return value


def _boolean(value, where):
    if not isinstance(value, bool):
        raise RecordError(f'{where}: expected true or false, got {_shown(value)}')
    return value


def _choice(*choices):
    def check(value, where):
        if not isinstance(value, str) or value not in choices:
            raise RecordError(f'{where}: {_shown(value)} is not one of {", ".join(choices)}')
        return value
    return check


def _optional(validator):
    def check(value, where):
        return None if value is None else validator(value, where)
    return check


def _list_of(validator, max_items=MAX_LIST_ITEMS):
    def check(value, where):
        if not isinstance(value, list):
            raise RecordError(f'{where}: expected a list, got {type(value).__name__}')
        if len(value) > max_items:
            raise RecordError(f'{where}: {len(value)} items, more than {max_items}')
        return [validator(item, f'{where}[{index}]') for index, item in enumerate(value)]
    return check


def _vector(length, item=_number):
    def check(value, where):
        if not isinstance(value, list) or len(value) != length:
            raise RecordError(f'{where}: expected a list of {length} numbers')
        return [item(entry, f'{where}[{index}]') for index, entry in enumerate(value)]
    return check


_position = _vector(3, _coordinate)
_quaternion = _vector(4, _bounded(-1.0 - 1e-6, 1.0 + 1e-6))


def _pose(value, where):
    _object(value, where, ('position', 'orientation'))
    position = _position(value['position'], f'{where}.position')
    orientation = _quaternion(value['orientation'], f'{where}.orientation')
    if math.sqrt(sum(q * q for q in orientation)) < 0.5:
        raise RecordError(f'{where}.orientation: not a unit quaternion')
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


def _tolerance(value, where):
    """Seven tolerances: three positions (m) and four quaternion components."""
    tolerance = _vector(len(POSE_DIMENSIONS))(value, where)
    limits = [MAX_POSITION_TOLERANCE] * 3 + [MAX_QUATERNION_TOLERANCE] * 4
    for index, (item, limit) in enumerate(zip(tolerance, limits)):
        if not 0.0 <= item <= limit:
            raise RecordError(f'{where}[{index}]: {item:g} is outside [0, {limit:g}]')
    return tolerance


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
    tolerance = _tolerance(value['tolerance'], f'{where}.tolerance')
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
                        _distance(error, f'{where}.{part}.{dim}') for dim, error in dims.items()}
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
            _bounded(0.0, 1.0)(value['initial_confidence'], f'{where}.initial_confidence'))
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
    try:
        return Evidence(
            _choice(*EVIDENCE_KINDS)(value['kind'], f'{where}.kind'),
            _choice(*BODY_PARTS)(value['body_part'], f'{where}.body_part'),
            _choice(*CONSTRAINT_DIMENSIONS)(value['dimension'], f'{where}.dimension'),
            _choice(*RELATIONS)(value['relation'], f'{where}.relation'),
            _number(value['value'], f'{where}.value'))
    except ValueError as error:
        if isinstance(error, RecordError):
            raise
        raise RecordError(f'{where}: {error}') from None


def _evidence_list(value, where):
    """At most MAX_EVIDENCE_ITEMS observations, at most one per constraint key."""
    items = _list_of(_evidence, MAX_EVIDENCE_ITEMS)(value, where)
    keys = [item.key for item in items]
    if len(set(keys)) != len(keys):
        raise RecordError(f'{where}: two observations of the same constraint')
    return items


@dataclass
class RequestRecord:
    """A repositioning request to the person (topic /user/request)."""

    KIND = 'request'
    FIELDS = {'id': _identifier, 'action': _choice(*ACTIONS),
              'body_part': _choice(*BODY_PARTS),
              'amount': _bounded(0.0, max(MAX_TRANSLATION_AMOUNT, MAX_TURN_AMOUNT)),
              'text': _string, 'reason': _string, 'wording': _choice(*REQUEST_WORDINGS)}
    id: str  # noqa: A003 (the wire field is "id")
    action: str
    body_part: str
    amount: float
    text: str = ''
    reason: str = ''
    # How ``text`` is worded (core/phrasing.py says it in the person's language from this):
    # first (the reason, then the request), again ("Let me ask again." then the request),
    # plain (the request in other words, after a misunderstanding), step (the reason is the
    # whole sentence: a template's user step).
    wording: str = 'first'

    def check(self):
        """Bound the amount by its kind on decoding: metres for moves, degrees for turns."""
        limit = MAX_TURN_AMOUNT if self.action.startswith('turn_') else MAX_TRANSLATION_AMOUNT
        if self.amount > limit:
            raise RecordError(f'request.amount: {self.amount:g} is more than {limit:g} '
                              f'for {self.action}')
        try:
            self.motion_request()
        except ValueError as error:
            raise RecordError(f'request: {error}') from None

    def motion_request(self):
        """Return the core MotionRequest this record carries (ValueError if it is none)."""
        return MotionRequest(self.action, self.body_part, self.amount)


@dataclass
class ExpectationRecord:
    """Where body parts are expected after a request (topic /vision/expectation)."""

    KIND = 'expectation'
    FIELDS = {'id': _identifier, 'expected': _list_of(_expected_part, 16),
              'respond_within': _seconds, 'timeout': _seconds}
    id: str  # noqa: A003 (the wire field is "id")
    expected: list
    respond_within: float = 10.0
    timeout: float = 60.0


@dataclass
class VerdictRecord:
    """Vision's answer to an expectation (topic /vision/verdict)."""

    KIND = 'verdict'
    FIELDS = {'id': _identifier, 'outcome': _choice(*VERDICT_OUTCOMES), 'actual': _parts,
              'misses': _misses, 'stamp': _stamp, 'detail': _string}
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
    FIELDS = {'user_id': check_user_id, 'constraints': _list_of(_constraint, 256)}
    user_id: str
    constraints: list


@dataclass
class EvidenceRecord:
    """Observations about a user's constraints (topic /constraints/evidence)."""

    KIND = 'evidence'
    FIELDS = {'id': _identifier, 'user_id': check_user_id, 'evidence': _evidence_list}
    id: str  # noqa: A003 (the wire field is "id")
    user_id: str
    evidence: list


@dataclass
class EpisodeReportRecord:
    """The summary of one dressing episode (topic /dressing/episode)."""

    KIND = 'episode_report'
    FIELDS = {
        'episode_id': _identifier, 'user_id': check_user_id, 'template': _identifier,
        'success': _boolean, 'reason': _string, 'duration': _seconds,
        'interactions': _count, 'failed_requests': _count, 'unanswered_requests': _count,
        'pauses': _count, 'replans': _count, 'goals_done': _count, 'goals_total': _count,
        'planning_time': _seconds, 'constraints_learned': _list_of(_text(200), 256),
        'min_arm_body_distance': _optional(_distance), 'hat_on_head': _optional(_boolean),
        'transcript': _list_of(_text(400), MAX_TRANSCRIPT_LINES),
        'garment_worn': _optional(_boolean), 'frames': _optional(_count),
        'occluded_frames': _optional(_count), 'map_cells': _optional(_count),
        'map_cached': _optional(_boolean), 'map_build_seconds': _optional(_seconds),
        'longest_motion_gap': _optional(_seconds)}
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
    garment_worn: bool = None  # the simulator's ground truth: hat on the head, backpack on
    frames: int = None           # skeleton frames vision took during the episode
    occluded_frames: int = None  # of them, frames with a joint hidden from the camera
    map_cells: int = None        # the reachability map the episode started with: its cells,
    map_cached: bool = None      # whether arm_planner had it cached,
    map_build_seconds: float = None  # and how long it took to build (0 when cached)
    # The longest wait (s, the executive's clock) between two /user/motion messages while the
    # arm planned or moved: against supervision_timeout, how close to a false halt it came.
    longest_motion_gap: float = None


def _goal(value, where):
    _object(value, where, ('pose', 'tolerance'))
    return {'pose': _pose(value['pose'], f'{where}.pose'),
            'tolerance': _tolerance(value['tolerance'], f'{where}.tolerance')}


_joint_positions = _list_of(_bounded(-MAX_JOINT_ANGLE, MAX_JOINT_ANGLE), 32)


def _trajectory_point(value, where):
    _object(value, where, ('positions', 'time'))
    positions = _joint_positions(value['positions'], f'{where}.positions')
    return {'positions': positions, 'time': _seconds(value['time'], f'{where}.time')}


@dataclass
class PlanRequestRecord:
    """Plan the arm to a pose goal (topic /arm_planner/request)."""

    KIND = 'plan_request'
    FIELDS = {'id': _identifier, 'goal': _goal, 'start': _joint_positions,
              'time_budget': _bounded(0.0, 60.0)}
    id: str  # noqa: A003 (the wire field is "id")
    goal: dict
    start: list = field(default_factory=list)  # empty: from /robot/joint_states
    time_budget: float = 0.0  # 0: the planner's own


@dataclass
class PlanResultRecord:
    """The planner's answer (topic /arm_planner/result)."""

    KIND = 'plan_result'
    FIELDS = {'id': _identifier, 'feasible': _boolean, 'reason': _string,
              'planning_time': _seconds, 'joint_names': _list_of(_identifier, 32),
              'points': _list_of(_trajectory_point), 'length': _bounded(0.0, 1e4),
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
    """
    Build (or load) the reachability map of a template for the person now seen.

    ``template`` is a template's name (never a path): arm_planner knows the templates of
    the package's config folder and those its operator named at start-up.
    """

    KIND = 'reachability_request'
    FIELDS = {'id': _identifier, 'template': _identifier}
    id: str  # noqa: A003 (the wire field is "id")
    template: str


@dataclass
class ReachabilityRecord:
    """Known feasible positions of a template's anchor part (topic /arm_planner/reachability)."""

    KIND = 'reachability'
    FIELDS = {'id': _identifier, 'anchor_part': _choice(*BODY_PARTS),
              'resolution': _bounded(0.005, 1.0), 'positions': _list_of(_position),
              'build_seconds': _seconds, 'cached': _boolean, 'detail': _string}
    id: str  # noqa: A003 (the wire field is "id")
    anchor_part: str
    resolution: float
    positions: list
    build_seconds: float = 0.0
    cached: bool = False
    detail: str = ''


TRAJECTORY_STATES = ('executing', 'succeeded', 'halted', 'rejected')
_STAMP_TEXT = re.compile(r'[0-9]{1,12}(\.[0-9]{1,18})?')


def _trajectory_id_text(value, where):
    """Check a trajectory id: its header stamp as seconds, ``sec.nanosec``."""
    if not isinstance(value, str) or not _STAMP_TEXT.fullmatch(value):
        raise RecordError(f'{where}: {_shown(value)} is not a trajectory id (the header stamp '
                          f'as "sec.nanosec")')
    return value


def trajectory_id(sec, nanosec):
    """Return the id of a trajectory whose header stamp is (sec, nanosec): "sec.nanosec"."""
    return f'{sec}.{nanosec:09d}'


def trajectory_id_values(text):
    """
    Return the stamps, in nanoseconds, that a trajectory id may stand for.

    The contract's form is ``sec.nanosec`` with nine digits of nanoseconds; a driver that
    writes the stamp as decimal seconds (``12.5``, ``12.500000001``) or leaves out the zero
    padding (``12.5`` for nanosec 5) still names the same trajectory, so ids are matched by
    value: every reading of the text is returned, and a status matches a trajectory when its
    stamp is among them. Text that is no stamp gives an empty set.
    """
    text = text.strip()
    whole, _, fraction = text.partition('.')
    if not whole.isdigit() or (fraction and not fraction.isdigit()) or len(text) > 40:
        return set()
    seconds = int(whole)
    values = set()
    if fraction:
        # Decimal seconds: the fraction's digits beyond nanoseconds are dropped.
        values.add(seconds * 1_000_000_000 + int((fraction + '0' * 9)[:9]))
        if len(fraction) <= 9:
            values.add(seconds * 1_000_000_000 + int(fraction))  # nanosec without padding
    else:
        values.add(seconds * 1_000_000_000)
    return values


# Decimal seconds printed from a double keep about 16 significant digits: 0.1 us at the
# epoch's 1.7e9 s. Two trajectories are never sent within a microsecond of each other.
TRAJECTORY_ID_TOLERANCE_NS = 1000


def trajectory_id_matches(text, stamp_ns):
    """Return True when the id ``text`` names the trajectory stamped ``stamp_ns``."""
    return any(abs(value - stamp_ns) <= TRAJECTORY_ID_TOLERANCE_NS
               for value in trajectory_id_values(text))


@dataclass
class TrajectoryStatusRecord:
    """
    The arm's progress on a trajectory (topic /robot/limb/right/trajectory_status).

    ``trajectory_id`` is the trajectory's header stamp as "sec.nanosec".
    """

    KIND = 'trajectory_status'
    FIELDS = {'trajectory_id': _trajectory_id_text, 'status': _choice(*TRAJECTORY_STATES),
              'reason': _string, 'stamp': _stamp, 'error': _bounded(0.0, 100.0)}
    trajectory_id: str
    status: str
    reason: str = ''
    stamp: float = 0.0
    error: float = 0.0


@dataclass
class SafetyRecord:
    """Arm-person distance and contacts over one motion (topic /sim/safety)."""

    KIND = 'safety'
    FIELDS = {'trajectory_id': _trajectory_id_text, 'min_distance': _distance,
              'contacts': _list_of(_identifier, 64), 'stamp': _stamp}
    trajectory_id: str
    min_distance: float
    contacts: list = field(default_factory=list)
    stamp: float = 0.0


@dataclass
class HatRecord:
    """Where the hat is (topic /sim/hat): held, falling, on_head or off_head."""

    KIND = 'hat'
    FIELDS = {'state': _choice('held', 'falling', 'on_head', 'off_head'),
              'position': _vector(3, _bounded(-100.0, 100.0)), 'stamp': _stamp}
    state: str
    position: list
    stamp: float = 0.0


@dataclass
class GarmentRecord:
    """The simulated garment's ground truth (topic /sim/garment)."""

    KIND = 'garment'
    FIELDS = {'garment': _choice('hat', 'backpack', 'none'), 'state': _text(200),
              'worn': _optional(_boolean), 'stamp': _stamp, 'held': _optional(_boolean)}
    garment: str
    state: str
    worn: bool = None
    stamp: float = 0.0
    held: bool = None  # the gripper holds the garment, ready for an episode


@dataclass
class OcclusionRecord:
    """What the camera does not see of the person (topic /user/occlusion)."""

    KIND = 'occlusion'
    FIELDS = {'hidden_joints': _list_of(_choice(*SKELETON_JOINTS), len(SKELETON_JOINTS)),
              'unjudged_parts': _list_of(_choice(*BODY_PARTS), len(BODY_PARTS)),
              'frames': _count, 'occluded_frames': _count, 'stamp': _stamp,
              'stale_joints': _list_of(_choice(*SKELETON_JOINTS), len(SKELETON_JOINTS)),
              'inferred_parts': _list_of(_choice(*BODY_PARTS), len(BODY_PARTS)),
              'estimated_joints': _list_of(_choice(*LEG_JOINTS), len(LEG_JOINTS))}
    hidden_joints: list
    unjudged_parts: list
    frames: int = 0            # valid frames since vision started
    occluded_frames: int = 0   # of them, frames with at least one joint hidden
    stamp: float = 0.0
    stale_joints: list = field(default_factory=list)  # hidden for longer than the hold
    inferred_parts: list = field(default_factory=list)  # wholly hidden, judged on the rest
    estimated_joints: list = field(default_factory=list)  # legs never seen, placed on the floor


CAREGIVER_ACTIONS = ('set', 'delete', 'reset')
MAX_PEOPLE = 256
MAX_HISTORY_ITEMS = 200   # episodes and edits per person in the people record


def _constraint_key(value, where):
    _object(value, where, ('body_part', 'dimension', 'relation'))
    return {'body_part': _choice(*BODY_PARTS)(value['body_part'], f'{where}.body_part'),
            'dimension': _choice(*CONSTRAINT_DIMENSIONS)(value['dimension'],
                                                         f'{where}.dimension'),
            'relation': _choice(*RELATIONS)(value['relation'], f'{where}.relation')}


@dataclass
class CaregiverEditRecord:
    """
    A caregiver's change to a person's constraints (topic /constraint_kb/edit).

    ``set`` inserts or replaces ``constraint`` (a constraint the caregiver knows of; its
    counts say how sure they are), ``delete`` removes the constraint with the key of
    ``constraint`` (its value is ignored), ``reset`` removes every constraint of the user.
    ``who`` is the caregiver, recorded in the user's history.
    """

    KIND = 'caregiver_edit'
    FIELDS = {'id': _identifier, 'user_id': check_user_id,
              'action': _choice(*CAREGIVER_ACTIONS), 'who': _text(64),
              'constraint': _optional(_constraint)}
    id: str  # noqa: A003 (the wire field is "id")
    user_id: str
    action: str
    who: str
    constraint: Constraint = None

    def check(self):
        """Refuse a set or delete without a constraint, and an edit by nobody."""
        if self.action in ('set', 'delete') and self.constraint is None:
            raise RecordError(f'caregiver_edit: {self.action} needs a constraint')
        if not self.who.strip():
            raise RecordError('caregiver_edit.who: say who made the change')


@dataclass
class EditResultRecord:
    """The knowledge base's answer to a caregiver edit (topic /constraint_kb/edit/result)."""

    KIND = 'edit_result'
    FIELDS = {'id': _identifier, 'success': _boolean, 'message': _string}
    id: str  # noqa: A003 (the wire field is "id")
    success: bool
    message: str


def _episode_entry(value, where):
    _object(value, where, ('episode_id', 'recorded', 'template', 'outcome', 'duration',
                           'interactions'))
    return {'episode_id': _identifier(value['episode_id'], f'{where}.episode_id'),
            'recorded': _stamp(value['recorded'], f'{where}.recorded'),
            'template': _identifier(value['template'], f'{where}.template'),
            'outcome': _string(value['outcome'], f'{where}.outcome'),
            'duration': _seconds(value['duration'], f'{where}.duration'),
            'interactions': _count(value['interactions'], f'{where}.interactions')}


def _edit_entry(value, where):
    _object(value, where, ('recorded', 'who', 'action', 'detail'))
    return {'recorded': _stamp(value['recorded'], f'{where}.recorded'),
            'who': _text(64)(value['who'], f'{where}.who'),
            'action': _choice(*CAREGIVER_ACTIONS)(value['action'], f'{where}.action'),
            'detail': _string(value['detail'], f'{where}.detail')}


def _person(value, where):
    _object(value, where, ('user_id', 'constraints', 'episodes', 'edits'))
    return {'user_id': check_user_id(value['user_id'], f'{where}.user_id'),
            'constraints': _list_of(_constraint, 256)(value['constraints'],
                                                      f'{where}.constraints'),
            'episodes': _list_of(_episode_entry, MAX_HISTORY_ITEMS)(value['episodes'],
                                                                    f'{where}.episodes'),
            'edits': _list_of(_edit_entry, MAX_HISTORY_ITEMS)(value['edits'],
                                                              f'{where}.edits')}


@dataclass
class PeopleRecord:
    """Every user of the knowledge base with constraints and history (/constraint_kb/people)."""

    KIND = 'people'
    FIELDS = {'current_user': check_user_id, 'people': _list_of(_person, MAX_PEOPLE)}
    current_user: str
    people: list


RECORD_TYPES = {cls.KIND: cls for cls in (
    RequestRecord, ExpectationRecord, VerdictRecord, ConstraintSetRecord, EvidenceRecord,
    EpisodeReportRecord, PlanRequestRecord, PlanResultRecord, ReachabilityRequestRecord,
    ReachabilityRecord, TrajectoryStatusRecord, SafetyRecord, HatRecord, GarmentRecord,
    OcclusionRecord, CaregiverEditRecord, EditResultRecord, PeopleRecord)}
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
    if not isinstance(text, str):
        raise RecordError(f'a record is text, got {type(text).__name__}')
    if len(text) > MAX_RECORD_BYTES:
        raise RecordError(f'record is {len(text)} bytes, more than {MAX_RECORD_BYTES}')
    depth = nesting_depth(text)
    if depth > MAX_NESTING:
        raise RecordError(f'record nests {depth} levels deep, more than {MAX_NESTING}')
    try:
        data = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as error:
        raise RecordError(f'invalid JSON: {str(error)[:80]}') from None
    except (RecursionError, MemoryError, ValueError) as error:
        # ValueError: e.g. an integer literal of more digits than Python converts.
        raise RecordError(f'invalid JSON: {type(error).__name__}: {str(error)[:80]}') from None
    if not isinstance(data, dict):
        raise RecordError('a record must be a JSON object')
    schema = data.get('schema')
    if not isinstance(schema, str):
        raise RecordError('missing schema field')
    parts = schema.split('/')
    if len(parts) != 3 or parts[0] != SCHEMA_PREFIX or parts[1] not in RECORD_TYPES:
        raise RecordError(f'unknown schema {_shown(schema)}')
    record_type = RECORD_TYPES[parts[1]]
    if parts[2] != str(SCHEMA_VERSION):
        version = parts[2] if parts[2].isdigit() and len(parts[2]) < 9 else _shown(parts[2])
        raise RecordError(f'schema {_shown(schema)}: version {version} is not '
                          f'supported (this build reads version {SCHEMA_VERSION})')
    if expected_type is not None and record_type is not expected_type:
        raise RecordError(f'expected a {expected_type.KIND} record, got {parts[1]}')
    required = [item.name for item in fields(record_type)
                if item.default is MISSING and item.default_factory is MISSING]
    optional = [item.name for item in fields(record_type) if item.name not in required]
    body = {key: value for key, value in data.items() if key != 'schema'}
    _object(body, parts[1], required, optional)
    values = {key: record_type.FIELDS[key](value, f'{parts[1]}.{key}')
              for key, value in body.items()}
    record = record_type(**values)
    if hasattr(record, 'check'):
        record.check()
    return record


def nesting_depth(text):
    """
    Return how deeply the brackets of a JSON text nest, without parsing it.

    Brackets inside strings are skipped. Parsing a deeply nested text would recurse once per
    level, so the depth is measured first, in one linear pass over the bracket characters.
    """
    depth = deepest = 0
    for match in _STRUCTURE.finditer(text):
        token = match.group()
        if token in '[{':
            depth += 1
            deepest = max(deepest, depth)
        elif token in ']}':
            depth -= 1
    return deepest


# A JSON string (skipped whole) or one bracket.
_STRUCTURE = re.compile(r'"(?:[^"\\]|\\.)*"|[\[\]{}]')


def _reject_constant(name):
    raise RecordError(f'invalid JSON: {name} is not a number')


USER_EXPORT_SCHEMA = f'{SCHEMA_PREFIX}/user_export/1'


def validate_user_export(data):
    """Return (user id, constraints) from a user export dict; raise RecordError if invalid."""
    _object(data, 'user_export', ('schema', 'user_id', 'constraints'), ('episodes',))
    if data['schema'] != USER_EXPORT_SCHEMA:
        raise RecordError(f'user_export: schema must be {USER_EXPORT_SCHEMA!r}')
    user_id = check_user_id(data['user_id'], 'user_export.user_id')
    return user_id, _list_of(_constraint, 256)(data['constraints'], 'user_export.constraints')
