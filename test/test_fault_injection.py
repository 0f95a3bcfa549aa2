# SPDX-License-Identifier: Apache-2.0
"""
Fault injection: each node killed with SIGKILL while the arm moves (issue 11).

The gripper's travel after the kill is measured on /robot/right_gripper/pose. Every node
the arm's motion depends on going silent halts the arm within the supervision bound
(0.2 s; at most 0.25 m/s at the gripper: 50 mm). The killed node is then restarted and the
episode either resumes and dresses the person or ends with a reason naming what happened.
"""

import json
import os
import signal
import time

from baxter_dressing.core.records import decode, EpisodeReportRecord, schema_of
from baxter_dressing.storage.constraint_store import ConstraintStore
import numpy as np
import pytest
from system_harness import latched_from_a_new_process, System

pytestmark = pytest.mark.ros
MAX_TRAVEL_AFTER_KILL = 0.050  # m


@pytest.fixture(scope='module')
def maps(tmp_path_factory):
    """One reachability cache for the module."""
    return tmp_path_factory.mktemp('reachability')


def start_moving(system):
    """Start a case-A episode and return once the gripper has moved 3 cm."""
    client = system.client
    response = client.call('executive/start', timeout=60)
    assert response is not None and response.success, system.logs()
    assert client.spin_until(lambda: 'executing' in client.states, 120), system.logs()
    assert client.spin_until(lambda: len(client.tips) > 1, 10)
    start = client.tips[-1][1]
    assert client.spin_until(
        lambda: np.linalg.norm(client.tips[-1][1] - start) > 0.03, 20), system.logs()
    assert client.states[-1] == 'executing' and not client.reports, (
        'the episode moved on before the fault could be injected', client.states)


def stored_report(database, user_id, timeout):
    """Return the newest episode report the knowledge base stored for the user, or None."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with ConstraintStore(database, read_only=True) as store:
            reports = store.episode_reports(user_id)
        if reports:  # stored as the fields of the record, without its schema
            fields = json.loads(reports[-1])
            return json.dumps({'schema': schema_of(EpisodeReportRecord), **fields})
        time.sleep(0.5)
    return None


# node killed -> what the episode must do once it is back: resume and succeed, or end with
# a reason containing this text
OUTCOMES = {
    'vision': None,
    'skeleton_publisher': None,
    'arm_planner': None,
    'constraint_kb': None,
    'executive': 'interrupted: the executive stopped during the episode',
    'arm_sim': 'the clock jumped back',
}


@pytest.mark.parametrize('victim', list(OUTCOMES))
def test_kill_while_the_arm_moves(tmp_path, maps, victim):
    """SIGKILL of one node mid-motion: the arm stops within 50 mm; the episode ends named."""
    system = System(tmp_path, maps, start='0.9,0.0', limits='none', real_time_factor=1.0)
    try:
        client = system.client
        start_moving(system)
        killed_at = client.now()
        system.kill(victim)
        client.spin_for(3.0)
        travel = client.travel_since(killed_at)
        assert travel <= MAX_TRAVEL_AFTER_KILL, (travel, system.logs())
        system.start(victim)
        if victim == 'executive':
            # The report comes from the restarted node: read as a new process sees it.
            text = latched_from_a_new_process('dressing/episode', 60)
            if text is None:
                # Fast DDS 2.14 after a SIGKILL (safety.md): in the whole suite a reader
                # started after the restart can miss the report that the knowledge base
                # received and stored, so it is read where the knowledge base keeps it.
                text = stored_report(tmp_path / 'constraints.db', 'standing_162', 90)
            assert text is not None, system.logs()
            report = decode(text, EpisodeReportRecord)
        else:
            assert client.spin_until(lambda: client.reports, 150), system.logs()
            report = client.reports[-1]
        expected = OUTCOMES[victim]
        if expected is None:
            assert report.success, (report.reason, report.transcript)
            assert report.hat_on_head is True
        elif victim == 'arm_sim' and report.success:
            # The restarted clock source was discovered late: the episode carried on, safely
            # (see test_clock_source_restart_then_a_new_episode_succeeds).
            assert report.hat_on_head is True, report
        else:
            assert not report.success and expected in report.reason, report
        print(f'{victim}: {travel * 1000:.1f} mm after the kill; {report.reason}')
    finally:
        system.close()


def test_clock_source_restart_then_a_new_episode_succeeds(tmp_path, maps):
    """
    After arm_sim restarts (the clock starts again at 0), vision and the rest recover.

    The episode under way either ends because the executive saw the clock go back, or, when
    discovery of the new /clock publisher took so long that the clock was already near where
    it stopped (seen under load in CI), carries on and dresses the person: both are safe.
    What must not happen is a node stuck on the old time, so a second episode must succeed.
    """
    system = System(tmp_path, maps, start='0.9,0.0', limits='none', real_time_factor=1.0)
    try:
        client = system.client
        assert client.call('executive/start', timeout=60).success
        assert client.spin_until(lambda: 'executing' in client.states, 120), system.logs()
        system.kill('arm_sim')  # at once: what is tested is the recovery, not the travel
        client.spin_for(1.0)
        system.start('arm_sim')
        assert client.spin_until(lambda: client.reports, 120), system.logs()
        first = client.reports[-1]
        assert 'clock jumped back' in first.reason or first.success, (first, system.logs())
        client.reports.clear()
        if first.success:
            assert client.call('arm_sim/reset_garment', timeout=30).success
        second = start_an_episode(system)
        if not second.success and 'did not accept the trajectory' in second.reason:
            # Fast DDS 2.14's shared memory after a SIGKILL (safety.md): the executive's
            # trajectories no longer reach the restarted arm_sim, and the episode ended named,
            # the arm still. The remedy the docs give: restart the executive too, cleanly.
            system.stop('executive')
            system.start('executive')
            second = start_an_episode(system)
        assert second.success, second
    finally:
        system.close()


def start_an_episode(system):
    """Start an episode once the executive takes it (it hears of a new hat) and report it."""
    client = system.client
    client.reports.clear()
    deadline = time.monotonic() + 10.0
    response = client.call('executive/start', timeout=60)
    while (response is not None and not response.success and time.monotonic() < deadline
           and ('holds no' in response.message or 'busy' in response.message)):
        client.spin_for(0.5)
        response = client.call('executive/start', timeout=60)
    assert response is not None and response.success, response
    assert client.spin_until(lambda: client.reports, 150), system.logs()
    return client.reports[-1]


def test_knowledge_base_down_for_30_s_loses_nothing_learned(tmp_path, maps):
    """constraint_kb killed during a request for 30 s: what the episode learned is stored."""
    system = System(tmp_path, maps, limits='head.x > 1.25', user_id='blocked')
    try:
        client = system.client
        response = client.call('executive/start', timeout=60)
        assert response is not None and response.success, system.logs()
        assert client.spin_until(lambda: 'requesting' in client.states, 120), system.logs()
        system.kill('constraint_kb')
        client.spin_for(30.0)
        system.start('constraint_kb')
        assert client.spin_until(lambda: client.reports, 150), system.logs()
        report = client.reports[-1]
        assert report.constraints_learned, report.transcript
        outbox = tmp_path / 'constraints.db.outbox.json'
        assert client.spin_until(lambda: '"pending": {}' in outbox.read_text(), 60), (
            outbox.read_text(), system.log('constraint_kb'))
        with ConstraintStore(tmp_path / 'constraints.db', read_only=True) as store:
            stored = {c.describe() for c in store.constraints('blocked')}
            history = [e['episode_id'] for e in store.episodes('blocked')]

        def keys(texts):  # 'head.x > 1.250 m' -> 'head.x >'
            return {' '.join(text.split()[:2]) for text in texts}
        assert keys(report.constraints_learned) <= keys(stored), (report, stored)
        assert 'head.x >' in keys(stored), stored
        assert report.episode_id in history
    finally:
        system.close()


def test_ctrl_c_of_the_executive_halts_the_arm_and_exits_cleanly(tmp_path, maps):
    """SIGINT mid-motion: the executive halts the arm itself, reports, and exits 0."""
    system = System(tmp_path, maps, start='0.9,0.0', limits='none', real_time_factor=1.0)
    try:
        client = system.client
        start_moving(system)
        stopped_at = client.now()
        process, _ = system.processes['executive']
        os.killpg(process.pid, signal.SIGINT)
        assert process.wait(timeout=10) == 0
        client.spin_for(2.0)
        assert client.travel_since(stopped_at) <= MAX_TRAVEL_AFTER_KILL
        log = system.log('executive')
        assert 'Traceback' not in log and 'halt: the executive is shutting down' in log
        assert client.spin_until(lambda: client.reports, 10)
        assert client.reports[-1].reason == 'aborted: the executive was shut down'
    finally:
        system.close()


def test_start_refuses_without_a_garment_in_the_gripper(tmp_path, maps):
    """After the hat went on, a second start is refused until a new hat is in the gripper."""
    system = System(tmp_path, maps, start='0.9,0.0', limits='none')
    try:
        client = system.client
        assert client.call('executive/start', timeout=60).success
        assert client.spin_until(lambda: client.reports, 150), system.logs()
        assert client.reports[-1].success
        refused = client.call('executive/start', timeout=10)
        assert not refused.success and 'holds no hat' in refused.message, refused.message
        assert 'reset_garment' in refused.message
        assert client.call('arm_sim/reset_garment', timeout=10).success
        client.spin_for(1.0)
        assert client.call('executive/start', timeout=10).success
        aborted = client.call('executive/abort', timeout=10)
        assert aborted.success
        nothing = client.call('executive/abort', timeout=10)
        assert not nothing.success and 'no episode is running' in nothing.message
    finally:
        system.close()
