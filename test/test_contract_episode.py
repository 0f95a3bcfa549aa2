# SPDX-License-Identifier: Apache-2.0
"""
A whole episode with a skeleton source and an arm driver written from the contract alone.

test/contract_driver.py and test/contract_skeleton.py were written by someone who read only
docs/driver_contract.md and the README: best-effort sensor publishers, trajectory ids as
decimal seconds, their own kinematics. With them in place of skeleton_publisher and
arm_sim, and every other node on the wall clock as on real hardware, the person is dressed
(issue 12). Both also pass dressing_check_driver.
"""

import json
import os
import pathlib
import subprocess
import sys

import pytest

pytestmark = pytest.mark.ros
ROOT = pathlib.Path(__file__).resolve().parents[1]
CAMERA = {'kinect_translation': '[0.10, 0.0, 0.80]', 'kinect_rpy': '[0.0, 0.25, 0.0]'}


def outsider(script, log, **parameters):
    """Start one of the contract-only programs as its own process group."""
    arguments = [sys.executable, str(ROOT / 'test' / script), '--ros-args']
    for name, value in parameters.items():
        arguments += ['-p', f'{name}:={value}']
    return subprocess.Popen(arguments, cwd=ROOT, stdout=open(log, 'w'),
                            stderr=subprocess.STDOUT, start_new_session=True,
                            env=dict(os.environ, PYTHONUNBUFFERED='1'))


def stop(process):
    """SIGINT, then SIGKILL."""
    if process.poll() is None:
        process.send_signal(2)
        try:
            process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def test_an_outsiders_driver_and_skeleton_source_pass_the_checker(tmp_path):
    """dressing_check_driver passes against the contract-only driver and skeleton source."""
    programs = [outsider('contract_driver.py', tmp_path / 'driver.log'),
                outsider('contract_skeleton.py', tmp_path / 'skeleton.log', **CAMERA)]
    try:
        completed = subprocess.run(
            [sys.executable, '-m', 'baxter_dressing.tools.check_driver'], cwd=ROOT,
            capture_output=True, text=True, timeout=180)
        print(completed.stdout)
        assert completed.returncode == 0, completed.stdout + completed.stderr
    finally:
        for program in programs:
            stop(program)


def test_an_outsiders_driver_and_skeleton_source_dress_the_person(tmp_path):
    """dressing_episode --hardware with them: every goal reached, on the wall clock."""
    programs = [outsider('contract_driver.py', tmp_path / 'driver.log'),
                outsider('contract_skeleton.py', tmp_path / 'skeleton.log', **CAMERA)]
    try:
        output = tmp_path / 'episode'
        completed = subprocess.run(
            [sys.executable, '-m', 'baxter_dressing.tools.episode', '--hardware',
             '--output', str(output), '--user-id', 'outsider', '--quiet', '--timeout', '150',
             '--no-web',
             '--reachability-cache', str(tmp_path / 'maps')],
            cwd=ROOT, capture_output=True, text=True, timeout=200)
        logs = completed.stdout + completed.stderr + ''.join(
            path.read_text()[-2000:] for path in sorted((output / 'logs').glob('*.log')))
        assert completed.returncode == 0, logs
        report = json.loads((output / 'report.json').read_text())
        assert report['success'], (report['reason'], report['transcript'])
        assert report['goals_done'] == report['goals_total'] == 1
        assert report['hat_on_head'] is None  # no simulator: no ground truth about the hat
        assert not (output / 'logs' / 'arm_sim.log').exists()
    finally:
        for program in programs:
            stop(program)
