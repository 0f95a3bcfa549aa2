# SPDX-License-Identifier: Apache-2.0
"""
The turn-taking executive of Algorithms 1 and 2 as a steppable state machine.

The machine takes one event at a time (``handle``) and answers with commands for the
outside world. It never waits, sleeps or talks to ROS, so a test can drive a whole episode
with fakes and a node can map events to topics and commands to publishers and service calls.

Algorithm 1: instantiate the template from vision; plan and execute goals (Algorithm 2);
when a goal is infeasible choose a new pose for the person that satisfies the active
constraints, plan the repositioning requests (x, y, z, rotation), ask them one at a time,
learn from vision's verdicts, and loop until every goal is done. A user step whose template
says what the hand passes through (``through``: a strap's loop under the gripper) is done
when vision saw the hand come that near while it was done, even if the arm stopped short,
and not done when it did not, even if the arm moved as asked; then the goal is placed
again where the hand is now and the step asked again in other words.

Algorithm 2 and the safety rules: the arm moves only while the person is stopped. When
vision says moving or lost, or its body parts or motion stream stop arriving (watchdog), the
arm is halted at once; once the person is still again the goal is re-instantiated and
replanned.

Every wait has a bound and a named reason: waiting for the person to hold still
(``still_timeout``), for the planner (``plan_timeout``, tried ``plan_attempts`` times), for
the arm driver to accept a trajectory (``accept_timeout``) and to finish it (its duration
plus ``execution_margin``), for the gripper (``release_timeout``) and for vision's verdict
(the request's timeout plus ``verdict_margin``). When one runs out the arm is halted and the
episode tries again or ends with a reason that names what did not answer. A clock that
jumps back (a restarted simulator) ends the episode.
"""

from collections import deque
from dataclasses import dataclass, field, replace
import math
import random

from baxter_dressing.core.actions import (
    dimension_value, expectations_for, how_missed, misunderstanding, MotionRequest, progress)
from baxter_dressing.core.body import ARM_POINTS, BODY_PARTS, HAND_POINTS, heading
from baxter_dressing.core.constraints import (
    active_constraints, apply_evidence, Evidence, evidence_from_verdict)
from baxter_dressing.core.geometry import matrix_from_quaternion, wrap_angle
from baxter_dressing.core.motion import LOST, MOVING, STOPPED
from baxter_dressing.core.records import (
    EpisodeReportRecord, ExpectationRecord, RequestRecord, VerdictRecord)
from baxter_dressing.core.repositioning import plan_interactions, select_pose
from baxter_dressing.core.speech import (
    ARM_IN_THE_WAY, ASK_AGAIN, CANNOT_REACH, FACE_ME, request_sentence, SAY_DIFFERENTLY,
    TRY_ANOTHER_PLACE)
from baxter_dressing.core.templates import instantiate_goal, MissingPointError
import numpy as np

# States
IDLE = 'idle'
WAITING_FOR_STILL = 'waiting_for_still'
PLANNING = 'planning'
EXECUTING = 'executing'
RELEASING = 'releasing'
REQUESTING = 'requesting'
SUCCEEDED = 'succeeded'
FAILED = 'failed'
FINAL_STATES = (SUCCEEDED, FAILED)


# What the transcript says of a request not complied with (actions.how_missed); only a stop
# short can teach a limit, and the numbers tell a researcher which it was.
# Plan answers that are about the arm driver, not the goal: the person is not asked to move.
ARM_STATE_REASONS = ('no_joint_states', 'joint_states_stale')
# s: the least time a plan refused for want of joint states keeps being retried before the
# episode ends. A driver started with the episode can take a few seconds to be discovered
# (Fast DDS announces participants every 3 s), and retries at retry_delay used to give up
# after 1 s (seen in CI with a driver written from the contract).
JOINT_STATES_GRACE = 5.0
MISSED_WORDS = {'short': 'The person stopped short of where I asked',
                'past': 'The person went past where I asked',
                'off': 'The person stopped away from where I asked'}
# Degrees: a person turned further than this from facing the robot, for whom no place is
# on the map (a garment worn on the front, their back to the arm), is asked to face it.
FACE_TURN_DEGREES = 30.0
# Poses set aside in one repositioning because no axis of the move exceeds the tolerance.
MAX_UNASKABLE_POSES = 20
# Frames with the hand seen, at least, before a step's hand is judged not to have passed
# through (a hand hidden the whole time, by the garment, say, is not judged: done as vision says).
THROUGH_MIN_FRAMES = 3
# Frames of the hand averaged before its distance to the loop is taken: the tracker's jitter
# (5 mm a coordinate) would otherwise bring the nearest of some 60 noisy frames about 1 cm
# nearer than the hand came; five frames of a hand swinging at 0.2 m/s lag it 1.3 cm, which
# moves when it is nearest, not how near.
THROUGH_SMOOTHING = 5
# s: a gripper pose measured (robot/right_gripper/pose) at most this long ago is where the
# gripper is; an older one, or none (a driver that does not publish it), is replaced by
# the goal the arm reached, uncertain by that goal's position tolerance.
TIP_FRESH = 0.5
# m: once the arm has reached a goal at the person (it holds the garment there or on them),
# a repositioning keeps every body part and hand this far from the gripper, or no nearer
# than it is already: walking into the arm that holds a strap on your arm is how a wrist
# touched a person in the 100-person run.
HELD_CLEARANCE = 0.12
# m behind the tip, along the gripper's axis, of the points kept clear: the tip, Baxter's
# right_hand (0.120 m behind it) and right_wrist (0.234 m).
HELD_POINTS_BEHIND = (0.0, 0.120, 0.234)
# m: the amounts of a step asked again from where the garment still is (see
# _on_planresult): at least a small move, at most what one request asks of an arm.
STEP_AGAIN_AMOUNT = (0.05, 0.40)


@dataclass
class ExecutiveConfig:
    """Tunables of the executive; the node fills them from ROS parameters."""

    position_tolerance: float = 0.06
    orientation_tolerance: float = 0.35
    shortfall_threshold: float = 0.04
    relax_margin: float = 0.03
    initial_confidence: float = 1.0
    selection_strategy: str = 'nearest'
    min_move: float = 0.08
    max_requests: int = 12
    max_unanswered: int = 2
    max_replans: int = 20
    max_selection_attempts: int = 5
    watchdog_timeout: float = 0.3
    supervision_timeout: float = 0.12
    respond_within: float = 10.0
    request_timeout: float = 60.0
    still_timeout: float = 60.0
    plan_timeout: float = 10.0
    plan_attempts: int = 3
    accept_timeout: float = 2.0
    execution_margin: float = 5.0
    driver_attempts: int = 2
    release_timeout: float = 5.0
    verdict_margin: float = 5.0
    clock_jump: float = 1.0
    retry_delay: float = 0.5
    map_timeout: float = 30.0
    max_map_requests: int = 2
    map_point_tolerance: float = 0.05
    supervised_nodes: tuple = ()
    seed: int = 0

    POSITIVE = ('position_tolerance', 'orientation_tolerance', 'shortfall_threshold',
                'watchdog_timeout', 'supervision_timeout', 'respond_within',
                'request_timeout', 'still_timeout',
                'plan_timeout', 'accept_timeout', 'release_timeout', 'clock_jump',
                'map_timeout', 'map_point_tolerance')
    NON_NEGATIVE = ('relax_margin', 'min_move', 'execution_margin', 'verdict_margin',
                    'retry_delay')
    COUNTS = ('max_requests', 'max_unanswered', 'max_replans', 'max_selection_attempts',
              'plan_attempts', 'driver_attempts')
    OPTIONAL_COUNTS = ('max_map_requests',)  # 0 turns the behaviour off
    STRATEGIES = ('nearest', 'uniform')

    @classmethod
    def bounds(cls, name):
        """
        Return ``(low, high, choices)`` of a tunable, as its parameter descriptor gives them.

        The descriptor's range is inclusive (ROS), so a positive tunable's range starts at
        0 and ``__post_init__`` refuses 0 itself, with the reason.
        """
        if name in cls.POSITIVE or name in cls.NON_NEGATIVE:
            return 0.0, 1e6, ()
        if name in cls.COUNTS:
            return 1, 1000, ()
        if name in cls.OPTIONAL_COUNTS:
            return 0, 1000, ()
        if name == 'initial_confidence':
            return 0.0, 1.0, ()
        if name == 'selection_strategy':
            return None, None, cls.STRATEGIES
        if name == 'seed':
            return 0, 2 ** 32 - 1, ()
        return None, None, ()

    def __post_init__(self):
        """Refuse values that cannot work, saying which and why."""
        for name in self.POSITIVE:
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not 0.0 < value < 1e6:
                raise ValueError(f'{name} must be a positive number of seconds or metres, '
                                 f'got {value!r}')
        for name in self.NON_NEGATIVE:
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not 0.0 <= value < 1e6:
                raise ValueError(f'{name} must be >= 0, got {value!r}')
        for name in self.COUNTS:
            value = getattr(self, name)
            if not isinstance(value, int) or not 1 <= value <= 1000:
                raise ValueError(f'{name} must be an integer from 1 to 1000, got {value!r}')
        for name in self.OPTIONAL_COUNTS:
            value = getattr(self, name)
            if not isinstance(value, int) or not 0 <= value <= 1000:
                raise ValueError(f'{name} must be an integer from 0 to 1000, got {value!r}')
        if not 0.0 <= self.initial_confidence <= 1.0:
            raise ValueError(f'initial_confidence must be in [0, 1], got '
                             f'{self.initial_confidence!r}')
        if self.selection_strategy not in self.STRATEGIES:
            raise ValueError(f'selection_strategy must be nearest or uniform, got '
                             f'{self.selection_strategy!r}')


# Events (inputs)

@dataclass
class Start:
    """Begin an episode for ``user_id`` with ``template`` and the feasible set for it."""

    now: float
    user_id: str
    template: object
    feasible: object
    constraints: list = field(default_factory=list)
    episode_id: str = 'episode'
    map_detail: str = ''  # why the feasible set is empty, when it is


@dataclass
class BodyParts:
    """Vision's latest body parts in ``base`` (and hands); ``hidden``: joints not seen now."""

    stamp: float
    parts: dict
    hidden: tuple = ()


@dataclass
class GripperPose:
    """Where the arm driver measures the gripper tip (base, m): robot/right_gripper/pose."""

    stamp: float
    position: tuple


@dataclass
class Motion:
    """Vision's motion state: stopped, moving or lost."""

    now: float
    state: str


@dataclass
class PlanResult:
    """The planner's answer for the plan with ``token``; ``duration`` of its trajectory (s)."""

    token: int
    feasible: bool
    reason: str = ''
    planning_time: float = 0.0
    duration: float = 0.0


@dataclass
class ExecutionAccepted:
    """The arm driver accepted the trajectory of the plan with ``token`` (status executing)."""

    token: int


@dataclass
class GripperReleased:
    """The gripper answered the release: ``success`` and its message."""

    success: bool
    message: str = ''


@dataclass
class ExecutionFinished:
    """The arm finished (or stopped) the trajectory of the plan with ``token``."""

    token: int
    success: bool
    reason: str = ''


@dataclass
class Verdict:
    """Vision's verdict record for a request."""

    now: float
    record: VerdictRecord


@dataclass
class MapResult:
    """The planner's new reachability map for RequestMap ``token``; None when it has none."""

    now: float
    token: int
    feasible: object
    detail: str = ''


@dataclass
class Constraints:
    """The knowledge base's current constraints for the user."""

    constraints: list


@dataclass
class NodeAlive:
    """A supervised node said it is alive (its heartbeat arrived at ``now``)."""

    now: float
    name: str


@dataclass
class Tick:
    """Time passes: checks the watchdog and every bounded wait."""

    now: float


@dataclass
class Abort:
    """Stop the episode now."""

    now: float
    reason: str


@dataclass
class Fault:
    """Something failed inside the node (a callback raised): stop moving, plan again."""

    now: float
    reason: str


# Commands (outputs)

@dataclass
class PlanGoal:
    """Plan to ``goal`` (a PoseGoal in base) from the arm's current state."""

    token: int
    goal_index: int
    goal: object
    replan: bool


@dataclass
class RequestMap:
    """Ask the planner for a new reachability map of the template, for the person as now seen."""

    token: int
    reason: str


@dataclass
class ExecutePlan:
    """Send the trajectory of the plan with ``token`` to the arm."""

    token: int


@dataclass
class HaltArm:
    """Stop the arm now."""

    reason: str


@dataclass
class OpenGripper:
    """Release what the gripper holds (the hat)."""

    goal_index: int


@dataclass
class AskUser:
    """Publish a request to the person and its expectation to vision."""

    request: RequestRecord
    expectation: ExpectationRecord


@dataclass
class SendEvidence:
    """Send constraint evidence to the knowledge base."""

    evidence: list


@dataclass
class Say:
    """A transcript line."""

    text: str


@dataclass
class Finished:
    """The episode is over."""

    report: EpisodeReportRecord


class _ThroughCheck:
    """The watch on an asked step's hand: how near it came to where it must pass."""

    def __init__(self, hand, spec, point, within, measured):
        """Watch ``hand`` against ``point`` (from ``spec``, a StepThrough), within ``within``."""
        self.hand, self.spec, self.point = hand, spec, point
        self.within, self.measured = within, measured
        self.closest = float('inf')
        self.frames = 0
        self.recent = deque(maxlen=THROUGH_SMOOTHING)

    def see(self, position):
        """Take one frame's hand position (a hand not seen, NaN, is no evidence either way)."""
        hand = np.asarray(position, dtype=float)
        if hand.shape != (3,) or not np.all(np.isfinite(hand)):
            return
        self.recent.append(hand)
        self.frames += 1
        mean = np.mean(self.recent, axis=0)
        self.closest = min(self.closest, float(np.linalg.norm(mean - self.point)))


class Executive:
    """Algorithm 1 with Algorithm 2 inside it; see the module docstring."""

    def __init__(self, config=None):
        """Create an idle executive with ``config`` (ExecutiveConfig)."""
        self.config = config or ExecutiveConfig()
        self.rng = random.Random(self.config.seed)
        self.state = IDLE
        self.parts = None
        self.parts_stamp = None
        self.motion = LOST
        self.motion_stamp = None
        self.alive = {}  # supervised node -> when it was last heard
        self.silent_ticks = 0  # consecutive ticks that found a supervision stream silent
        self.clock = None
        self.measured_tip = None  # (when, position) the driver last measured the gripper tip
        self.constraints = []
        self._token = 0
        self._map_token = 0  # of RequestMap: never reused, so an old episode's map is stale
        self._reset_episode()

    def _reset_episode(self):
        self.longest_motion_gap = 0.0  # s between /user/motion arrivals, planning or moving
        self.template = None
        self.feasible = None
        self.user_id = ''
        self.episode_id = ''
        self.goal_index = 0
        self.started = 0.0
        self.face_first = None  # begun with no place on the map: why, until acted on
        self.pending_requests = []
        self.current_request = None
        self.request_start_parts = None
        self.request_is_step = False
        self.excluded = []
        self.target = None
        self.reposition_reason = CANNOT_REACH
        self.plain_words = False  # say the next request in other words (a misunderstanding)
        self.needs_replan = False
        self.deadline = None       # (time, what runs out) of the current state's wait
        self.waiting_since = None  # when the person was last asked to hold still
        self.unseen_point = ''  # why the current goal cannot be placed yet (a hand not seen)
        self.planned_tip = None  # where the last goal reached put the gripper tip (base)
        self.pending_tip = None  # where the goal being planned or executed puts it
        self.planned_axis = None  # the gripper's axis (base) at the last goal reached
        self.pending_axis = None
        # (request, progress, goal index) of a user step done wrong, while its goal is
        # placed again where the part is now
        self.replacing_step = None
        self.step_through = None  # the _ThroughCheck of the asked step
        # The goal index whose loop the robot brings over the hand itself (a step with
        # ``through`` stopped short: the hand cannot come further), and those it has tried.
        self.threading = None
        self.threaded_goals = set()
        self._through_miss = None  # (hand, closest, within) of the last step judged
        self.plan_duration = 0.0
        self.retry_after = None    # a trajectory the arm refused or stopped: not before this
        self.plan_failures = 0     # plans the planner did not answer in time, in a row
        self.driver_failures = 0   # trajectories the arm driver did not finish in time
        self.joint_state_failures = 0  # plans refused in a row: no fresh joint states
        self.joint_state_since = 0.0  # when the first of them was refused
        self.counts = {'interactions': 0, 'failed_requests': 0, 'unanswered_requests': 0,
                       'pauses': 0, 'replans': 0}
        self.planning_time = 0.0
        self.learned = []
        self.learned_keys = []   # constraints first learned in this episode
        self.retried_keys = set()  # of them, those the person was asked to try once more
        self.retrying_keys = set()  # those the request awaiting its verdict tries once more
        # Of them, those whose last stop was further than the limit they had stopped at
        # before (a retry that got further): that stop is as doubtful as a first one.
        self.progressed_keys = set()
        self.transcript = []
        self.report = None
        # The person's shape (each part and arm point relative to the anchor) the map was
        # made for; a map asked again (RequestMap) and not yet answered, and how often.
        self.map_shape = None
        self.map_pending = None   # (token, the shape it was asked for)
        self.map_deadline = None
        self.map_requests = 0
        self.map_reason = CANNOT_REACH
        self.arm_back_due = False  # the map came empty while paused: ask the arm back next

    # ----------------------------------------------------------------- public interface

    def handle(self, event):
        """Process one event and return the list of commands it causes."""
        handler = getattr(self, f'_on_{type(event).__name__.lower()}', None)
        if handler is None:
            raise TypeError(f'unknown event {type(event).__name__}')
        commands = []
        if isinstance(event, Tick) and self.clock is not None:
            if event.now < self.clock - self.config.clock_jump:
                self._clock_jumped(commands, self.clock - event.now)
                self.clock = event.now
                return commands
        stamp = getattr(event, 'now', getattr(event, 'stamp', None))
        if stamp is not None:
            self.clock = max(self.clock, stamp) if self.clock is not None else stamp
        handler(event, commands)
        return commands

    @property
    def done(self):
        """Return True once the episode succeeded or failed."""
        return self.state in FINAL_STATES

    # ----------------------------------------------------------------- event handlers

    def _on_start(self, event, commands):
        self._reset_episode()
        self.template = event.template
        self.feasible = event.feasible
        self.user_id = event.user_id
        self.episode_id = event.episode_id
        self.constraints = list(event.constraints)
        self.started = event.now
        self.map_shape = self._shape()
        self._wait_for_still()
        self._say(commands, f'Episode {event.episode_id}: {event.template.name} for user '
                            f'{event.user_id} ({len(self.constraints)} known constraints).')
        if not len(self.feasible.positions):
            self.face_first = event.map_detail or 'an empty map'  # asked once still
        self._try_plan(commands)

    def _face_the_robot(self, commands, detail):
        """
        Begin with no place on the map: ask a person turned away to face the robot, or end.

        The map is made for the person as they stand: turned side-on or away, their body is
        between the arm and the goals of a garment worn on the front, and no place is good.
        Turned to face the robot, the goal points have moved since the map, and the first
        goal out of reach asks for the map again (_map_again).
        """
        turn = self._turn_to_face()
        if turn is None:
            self._finish(commands, False, f'no reachability map: {detail}')
            return
        self._say(commands, f'No place on the map ({detail}); the person faces '
                            f'{abs(turn):.0f} degrees away from me.')
        action = 'turn_left' if turn > 0.0 else 'turn_right'
        self._ask(commands, MotionRequest(action, 'torso', float(round(abs(turn)))), FACE_ME)

    def _turn_to_face(self):
        """Return the degrees (left positive) the torso turns to face the robot, or None."""
        torso = (self.parts or {}).get('torso')
        if torso is None:
            return None
        x, y = np.asarray(torso.position, dtype=float)[:2]
        turn = math.degrees(wrap_angle(math.atan2(-y, -x) - heading(torso)))
        return turn if abs(turn) >= FACE_TURN_DEGREES else None

    def _on_nodealive(self, event, commands):
        if event.name in self.config.supervised_nodes:
            self.alive[event.name] = event.now

    def _on_bodyparts(self, event, commands):
        self.parts = event.parts
        self.parts_stamp = event.stamp
        if self.map_shape is None and self.template is not None:
            self.map_shape = self._shape()  # the episode began before the person was seen
        elif self.map_shape is not None and self.counts['interactions'] == 0:
            # Points vision had not placed yet when the episode began (the hands come with
            # the joints): as first seen, before anything was asked. Without them a turn
            # asked for later would not count as a change of shape, and no map be asked.
            shape = self._shape() or {}
            self.map_shape.update({name: point for name, point in shape.items()
                                   if name not in self.map_shape})
        check = self.step_through
        if (self.state == REQUESTING and check is not None and check.hand in event.parts
                and check.hand not in event.hidden):
            check.see(event.parts[check.hand].position)

    def _on_gripperpose(self, event, commands):
        position = np.asarray(event.position, dtype=float)
        if position.shape != (3,) or not np.all(np.isfinite(position)):
            return
        self.measured_tip = (self.clock, position)
        check = self.step_through
        if self.state == REQUESTING and check is not None and check.measured:
            # A compliant arm pushed by the person carries the loop with it.
            check.point = check.spec.point(position)

    def _tip(self):
        """Return (position, measured) of the gripper tip now, or (None, False) if unknown."""
        if self.measured_tip is not None and self.clock - self.measured_tip[0] <= TIP_FRESH:
            return self.measured_tip[1], True
        return self.planned_tip, False

    def _on_motion(self, event, commands):
        previous, self.motion = self.motion, event.state
        if self.motion_stamp is not None and self.state in (PLANNING, EXECUTING):
            # How near vision's stream came to the supervision timeout while it mattered.
            self.longest_motion_gap = max(self.longest_motion_gap,
                                          event.now - self.motion_stamp)
        self.motion_stamp = event.now
        if event.state in (MOVING, LOST):
            if self.state in (PLANNING, EXECUTING):
                self._pause(commands, f'the person is {event.state}')
        elif event.state == STOPPED and previous != STOPPED:
            self._try_plan(commands)

    def _on_planresult(self, event, commands):
        if self.state != PLANNING or event.token != self._token:
            return
        self.plan_failures = 0
        self.planning_time += event.planning_time
        if event.feasible:
            self.joint_state_failures = 0
        if self.motion != STOPPED:
            self._pause(commands, 'the person moved while I planned')
            return
        goal = self.template.goals[self.goal_index]
        if event.feasible:
            self.replacing_step = None  # the arm moves: the garment leaves where it was
            self.state = EXECUTING
            self.plan_duration = max(0.0, event.duration)
            self.deadline = (self.clock + self.config.accept_timeout, 'accept')
            self._say(commands, f'Moving to goal {self.goal_index + 1}/'
                                f'{len(self.template.goals)} ({goal.name}).')
            commands.append(ExecutePlan(event.token))
            return
        if event.reason in ARM_STATE_REASONS:
            self._no_arm_state(commands, event.reason)
            return
        self.joint_state_failures = 0
        self._say(commands, f'Goal {goal.name} is out of reach ({event.reason}).')
        if self.threading == self.goal_index:
            # The loop cannot be brought over the hand: the person is asked once more.
            self.threading = None
            self.plain_words = True
            self._ask(commands, goal.user_step, goal.user_step_text, is_step=True, again=True)
            return
        if self.replacing_step is not None and self.replacing_step[2] == self.goal_index:
            self._step_again_from_the_garment(commands)
            return
        reason, self.reposition_reason = self.reposition_reason, CANNOT_REACH
        if self._map_again(commands, reason):
            return
        self._reposition(commands, reason)

    def _no_arm_state(self, commands, reason):
        """
        Handle a plan refused for want of fresh joint states from the arm driver.

        That is the driver, not the goal: the person is not asked to move. Planned again
        after ``retry_delay`` (0.5 s at least: the planner answers at once); once it has
        failed ``plan_attempts`` times in a row and for JOINT_STATES_GRACE seconds, the
        episode ends.
        """
        self.joint_state_failures += 1
        if self.joint_state_failures == 1:
            self.joint_state_since = self.clock
        what = ('no joint states' if reason == 'no_joint_states' else
                'no fresh joint states')
        if (self.joint_state_failures >= self.config.plan_attempts
                and self.clock - self.joint_state_since >= JOINT_STATES_GRACE):
            self._finish(commands, False, f'the arm planner had {what} from the arm driver, '
                                          f'{self.joint_state_failures} times in a row (is the '
                                          f'driver publishing /robot/joint_states?)')
            return
        self._say(commands, f'The arm planner has {what} from the arm driver; '
                            f'trying again.')
        self._wait_for_still()
        self.retry_after = self.clock + max(self.config.retry_delay, 0.5)

    def _step_again_from_the_garment(self, commands):
        """
        Ask a user step again that was done wrong and whose goal cannot follow the part.

        The arm has not moved: the garment is still where the step began, so the step is
        asked again by the amount that takes the part back there (what it asked, less how
        far the part went the way asked: more after a move the other way), in other words.
        Moving the whole person instead keeps the part as far from the garment as it went.
        """
        request, went, _ = self.replacing_step
        self.replacing_step = None
        low, high = STEP_AGAIN_AMOUNT
        amount = float(np.clip(request.amount - went, low, high))
        self._say(commands, 'I cannot hold it there; I will ask from where it is.')
        self.plain_words = True
        self._ask(commands, MotionRequest(request.action, request.body_part, round(amount, 2)),
                  '', is_step=True, again=True)

    def _on_executionaccepted(self, event, commands):
        if self.state != EXECUTING or event.token != self._token:
            return
        if self.deadline is not None and self.deadline[1] == 'accept':
            self.deadline = (self.clock + self.plan_duration + self.config.execution_margin,
                             'finish')

    def _on_executionfinished(self, event, commands):
        if self.state != EXECUTING or event.token != self._token:
            return
        self.driver_failures = 0
        if not event.success:
            self._say(commands, f'The arm stopped before the goal ({event.reason}).')
            self._wait_for_still()
            self.needs_replan = True
            # Whatever stopped it (supervision not yet established after a restart, say)
            # may take a moment to clear: replanning at once would spend every replan.
            self.retry_after = self.clock + self.config.retry_delay
            self._try_plan(commands)
            return
        goal = self.template.goals[self.goal_index]
        self.planned_tip, self.replacing_step = self.pending_tip, None
        self.planned_axis = self.pending_axis
        self._say(commands, f'Reached goal {goal.name}.')
        if self.threading == self.goal_index:
            self._threaded(commands)
            return
        if goal.release:
            self.state = RELEASING
            self.deadline = (self.clock + self.config.release_timeout, 'release')
            commands.append(OpenGripper(self.goal_index))
            self._say(commands, 'Releasing the garment.')
            return
        self._after_goal(commands)

    def _after_goal(self, commands):
        goal = self.template.goals[self.goal_index]
        if goal.user_step is not None:
            self._ask(commands, goal.user_step, goal.user_step_text, is_step=True)
            return
        self._next_goal(commands)

    def _on_gripperreleased(self, event, commands):
        if self.state != RELEASING:
            return
        self.deadline = None
        if not event.success:
            self._finish(commands, False, f'the gripper did not release the garment '
                                          f'({event.message or "no reason given"})')
            return
        self._after_goal(commands)

    def _on_verdict(self, event, commands):
        record = event.record
        if self.state != REQUESTING or self.current_request is None:
            return
        if record.id != self.current_request.id:
            return
        request = self.current_request.motion_request()
        self.deadline = None
        if record.outcome in ('timeout', 'cancelled'):
            self._say(commands, f'No answer to the request ({record.detail or record.outcome}).')
            self._unanswered(commands, '')
            return
        if set(record.actual) != set(self.request_start_parts):
            self._say(commands, 'The verdict lacks body parts; asking again.')
            self._ask(commands, request, self.current_request.reason, self.request_is_step,
                      again=True)
            return
        self.parts = record.actual
        retrying, self.retrying_keys = self.retrying_keys, set()
        through = self._step_through_result() if self.request_is_step else None
        # A hand seen through the loop has done the step, whatever the arm's centre did (a
        # move cut short with the hand already through): no limit is learned from it.
        complied = record.complied or through is True
        misunderstood = '' if complied else misunderstanding(
            request, self.request_start_parts, record.actual, self.config.shortfall_threshold)
        evidence = evidence_from_verdict(
            request, self.request_start_parts, record.actual,
            complied or bool(misunderstood),  # a misunderstanding reveals no limit
            self.constraints, self.config.shortfall_threshold, self.config.relax_margin)
        if evidence:
            self._learn(evidence, commands)
        if complied and through is False:
            self.counts['failed_requests'] += 1
            hand, closest, within = self._through_miss
            # Three decimals: 0.1404 m against 0.14 m must not read "0.14 m, not 0.14 m".
            self._say(commands, f'The {hand.replace("_", " ")} did not pass through (it came '
                                f'no nearer than {closest:.3f} m; {within:.3f} m needed). I '
                                f'will hold it where you are now and ask again.')
            self.plain_words = True
            self.current_request = None
            self._wait_for_still()
            self._try_plan(commands)
            return
        if complied:
            self._say(commands, 'The person did as asked.' if record.complied else
                      'The hand is through, though the arm stopped short of where I asked.')
            if self.request_is_step:
                self.current_request = None
                self._next_goal(commands)
            elif self.pending_requests:
                self._ask(commands, self.pending_requests.pop(0), '')
            else:
                self.current_request = None
                self._wait_for_still()
                self._try_plan(commands)
            return
        self.counts['failed_requests'] += 1
        if misunderstood:
            self._say(commands, f'I was not understood: {misunderstood}. I will say it '
                                f'differently.')
            self.plain_words = True
            # A request not understood tried nothing: the limits it was to try once more
            # may be tried again (max_requests bounds it). Population person_029 stopped
            # short, went the wrong way when asked once more, and the episode then ended.
            self.retried_keys -= retrying
        else:
            how, words = how_missed(request, self.request_start_parts, record.actual,
                                    record.misses)
            self._say(commands, f'{MISSED_WORDS[how]} ({words}).')
        if self.request_is_step:
            if (through is False and not misunderstood
                    and self.goal_index not in self.threaded_goals):
                self._thread_over_hand(commands, request)
                return
            if self._step_part_moved(request, record.actual):
                # The garment is held where the part was (a strap at the hand): moved the
                # wrong way or part of the way, the part is now elsewhere, and the same step
                # from there would miss it. The goal is placed and reached again first.
                self._say(commands, 'I will hold it where you are now and ask again.')
                self.replacing_step = (request, progress(
                    request, self.request_start_parts[request.body_part],
                    record.actual[request.body_part]), self.goal_index)
                self.current_request = None
                self._wait_for_still()
                self._try_plan(commands)
                return
            self._ask(commands, request, self.current_request.reason, is_step=True, again=True)
            return
        # Algorithm 1: back to instantiating the template where the person now is; a new
        # pose is chosen, with what was just learned, only if the goal is out of reach.
        self.current_request = None
        self.pending_requests = []
        self.reposition_reason = TRY_ANOTHER_PLACE
        self._wait_for_still()
        self._try_plan(commands)

    def _step_through_result(self):
        """
        Return whether the asked step's hand passed through what it was for: True or False.

        None when the step's template says nothing (no ``through``) or vision saw the hand in
        fewer than THROUGH_MIN_FRAMES frames while it was done (hidden by the strap, say).
        """
        check, self.step_through = self.step_through, None
        if check is None or check.frames < THROUGH_MIN_FRAMES:
            return None
        self._through_miss = (check.hand, check.closest, check.within)
        return check.closest <= check.within

    def _step_part_moved(self, request, actual):
        """Return True when the step's body part moved more than the position tolerance."""
        before, after = self.request_start_parts.get(request.body_part), actual.get(
            request.body_part)
        if before is None or after is None:
            return False
        moved = np.asarray(after.position) - np.asarray(before.position)
        return float(np.linalg.norm(moved)) > self.config.position_tolerance

    def _unanswered(self, commands, why):
        """Count an unanswered request; ask it again or end the episode."""
        self.counts['unanswered_requests'] += 1
        if self.counts['unanswered_requests'] >= self.config.max_unanswered:
            self._finish(commands, False, why or (
                f'the person did not respond to {self.counts["unanswered_requests"]} '
                f'requests'))
            return
        request = self.current_request
        self._ask(commands, request.motion_request(), request.reason, self.request_is_step,
                  again=True)

    def _on_mapresult(self, event, commands):
        if (self.map_pending is None or event.token != self.map_pending[0]
                or self.state in (IDLE,) + FINAL_STATES):
            return
        shape = self.map_pending[1]
        self.map_pending = None
        positions = (np.asarray(event.feasible.positions, dtype=float).reshape(-1, 3)
                     if event.feasible is not None else np.empty((0, 3)))
        if len(positions):
            self.feasible = event.feasible
            self.map_shape = shape
            self.excluded = []  # set aside on the old map, for the person as they were
            places = 'place' if len(positions) == 1 else 'places'
            self._say(commands, f'Mapped again: {len(positions)} {places} from which I can '
                                f'reach every step.')
        else:
            self._say(commands, f'No new map ({event.detail or "it is empty"}); going on '
                                f'with the one I have.')
        if self.state == PLANNING and self.deadline is not None and self.deadline[1] == 'map':
            self.deadline = None
            if len(positions) or not self._ask_arm_back(commands):
                self._reposition(commands, self.map_reason)
        else:
            self.arm_back_due = not len(positions)

    def _on_constraints(self, event, commands):
        self.constraints = list(event.constraints)

    def _on_tick(self, event, commands):
        waiting_for_map = self.deadline is not None and self.deadline[1] == 'map'
        # Nothing moves or is planned while a map is made, and arm_planner's heartbeat can
        # lapse while it makes one: its wait is bounded by map_timeout instead.
        if self.state in (PLANNING, EXECUTING) and not waiting_for_map:
            stale = self._stale_vision(event.now)
            # A silent stream must be silent on two ticks running: one tick can run before
            # the node handled messages already waiting for it (under simulated time, a
            # few milliseconds of its own lag are many simulated ones).
            self.silent_ticks = self.silent_ticks + 1 if stale else 0
            if stale and (stale == 'body parts stopped arriving' or self.silent_ticks >= 2):
                self.silent_ticks = 0
                self._pause(commands, stale)
                return
        if self.state == WAITING_FOR_STILL:
            self._try_plan(commands)
            if self.state == WAITING_FOR_STILL and self.waiting_since is not None:
                if event.now - self.waiting_since > self.config.still_timeout:
                    self._finish(commands, False, self._not_still_reason())
            return
        if self.deadline is not None and event.now > self.deadline[0]:
            self._deadline_passed(commands, self.deadline[1])

    def _stale_vision(self, now):
        """Return why vision or a supervised node is not fresh, or '' when all are."""
        if self.parts_stamp is None or now - self.parts_stamp > self.config.watchdog_timeout:
            return 'body parts stopped arriving'
        timeout = self.config.supervision_timeout
        if self.motion_stamp is None or now - self.motion_stamp > timeout:
            return f'no motion state from vision for more than {timeout:g} s'
        for name in self.config.supervised_nodes:
            heard = self.alive.get(name)
            if heard is None or now - heard > timeout:
                return f'{name} is not running (no heartbeat for more than {timeout:g} s)'
        return ''

    def _not_still_reason(self):
        waited = self.config.still_timeout
        if self.motion_stamp is None or self.clock - self.motion_stamp > 1.0:
            return (f'no motion state from vision for {waited:g} s (is vision running?)')
        silent = [name for name in self.config.supervised_nodes
                  if self.alive.get(name) is None or self.clock - self.alive[name] > 1.0]
        if silent:
            return f'{", ".join(silent)} not running for {waited:g} s (no heartbeat)'
        if self.motion == LOST:
            return f'the person was not seen for {waited:g} s (lost from tracking)'
        if self.motion == MOVING:
            return f'the person did not hold still for {waited:g} s'
        if self.unseen_point:
            return f'{self.unseen_point} (waited {waited:g} s)'
        return f'no fresh body parts from vision for {waited:g} s'

    def _deadline_passed(self, commands, what):
        """Handle a bounded wait that ran out: halt, then retry, or end naming what was silent."""
        self.deadline = None
        if what == 'plan':
            self.plan_failures += 1
            self._token += 1  # a late answer to this plan is stale
            timeout = self.config.plan_timeout
            if self.plan_failures >= self.config.plan_attempts:
                self._finish(commands, False, f'the arm planner did not answer '
                                              f'{self.plan_failures} plan requests within '
                                              f'{timeout:g} s each (is arm_planner running?)')
                return
            self._say(commands, f'The arm planner did not answer within {timeout:g} s; '
                                f'asking again.')
            self._wait_for_still()
            self._try_plan(commands)
        elif what in ('accept', 'finish'):
            self.driver_failures += 1
            detail = ('did not accept the trajectory (no executing status) within '
                      f'{self.config.accept_timeout:g} s' if what == 'accept' else
                      'did not report the end of the trajectory within '
                      f'{self.plan_duration + self.config.execution_margin:.1f} s')
            self._pause(commands, f'the arm driver {detail}')
            if self.driver_failures >= self.config.driver_attempts:
                self._finish(commands, False, f'the arm driver {detail}, '
                                              f'{self.driver_failures} times in a row')
        elif what == 'map':
            self.map_pending = None  # a late answer is stale
            self._say(commands, f'The arm planner sent no new map within '
                                f'{self.config.map_timeout:g} s; going on with the one I have.')
            self._reposition(commands, self.map_reason)
        elif what == 'release':
            self._finish(commands, False, f'the gripper did not confirm the release within '
                                          f'{self.config.release_timeout:g} s')
        elif what == 'verdict':
            self._say(commands, 'Vision gave no verdict on the request in time.')
            self._unanswered(commands, 'vision gave no verdict within '
                             f'{self.config.request_timeout + self.config.verdict_margin:g} s '
                             f'(is vision running?)')

    def _clock_jumped(self, commands, back):
        if self.state in (IDLE,) + FINAL_STATES:
            return
        commands.append(HaltArm(f'the clock jumped back by {back:.1f} s'))
        self._finish(commands, False, f'the clock jumped back by {back:.1f} s '
                                      f'(did the simulator or the clock source restart?)')

    def _on_fault(self, event, commands):
        if self.state in (PLANNING, EXECUTING):
            self._pause(commands, event.reason)

    def _on_abort(self, event, commands):
        if self.state in (IDLE,) + FINAL_STATES:
            return
        commands.append(HaltArm(f'abort: {event.reason}'))
        self._finish(commands, False, f'aborted: {event.reason}')

    # ----------------------------------------------------------------- steps

    def _say(self, commands, text):
        self.transcript.append(text)
        commands.append(Say(text))

    def _pause(self, commands, reason):
        commands.append(HaltArm(reason))
        if self.state == EXECUTING:
            self.counts['pauses'] += 1
            self._say(commands, f'Halting the arm: {reason}.')
        self._wait_for_still()
        self.needs_replan = True
        self._token += 1  # whatever the planner or arm answers for the old plan is stale

    def _wait_for_still(self):
        """Enter WAITING_FOR_STILL; its bound counts from the first time it is entered."""
        if self.state != WAITING_FOR_STILL or self.waiting_since is None:
            self.waiting_since = self.clock if self.clock is not None else self.started
        self.state = WAITING_FOR_STILL
        self.deadline = None

    def _try_plan(self, commands):
        """Plan the current goal if the person is still and freshly seen."""
        if self.state != WAITING_FOR_STILL or self.motion != STOPPED or self.parts is None:
            return
        if self._stale_vision(self.clock):
            return
        if self.retry_after is not None and self.clock < self.retry_after:
            return
        if self.face_first is not None:
            if any(goal.point not in self.parts for goal in self.template.goals):
                return  # the hands come with the joints: the map's shape needs them first
            detail, self.face_first = self.face_first, None
            self._face_the_robot(commands, detail)
            return
        try:
            goal = instantiate_goal(self._goal_spec(), self.parts)
        except MissingPointError as error:
            # Wait for vision to see it (still_timeout bounds the wait and names it).
            self.unseen_point = str(error)
            return
        self.unseen_point = ''
        if (self.goal_index == 0 and self.planned_tip is None and len(self.template.goals) > 1
                and not self._anchor_on_map()):
            # A garment of several steps is begun only where every step can be reached (the
            # map is built for all of them), however often the person stops short of it:
            # asking them to move halfway, a strap on their arm, walks them into the arm
            # that holds it (population person_098, begun after a move cut short).
            self._say(commands, f'Not every step of the {self.template.name} can be '
                                f'reached from here.')
            if not len(self.feasible.positions) and self._map_again(commands, CANNOT_REACH):
                return  # begun with no place on the map, turned since: mapped again
            self._reposition(commands, CANNOT_REACH)
            return
        self.retry_after = None
        replan = self.needs_replan
        if replan:
            self.counts['replans'] += 1
            if self.counts['replans'] > self.config.max_replans:
                self._finish(commands, False, f'gave up after {self.config.max_replans} replans')
                return
        self.needs_replan = False
        self._check_passed_constraints(commands)
        self._token += 1
        self.state = PLANNING
        self.waiting_since = None
        self.deadline = (self.clock + self.config.plan_timeout, 'plan')
        self.pending_tip = np.asarray(goal.pose.position, dtype=float)
        self.pending_axis = matrix_from_quaternion(goal.pose.orientation)[:, 2]
        commands.append(PlanGoal(self._token, self.goal_index, goal, replan=replan))

    def _goal_spec(self):
        """
        Return the template goal to plan now: the current one, or its loop over the hand.

        Bringing the loop over the hand, the gripper goes straight above the hand by the
        loop's drop (``through.below_gripper``), so the loop hanging under it is round the
        hand; the orientation and tolerance are the goal's.
        """
        goal = self.template.goals[self.goal_index]
        if self.threading != self.goal_index:
            return goal
        return replace(goal, frame='base', at='hand',
                       offset=(0.0, 0.0, goal.user_step_through.below_gripper))

    def _thread_over_hand(self, commands, request):
        """Bring the loop over the hand of a step stopped short with the hand not through."""
        self.threading = self.goal_index
        self.threaded_goals.add(self.goal_index)
        hand = HAND_POINTS[request.body_part].replace('_', ' ')
        self._say(commands, f'I will bring the strap over the {hand}; please hold still.')
        self.current_request = None
        self._wait_for_still()
        self._try_plan(commands)

    def _threaded(self, commands):
        """
        Judge the loop the robot brought over the hand: on to the next goal, or ask the step.

        The hand (as vision last saw it: the person held still while the arm moved) must be
        within the step's ``within`` of the loop, as for a step the person did.
        """
        goal = self.template.goals[self.goal_index]
        self.threading = None
        through, request = goal.user_step_through, goal.user_step
        hand_name = HAND_POINTS[request.body_part]
        tip, measured = self._tip()
        within = through.within + (0.0 if measured else float(max(goal.tolerance[:3])))
        hand = self.parts.get(hand_name) if self.parts is not None else None
        distance = (float(np.linalg.norm(np.asarray(hand.position, dtype=float)
                                         - through.point(tip)))
                    if hand is not None and tip is not None else float('inf'))
        if distance <= within:
            self._say(commands, f'The strap is over the {hand_name.replace("_", " ")} '
                                f'({distance:.3f} m from the centre of the loop).')
            self._next_goal(commands)
            return
        self._say(commands, f'The strap did not go over the {hand_name.replace("_", " ")} '
                            f'({distance:.3f} m from the centre of the loop; {within:.3f} m '
                            f'needed).')
        self.plain_words = True
        self._ask(commands, request, goal.user_step_text, is_step=True, again=True)

    def _check_passed_constraints(self, commands):
        """Relax constraints the person now stands beyond (they were too strict)."""
        evidence = []
        for constraint in self.constraints:
            pose = self.parts.get(constraint.body_part)
            if pose is not None and not constraint.allows_pose(pose, self.config.relax_margin):
                evidence.append(Evidence('passed', constraint.body_part, constraint.dimension,
                                         constraint.relation,
                                         dimension_value(pose, constraint.dimension)))
        if evidence:
            self._learn(evidence, commands)

    def _learn(self, evidence, commands):
        commands.append(SendEvidence(evidence))
        for item in evidence:
            before = {c.key: c for c in self.constraints}.get(item.key)
            self.constraints = apply_evidence(self.constraints, item,
                                              self.config.initial_confidence)
            after = {c.key: c for c in self.constraints}[item.key]
            if item.kind == 'shortfall' and before is None:
                self.learned.append(after.describe())
                self.learned_keys.append(item.key)
                self._say(commands, f'Learned: {after.describe()}.')
            elif item.kind == 'shortfall' and self._went_past(before, item):
                # Tried once more, the person got further than the limit: it was a move cut
                # short, and so may this stop be; they may be asked once more from here.
                self.progressed_keys.add(item.key)
                self.retried_keys.discard(item.key)
                self._say(commands, f'Moved past {before.value:.3f} m: {after.describe()}.')
            elif item.kind == 'shortfall':
                self.progressed_keys.discard(item.key)
                self._say(commands, f'Confirmed: {after.describe()} '
                                    f'(confidence {after.confidence:.2f}).')
            else:
                self._say(commands, f'Relaxed: {after.describe()} '
                                    f'(confidence {after.confidence:.2f}).')

    def _shape(self):
        """Return {name: position relative to the anchor} of what vision sees, or None."""
        anchor = self.parts.get(self.template.anchor_part) if self.parts else None
        if anchor is None:
            return None
        origin = np.asarray(anchor.position, dtype=float)
        return {name: np.asarray(pose.position, dtype=float) - origin
                for name, pose in self.parts.items()}

    def _moved_since_map(self):
        """
        Return (name, m) of the goals' point furthest from the map's shape, or None.

        The points the template's goals are placed at (a hand, a shoulder), relative to the
        anchor, as arm_planner tells one person's map from another's; None while each is
        within ``map_point_tolerance`` on each axis.
        """
        shape = self._shape()
        if shape is None or self.map_shape is None:
            return None
        points = {goal.point for goal in self.template.goals}
        moved = [(float(np.max(np.abs(shape[name] - before))), name)
                 for name, before in self.map_shape.items() if name in shape and name in points]
        if not moved or max(moved)[0] <= self.config.map_point_tolerance:
            return None
        distance, name = max(moved)
        return name, float(np.linalg.norm(shape[name] - self.map_shape[name]))

    def _map_again(self, commands, reason):
        """
        Ask for a new map when the person is no longer shaped as the map's; True: wait.

        A goal the planner cannot reach where the map promised it, after an arm moved
        instead of the whole person (or any change of posture), is out of reach at every
        place of that map. Asked only before the arm has reached a goal of the episode
        (after that it holds the garment at the person, and a map of every step no longer
        tells what is left), at most ``max_map_requests`` times an episode.
        """
        if self.arm_back_due:
            self.arm_back_due = False
            if self._ask_arm_back(commands):
                return True
        if self.map_pending is None:
            moved = self._moved_since_map()
            if (moved is None or self.planned_tip is not None
                    or self.map_requests >= self.config.max_map_requests):
                return False
            name, distance = moved
            name = name.replace('_', ' ')
            self.map_requests += 1
            self._map_token += 1
            self.map_pending = (self._map_token, self._shape())
            self.map_deadline = self.clock + self.config.map_timeout
            self._say(commands, f'The {name} is {distance:.2f} m from where '
                                f'it was when I mapped where I can reach: mapping again.')
            commands.append(RequestMap(self._map_token, f'the {name} moved {distance:.2f} m '
                                                        f'since the map was made'))
        # Waiting for the map (asked now, or before a pause): nothing is planned meanwhile.
        self.map_reason = reason
        self.state = PLANNING
        self.deadline = (self.map_deadline, 'map')
        self._token += 1  # a plan answered twice is not taken twice
        return True

    def _ask_arm_back(self, commands):
        """
        Ask for the arm that moved since the map was made back where it was; False if none.

        The map of the person as now seen is empty (an arm held out is in the way of every
        approach): the old map holds again once the arm is back.
        """
        shape = self._shape()
        if shape is None or self.map_shape is None:
            return False
        moved = []
        for arm in HAND_POINTS:
            names = [arm] + [points[arm] for points in ARM_POINTS.values()]
            distances = [float(np.max(np.abs(shape[name] - self.map_shape[name])))
                         for name in names if name in shape and name in self.map_shape]
            if arm in shape and arm in self.map_shape and distances:
                moved.append((max(distances), arm))
        if not moved or max(moved)[0] <= self.config.map_point_tolerance:
            return False
        arm = max(moved)[1]
        anchor = np.asarray(self.parts[self.template.anchor_part].position, dtype=float)
        requests = plan_interactions(self.parts[arm], anchor + self.map_shape[arm],
                                     body_part=arm,
                                     min_translation=self.config.position_tolerance)
        if not requests:
            return False
        self.pending_requests = requests[1:]
        self._ask(commands, requests[0], ARM_IN_THE_WAY)
        return True

    def _reposition(self, commands, reason):
        anchor = self.template.anchor_part
        self.excluded.append(self.parts[anchor].position)
        # A pose can be far enough to count as a move (min_move, z weighted) while each axis
        # of it is within the expectation's tolerance: there is nothing to ask, so that pose
        # is set aside and another chosen rather than the episode ended.
        ignored = set()
        for _ in range(MAX_UNASKABLE_POSES + 1):
            target = self._choose_pose(ignored)
            if target is None and not ignored:
                ignored = self._doubtful_limits()
                if ignored:
                    # A stop short may be a move cut short (hesitation, a slip), not a
                    # limit: before giving up, the person tries once more, in other words.
                    # Going past the limit then relaxes it; stopping again confirms it.
                    self.retried_keys |= ignored
                    self.retrying_keys = set(ignored)
                    self.plain_words = True
                    self._say(commands, 'No pose fits what I learned this episode; it may '
                                        'come from a move cut short: asking once more.')
                    target = self._choose_pose(ignored)
            if target is None:
                self._finish(commands, False,
                             'no known feasible pose satisfies what I know of the person')
                return
            # A move within the expectation's tolerance would be "complied" before the
            # person starts it, and they would then move under a moving arm: not asked.
            requests = plan_interactions(self.parts[anchor], target,
                                         min_translation=self.config.position_tolerance)
            if requests:
                break
            self.excluded.append(tuple(float(value) for value in target))
        else:
            self._finish(commands, False, 'the chosen pose needs no move; nothing to ask')
            return
        self.target = target
        self._say(commands, 'New pose for the {}: ({:.2f}, {:.2f}, {:.2f}).'.format(
            anchor, *target))
        self.pending_requests = requests[1:]
        self._ask(commands, requests[0], reason)

    def _anchor_on_map(self):
        """Return True when the anchor part stands within one grid cell of a mapped pose."""
        positions = np.asarray(self.feasible.positions, dtype=float).reshape(-1, 3)
        if not len(positions):
            return False
        anchor = np.asarray(self.parts[self.feasible.anchor_part].position, dtype=float)
        distances = np.linalg.norm(positions[:, :2] - anchor[:2], axis=1)
        return bool(distances.min() <= self.feasible.resolution)

    def _went_past(self, before, item):
        """Return True when shortfall ``item`` stopped beyond the limit ``before`` said."""
        if before is None or item.key not in self.learned_keys:
            return False
        beyond = before.value - item.value if before.relation == '>' else item.value - before.value
        return beyond > self.config.shortfall_threshold

    def _doubtful_limits(self):
        """
        Return the keys of limits learned this episode from one stop, not yet retried.

        One stop: the first, or one further on than the stop before it (a retry that got
        further shows the limit was a move cut short, and this stop may be one too). Every
        retry is a request, so ``max_requests`` bounds them.
        """
        return {c.key for c in self.constraints
                if c.key in self.learned_keys and c.key not in self.retried_keys
                and c.n_failed == 0 and (c.n_satisfied == 0 or c.key in self.progressed_keys)}

    def _held_clear(self):
        """
        Return select_pose's keep_clear once the arm has reached a goal this episode.

        The gripper then holds the garment at or on the person (a strap in front of the
        hand, or on the arm): its tip and the hand and wrist behind it (HELD_POINTS_BEHIND
        along the axis of the goal reached) are kept HELD_CLEARANCE from every part the
        repositioning moves. Before the first goal is reached the arm is not near them.
        """
        tip, _ = self._tip()
        if tip is None or self.planned_tip is None or self.planned_axis is None:
            return None
        points = [np.asarray(tip) - behind * self.planned_axis for behind in HELD_POINTS_BEHIND]
        return np.array(points), HELD_CLEARANCE

    def _choose_pose(self, ignored=()):
        """Return a target for the anchor part, or None when no known pose fits."""
        constraints = [c for c in self.constraints if c.key not in ignored]
        keep_clear = self._held_clear()
        # Another draw can only help while some constraint is neither certain nor dismissed.
        uncertain = any(0.0 < c.confidence < 1.0 for c in constraints)
        for _ in range(self.config.max_selection_attempts if uncertain else 1):
            active = active_constraints(constraints, self.rng)
            target = select_pose(self.feasible, self.parts, active, self.rng,
                                 self.config.selection_strategy, self.config.min_move,
                                 excluded=self.excluded, keep_clear=keep_clear)
            if target is not None:
                return target
        return None

    def _ask(self, commands, request, reason, is_step=False, again=False):
        """
        Ask one request; ``reason`` is said before it (for a user step: the whole sentence).

        Asked ``again``, the sentence says so once ("Let me ask again."), never twice.
        """
        if self.counts['interactions'] >= self.config.max_requests:
            self._finish(commands, False, f'gave up after {self.config.max_requests} requests')
            return
        self.counts['interactions'] += 1
        request_id = f'{self.episode_id}-r{self.counts["interactions"]}'
        plain, self.plain_words = self.plain_words, False
        if is_step and reason and not plain:
            text, wording = reason, 'step'
        elif plain:
            text, wording = request_sentence(request, SAY_DIFFERENTLY, plain=True), 'plain'
        else:
            text = request_sentence(request, ASK_AGAIN if again else reason)
            wording = 'again' if again else 'first'
        expectations = expectations_for(request, self.parts, self.config.position_tolerance,
                                        self.config.orientation_tolerance)
        record = RequestRecord(request_id, request.action, request.body_part, request.amount,
                               text, reason, wording)
        expectation = ExpectationRecord(
            request_id,
            [{'body_part': e.body_part, 'pose': e.goal.pose, 'tolerance': list(e.goal.tolerance)}
             for e in expectations],
            self.config.respond_within, self.config.request_timeout)
        self.current_request = record
        # The body parts alone: the verdict's parts are compared with these (no hands).
        self.request_start_parts = {name: pose for name, pose in self.parts.items()
                                    if name in BODY_PARTS}
        self.request_is_step = is_step
        self.step_through = None
        goals = self.template.goals if self.template is not None else ()
        through = (goals[self.goal_index].user_step_through
                   if is_step and self.goal_index < len(goals) else None)
        tip, measured = self._tip()
        if through is not None and tip is not None:
            within = through.within
            if not measured:
                within += float(max(goals[self.goal_index].tolerance[:3]))
            self.step_through = _ThroughCheck(HAND_POINTS[request.body_part], through,
                                              through.point(tip), within, measured)
        self.state = REQUESTING
        self.deadline = (self.clock + self.config.request_timeout + self.config.verdict_margin,
                         'verdict')
        self._say(commands, f'Request {self.counts["interactions"]}: "{text}"')
        commands.append(AskUser(record, expectation))

    def _next_goal(self, commands):
        self.goal_index += 1
        if self.goal_index >= len(self.template.goals):
            self._finish(commands, True, 'every goal reached')
            return
        self._wait_for_still()
        self._try_plan(commands)

    def _finish(self, commands, success, reason):
        end = self.clock if self.clock is not None else self.started
        self.state = SUCCEEDED if success else FAILED
        self.deadline = None
        self.map_pending = None  # nobody waits for it any more
        self._say(commands, f'Episode {"succeeded" if success else "failed"}: {reason}.')
        self.report = EpisodeReportRecord(
            episode_id=self.episode_id, user_id=self.user_id, template=self.template.name,
            success=success, reason=reason, duration=max(0.0, end - self.started),
            interactions=self.counts['interactions'],
            failed_requests=self.counts['failed_requests'],
            unanswered_requests=self.counts['unanswered_requests'],
            pauses=self.counts['pauses'], replans=self.counts['replans'],
            goals_done=min(self.goal_index, len(self.template.goals)),
            goals_total=len(self.template.goals), planning_time=self.planning_time,
            constraints_learned=list(self.learned), transcript=list(self.transcript),
            longest_motion_gap=round(self.longest_motion_gap, 4))
        commands.append(Finished(self.report))
