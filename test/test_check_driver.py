# SPDX-License-Identifier: Apache-2.0
"""dressing_check_driver against arm_sim and against the ros2_control bridge (issue 12)."""

import os
import pathlib
import subprocess
import sys

import pytest
from ros_harness import NodeProcess

pytestmark = pytest.mark.ros
ROOT = pathlib.Path(__file__).resolve().parents[1]


def check_driver(*arguments, timeout=180):
    """Run dressing_check_driver; return (exit code, output)."""
    completed = subprocess.run(
        [sys.executable, '-m', 'baxter_dressing.tools.check_driver', *arguments], cwd=ROOT,
        capture_output=True, text=True, timeout=timeout, env=dict(os.environ))
    return completed.returncode, completed.stdout + completed.stderr


def assert_all_passed(code, output, expected_checks=12, skipped=0):
    """Every check printed PASS (or the expected SKIPs) and the exit code is 0."""
    lines = [line for line in output.splitlines() if line[:4] in ('PASS', 'FAIL', 'SKIP')]
    assert len(lines) == expected_checks, output
    assert sum(line.startswith('SKIP') for line in lines) == skipped, output
    assert code == 0 and not any(line.startswith('FAIL') for line in lines), output


def test_arm_sim_and_skeleton_publisher_keep_the_contract(tmp_path):
    """The simulated arm and person pass every check (on the wall clock, as hardware)."""
    processes = [NodeProcess('arm_sim', {'publish_clock': False}, tmp_path),
                 NodeProcess('skeleton_publisher', {}, tmp_path)]
    try:
        code, output = check_driver()
        print(output)
        assert_all_passed(code, output)
    finally:
        for process in processes:
            process.stop()


def test_ros2_control_bridge_with_a_trajectory_controller_keeps_the_contract(tmp_path):
    """The bridge in front of a stand-in joint_trajectory_controller passes every check."""
    standin = subprocess.Popen([sys.executable, str(ROOT / 'test' / 'jtc_standin.py')],
                               cwd=ROOT, stdout=open(tmp_path / 'standin.log', 'w'),
                               stderr=subprocess.STDOUT, start_new_session=True)
    bridge = NodeProcess('ros2_control_bridge', {}, tmp_path)
    try:
        code, output = check_driver('--no-skeleton')
        print(output)
        assert_all_passed(code, output, skipped=1)
        assert 'no gripper_service configured' in output
    finally:
        bridge.stop()
        standin.terminate()
        standin.wait(timeout=10)
