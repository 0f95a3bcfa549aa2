# SPDX-License-Identifier: Apache-2.0
"""
The caregiver page with the real nodes, driven in headless Chromium (Debian's chromium).

One bringup for the module (the six nodes, caregiver_web and speech): a caregiver sets a
limit they know of on the page, starts an episode from it and watches each transcript line
appear within a second; the executive's pose keeps the limit. A second episode is stopped
with the page's stop button, and /robot/joint_states shows the arm still. Screenshots at
1280x900 and 390x844 (into docs/images/ with BAXTER_DRESSING_UPDATE_IMAGES=1). After the
first episode the person's card shows the last scene picture, arm_sim's render of the end.
"""

import json
import os
import pathlib
import re
import socket
import struct
import time

from baxter_dressing.nodes.common import RELIABLE, SENSOR_IN
from baxter_dressing.robot_model import RIGHT_ARM_JOINTS
from cdp import Browser, chromium_path
import numpy as np
import pytest
from ros_harness import NodeProcess
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from system_harness import System

pytestmark = [pytest.mark.ros, pytest.mark.skipif(
    chromium_path() is None, reason='chromium is not installed (scripts/run_tests.sh '
                                    'installs it with apt-get)')]
ROOT = pathlib.Path(__file__).resolve().parents[1]
USER = 'wheelchair_175'
START = '1.45,0.3'  # hips of the person, 0.3 m to the robot's left of the centre line
KNOWN = 0.15  # the caregiver knows the head cannot go further to the person's left (-y)


def free_port():
    """Return a TCP port nobody listens on now."""
    with socket.socket() as sock:
        sock.bind(('127.0.0.1', 0))
        return sock.getsockname()[1]


def png_size(path):
    """Return (width, height) of a PNG file."""
    header = pathlib.Path(path).read_bytes()[:24]
    assert header[:8] == b'\x89PNG\r\n\x1a\n'
    return struct.unpack('>II', header[16:24])


class Session:
    """The bringup with the page, a browser on it, and what the test hears on ROS."""

    def __init__(self, folder):
        """Start the nodes and the browser; open the page."""
        self.port = free_port()
        self.system = System(folder, folder / 'maps', switches=('web', 'speech'),
                             profile=USER, user_id=USER, start=START, web_port=self.port,
                             speech_output=str(folder / 'speech'),
                             snapshot_path=str(folder / 'arm_sim_snapshot.png'),
                             scene_directory=str(folder / 'scenes'))
        self.folder = folder
        self.browser = None
        try:
            self.lines, self.joints = [], []
            node = self.system.client.node
            node.create_subscription(String, 'dressing/transcript', lambda m: self.lines.append(
                (time.monotonic(), m.data)), RELIABLE)
            node.create_subscription(JointState, 'robot/joint_states', self._on_joints,
                                     SENSOR_IN)
            self.browser = Browser(1280, 900)
            self.url = f'http://127.0.0.1:{self.port}/'
            ready = self.client.spin_until(lambda: _answers(self.url), 60)
            assert ready, self.system.logs()
            self.browser.navigate(self.url)
            assert self.browser.wait_for(
                f'document.querySelector(\'.person[data-user="{USER}"]\') !== null', 30), \
                self.system.logs()
        except BaseException:
            self.close()
            raise

    @property
    def client(self):
        """Return the system's ROS client."""
        return self.system.client

    def _on_joints(self, message):
        positions = dict(zip(message.name, message.position))
        if all(name in positions for name in RIGHT_ARM_JOINTS):
            self.joints.append((time.monotonic(),
                                np.array([positions[name] for name in RIGHT_ARM_JOINTS])))

    def page(self, expression, timeout=30.0):
        """Evaluate JavaScript in the page."""
        return self.browser.evaluate(expression, timeout)

    def wait_page(self, expression, timeout):
        """Spin ROS and poll the page until ``expression`` is true; return whether it was."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.page(expression):
                return True
            self.client.spin_for(0.05)
        return bool(self.page(expression))

    def close(self):
        """Stop the browser and every node."""
        if self.browser is not None:
            self.browser.close()
        self.system.close()


def _answers(url):
    import urllib.request
    try:
        with urllib.request.urlopen(url, timeout=1.0) as response:
            return response.status == 200
    except OSError:
        return False


@pytest.fixture(scope='module')
def session(tmp_path_factory):
    """Yield the running Session; stop it afterwards."""
    value = Session(tmp_path_factory.mktemp('caregiver_page'))
    try:
        yield value
    finally:
        value.close()


TRANSCRIPT = 'Array.from(document.querySelectorAll("#transcript li"), li => li.textContent)'


def test_a_known_limit_set_on_the_page_changes_the_pose_and_lines_show_within_a_second(
        session, tmp_path):
    """Set head.y > 0.15 as a caregiver; start; each line shows within 1 s; the pose keeps it."""
    who = 'Nurse <b>Ann</b>'
    session.page(f'document.getElementById("who").value = {json.dumps(who)}')
    session.page(f"""(() => {{
        const card = document.querySelector('.person[data-user="{USER}"]');
        const form = card.querySelector('form.known');
        form.elements.namedItem('body_part').value = 'head';
        form.elements.namedItem('dimension').value = 'y';
        form.elements.namedItem('relation').value = '>';
        form.elements.namedItem('value').value = '{KNOWN}';
        form.querySelector('button[type=submit]').click();
        return true; }})()""")
    assert session.wait_page(
        f'document.querySelector(\'.person[data-user="{USER}"] table\').textContent'
        f'.includes("head.y > 0.150 m")', 15), session.page('document.body.innerText')
    # The table follows /constraints, the notice the edit's answer: either can come first.
    assert session.wait_page('document.getElementById("notice").textContent'
                             '.includes("set head.y > 0.150 m")', 10), session.page(
        'document.getElementById("notice").textContent')
    # The caregiver's name is shown as text, never as markup.
    assert session.page('document.querySelector("#users b") === null')
    assert who in session.page('document.getElementById("users").textContent')

    session.page('document.getElementById("start").click()')
    assert session.wait_page('document.getElementById("notice").textContent'
                             '.includes("starting")', 10), session.page(
        'document.getElementById("notice").textContent')
    shown = {}  # line index -> when the page first showed it
    deadline = time.monotonic() + 150
    while time.monotonic() < deadline and not session.client.reports:
        session.client.spin_for(0.02)
        for index, text in enumerate(session.page(TRANSCRIPT)):
            shown.setdefault(index, (time.monotonic(), text))
    assert session.client.reports, session.system.logs()
    session.client.spin_for(1.0)
    for index, text in enumerate(session.page(TRANSCRIPT)):
        shown.setdefault(index, (time.monotonic(), text))
    report = session.client.reports[-1]
    assert len(session.lines) >= 4 and len(shown) == len(session.lines)
    for index, (heard, text) in enumerate(session.lines):
        when, on_page = shown[index]
        assert on_page == text
        assert when - heard < 1.0, (text, when - heard)
    poses = [re.search(r'New pose for the head: \(([-0-9.]+), ([-0-9.]+), ([-0-9.]+)\)', text)
             for _, text in session.lines]
    poses = [tuple(float(v) for v in match.groups()) for match in poses if match]
    # Without the caregiver's limit this person is asked to (1.10, 0.10, 0.35)
    # (dressing_episode --profile wheelchair_175 --start 1.45,0.3).
    assert poses and all(pose[1] >= KNOWN - 1e-6 for pose in poses), poses
    assert report.success, (report.reason, report.transcript)
    assert session.wait_page('document.getElementById("report").textContent'
                             '.startsWith("dressed")', 10)
    assert session.wait_page(
        f'document.querySelector(\'.person[data-user="{USER}"] summary\').textContent'
        f'.includes("1 episodes")', 10)
    # The last scene picture: arm_sim's render of the end, kept for this person and shown.
    picture = f'document.querySelector(\'.person[data-user="{USER}"] img.scene\')'
    assert session.wait_page(f'{picture} !== null && {picture}.complete && '
                             f'{picture}.naturalWidth === 640', 20), session.system.logs()
    assert session.page(f'{picture}.getAttribute("src")').startswith(
        f'/api/users/{USER}/scene.png?v=')
    assert png_size(session.folder / 'scenes' / f'{USER}.png') == (640, 480)

    folder = ROOT / 'docs' / 'images' if os.environ.get(
        'BAXTER_DRESSING_UPDATE_IMAGES') == '1' else tmp_path
    session.page('document.querySelector(".person details").open = true')
    desktop, phone = folder / 'caregiver_desktop.png', folder / 'caregiver_phone.png'
    session.browser.resize(1280, 900)
    time.sleep(0.3)
    session.browser.screenshot(desktop)
    session.browser.resize(390, 844, mobile=True)
    time.sleep(0.3)
    stop_box = session.page('JSON.stringify(document.getElementById("stop")'
                            '.getBoundingClientRect())')
    session.browser.screenshot(phone)
    session.browser.resize(1280, 900)
    assert png_size(desktop) == (1280, 900) and png_size(phone) == (390, 844)
    box = json.loads(stop_box)
    assert box['top'] >= 0 and box['bottom'] <= 844 and box['width'] > 300  # in view, wide


def test_the_stop_button_halts_the_arm(session):
    """Start a second episode; press stop while the arm moves; the joints stand still."""
    # The arm back at neutral with a new hat: left at the first episode's goal, the second
    # would reach it at once (a straight path of no length) and never move.
    assert session.client.call('arm_sim/reset').success
    session.joints.clear()
    reports = len(session.client.reports)
    # The executive hears the new hat on /sim/garment a moment after the reset answers; until
    # then it refuses to start (the gripper holds no hat), and the caregiver presses again.
    notice = 'document.getElementById("notice").textContent'
    for _ in range(10):
        session.page(f'{notice} = ""; document.getElementById("start").click()')
        assert session.wait_page(f'{notice} !== ""', 10)
        if 'starting' in session.page(notice):
            break
        session.client.spin_for(1.0)
    assert 'starting' in session.page(notice), session.page(notice)
    assert session.wait_page('document.getElementById("state").textContent === "executing"',
                             60), session.system.logs()

    def moving():
        recent = [q for t, q in session.joints if t > time.monotonic() - 0.3]
        return len(recent) > 2 and np.abs(recent[-1] - recent[0]).max() > 0.01
    assert session.client.spin_until(moving, 20), 'the arm never moved'
    pressed = time.monotonic()
    session.page('document.getElementById("stop").click()')
    assert session.wait_page('document.getElementById("notice").textContent'
                             '.startsWith("arm halted")', 5), session.page(
        'document.getElementById("notice").textContent')
    # The page says 'arm halted' once the halt service answered: the arm stood still from
    # then on (measured from the press instead, a slow machine's late halt looked like drift).
    halted = time.monotonic()
    assert halted - pressed < 5.0
    session.client.spin_for(1.5)
    after = [q for t, q in session.joints if t > halted + 0.2]
    assert len(after) > 5
    # Moving, the arm turned more than 0.01 rad in 0.3 s (over 0.04 rad in the 1.3 s
    # watched); halted, it holds its pose but for the simulated arm's settling, which
    # is compliant (the person's body and gravity move it): up to 7.8 mrad measured
    # in CI on a loaded machine, so the bound is 15 mrad, a third of a moving arm's.
    drift = np.abs(np.array(after) - after[0]).max()
    assert drift < 0.015, f'the arm kept moving: {drift:.4f} rad in 1.3 s'
    assert session.client.spin_until(lambda: len(session.client.reports) > reports, 15)
    report = session.client.reports[-1]
    assert not report.success and 'abort' in report.reason, report.reason
    assert session.wait_page('document.getElementById("state").textContent === "failed"', 5)


def test_bound_elsewhere_the_node_needs_a_token(tmp_path):
    """Off localhost: no token stops the node at start-up; with one, requests need it."""
    port = free_port()
    refused = NodeProcess('caregiver_web', {'host': '127.0.0.2', 'port': port}, tmp_path)
    try:
        refused.process.wait(timeout=30)
        log = refused.log()
    finally:
        refused.stop()
    assert refused.process.returncode == 2 and 'needs a token' in log, log
    node = NodeProcess('caregiver_web', {'host': '127.0.0.2', 'port': port,
                                         'token': 'k3y-for-the-test'}, tmp_path)
    import urllib.error
    import urllib.request
    try:
        deadline = time.monotonic() + 30
        statuses = {}
        while time.monotonic() < deadline and not statuses:
            for name, url in (('none', f'http://127.0.0.2:{port}/api/state'),
                              ('token', f'http://127.0.0.2:{port}/api/state?token='
                                        'k3y-for-the-test')):
                try:
                    with urllib.request.urlopen(url, timeout=1.0) as response:
                        statuses[name] = response.status
                except urllib.error.HTTPError as error:
                    statuses[name] = error.code
                except OSError:
                    statuses.clear()
                    time.sleep(0.2)
                    break
        log = node.log()
    finally:
        node.stop()
    assert statuses == {'none': 401, 'token': 200}, log
