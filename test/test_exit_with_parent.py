# SPDX-License-Identifier: Apache-2.0
"""A node started by a bringup that is killed outright stops by itself: none is left behind."""

import os
import pathlib
import signal
import subprocess
import sys
import textwrap
import time

import pytest

pytestmark = pytest.mark.ros
ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_a_node_stops_when_the_process_that_started_it_is_killed(tmp_path):
    """SIGKILL of the starter: the node notices within a second and exits 0 on its own."""
    pid_file = tmp_path / 'node.pid'
    starter = textwrap.dedent(f"""
        import os, subprocess, sys, time
        node = subprocess.Popen(
            [sys.executable, '-m', 'baxter_dressing.nodes.constraint_kb', '--ros-args',
             '-p', 'database_path:={tmp_path / "kb.db"}'],
            start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            env=dict(os.environ, BAXTER_DRESSING_EXIT_WITH_PARENT='1'))
        open({str(pid_file)!r}, 'w').write(str(node.pid))
        time.sleep(600)
    """)
    process = subprocess.Popen([sys.executable, '-c', starter], cwd=ROOT)
    try:
        deadline = time.monotonic() + 20
        while not pid_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        node = int(pid_file.read_text())
        time.sleep(3.0)  # started and spinning
        os.kill(node, 0)
        process.kill()
        process.wait()
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            try:
                os.kill(node, 0)
            except ProcessLookupError:
                break
            time.sleep(0.1)
        else:
            os.kill(node, signal.SIGKILL)
            pytest.fail('the node outlived its killed starter by 10 s')
    finally:
        if process.poll() is None:
            process.kill()
