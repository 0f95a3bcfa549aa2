# SPDX-License-Identifier: Apache-2.0
"""Every wait of the executive has a bound and a named reason (issue 11), without ROS."""

import pathlib

from baxter_dressing.core.executive import (
    AskUser, BodyParts, ExecutePlan, ExecutionAccepted, ExecutionFinished, Executive,
    ExecutiveConfig, Finished, GripperReleased, HaltArm, Motion, NodeAlive, OpenGripper,
    PlanGoal, PlanResult, Start, Tick, Verdict)
from baxter_dressing.core.records import VerdictRecord
from baxter_dressing.core.repositioning import FeasibleSet
from baxter_dressing.core.templates import load_template
from helpers import person_parts
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
HAT = load_template(ROOT / 'config/templates/hat.yaml')


class Clock:
    """Feeds an executive vision's streams at 20 Hz while time passes."""

    def __init__(self, executive, x=0.85, motion='stopped'):
        """Drive ``executive`` with a person whose hips are at x."""
        self.executive = executive
        self.now = 0.0
        self.parts = person_parts(x, 0.0)
        self.motion = motion
        self.vision_alive = True
        self.nodes = list(executive.config.supervised_nodes)
        self.log = []

    def send(self, event):
        """Handle one event; return (and log) its commands."""
        commands = self.executive.handle(event)
        self.log.extend(commands)
        return commands

    def advance(self, seconds, step=0.05):
        """Let ``seconds`` pass; return every command issued meanwhile."""
        commands = []
        end = self.now + seconds
        while self.now < end - 1e-9:
            self.now += step
            if self.vision_alive:
                commands += self.send(BodyParts(self.now, self.parts))
                commands += self.send(Motion(self.now, self.motion))
            for name in self.nodes:
                commands += self.send(NodeAlive(self.now, name))
            commands += self.send(Tick(self.now))
        return commands

    def start(self, feasible=None):
        """Start a hat episode; return the commands."""
        z = self.parts['head'].position[2]
        feasible = feasible or FeasibleSet('head', [(0.75, 0.0, z), (0.8, 0.0, z)], 0.05)
        self.send(BodyParts(self.now, self.parts))
        self.send(Motion(self.now, self.motion))
        for name in self.nodes:
            self.send(NodeAlive(self.now, name))
        return self.send(Start(self.now, 'u', HAT, feasible, [], 'e'))


def of(commands, kind):
    """Return the commands of one type."""
    return [command for command in commands if isinstance(command, kind)]


def report(commands):
    """Return the report of the Finished command in ``commands``."""
    (finished,) = of(commands, Finished)
    return finished.report


def executing(clock, duration=3.0):
    """Bring ``clock``'s episode to EXECUTING; return the plan token."""
    (plan,) = of(clock.start(), PlanGoal)
    assert of(clock.send(PlanResult(plan.token, True, duration=duration)), ExecutePlan)
    return plan.token


def test_planner_that_never_answers_ends_the_episode_naming_it():
    """No plan result within plan_timeout: asked again, then the episode names the planner."""
    clock = Clock(Executive(ExecutiveConfig(plan_timeout=2.0, plan_attempts=3)))
    assert of(clock.start(), PlanGoal)
    commands = clock.advance(2.2)
    assert len(of(commands, PlanGoal)) == 1  # asked again
    commands = clock.advance(5.0)
    result = report(commands)
    assert not result.success
    assert 'arm planner did not answer 3 plan requests' in result.reason
    assert 'arm_planner' in result.reason


def test_late_plan_result_is_ignored():
    """An answer to a plan that already timed out is stale and never executed."""
    clock = Clock(Executive(ExecutiveConfig(plan_timeout=1.0)))
    (first,) = of(clock.start(), PlanGoal)
    clock.advance(1.1)
    assert clock.send(PlanResult(first.token, True, duration=2.0)) == []


def test_driver_that_never_accepts_halts_and_names_the_driver():
    """No executing status within accept_timeout: halt; twice in a row ends the episode."""
    clock = Clock(Executive(ExecutiveConfig(accept_timeout=1.0, driver_attempts=2)))
    token = executing(clock)
    commands = clock.advance(1.1)
    assert any('did not accept the trajectory' in c.reason for c in of(commands, HaltArm))
    assert clock.executive.state == 'planning'  # replanned at once: the person is still
    (replan,) = of(commands, PlanGoal)
    assert replan.token != token
    clock.send(PlanResult(replan.token, True, duration=3.0))
    result = report(clock.advance(1.2))
    assert not result.success and 'the arm driver did not accept' in result.reason


def test_driver_that_never_finishes_halts_after_duration_plus_margin():
    """Accepted but never finished: halted at the trajectory's duration plus the margin."""
    clock = Clock(Executive(ExecutiveConfig(execution_margin=2.0, driver_attempts=1)))
    token = executing(clock, duration=3.0)
    clock.send(ExecutionAccepted(token))
    assert not of(clock.advance(4.9), HaltArm)
    commands = clock.advance(0.3)
    assert of(commands, HaltArm)
    result = report(commands)
    assert 'did not report the end of the trajectory within 5.0 s' in result.reason


def test_gripper_release_is_awaited_and_bounded():
    """The episode succeeds only once the gripper confirms; silence or refusal is named."""
    for answer, expected in ((GripperReleased(True), None),
                             (GripperReleased(False, 'the gripper is empty'),
                              'the gripper did not release the garment (the gripper is '
                              'empty)'),
                             (None, 'the gripper did not confirm the release within 5 s')):
        clock = Clock(Executive())
        token = executing(clock)
        clock.send(ExecutionAccepted(token))
        commands = clock.send(ExecutionFinished(token, True))
        assert of(commands, OpenGripper) and clock.executive.state == 'releasing'
        if answer is not None:
            commands = clock.send(answer)
        else:
            commands = clock.advance(5.2)
        result = report(commands)
        assert result.success is (expected is None)
        if expected:
            assert result.reason == expected


def test_silent_vision_verdict_is_unanswered_then_named():
    """No verdict by request_timeout + verdict_margin: asked again, then vision is named."""
    config = ExecutiveConfig(request_timeout=4.0, verdict_margin=1.0, max_unanswered=2)
    clock = Clock(Executive(config), x=1.5)
    z = clock.parts['head'].position[2]
    feasible = FeasibleSet('head', [(0.8, 0.0, z), (0.85, 0.0, z), (0.8, 0.05, z),
                                    (0.85, 0.05, z), (0.8, -0.05, z), (0.85, -0.05, z)], 0.05)
    (plan,) = of(clock.start(feasible), PlanGoal)
    (ask,) = of(clock.send(PlanResult(plan.token, False, 'no_ik')), AskUser)
    commands = clock.advance(5.1)
    (again,) = of(commands, AskUser)
    assert again.request.text.startswith('Let me ask again. Please move')
    assert again.request.text.count('Please') == 1
    result = report(clock.advance(5.1))
    assert not result.success and 'vision gave no verdict' in result.reason
    assert result.unanswered_requests == 2


def test_waiting_for_still_is_bounded_with_the_reason():
    """A person who never holds still, is never seen, or a silent vision: a named end."""
    for motion, alive, expected in (('moving', True, 'did not hold still for 3 s'),
                                    ('lost', True, 'not seen for 3 s'),
                                    ('stopped', False, 'no motion state from vision')):
        clock = Clock(Executive(ExecutiveConfig(still_timeout=3.0)), motion=motion)
        clock.start()
        clock.vision_alive = alive
        result = report(clock.advance(3.5))
        assert not result.success and expected in result.reason, result.reason


def test_stale_motion_stream_halts_the_arm():
    """Body parts still arrive but the motion stream stops: the arm halts."""
    clock = Clock(Executive(ExecutiveConfig(supervision_timeout=0.3)))
    token = executing(clock)
    clock.send(ExecutionAccepted(token))
    commands = []
    for _ in range(8):
        clock.now += 0.05
        commands += clock.send(BodyParts(clock.now, clock.parts))
        commands += clock.send(Tick(clock.now))
    (halt,) = of(commands, HaltArm)
    assert halt.reason == 'no motion state from vision for more than 0.3 s'


def test_a_supervised_node_going_silent_halts_the_arm_and_is_named():
    """The planner dies mid-motion: halt; still silent after still_timeout: named end."""
    config = ExecutiveConfig(supervised_nodes=('arm_planner', 'constraint_kb'),
                             still_timeout=3.0)
    clock = Clock(Executive(config))
    token = executing(clock)
    clock.send(ExecutionAccepted(token))
    clock.advance(0.5)
    clock.nodes.remove('arm_planner')
    commands = clock.advance(0.4)
    (halt,) = of(commands, HaltArm)
    assert halt.reason == 'arm_planner is not running (no heartbeat for more than 0.12 s)'
    assert not of(clock.advance(1.0), PlanGoal)  # no planning while it is silent
    result = report(clock.advance(3.0))
    assert 'arm_planner not running for 3 s' in result.reason


def test_a_supervised_node_back_in_time_resumes_the_episode():
    """The knowledge base restarts within the bound: the goal is planned again."""
    config = ExecutiveConfig(supervised_nodes=('constraint_kb',))
    clock = Clock(Executive(config))
    executing(clock)
    clock.nodes.clear()
    assert of(clock.advance(0.5), HaltArm)
    clock.nodes.append('constraint_kb')
    (replan,) = of(clock.advance(0.2), PlanGoal)
    assert replan.replan


def test_clock_jumping_back_ends_the_episode():
    """A restarted clock source: halt, and end the episode saying so."""
    clock = Clock(Executive())
    executing(clock)
    clock.advance(2.0)
    commands = clock.send(Tick(0.1))
    assert of(commands, HaltArm)
    assert 'the clock jumped back by 1.9 s' in report(commands).reason


def test_verdict_after_a_timeout_reask_matches_only_the_new_request():
    """A late verdict for an old request id is ignored."""
    clock = Clock(Executive(ExecutiveConfig(request_timeout=2.0, verdict_margin=0.5)), x=1.5)
    z = clock.parts['head'].position[2]
    (plan,) = of(clock.start(FeasibleSet('head', [(0.8, 0.0, z)], 0.05)), PlanGoal)
    (first,) = of(clock.send(PlanResult(plan.token, False, 'no_ik')), AskUser)
    clock.advance(2.6)
    late = VerdictRecord(first.request.id, 'complied', dict(clock.parts))
    assert clock.send(Verdict(clock.now, late)) == []


@pytest.mark.parametrize('changes', [
    {'plan_timeout': 0.0}, {'watchdog_timeout': -1.0}, {'max_requests': 0},
    {'selection_strategy': 'bogus'}, {'initial_confidence': 1.5}, {'position_tolerance': 'x'}])
def test_config_refuses_values_that_cannot_work(changes):
    """A configuration that cannot work is refused with the parameter's name."""
    with pytest.raises(ValueError, match=next(iter(changes))):
        ExecutiveConfig(**changes)


def test_a_refused_trajectory_is_retried_after_a_delay_not_at_once():
    """The arm refuses (supervision not yet up): replanned after retry_delay, not at once."""
    clock = Clock(Executive(ExecutiveConfig(retry_delay=0.5)))
    token = executing(clock)
    commands = clock.send(ExecutionFinished(token, False, 'no motion state from vision yet'))
    assert not of(commands, PlanGoal)
    assert not of(clock.advance(0.4), PlanGoal)
    (replan,) = of(clock.advance(0.2), PlanGoal)
    assert replan.replan
