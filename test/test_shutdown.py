# SPDX-License-Identifier: Apache-2.0
"""Ctrl-C and SIGTERM end every node cleanly: exit 0, no traceback, also without a clock."""

import os
import signal
import subprocess
import time

import pytest
from ros_harness import NodeProcess

pytestmark = pytest.mark.ros
NODES = ('vision', 'constraint_kb', 'executive', 'arm_planner', 'skeleton_publisher',
         'arm_sim', 'ros2_control_bridge', 'caregiver_web', 'speech')


def parameters(name, tmp_path):
    """Return the parameters each node needs to start on its own."""
    extra = {'constraint_kb': {'database_path': str(tmp_path / 'kb.db')},
             'executive': {'outbox_path': str(tmp_path / 'outbox.json')},
             'arm_planner': {'reachability_cache': str(tmp_path / 'maps')},
             'caregiver_web': {'port': 0},
             'speech': {'output_directory': str(tmp_path / 'speech')}}.get(name, {})
    # Simulated time with nobody publishing /clock: its timers never fire, and the node
    # must still notice the signal.
    return {**extra, 'use_sim_time': name != 'arm_sim'}


@pytest.mark.parametrize('signals', [(signal.SIGINT,), (signal.SIGINT, signal.SIGINT),
                                     (signal.SIGTERM,), (signal.SIGINT,) * 8],
                         ids=['ctrl-c', 'twice', 'sigterm', 'burst'])
def test_every_node_stops_cleanly(tmp_path, signals, monkeypatch):
    """Each node, sent the signals once it runs, exits 0 within 3 s and prints no traceback."""
    monkeypatch.setenv('PYTHONFAULTHANDLER', '1')
    processes = {name: NodeProcess(name, parameters(name, tmp_path), tmp_path)
                 for name in NODES}
    try:
        time.sleep(6.0)  # every node up (arm_planner, the slowest, takes about 3 s)
        for process in processes.values():
            assert process.alive(), process.log()
        for number in signals:
            for process in processes.values():
                os.killpg(process.process.pid, number)
            time.sleep(0.05)
        for name, process in processes.items():
            try:
                code = process.process.wait(timeout=3.0)
            except subprocess.TimeoutExpired:
                # Where it hangs: faulthandler prints every thread's stack on SIGABRT.
                os.kill(process.process.pid, signal.SIGABRT)
                time.sleep(1.0)
                raise AssertionError((name, 'still running 3 s after the signals',
                                      process.log()[-6000:])) from None
            log = process.log()
            assert code == 0, (name, code, log[-2000:])
            assert 'Traceback' not in log, (name, log[-2000:])
    finally:
        for process in processes.values():
            process.stop()


@pytest.mark.parametrize('signals', [(signal.SIGINT, signal.SIGINT), (signal.SIGTERM,)],
                         ids=['twice', 'sigterm'])
def test_every_node_stops_cleanly_with_the_standard_executor(tmp_path, monkeypatch, signals):
    """
    BAXTER_DRESSING_EXECUTOR=single: the same clean stops as with the default EventsExecutor.

    (The EventsExecutor logs a KeyboardInterrupt raised in a callback and spins on, so every
    executor is spun in steps that look for the signal between them: nodes/common.py.)
    """
    monkeypatch.setenv('BAXTER_DRESSING_EXECUTOR', 'single')
    test_every_node_stops_cleanly(tmp_path, signals, monkeypatch)


def test_an_unknown_executor_ends_the_node_with_the_reason(tmp_path, monkeypatch):
    """BAXTER_DRESSING_EXECUTOR names no executor: exit code 2, and the log says why."""
    monkeypatch.setenv('BAXTER_DRESSING_EXECUTOR', 'fastest')
    process = NodeProcess('constraint_kb', parameters('constraint_kb', tmp_path), tmp_path)
    try:
        assert process.process.wait(timeout=30.0) == 2, process.log()
        assert "BAXTER_DRESSING_EXECUTOR must be events or single, got 'fastest'" in (
            process.log())
    finally:
        process.stop()


@pytest.mark.parametrize('name', ['constraint_kb', 'arm_sim', 'executive'])
def test_a_ctrl_c_while_the_node_starts_ends_it_cleanly(tmp_path, name):
    """
    Ctrl-C as soon as the node logs its first line, while it is still being built.

    A signal inside a constructor used to leave a half-built executor whose destructor
    printed 'Exception ignored ... AttributeError' (found by the docs' workspace test).
    """
    for attempt in range(3):
        process = NodeProcess(name, parameters(name, tmp_path), tmp_path)
        try:
            deadline = time.monotonic() + 30.0
            while time.monotonic() < deadline and '[INFO]' not in process.log():
                time.sleep(0.002)
            os.killpg(process.process.pid, signal.SIGINT)
            code = process.process.wait(timeout=10.0)
            log = process.log()
            assert code == 0, (attempt, code, log[-2000:])
            assert 'Traceback' not in log and 'Exception ignored' not in log, log[-2000:]
        finally:
            process.stop()


def test_only_the_first_signal_raises_once_the_node_runs(monkeypatch):
    """A second Ctrl-C while the first unwinds is counted, never raised outside run()'s guard."""
    from baxter_dressing.nodes import common
    for name in ('_signalled', '_starting', '_stopping'):
        monkeypatch.setattr(common, name, [])
    with pytest.raises(KeyboardInterrupt):
        common._interrupt(signal.SIGINT, None)
    common._interrupt(signal.SIGINT, None)
    common._interrupt(signal.SIGTERM, None)
    assert common._signalled == [signal.SIGINT, signal.SIGINT, signal.SIGTERM]


def test_during_start_up_the_first_signal_waits_and_a_second_stops(monkeypatch):
    """While the node is built the first signal waits for it to be whole; a second stops."""
    from baxter_dressing.nodes import common
    for name in ('_signalled', '_stopping'):
        monkeypatch.setattr(common, name, [])
    monkeypatch.setattr(common, '_starting', [True])
    common._interrupt(signal.SIGINT, None)
    with pytest.raises(KeyboardInterrupt):
        common._interrupt(signal.SIGINT, None)
    common._interrupt(signal.SIGINT, None)
