# SPDX-License-Identifier: Apache-2.0
"""Watching an expectation until the person next stops."""

from baxter_dressing.core.actions import expectations_for, MotionRequest
from baxter_dressing.core.records import ExpectationRecord
from baxter_dressing.core.verification import ExpectationWatcher
from helpers import person_parts


def record_for(request, parts, respond_within=5.0, timeout=30.0):
    """Return the expectation record of ``request`` from ``parts``."""
    expected = [{'body_part': e.body_part, 'pose': e.goal.pose, 'tolerance': e.goal.tolerance}
                for e in expectations_for(request, parts, 0.05, 0.3)]
    return ExpectationRecord('r1', expected, respond_within, timeout)


def test_complied_after_moving_then_stopping():
    """Moving, then stopped at the expected pose: complied."""
    start = person_parts(x=1.3)
    watcher = ExpectationWatcher(record_for(MotionRequest('forwards', 'torso', 0.3), start), 0.0)
    assert watcher.update(0.5, 'stopped', start) is None
    assert watcher.update(1.0, 'moving', person_parts(x=1.2)) is None
    verdict = watcher.update(3.0, 'stopped', person_parts(x=1.0))
    assert verdict.outcome == 'complied' and verdict.misses == {}
    assert watcher.update(3.1, 'stopped', person_parts(x=1.0)) is None


def test_missed_names_the_short_dimension():
    """Stopped short: missed, with the error per part and dimension."""
    start = person_parts(x=1.3)
    watcher = ExpectationWatcher(record_for(MotionRequest('forwards', 'torso', 0.3), start), 0.0)
    watcher.update(1.0, 'moving', person_parts(x=1.2))
    verdict = watcher.update(2.0, 'stopped', person_parts(x=1.15))
    assert verdict.outcome == 'missed'
    assert abs(verdict.misses['head']['x'] - 0.15) < 1e-6


def test_already_there_counts_as_complied():
    """A person already at the expected pose need not move."""
    start = person_parts(x=1.3)
    watcher = ExpectationWatcher(record_for(MotionRequest('forwards', 'torso', 0.3), start), 0.0)
    assert watcher.update(0.2, 'stopped', person_parts(x=1.0)).outcome == 'complied'


def test_no_response_and_no_stop_time_out():
    """Not moving within respond_within, or not stopping by timeout: timeout."""
    start = person_parts(x=1.3)
    request = MotionRequest('forwards', 'torso', 0.3)
    watcher = ExpectationWatcher(record_for(request, start), 0.0)
    assert watcher.check_time(4.9) is None
    assert watcher.check_time(5.1).outcome == 'timeout'
    restless = ExpectationWatcher(record_for(request, start), 0.0)
    restless.update(1.0, 'moving', start)
    assert restless.check_time(29.0) is None
    verdict = restless.check_time(31.0)
    assert verdict.outcome == 'timeout' and 'did not stop' in verdict.detail


def test_being_seen_again_after_lost_is_not_a_response():
    """Lost, then moving while re-acquired, then stopped: no verdict; real motion counts."""
    start = person_parts(x=1.3)
    watcher = ExpectationWatcher(record_for(MotionRequest('forwards', 'torso', 0.3), start), 0.0)
    assert watcher.update(0.5, 'lost', start) is None
    assert watcher.update(0.6, 'moving', start) is None
    assert watcher.update(1.2, 'stopped', start) is None
    assert watcher.update(2.0, 'moving', person_parts(x=1.2)) is None
    assert watcher.update(3.0, 'stopped', person_parts(x=1.0)).outcome == 'complied'


def test_a_motion_under_way_when_asked_is_not_a_response():
    """Moving when the request arrives, then stopped where they were: no verdict yet."""
    start = person_parts(x=1.3)
    record = record_for(MotionRequest('forwards', 'torso', 0.3), start)
    watcher = ExpectationWatcher(record, 0.0, 'moving')
    assert watcher.update(0.1, 'moving', start) is None
    assert watcher.update(0.6, 'stopped', start) is None  # not 'missed': they had not begun
    assert watcher.update(2.0, 'moving', person_parts(x=1.2)) is None
    assert watcher.update(3.0, 'stopped', person_parts(x=1.1)).outcome == 'missed'
    lost = ExpectationWatcher(record, 0.0, 'lost')
    assert lost.update(0.5, 'moving', start) is None
    assert lost.update(1.0, 'stopped', person_parts(x=1.0)).outcome == 'complied'


def test_frames_captured_before_the_request_are_ignored():
    """A late frame stamped before the watch began cannot show a response."""
    start = person_parts(x=1.3)
    watcher = ExpectationWatcher(record_for(MotionRequest('forwards', 'torso', 0.3), start), 5.0)
    assert watcher.update(4.9, 'moving', start) is None
    assert watcher.update(5.2, 'stopped', start) is None
    assert not watcher.seen_moving
    assert watcher.update(6.0, 'moving', person_parts(x=1.2)) is None
    assert watcher.update(7.0, 'stopped', person_parts(x=1.0)).outcome == 'complied'


def test_a_stir_where_the_person_stood_is_not_a_response():
    """Moving for a moment and stopped a centimetre away: no verdict; a real move counts."""
    start = person_parts(x=1.3)
    watcher = ExpectationWatcher(record_for(MotionRequest('forwards', 'torso', 0.3), start), 0.0)
    assert watcher.update(0.1, 'stopped', start) is None
    assert watcher.update(0.2, 'moving', person_parts(x=1.295)) is None
    assert watcher.update(0.7, 'stopped', person_parts(x=1.29)) is None  # not 'missed'
    assert watcher.check_time(4.9) is None
    assert watcher.update(2.0, 'moving', person_parts(x=1.2)) is None
    verdict = watcher.update(3.0, 'stopped', person_parts(x=1.15))
    assert verdict.outcome == 'missed' and abs(verdict.misses['head']['x'] - 0.15) < 1e-6
    # Nobody moved after the stir: no response, and nothing learned from it.
    idle = ExpectationWatcher(record_for(MotionRequest('forwards', 'torso', 0.3), start), 0.0)
    idle.update(0.1, 'stopped', start)
    idle.update(0.2, 'moving', person_parts(x=1.29))
    assert idle.update(0.7, 'stopped', person_parts(x=1.29)) is None
    assert idle.check_time(5.1).outcome == 'timeout'
