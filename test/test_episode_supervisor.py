# SPDX-License-Identifier: Apache-2.0
"""dressing_episode restarts a node that crashes and ends on one that cannot start."""

import io

from baxter_dressing.bringup_description import NodeSpec
from baxter_dressing.tools import episode


class FakeProcess:
    """A process that has exited with ``code`` (None: still running)."""

    def __init__(self, code=None):
        """Exit with ``code``."""
        self.code = code

    def poll(self):
        """Return the exit code."""
        return self.code


def test_a_crashed_node_is_restarted_then_given_up(tmp_path, monkeypatch):
    """SIGKILL (-9): started again up to RESTARTS times, then the episode ends naming it."""
    started = []

    def fake_start(nodes, overrides, log_dir, env, sim_time=True):
        started.append(nodes[0].name)
        return {nodes[0].name: (FakeProcess(-9), io.StringIO())}
    monkeypatch.setattr(episode, 'start_nodes', fake_start)
    nodes = [NodeSpec('vision', ()), NodeSpec('executive', ())]
    processes = {'vision': (FakeProcess(-9), io.StringIO()),
                 'executive': (FakeProcess(), io.StringIO())}
    said = []
    supervisor = episode.Supervisor(nodes, {}, tmp_path, {}, True, processes)
    for _ in range(episode.RESTARTS):
        supervisor.check(said.append)
        assert not supervisor.fatal
    assert started == ['vision'] * episode.RESTARTS
    assert said[0] == 'dressing_episode: vision exited with code -9; starting it again (1/3)'
    supervisor.check(said.append)
    assert 'vision exited with code -9 after 3 restarts' in supervisor.fatal
    assert 'executive' in processes


def test_a_node_that_cannot_start_is_not_restarted(tmp_path):
    """Exit code 2 is a start-up error (a bad parameter, an unusable file): no restart."""
    processes = {'constraint_kb': (FakeProcess(2), io.StringIO())}
    supervisor = episode.Supervisor([NodeSpec('constraint_kb', ())], {}, tmp_path, {}, True,
                                    processes)
    supervisor.check()
    assert supervisor.fatal.startswith('constraint_kb exited with code 2; see ')
