# SPDX-License-Identifier: Apache-2.0
"""The turn-taking executive driven through whole episodes with fakes (Algorithms 1, 2)."""

from collections import deque
import math
import pathlib

from baxter_dressing.core.actions import Expectation, verify_expectation
from baxter_dressing.core.body import BODY_PARTS
from baxter_dressing.core.constraints import Constraint
from baxter_dressing.core.executive import (
    Abort, AskUser, BodyParts, ExecutePlan, ExecutionAccepted, ExecutionFinished, Executive,
    ExecutiveConfig, Finished, GripperPose, GripperReleased, HaltArm, JOINT_STATES_GRACE,
    MapResult, Motion, OpenGripper, PlanGoal, PlanResult, RequestMap, Say, SendEvidence, Start,
    Tick, Verdict)
from baxter_dressing.core.poses import PoseGoal
from baxter_dressing.core.records import VerdictRecord
from baxter_dressing.core.repositioning import FeasibleSet
from baxter_dressing.core.templates import load_template
from helpers import person_parts, person_points
import numpy as np
import pytest

HAT = load_template(pathlib.Path(__file__).resolve().parents[1] / 'config/templates/hat.yaml')
REACH_X = (0.60, 1.00)
REACH_Y = (-0.30, 0.30)


def head_reachable(head):
    """Return whether the fake planner reaches a head position (a box)."""
    return REACH_X[0] <= head[0] <= REACH_X[1] and REACH_Y[0] <= head[1] <= REACH_Y[1]


def feasible_set(z):
    """Return the fake reachability map: the reach box on a 5 cm grid at the head's height."""
    xs = np.arange(REACH_X[0], REACH_X[1] + 1e-9, 0.05)
    ys = np.arange(REACH_Y[0], REACH_Y[1] + 1e-9, 0.05)
    return FeasibleSet('head', [(x, y, z) for x in xs for y in ys], 0.05)


class FakeWorld:
    """A person with hidden limits on the hip position, a planner and an arm, all instant."""

    def __init__(self, x, y, min_x=None, min_y=None, responds=True, move_during_execution=0):
        """Place the person's hips at (x, y); min_x, min_y are their hidden limits."""
        self.x, self.y = x, y
        self.min_x, self.min_y = min_x, min_y
        self.responds = responds
        self.moves_left = move_during_execution
        self.now = 0.0
        self.log = []
        self.evidence = []

    def parts(self):
        """Return the person's body parts now."""
        return person_parts(self.x, self.y)

    def _obey(self, request):
        offset = request.displacement()
        if request.dimension == 'x':
            self.x += offset
            if self.min_x is not None:
                self.x = max(self.x, self.min_x)
        elif request.dimension == 'y':
            self.y += offset
            if self.min_y is not None:
                self.y = max(self.y, self.min_y)

    def run(self, executive, constraints=(), max_events=500):
        """Run one episode; return the report."""
        events = deque([BodyParts(0.0, self.parts()), Motion(0.0, 'stopped')])
        z = self.parts()['head'].position[2]
        events.append(Start(0.0, 'u', HAT, feasible_set(z), list(constraints), 'e'))
        for _ in range(max_events):
            if not events:
                self.now += 0.1
                # Vision's streams: body parts and the motion state, then time passes.
                events.extend([BodyParts(self.now, self.parts()), Motion(self.now, 'stopped'),
                               Tick(self.now)])
            for command in executive.handle(events.popleft()):
                self.log.append(command)
                if isinstance(command, Finished):
                    return command.report
                events.extend(self._respond(command))
        raise AssertionError('episode did not end')

    def _respond(self, command):
        if isinstance(command, PlanGoal):
            head = np.asarray(command.goal.pose.position) - (0.01, 0, 0.11)
            return [PlanResult(command.token, head_reachable(head), 'out of reach', 0.05)]
        if isinstance(command, ExecutePlan):
            self.now += 2.0
            if self.moves_left:
                self.moves_left -= 1
                return [ExecutionAccepted(command.token), Motion(self.now, 'moving'),
                        Motion(self.now + 1.0, 'stopped'),
                        ExecutionFinished(command.token, False, 'halted')]
            return [ExecutionAccepted(command.token), BodyParts(self.now, self.parts()),
                    ExecutionFinished(command.token, True)]
        if isinstance(command, OpenGripper):
            return [GripperReleased(True, 'released')]
        if isinstance(command, RequestMap):  # the box does not depend on the arms
            self.now += 1.0
            return [MapResult(self.now, command.token,
                              feasible_set(self.parts()['head'].position[2]))]
        if isinstance(command, AskUser):
            self.now += 5.0
            if not self.responds:
                record = VerdictRecord(command.request.id, 'timeout', detail='no response')
                return [Verdict(self.now, record)]
            self._obey(command.request.motion_request())
            actual = self.parts()
            expectations = [Expectation(e['body_part'], PoseGoal(e['pose'], e['tolerance']))
                            for e in command.expectation.expected]
            result = verify_expectation(expectations, actual)
            record = VerdictRecord(command.request.id,
                                   'complied' if result.complied else 'missed', actual,
                                   result.misses, self.now)
            return [BodyParts(self.now, actual), Verdict(self.now, record)]
        if isinstance(command, SendEvidence):
            self.evidence.extend(command.evidence)
        return []


def commands_of(log, kind):
    """Return the commands of one type from a log."""
    return [command for command in log if isinstance(command, kind)]


def test_case_a_starts_feasible_and_asks_nothing():
    """Case A: the person is in reach, the hat goes on with no request."""
    world = FakeWorld(0.85, 0.0)
    report = world.run(Executive())
    assert report.success and report.interactions == 0
    assert len(commands_of(world.log, OpenGripper)) == 1


def test_case_b_repositions_a_person_without_limits():
    """Case B: out of reach, asked to come closer, then dressed."""
    world = FakeWorld(1.5, 0.0)
    report = world.run(Executive())
    assert report.success and report.failed_requests == 0
    assert report.interactions == 1
    (request,) = [c.request for c in commands_of(world.log, AskUser)]
    assert request.action == 'forwards' and 'closer' in request.text


@pytest.mark.parametrize('seed', range(5))
def test_case_c_learns_head_x_and_finishes(seed):
    """
    Case C: the person cannot come closer than 0.8 m; the robot learns it and adapts.

    Uniform sampling (the paper's) picks poses the person cannot reach, as in Table 1.
    """
    world = FakeWorld(1.5, 0.0, min_x=0.8)
    executive = Executive(ExecutiveConfig(seed=seed, selection_strategy='uniform'))
    report = world.run(executive)
    assert report.success, report.transcript
    learned = {c.key: c for c in executive.constraints}
    if report.failed_requests:
        assert learned[('head', 'x', '>')].value == pytest.approx(0.8, abs=0.01)
        assert any(text.startswith('head.x >') for text in report.constraints_learned)
    assert world.x >= 0.8


def test_case_c_fails_a_request_for_some_seed():
    """Across seeds uniform sampling does ask for the impossible, and learns from it."""
    failed = [FakeWorld(1.5, 0.0, min_x=0.8).run(
        Executive(ExecutiveConfig(seed=seed, selection_strategy='uniform'))).failed_requests
        for seed in range(5)]
    assert max(failed) >= 1


@pytest.mark.parametrize('seed', range(5))
def test_case_d_two_limits(seed):
    """Case D: limits on x and y; every constraint learned is one the person has."""
    world = FakeWorld(1.5, 0.3, min_x=0.8, min_y=0.1)
    executive = Executive(ExecutiveConfig(seed=seed, selection_strategy='uniform'))
    report = world.run(executive)
    assert report.success, report.transcript
    for constraint in executive.constraints:
        assert constraint.key in {('head', 'x', '>'), ('head', 'y', '>'), ('torso', 'x', '>'),
                                  ('torso', 'y', '>'), ('left_arm', 'x', '>'),
                                  ('left_arm', 'y', '>'), ('right_arm', 'x', '>'),
                                  ('right_arm', 'y', '>')}


def test_nearest_strategy_asks_for_the_smallest_move():
    """The default strategy asks for the closest interior reachable pose: no failure."""
    world = FakeWorld(1.5, 0.0, min_x=0.8)
    report = world.run(Executive())
    assert report.success and report.failed_requests == 0 and report.interactions == 1


def test_known_constraints_avoid_failed_requests():
    """With the constraint already known, no request fails."""
    world = FakeWorld(1.5, 0.0, min_x=0.97)
    report = world.run(Executive(), constraints=[Constraint('head', 'x', '>', 0.97, 1, 0)])
    assert report.success and report.failed_requests == 0


def test_person_moving_during_execution_halts_and_replans():
    """Moving mid-motion halts the arm at once; once stopped the goal is replanned."""
    world = FakeWorld(0.85, 0.0, move_during_execution=1)
    report = world.run(Executive())
    assert report.success and report.pauses == 1 and report.replans == 1
    halt_index = next(i for i, c in enumerate(world.log) if isinstance(c, HaltArm))
    assert isinstance(world.log[halt_index - 1], ExecutePlan)
    assert len(commands_of(world.log, PlanGoal)) == 2


def test_never_executes_while_the_person_moves():
    """A plan that arrives while the person moves is not executed."""
    executive = Executive()
    parts = person_parts(0.85, 0.0)
    executive.handle(BodyParts(0.0, parts))
    executive.handle(Motion(0.0, 'stopped'))
    (plan,) = [c for c in executive.handle(Start(0.0, 'u', HAT, feasible_set(0.58)))
               if isinstance(c, PlanGoal)]
    assert any(isinstance(c, HaltArm) for c in executive.handle(Motion(0.1, 'moving')))
    assert executive.handle(PlanResult(plan.token, True)) == []
    executive.handle(BodyParts(0.2, parts))
    commands = executive.handle(Motion(0.2, 'stopped'))
    (replan,) = [c for c in commands if isinstance(c, PlanGoal)]
    assert replan.replan and replan.token != plan.token


def test_watchdog_halts_when_body_parts_stop_arriving():
    """No body parts for longer than watchdog_timeout while executing: halt."""
    executive = Executive(ExecutiveConfig(watchdog_timeout=0.5))
    executive.handle(BodyParts(0.0, person_parts(0.85, 0.0)))
    executive.handle(Motion(0.0, 'stopped'))
    (plan,) = [c for c in executive.handle(Start(0.0, 'u', HAT, feasible_set(0.58)))
               if isinstance(c, PlanGoal)]
    assert any(isinstance(c, ExecutePlan) for c in executive.handle(PlanResult(plan.token, True)))
    executive.handle(Motion(0.4, 'stopped'))  # vision's motion stream goes on
    assert executive.handle(Tick(0.4)) == []
    executive.handle(Motion(0.6, 'stopped'))
    commands = executive.handle(Tick(0.6))
    assert [c.reason for c in commands if isinstance(c, HaltArm)] == [
        'body parts stopped arriving']
    assert executive.state == 'waiting_for_still'


@pytest.mark.parametrize('reason', ['no_joint_states', 'joint_states_stale'])
def test_a_plan_refused_for_want_of_joint_states_is_the_driver_not_the_person(reason):
    """The person is not asked to move: planned again after a wait, then a named end."""
    executive = Executive(ExecutiveConfig(plan_attempts=3, retry_delay=0.5))
    executive.handle(BodyParts(0.0, person_parts(0.85, 0.0)))
    executive.handle(Motion(0.0, 'stopped'))
    (plan,) = commands_of(executive.handle(Start(0.0, 'u', HAT, feasible_set(0.58))), PlanGoal)
    now, spoken, ends = 0.0, [], []
    for attempt in range(20):
        commands = executive.handle(PlanResult(plan.token, False, reason))
        assert not commands_of(commands, AskUser), commands
        spoken += [c.text for c in commands_of(commands, Say)]
        ends += commands_of(commands, Finished)
        if ends:
            break
        assert executive.state == 'waiting_for_still'
        # Not planned again before the wait is over, then at once.
        assert not commands_of(executive.handle(Tick(now + 0.2)), PlanGoal)
        now += 0.6
        executive.handle(BodyParts(now, person_parts(0.85, 0.0)))
        executive.handle(Motion(now, 'stopped'))
        (plan,) = commands_of(executive.handle(Tick(now)), PlanGoal)
    # Retried for JOINT_STATES_GRACE (5 s) at least, not only plan_attempts (3) times.
    assert ends and now >= JOINT_STATES_GRACE and attempt == 9
    report = ends[0].report
    assert not report.success and report.interactions == 0
    assert 'from the arm driver, 10 times in a row' in report.reason
    assert '/robot/joint_states' in report.reason
    assert all('out of reach' not in text for text in spoken), spoken
    assert 'from the arm driver; trying again.' in spoken[0]


def test_a_plan_refused_for_joint_states_then_planned_goes_on():
    """Joint states back (a driver restarted): the count starts again, the hat goes on."""
    executive = Executive(ExecutiveConfig(plan_attempts=2))
    executive.handle(BodyParts(0.0, person_parts(0.85, 0.0)))
    executive.handle(Motion(0.0, 'stopped'))
    (plan,) = commands_of(executive.handle(Start(0.0, 'u', HAT, feasible_set(0.58))), PlanGoal)
    executive.handle(PlanResult(plan.token, False, 'joint_states_stale'))
    executive.handle(BodyParts(1.0, person_parts(0.85, 0.0)))
    executive.handle(Motion(1.0, 'stopped'))
    (plan,) = commands_of(executive.handle(Tick(1.0)), PlanGoal)
    assert commands_of(executive.handle(PlanResult(plan.token, True)), ExecutePlan)
    assert executive.joint_state_failures == 0


def test_unresponsive_person_ends_the_episode_with_a_reason():
    """Two unanswered requests end the episode cleanly, not in a hang."""
    world = FakeWorld(1.5, 0.0, responds=False)
    report = world.run(Executive(ExecutiveConfig(max_unanswered=2)))
    assert not report.success
    assert report.reason == 'the person did not respond to 2 requests'
    assert report.unanswered_requests == 2


def test_abort_halts_and_reports():
    """Abort halts the arm and ends the episode as failed."""
    executive = Executive()
    executive.handle(Start(0.0, 'u', HAT, feasible_set(0.58)))
    commands = executive.handle(Abort(1.0, 'operator'))
    assert isinstance(commands[0], HaltArm)
    assert commands[-1].report.reason == 'aborted: operator' and executive.done


def test_impossible_person_fails_with_a_reason():
    """A person who can come no closer than the reach gives a clear failure."""
    world = FakeWorld(1.5, 0.0, min_x=1.45)
    report = world.run(Executive(ExecutiveConfig(max_requests=6)))
    assert not report.success
    assert ('no known feasible pose' in report.reason or 'gave up' in report.reason)


class UnaskableNeighbourWorld(FakeWorld):
    """
    A planner that fails where the person is, and a map whose nearest pose asks nothing.

    The nearest known pose is a diagonal step whose every axis is within the expectation's
    tolerance (the population's person_004).
    """

    def run(self, executive, constraints=(), max_events=500):
        """Run with a two-pose map: the unaskable neighbour, and one 0.3 m closer."""
        head = np.asarray(self.parts()['head'].position)
        self.neighbour = tuple(head + (-0.05, 0.05, 0.02))
        self.reachable = tuple(head + (-0.30, 0.0, 0.0))
        original = feasible_set
        try:
            globals()['feasible_set'] = lambda z: FeasibleSet(
                'head', [self.neighbour, self.reachable], 0.05)
            return super().run(executive, constraints, max_events)
        finally:
            globals()['feasible_set'] = original

    def _respond(self, command):
        if isinstance(command, PlanGoal):
            head = np.asarray(command.goal.pose.position) - (0.01, 0, 0.11)
            near = np.linalg.norm(head[:2] - np.asarray(self.reachable[:2])) < 0.04
            return [PlanResult(command.token, bool(near), 'no_path', 0.05)]
        return super()._respond(command)


def test_a_pose_with_nothing_to_ask_is_set_aside_for_another():
    """A chosen pose whose every axis is within tolerance: choose again, do not give up."""
    world = UnaskableNeighbourWorld(1.2, 0.0)
    report = world.run(Executive())
    assert 'needs no move' not in report.reason
    assert report.success and report.interactions == 1, report.reason


BACKPACK = load_template(pathlib.Path(__file__).resolve().parents[1]
                         / 'config/templates/backpack.yaml')


def test_a_goal_at_the_hand_waits_for_the_hand_and_then_plans_at_it():
    """Parts without hands place no strap goal; the wait is bounded and names the hand."""
    executive = Executive(ExecutiveConfig(still_timeout=2.0))
    parts = person_parts(0.85, 0.0)
    executive.handle(BodyParts(0.0, parts))
    executive.handle(Motion(0.0, 'stopped'))
    start = executive.handle(Start(0.0, 'u', BACKPACK, feasible_set(0.58)))
    assert not [c for c in start if isinstance(c, PlanGoal)]
    assert executive.state == 'waiting_for_still'
    points = person_points(0.85, 0.0)
    executive.handle(BodyParts(0.5, points))
    executive.handle(Motion(0.5, 'stopped'))
    (plan,) = [c for c in executive.handle(Tick(0.5)) if isinstance(c, PlanGoal)]
    assert not plan.replan  # waiting for the hand is not a replan
    hand = np.asarray(points['right_hand'].position)
    assert np.allclose(plan.goal.pose.position, hand + (-0.18, 0.0, 0.19))
    # A person whose hand vision never sees: the wait ends and says why.
    executive = Executive(ExecutiveConfig(still_timeout=2.0))
    executive.handle(BodyParts(0.0, parts))
    executive.handle(Motion(0.0, 'stopped'))
    executive.handle(Start(0.0, 'u', BACKPACK, feasible_set(0.58)))
    finished = []
    for step in range(1, 40):
        now = step * 0.1
        executive.handle(BodyParts(now, parts))
        executive.handle(Motion(now, 'stopped'))
        finished += [c for c in executive.handle(Tick(now)) if isinstance(c, Finished)]
    (done,) = finished
    assert not done.report.success
    assert 'right hand, which vision does not see' in done.report.reason


class CutShortWorld(FakeWorld):
    """A person without limits whose first move stops short (a hesitation, a slip)."""

    def __init__(self, x, y, stop_at):
        """Place the hips at (x, y); the first x move ends at ``stop_at``."""
        super().__init__(x, y)
        self.stop_at = stop_at

    def _obey(self, request):
        if request.dimension == 'x' and self.stop_at is not None:
            self.x, self.stop_at = self.stop_at, None
            return
        super()._obey(request)


def test_a_move_cut_short_that_leaves_no_pose_is_tried_once_more_not_learned_for_good():
    """No pose fits what one stop taught: the person tries once more and is dressed."""
    world = CutShortWorld(1.5, 0.0, stop_at=1.42)
    report = world.run(Executive())
    assert report.success, report.reason
    assert report.interactions == 2
    asked = [c.request for c in commands_of(world.log, AskUser)]
    assert asked[1].wording == 'plain' and 'differently' in asked[1].text
    kinds = [e.kind for e in world.evidence]
    assert kinds[0] == 'shortfall' and 'passed' in kinds  # learned, then relaxed
    # A real limit stops the person again: confirmed, then the episode ends with the reason.
    world = FakeWorld(1.5, 0.0, min_x=1.42)
    report = world.run(Executive())
    assert not report.success and 'no known feasible pose' in report.reason
    assert report.interactions == 2
    assert [e.kind for e in world.evidence].count('shortfall') >= 2


class CutShortTwiceWorld(FakeWorld):
    """A person without limits whose first two x moves stop short, the second further on."""

    def __init__(self, x, y, stops):
        """Place the hips at (x, y); the first x moves end at ``stops``, in turn."""
        super().__init__(x, y)
        self.stops = list(stops)

    def _obey(self, request):
        if request.dimension == 'x' and self.stops:
            self.x = self.stops.pop(0)
            return
        super()._obey(request)


def test_a_retry_that_gets_further_but_stops_short_again_is_tried_once_more():
    """
    Tried once more, the person got 0.10 m further, still short: a limit it was not.

    Population person_017 (hat) stopped short twice, the second time 0.10 m past the
    first; that stop was "confirmed" and the episode failed. A stop past the limit taught
    before is as doubtful as the first: the person is asked once more, and dressed.
    """
    world = CutShortTwiceWorld(1.5, 0.0, stops=(1.42, 1.32))
    report = world.run(Executive())
    assert report.success, report.reason
    assert report.interactions == 3
    executive = Executive()
    # A real limit still ends it: the same stop twice is confirmed, not retried for ever.
    world = CutShortTwiceWorld(1.5, 0.0, stops=(1.42, 1.32, 1.32, 1.32, 1.32))
    report = world.run(executive)
    assert not report.success and 'no known feasible pose' in report.reason
    assert report.interactions == 3
    assert any('Moved past' in line for line in executive.transcript)


class ScriptedXMovesWorld(FakeWorld):
    """A person without limits whose first x moves follow a script, then obey."""

    def __init__(self, x, y, script):
        """
        Place the hips at (x, y); each x move takes the next entry of ``script``.

        ('stop', x) ends the move at x; ('wrong', d) goes d m the other way.
        """
        super().__init__(x, y)
        self.script = list(script)

    def _obey(self, request):
        if request.dimension == 'x' and self.script:
            kind, value = self.script.pop(0)
            if kind == 'stop':
                self.x = value
            else:
                self.x -= math.copysign(value, request.displacement())
            return
        super()._obey(request)


def test_a_retry_not_understood_does_not_spend_the_retry():
    """
    Asked once more after a stop short, the person goes the wrong way: asked once more again.

    Population person_029 (hat, compliance errors) stopped short, so a limit was learned
    that left no pose; asked once more, they went 0.11 m the wrong way, and the episode
    ended "no known feasible pose". A request not understood tried nothing.
    """
    world = ScriptedXMovesWorld(1.5, 0.0, script=(('stop', 1.42), ('wrong', 0.11)))
    executive = Executive()
    report = world.run(executive)
    assert report.success, (report.reason, executive.transcript)
    assert any('not understood' in line for line in executive.transcript)
    assert sum('asking once more' in line for line in executive.transcript) == 2
    # A real limit is still confirmed: the stop after the misunderstanding ends it.
    world = ScriptedXMovesWorld(1.5, 0.0, script=(('stop', 1.42), ('wrong', 0.11)) + (
        ('stop', 1.42),) * 6)
    report = world.run(Executive())
    assert not report.success and 'no known feasible pose' in report.reason


def start_backpack(x):
    """Start a backpack episode with the person's hips at (x, 0); return (executive, commands)."""
    executive = Executive()
    executive.handle(BodyParts(0.0, person_points(x, 0.0)))
    executive.handle(Motion(0.0, 'stopped'))
    commands = executive.handle(Start(0.0, 'u', BACKPACK, feasible_set(0.58)))
    return executive, commands + executive.handle(Tick(0.1))


def test_a_garment_of_several_steps_is_begun_only_where_every_step_can_be_reached():
    """Off the map, the backpack's first goal is not tried: the person is asked to move."""
    executive, commands = start_backpack(1.5)
    assert not [c for c in commands if isinstance(c, PlanGoal)]
    (ask,) = [c for c in commands if isinstance(c, AskUser)]
    assert ask.request.action == 'forwards'
    assert any('Not every step of the backpack' in line for line in executive.transcript)
    # On the map: planned at once, as the hat is wherever the person stands.
    _, commands = start_backpack(0.85)
    assert [c for c in commands if isinstance(c, PlanGoal)]


def test_a_step_done_the_wrong_way_places_the_strap_again_before_asking_again():
    """The arm went back, not through: the strap goal is reached anew at the hand, then asked."""
    executive, see, ask, points, now = backpack_step_asked()
    assert ask.request.wording == 'step'
    # The right arm went 0.17 m the other way (away from the robot, +x).
    moved = dict(points)
    moved['right_arm'] = points['right_arm'].translated((0.17, 0.0, 0.0))
    moved['right_hand'] = points['right_hand'].translated((0.25, 0.0, 0.0))
    actual = {name: pose for name, pose in moved.items() if name in BODY_PARTS}
    record = VerdictRecord(ask.request.id, 'missed', actual, {}, now[0])
    commands = executive.handle(Verdict(now[0], record))
    assert not [c for c in commands if isinstance(c, AskUser)]
    (replan,) = [c for c in see(moved) if isinstance(c, PlanGoal)]
    assert replan.goal.name == 'right_strap_at_hand'
    hand = np.asarray(moved['right_hand'].position)
    assert np.allclose(replan.goal.pose.position, hand + (-0.18, 0.0, 0.19))
    executive.handle(PlanResult(replan.token, True, duration=1.0))
    executive.handle(ExecutionAccepted(replan.token))
    commands = executive.handle(ExecutionFinished(replan.token, True))
    (again,) = [c for c in commands if isinstance(c, AskUser)]
    assert again.request.wording == 'plain'  # in other words: it was misunderstood
    assert 'right arm' in again.request.text


def backpack_step_asked(measured_tip=None):
    """
    Start the backpack on the map and reach its first goal; return (executive, see, ask...).

    ``measured_tip``: (dx, dy, dz) from the goal reached, where the driver then measures
    the gripper tip (robot/right_gripper/pose); None: a driver that does not publish it.
    """
    executive = Executive()
    points = person_points(0.85, 0.0)
    now = [0.0]

    def see(parts, dt=0.1, hidden=()):
        now[0] += dt
        return (executive.handle(BodyParts(now[0], parts, hidden))
                + executive.handle(Motion(now[0], 'stopped')) + executive.handle(Tick(now[0])))

    executive.handle(BodyParts(0.0, points))
    executive.handle(Motion(0.0, 'stopped'))
    commands = executive.handle(Start(0.0, 'u', BACKPACK, feasible_set(0.58))) + see(points)
    (plan,) = [c for c in commands if isinstance(c, PlanGoal)]
    executive.handle(PlanResult(plan.token, True, duration=1.0))
    executive.handle(ExecutionAccepted(plan.token))
    if measured_tip is not None:
        executive.handle(GripperPose(now[0], tuple(
            np.asarray(plan.goal.pose.position) + measured_tip)))
    commands = executive.handle(ExecutionFinished(plan.token, True))
    (ask,) = [c for c in commands if isinstance(c, AskUser)]
    return executive, see, ask, points, now


def swing_hand(executive, see, points, hand_offset, hidden=(), frames=6, hold=5):
    """
    Move the right arm and hand by ``hand_offset`` over ``frames`` frames; return the parts.

    Then ``hold`` frames where it stopped: vision's verdict waits for the person to be
    still, and the executive averages the hand over a few frames.
    """
    parts = dict(points)
    for step in range(1, frames + hold + 1):
        share = min(step / frames, 1.0)
        parts = dict(points)
        parts['right_hand'] = points['right_hand'].translated(tuple(
            share * np.asarray(hand_offset)))
        parts['right_arm'] = points['right_arm'].translated(tuple(
            share * np.asarray(hand_offset) / 2.0))
        see(parts, hidden=hidden)
    return parts


def complied(ask, parts, now):
    """Return vision's verdict that the step was done as asked."""
    actual = {name: pose for name, pose in parts.items() if name in BODY_PARTS}
    return Verdict(now[0], VerdictRecord(ask.request.id, 'complied', actual, {}, now[0]))


def test_a_hand_that_went_past_the_strap_is_not_a_step_done():
    """
    Vision says the arm moved as asked, but the hand never came near the loop: not done.

    The loop hangs 0.15 m under the gripper; the hand went 0.3 m aside as it came forwards
    and passed 0.17 m from the loop's centre. The strap is held again where the hand is
    now and the step asked again, in other words.
    """
    executive, see, ask, points, now = backpack_step_asked()
    parts = swing_hand(executive, see, points, (-0.20, 0.30, 0.0))
    commands = executive.handle(complied(ask, parts, now))
    assert not [c for c in commands if isinstance(c, (AskUser, PlanGoal))]
    assert any('right hand did not pass through' in line for line in executive.transcript)
    assert executive.counts['failed_requests'] == 1
    (replan,) = [c for c in see(parts) if isinstance(c, PlanGoal)]
    assert replan.goal.name == 'right_strap_at_hand'  # not on to the shoulder
    assert np.allclose(replan.goal.pose.position,
                       np.asarray(parts['right_hand'].position) + (-0.18, 0.0, 0.19))
    executive.handle(PlanResult(replan.token, True, duration=1.0))
    executive.handle(ExecutionAccepted(replan.token))
    (again,) = [c for c in executive.handle(ExecutionFinished(replan.token, True))
                if isinstance(c, AskUser)]
    assert again.request.wording == 'plain'


def test_a_hand_seen_through_the_strap_is_a_step_done():
    """The hand came within 0.14 m of the loop's centre: on to the shoulder."""
    executive, see, ask, points, now = backpack_step_asked()
    parts = swing_hand(executive, see, points, (-0.20, 0.0, 0.03))
    commands = executive.handle(complied(ask, parts, now))
    assert any('The person did as asked' in line for line in executive.transcript)
    commands += see(parts)
    (plan,) = [c for c in commands if isinstance(c, PlanGoal)]
    assert plan.goal.name == 'right_strap_at_shoulder'
    assert executive.counts['failed_requests'] == 0


def test_a_hand_the_camera_did_not_see_is_not_judged():
    """Hidden (held where last seen by vision) the whole step: done as vision says."""
    executive, see, ask, points, now = backpack_step_asked()
    parts = swing_hand(executive, see, points, (-0.20, 0.30, 0.0), hidden=('right_hand',))
    commands = executive.handle(complied(ask, parts, now)) + see(parts)
    (plan,) = [c for c in commands if isinstance(c, PlanGoal)]
    assert plan.goal.name == 'right_strap_at_shoulder'


def test_a_hand_through_the_strap_is_a_step_done_though_the_arm_stopped_short():
    """Cut short with the hand already in the loop: done, and no limit learned from it."""
    executive, see, ask, points, now = backpack_step_asked()
    parts = swing_hand(executive, see, points, (-0.17, 0.0, 0.03))
    actual = {name: pose for name, pose in parts.items() if name in BODY_PARTS}
    record = VerdictRecord(ask.request.id, 'missed', actual, {}, now[0])
    commands = executive.handle(Verdict(now[0], record)) + see(parts)
    assert any('The hand is through' in line for line in executive.transcript)
    (plan,) = [c for c in commands if isinstance(c, PlanGoal)]
    assert plan.goal.name == 'right_strap_at_shoulder'
    assert not [c for c in commands if isinstance(c, SendEvidence)]
    assert executive.counts['failed_requests'] == 0 and not executive.learned


def test_a_strap_that_cannot_follow_the_hand_is_asked_for_from_where_it_is():
    """
    The arm went the other way, out of the robot's reach: the step is asked again from there.

    Population person_000: the hand went 0.2 m back, the strap's new place had no IK, and
    moving the whole person kept the hand as far from the strap: 12 requests, then "gave
    up". The arm has not moved, so the step is asked again by what takes the arm back
    (0.10 m asked + 0.10 m the other way), in other words, with the strap where it was.
    """
    executive, see, ask, points, now = backpack_step_asked()
    back = swing_hand(executive, see, points, (0.20, 0.0, 0.0))
    actual = {name: pose for name, pose in back.items() if name in BODY_PARTS}
    record = VerdictRecord(ask.request.id, 'missed', actual, {}, now[0])
    commands = executive.handle(Verdict(now[0], record)) + see(back)
    (replan,) = [c for c in commands if isinstance(c, PlanGoal)]
    assert replan.goal.name == 'right_strap_at_hand'
    commands = executive.handle(PlanResult(replan.token, False, 'no_ik'))
    (again,) = [c for c in commands if isinstance(c, AskUser)]
    assert (again.request.action, again.request.body_part) == ('forwards', 'right_arm')
    assert again.request.amount == pytest.approx(0.20)
    assert again.request.wording == 'plain'
    # The hand comes back through the strap, which is still where it was: done.
    for step in range(1, 12):
        share = min(step / 6, 1.0)
        parts = dict(points)
        parts['right_hand'] = back['right_hand'].translated((-0.37 * share, 0.0, 0.03))
        parts['right_arm'] = back['right_arm'].translated((-0.19 * share, 0.0, 0.0))
        see(parts)
    commands = executive.handle(complied(again, parts, now)) + see(parts)
    (plan,) = [c for c in commands if isinstance(c, PlanGoal)]
    assert plan.goal.name == 'right_strap_at_shoulder'


def test_a_hand_beside_the_measured_loop_is_not_through():
    """
    Measured, the loop is where it is: a hand 0.10 m from its centre did not pass into it.

    Population person_069: the hand came within 0.14 m of the loop as placed by the goal,
    but not within the loop's 0.10 m, and the strap ended loose. With the gripper's pose
    measured the check is 0.09 m; without it, the goal's 0.04 m tolerance is added (0.13).
    """
    beside = (-0.18, 0.12, 0.04)  # the loop's centre is 0.18 m forwards and 0.04 m up
    executive, see, ask, points, now = backpack_step_asked(measured_tip=(0.0, 0.0, 0.0))
    parts = swing_hand(executive, see, points, beside)
    executive.handle(complied(ask, parts, now))
    assert any('did not pass through' in line and '0.090 m needed' in line
               for line in executive.transcript)
    executive, see, ask, points, now = backpack_step_asked()
    parts = swing_hand(executive, see, points, beside)
    executive.handle(complied(ask, parts, now))
    assert any('The person did as asked' in line for line in executive.transcript)


def test_the_loop_is_judged_where_the_gripper_is_measured():
    """The compliant arm stands 0.22 m aside of the goal it reached: the loop is there too."""
    aside = (0.0, 0.22, 0.0)
    executive, see, ask, points, now = backpack_step_asked(measured_tip=aside)
    parts = swing_hand(executive, see, points, np.add((-0.18, 0.0, 0.04), aside))
    commands = executive.handle(complied(ask, parts, now)) + see(parts)
    (plan,) = [c for c in commands if isinstance(c, PlanGoal)]
    assert plan.goal.name == 'right_strap_at_shoulder'
    # Judged at the goal instead (no pose from the driver), the same hand missed the loop.
    executive, see, ask, points, now = backpack_step_asked()
    parts = swing_hand(executive, see, points, np.add((-0.18, 0.0, 0.04), aside))
    executive.handle(complied(ask, parts, now))
    assert any('did not pass through' in line for line in executive.transcript)


def test_a_backpack_is_not_begun_after_a_move_cut_short_off_the_map():
    """
    Asked onto the map, the person stopped short: asked again, the strap not yet placed.

    Population person_098 stopped 0.09 m short, was given the strap there, and the
    shoulder could not be reached: they walked toward the robot with the strap on the arm.
    """
    executive, commands = start_backpack(1.5)
    (ask,) = [c for c in commands if isinstance(c, AskUser)]
    short = person_points(1.2, 0.0)  # asked to 1.0 or nearer; the map ends at x = 1.0
    actual = {name: pose for name, pose in short.items() if name in BODY_PARTS}
    record = VerdictRecord(ask.request.id, 'missed', actual, {}, 1.0)
    commands = executive.handle(Verdict(1.0, record))
    commands += executive.handle(BodyParts(1.1, short)) + executive.handle(Motion(1.1, 'stopped'))
    commands += executive.handle(Tick(1.2))
    assert not [c for c in commands if isinstance(c, PlanGoal)]
    (again,) = [c for c in commands if isinstance(c, AskUser)]
    assert again.request.action == 'forwards'  # once more, in other words (a move cut short?)
    assert sum('Not every step of the backpack' in line for line in executive.transcript) == 2


def test_a_person_with_a_strap_on_is_not_walked_into_the_gripper():
    """
    The shoulder is out of reach with the strap on: the nearest pose is not one toward it.

    The driver measures the gripper 0.13 m in front of the right arm; walking 0.10 m
    forwards (the nearest pose) would bring the arm within 0.03 m of it.
    """
    executive, see, ask, points, now = backpack_step_asked()
    parts = swing_hand(executive, see, points, (-0.20, 0.0, 0.03))
    commands = executive.handle(complied(ask, parts, now)) + see(parts)
    (plan,) = [c for c in commands if isinstance(c, PlanGoal)]
    tip = np.asarray(executive.parts['right_arm'].position) - (0.13, 0.0, 0.0)
    executive.handle(GripperPose(now[0], tuple(tip)))
    commands = executive.handle(PlanResult(plan.token, False, 'no_ik'))
    (reposition,) = [c for c in commands if isinstance(c, AskUser)]
    assert reposition.request.action != 'forwards'
    move = np.asarray(executive.target) - np.asarray(executive.parts['head'].position)
    for name, pose in executive.parts.items():
        assert np.linalg.norm(np.asarray(pose.position) + move - tip) >= 0.12
    # Without the measured gripper, the goal reached places it; forwards is then clear.
    executive, see, ask, points, now = backpack_step_asked()
    parts = swing_hand(executive, see, points, (-0.20, 0.0, 0.03))
    commands = executive.handle(complied(ask, parts, now)) + see(parts)
    (plan,) = [c for c in commands if isinstance(c, PlanGoal)]
    (reposition,) = [c for c in executive.handle(PlanResult(plan.token, False, 'no_ik'))
                     if isinstance(c, AskUser)]
    assert reposition.request.action == 'forwards'


def stopped_short(executive, see, ask, points, now, hand_offset=(-0.02, 0.0, 0.0)):
    """Move the step's arm hardly (an arm held straight out); vision says it stopped short."""
    parts = swing_hand(executive, see, points, hand_offset)
    actual = {name: pose for name, pose in parts.items() if name in BODY_PARTS}
    record = VerdictRecord(ask.request.id, 'missed', actual, {}, now[0])
    return parts, executive.handle(Verdict(now[0], record)) + see(parts)


def test_a_hand_that_cannot_come_further_gets_the_strap_brought_over_it():
    """
    Stopped short, the hand not through: the robot brings the loop round the hand itself.

    The gripper goes straight above the hand by the loop's drop (0.15 m); the hand then
    within 0.09 m of the loop's centre, the step is done and the shoulder goal is next.
    """
    executive, see, ask, points, now = backpack_step_asked(measured_tip=(0.0, 0.0, 0.0))
    parts, commands = stopped_short(executive, see, ask, points, now)
    assert any('bring the strap over the right hand' in line for line in executive.transcript)
    (plan,) = [c for c in commands if isinstance(c, PlanGoal)]
    hand = np.asarray(parts['right_hand'].position)
    assert np.allclose(plan.goal.pose.position, hand + (0.0, 0.0, 0.15))
    executive.handle(PlanResult(plan.token, True, duration=1.0))
    executive.handle(ExecutionAccepted(plan.token))
    executive.handle(GripperPose(now[0], tuple(hand + (0.01, 0.0, 0.15))))
    commands = executive.handle(ExecutionFinished(plan.token, True)) + see(parts)
    assert any('The strap is over the right hand' in line for line in executive.transcript)
    (plan,) = [c for c in commands if isinstance(c, PlanGoal)]
    assert plan.goal.name == 'right_strap_at_shoulder'
    assert not [c for c in commands if isinstance(c, AskUser)]


def test_a_strap_that_did_not_go_over_the_hand_is_asked_for_again():
    """The hand moved away while the loop came (0.2 m from it): the step is asked again."""
    executive, see, ask, points, now = backpack_step_asked(measured_tip=(0.0, 0.0, 0.0))
    parts, commands = stopped_short(executive, see, ask, points, now)
    (plan,) = [c for c in commands if isinstance(c, PlanGoal)]
    executive.handle(PlanResult(plan.token, True, duration=1.0))
    executive.handle(ExecutionAccepted(plan.token))
    goal = np.asarray(plan.goal.pose.position)
    executive.handle(GripperPose(now[0], tuple(goal + (0.0, 0.2, 0.0))))
    (again,) = [c for c in executive.handle(ExecutionFinished(plan.token, True))
                if isinstance(c, AskUser)]
    assert any('did not go over the right hand' in line for line in executive.transcript)
    assert again.request.wording == 'plain'
    # Stopped short once more: not brought again (once a goal), the step is asked again.
    parts, commands = stopped_short(executive, see, again, points, now)
    assert [c for c in commands if isinstance(c, AskUser)]
    assert sum('bring the strap over' in line for line in executive.transcript) == 1


def test_a_loop_that_cannot_be_brought_over_the_hand_is_asked_for_once_more():
    """No IK above the hand: the person is asked the step again, in other words."""
    executive, see, ask, points, now = backpack_step_asked()
    parts, commands = stopped_short(executive, see, ask, points, now)
    (plan,) = [c for c in commands if isinstance(c, PlanGoal)]
    (again,) = [c for c in executive.handle(PlanResult(plan.token, False, 'no_ik'))
                if isinstance(c, AskUser)]
    assert (again.request.action, again.request.body_part) == ('forwards', 'right_arm')
    assert again.request.wording == 'plain'


def arm_held_forward(points, forward=0.30):
    """Return the parts with the right arm held ``forward`` m towards the robot (-x), raised."""
    parts = dict(points)
    parts['right_hand'] = points['right_hand'].translated((-forward, 0.0, forward / 3.0))
    parts['right_arm'] = points['right_arm'].translated((-forward / 2.0, 0.0, forward / 6.0))
    return parts


def backpack_out_of_reach_after(parts, config=None):
    """
    Start the backpack on the map, then see ``parts`` and answer the first plan no_ik.

    Return (executive, commands of the answer, time now).
    """
    executive = Executive(config or ExecutiveConfig())
    points = person_points(0.85, 0.0)
    executive.handle(BodyParts(0.0, points))
    executive.handle(Motion(0.0, 'stopped'))
    commands = executive.handle(Start(0.0, 'u', BACKPACK, feasible_set(0.58)))
    (plan,) = [c for c in commands + executive.handle(Tick(0.1)) if isinstance(c, PlanGoal)]
    executive.handle(BodyParts(0.2, parts))
    executive.handle(Motion(0.2, 'stopped'))
    return executive, executive.handle(PlanResult(plan.token, False, 'no_ik', 0.05)), 0.2


def test_an_arm_moved_since_the_map_was_made_gets_a_new_map_before_a_new_pose():
    """
    A hand moved since the map was made: the map is asked again, and the next pose is of it.

    The strap goal at a hand held forward is out of reach at every place of a map made for
    the hand hanging (population person_016, person_095).
    """
    executive, commands, now = backpack_out_of_reach_after(
        arm_held_forward(person_points(0.85, 0.0)))
    (ask_map,) = commands_of(commands, RequestMap)
    assert not commands_of(commands, AskUser) and executive.state == 'planning'
    assert 'right hand' in ask_map.reason
    assert any('right hand is 0.32 m from where it was' in line
               for line in executive.transcript), executive.transcript
    # Nothing is planned or asked while the map is made, however long the person is still.
    for step in range(1, 20):
        waiting = executive.handle(Tick(now + 0.1 * step))
        assert not commands_of(waiting, PlanGoal) and not commands_of(waiting, AskUser)
        executive.handle(BodyParts(now + 0.1 * step, arm_held_forward(person_points(0.85))))
        executive.handle(Motion(now + 0.1 * step, 'stopped'))
    now += 2.0
    assert not executive.handle(MapResult(now, ask_map.token + 1, feasible_set(0.58)))  # stale
    new_map = FeasibleSet('head', [(0.70, 0.20, 0.58), (0.70, 0.25, 0.58)], 0.05)
    commands = executive.handle(MapResult(now, ask_map.token, new_map))
    (ask,) = commands_of(commands, AskUser)
    assert 'Mapped again: 2 places from which I can reach every step.' in executive.transcript
    assert tuple(np.round(executive.target[:2], 2)) in {(0.70, 0.20), (0.70, 0.25)}
    assert ask.request.action in ('forwards', 'left', 'right')


def test_no_new_map_when_the_person_is_shaped_as_the_map_was_made_for():
    """A goal out of reach with the arms as they were: a new pose of the same map, at once."""
    executive, commands, _ = backpack_out_of_reach_after(person_points(0.85, 0.0))
    assert not commands_of(commands, RequestMap)
    assert commands_of(commands, AskUser)
    # Within the tolerance (5 cm on each axis, as arm_planner's maps): the same.
    executive, commands, _ = backpack_out_of_reach_after(
        arm_held_forward(person_points(0.85, 0.0), forward=0.04))
    assert not commands_of(commands, RequestMap) and commands_of(commands, AskUser)


def test_a_new_map_that_does_not_come_leaves_the_old_one_in_use():
    """No map within map_timeout: a pose of the old map; late maps unused."""
    config = ExecutiveConfig(map_timeout=3.0)
    parts = arm_held_forward(person_points(0.85, 0.0))
    executive, commands, now = backpack_out_of_reach_after(parts, config)
    (ask_map,) = commands_of(commands, RequestMap)
    asked = []
    for step in range(1, 40):
        executive.handle(BodyParts(now + 0.1 * step, parts))
        executive.handle(Motion(now + 0.1 * step, 'stopped'))
        asked += commands_of(executive.handle(Tick(now + 0.1 * step)), AskUser)
    assert len(asked) == 1 and asked[0].request.body_part == 'torso'
    assert head_reachable(executive.target)  # a pose of the map it started with
    assert any('sent no new map within 3 s' in line for line in executive.transcript)
    assert not executive.handle(MapResult(now + 4.0, ask_map.token, feasible_set(0.58)))
    # An episode aborted while its map is made: the map that comes is not taken.
    executive, commands, now = backpack_out_of_reach_after(parts, config)
    (ask_map,) = commands_of(commands, RequestMap)
    executive.handle(Abort(now + 0.5, 'the operator stopped it'))
    said = list(executive.transcript)
    assert not executive.handle(MapResult(now + 1.0, ask_map.token, feasible_set(0.58)))
    assert executive.transcript == said and executive.state == 'failed'


def test_an_arm_in_the_way_of_every_approach_is_asked_back_where_it_was():
    """
    An empty map for the person as now seen: the arm that moved is asked back where it was.

    The arm held out blocks every approach; the old map is used once it is back.
    """
    points = person_points(0.85, 0.0)
    parts = arm_held_forward(points)
    executive, commands, now = backpack_out_of_reach_after(parts)
    (ask_map,) = commands_of(commands, RequestMap)
    commands = executive.handle(MapResult(now + 1.0, ask_map.token, FeasibleSet(
        'head', [], 0.05), 'no place on the map where the backpack goals can be reached'))
    assert any('No new map (no place on the map' in line for line in executive.transcript)
    (ask,) = commands_of(commands, AskUser)
    assert (ask.request.body_part, ask.request.action) == ('right_arm', 'backwards')
    assert ask.request.text == ('Your arm is in my way. Please move your right arm 0.15 m '
                                'back toward you.')
    # The arm comes back: the goal is planned where the person stands, on the old map.
    now += 5.0
    record = VerdictRecord(ask.request.id, 'complied', {
        name: pose for name, pose in points.items() if name in BODY_PARTS}, [], now)
    commands = executive.handle(Verdict(now, record)) + executive.handle(BodyParts(now, points))
    commands += executive.handle(Motion(now, 'stopped')) + executive.handle(Tick(now))
    (plan,) = commands_of(commands, PlanGoal)
    commands = executive.handle(PlanResult(plan.token, False, 'no_ik'))
    assert not commands_of(commands, RequestMap)
    (ask,) = commands_of(commands, AskUser)
    assert ask.request.body_part == 'torso' and head_reachable(executive.target)


def test_the_map_is_asked_again_at_most_max_map_requests_times():
    """A person who keeps changing their posture is not mapped again and again."""
    config = ExecutiveConfig(max_map_requests=1)
    executive, commands, now = backpack_out_of_reach_after(
        arm_held_forward(person_points(0.85, 0.0)), config)
    (ask_map,) = commands_of(commands, RequestMap)
    executive.handle(MapResult(now + 1.0, ask_map.token, feasible_set(0.58)))
    assert executive.state == 'requesting'
    # The arm moves again, further, and the next goal is out of reach: a pose, no map.
    executive.state = 'planning'
    executive._token += 1
    executive.handle(BodyParts(now + 2.0, arm_held_forward(person_points(0.85, 0.0), 0.6)))
    commands = executive.handle(PlanResult(executive._token, False, 'no_ik'))
    assert not commands_of(commands, RequestMap) and commands_of(commands, AskUser)


def test_a_map_being_made_is_waited_for_though_the_heartbeats_lapse():
    """
    arm_planner's heartbeat can lapse while it makes a map: nothing moves, nothing pauses.

    An empty map that comes after a pause all the same (the person moved meanwhile) has the
    arm asked back at the next goal out of reach, without asking for the same map again.
    """
    parts = arm_held_forward(person_points(0.85, 0.0))
    executive, commands, now = backpack_out_of_reach_after(parts)
    (ask_map,) = commands_of(commands, RequestMap)
    for step in range(1, 11):  # 1 s of no stream at all
        assert not executive.handle(Tick(now + 0.1 * step))
    assert executive.state == 'planning'
    # The person moves: a pause (the arm halted, though it does not move), then the map.
    commands = executive.handle(Motion(now + 1.1, 'moving'))
    assert commands_of(commands, HaltArm) and executive.state == 'waiting_for_still'
    assert not executive.handle(MapResult(now + 1.5, ask_map.token, FeasibleSet(
        'head', [], 0.05), 'no place on the map'))[1:]
    now += 2.0
    commands = executive.handle(BodyParts(now, parts)) + executive.handle(
        Motion(now, 'stopped')) + executive.handle(Tick(now))
    (plan,) = commands_of(commands, PlanGoal)
    commands = executive.handle(PlanResult(plan.token, False, 'no_ik'))
    assert not commands_of(commands, RequestMap)
    (ask,) = commands_of(commands, AskUser)
    assert (ask.request.body_part, ask.request.reason) == ('right_arm', 'Your arm is in my way.')


def empty_start(heading_angle, now=0.0):
    """Return an executive begun with no place on the map, the person turned so."""
    executive = Executive()
    parts = person_parts(1.3, 0.0, heading_angle=heading_angle)
    executive.handle(BodyParts(now, parts))
    executive.handle(Motion(now, 'stopped'))
    commands = executive.handle(Start(now, 'u', HAT, FeasibleSet('head', [], 0.05), [], 'e',
                                      'their body is in the way of every approach'))
    return executive, commands


@pytest.mark.parametrize('heading_degrees, action, amount', [
    (90.0, 'turn_left', 90.0), (-60.0, 'turn_right', 120.0), (10.0, 'turn_left', 170.0)])
def test_a_person_turned_away_with_no_place_on_the_map_is_asked_to_face_the_robot(
        heading_degrees, action, amount):
    """No place on the map and turned away: asked to turn and face the robot, first."""
    executive, commands = empty_start(math.radians(heading_degrees))
    (ask,) = commands_of(commands, AskUser)
    assert (ask.request.action, ask.request.amount) == (action, pytest.approx(amount, abs=1))
    assert ask.request.text.startswith('I can only reach you from the front. Please turn ')
    assert not commands_of(commands, Finished)


def test_the_turn_is_asked_once_the_person_is_still():
    """Begun while the person moves, the turn waits for them to be still, as any request."""
    executive = Executive()
    executive.handle(BodyParts(0.0, person_parts(1.3, 0.0, heading_angle=math.pi / 2)))
    executive.handle(Motion(0.0, 'moving'))
    commands = executive.handle(Start(0.0, 'u', HAT, FeasibleSet('head', [], 0.05), [], 'e',
                                      'an empty map'))
    assert not commands_of(commands, AskUser) and not commands_of(commands, Finished)
    executive.handle(BodyParts(0.5, person_parts(1.3, 0.0, heading_angle=math.pi / 2)))
    (ask,) = commands_of(executive.handle(Motion(0.5, 'stopped')), AskUser)
    assert ask.request.action == 'turn_left'


def test_a_person_facing_the_robot_with_no_place_on_the_map_ends_the_episode():
    """Facing the robot already, an empty map ends the episode at once, with its reason."""
    executive, commands = empty_start(math.pi - 0.3)
    (finished,) = commands_of(commands, Finished)
    assert not finished.report.success
    assert finished.report.reason == ('no reachability map: their body is in the way of '
                                      'every approach')
    assert not commands_of(commands, AskUser)


def test_a_person_who_turned_to_face_the_robot_is_mapped_again():
    """Backpack, side-on, no place on the map: asked to turn, then the map is asked again."""
    backpack = load_template(pathlib.Path(__file__).resolve().parents[1]
                             / 'config/templates/backpack.yaml')
    executive = Executive()
    # The hands come a frame after the body parts (with the joints), as in vision.
    executive.handle(BodyParts(0.0, person_parts(1.3, 0.0, heading_angle=math.pi / 2)))
    executive.handle(Motion(0.0, 'stopped'))
    commands = executive.handle(Start(0.0, 'u', backpack, FeasibleSet('torso', [], 0.05), [],
                                      'e', 'their body is in the way of every approach'))
    assert not commands_of(commands, AskUser)  # not before the hands are seen
    executive.handle(BodyParts(0.1, person_points(1.3, 0.0, heading_angle=math.pi / 2)))
    (ask,) = commands_of(executive.handle(Tick(0.1)), AskUser)
    assert ask.request.action == 'turn_left' and ask.request.amount == 90.0
    turned = person_points(1.3, 0.0, heading_angle=math.pi)
    record = VerdictRecord(ask.request.id, 'complied',
                           {name: pose for name, pose in turned.items() if name in BODY_PARTS},
                           {}, 5.0)
    commands = executive.handle(Verdict(5.0, record))
    commands += executive.handle(BodyParts(5.0, turned))
    commands += executive.handle(Motion(5.0, 'stopped'))
    commands += executive.handle(Tick(5.05))
    assert commands_of(commands, RequestMap), [getattr(c, 'text', c) for c in commands]
    assert not commands_of(commands, Finished)


def test_the_report_carries_the_longest_wait_for_vision_while_the_arm_could_move():
    """/user/motion gaps count while planning or moving only, not before the episode began."""
    executive = Executive(ExecutiveConfig(supervision_timeout=0.5, watchdog_timeout=5.0))
    executive.handle(BodyParts(0.0, person_parts(0.85, 0.0)))
    executive.handle(Motion(0.0, 'stopped'))
    executive.handle(Motion(2.0, 'stopped'))  # idle: a long gap that does not count
    (plan,) = commands_of(executive.handle(Start(2.0, 'u', HAT, feasible_set(0.58))), PlanGoal)
    executive.handle(Motion(2.05, 'stopped'))
    assert commands_of(executive.handle(PlanResult(plan.token, True, duration=1.0)),
                       ExecutePlan)
    executive.handle(Motion(2.20, 'stopped'))  # 0.15 s after the last one, while moving
    executive.handle(Motion(2.25, 'stopped'))
    commands = executive.handle(Abort(2.3, 'test'))
    (finished,) = commands_of(commands, Finished)
    assert finished.report.longest_motion_gap == pytest.approx(0.15)
