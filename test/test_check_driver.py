# SPDX-License-Identifier: Apache-2.0
"""dressing_check_driver against arm_sim and against the ros2_control bridge (issue 12)."""

import argparse
import math
import os
import pathlib
import subprocess
import sys

from baxter_dressing.robot_model import NEUTRAL_POSITIONS, tip_position
from baxter_dressing.tools.check_driver import check_skeleton, MAX_TIP_SPEED, peak_tip_speed
from geometry_msgs.msg import Pose, PoseArray
import numpy as np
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


class FakeChecker:
    """What check_skeleton reads of the checker: its options and the frames it heard."""

    def __init__(self, frames):
        """Keep ``frames``: (arrival, PoseArray), 30 Hz."""
        self.args = argparse.Namespace(no_skeleton=False, kinect_frame='kinect')
        self.skeletons = frames

    def spin_until(self, predicate, timeout):
        """Nothing more will arrive."""
        return predicate()


def frames(nan_joints=(), bad=None, gap_after=None, gap=0.0):
    """
    Return 40 frames at 30 Hz; ``nan_joints`` untracked (all NaN); ``bad`` one NaN x.

    After frame ``gap_after`` the stamps (and arrivals) jump by ``gap`` more seconds.
    """
    result = []
    for index in range(40):
        stamp = 10.0 + index / 30.0 + (gap if gap_after is not None and index > gap_after
                                       else 0.0)
        message = PoseArray()
        message.header.frame_id = 'kinect'
        message.header.stamp.sec = int(stamp)
        message.header.stamp.nanosec = int((stamp - int(stamp)) * 1e9)
        for joint in range(15):
            pose = Pose()
            pose.position.x, pose.position.y, pose.position.z = 2.0, 0.01 * joint, 0.5
            if joint in nan_joints:
                pose.position.x = pose.position.y = pose.position.z = math.nan
            if joint == bad:
                pose.position.x = math.nan
            message.poses.append(pose)
        result.append((stamp, message))
    return result


def test_an_untracked_joint_keeps_the_contract_and_a_lone_nan_does_not():
    """All three NaN is a joint not seen (the contract); one NaN coordinate is malformed."""
    ok, detail = check_skeleton(FakeChecker(frames(nan_joints=(0, 1))))
    assert ok, detail
    ok, detail = check_skeleton(FakeChecker(frames(bad=4)))
    assert not ok and 'non-finite' in detail
    ok, detail = check_skeleton(FakeChecker(frames(nan_joints=range(15))))
    assert not ok and 'untracked' in detail


def test_a_gap_longer_than_vision_s_lost_timeout_fails_the_skeleton_check():
    """A source whose stamps leave a 0.2 s gap fails: vision would count the person lost."""
    ok, detail = check_skeleton(FakeChecker(frames()))
    assert ok and 'longest gap 33 ms' in detail, detail
    ok, detail = check_skeleton(FakeChecker(frames(gap_after=20, gap=0.17)))
    assert not ok and 'a gap of 0.20 s between stamps' in detail, detail


def test_a_skeleton_source_alone_is_checked_with_no_arm(tmp_path):
    """--no-arm: the simulated person alone passes the skeleton check; nothing else runs."""
    source = NodeProcess('skeleton_publisher', {}, tmp_path)
    try:
        code, output = check_driver('--no-arm', timeout=60)
        assert_all_passed(code, output, expected_checks=1)
        assert '1 of 1 checks passed' in output, output
    finally:
        source.stop()
    code, output = check_driver('--no-arm', '--no-skeleton', timeout=60)
    assert code == 2 and 'leave nothing to check' in output


def test_hardware_needs_the_real_person_s_user_id(tmp_path):
    """--hardware without --user-id stops before starting anything, saying why."""
    completed = subprocess.run(
        [sys.executable, '-m', 'baxter_dressing.tools.episode', '--hardware', '--output',
         str(tmp_path / 'out')], capture_output=True, text=True, timeout=60)
    assert completed.returncode == 2 and 'needs --user-id' in completed.stderr


def test_the_gripper_speed_is_measured_over_50_ms_not_between_two_noisy_samples():
    """1 mrad of encoder noise at 100 Hz passes at 0.2 m/s; 0.4 m/s fails however sampled."""
    def samples(tip_speed, noise, rate=100.0, seconds=1.0, seed=0):
        rng = np.random.default_rng(seed)
        start = np.array(NEUTRAL_POSITIONS, dtype=float)
        lever = np.linalg.norm(np.subtract(
            tip_position(start + [1e-4, 0, 0, 0, 0, 0, 0]), tip_position(start))) / 1e-4
        rate_s0 = tip_speed / lever  # rad/s of right_s0 that moves the tip at tip_speed
        times = np.arange(0.0, seconds, 1.0 / rate)
        return [(t, start + [rate_s0 * t, 0, 0, 0, 0, 0, 0]
                 + noise * rng.standard_normal(7)) for t in times]

    noisy = samples(0.20, 0.001)
    pairwise = max(math.dist(tip_position(q1), tip_position(q0)) / (t1 - t0)
                   for (t0, q0), (t1, q1) in zip(noisy, noisy[1:]))
    assert pairwise > MAX_TIP_SPEED * 1.1  # two samples apart, the noise alone fails it
    assert peak_tip_speed(noisy) <= MAX_TIP_SPEED * 1.1
    assert peak_tip_speed(samples(0.20, 0.0)) == pytest.approx(0.20, rel=0.05)
    assert peak_tip_speed(samples(0.40, 0.001)) > MAX_TIP_SPEED * 1.1
    assert peak_tip_speed(samples(0.40, 0.0, rate=20.0)) == pytest.approx(0.40, rel=0.05)
    assert peak_tip_speed(samples(0.40, 0.0)[:3]) == 0.0  # less than 50 ms: nothing to say
