# SPDX-License-Identifier: Apache-2.0
"""dressing_episode calls the start service again when its answer is lost (Fast DDS race)."""

import os
import pathlib
import signal
import subprocess
import sys
import time

from baxter_dressing.tools.episode import episode_started, Observer
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]

# A stand-in for the executive's start service: START (below) answers the calls, on a
# reentrant group so that a call waits (forever) while the next is answered. It says on the
# transcript what START says there, and counts the calls when it stops.
STAND_IN = """
import rclpy
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from std_msgs.msg import String
from std_srvs.srv import Trigger

rclpy.init()
node = rclpy.create_node('executive')
transcript = node.create_publisher(
    String, 'dressing/transcript', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
calls = []
START
node.create_service(Trigger, 'executive/start', start, callback_group=ReentrantCallbackGroup())
executor = SingleThreadedExecutor()
executor.add_node(node)
print('ready', flush=True)
try:
    executor.spin()
except (KeyboardInterrupt, ExternalShutdownException):
    pass
finally:
    print(f'{len(calls)} calls', flush=True)
    rclpy.try_shutdown()
"""

# The first two answers never come, as when Fast DDS drops the response to a call made just
# after discovery ("failed to send response (timeout)"); the third answers as the executive
# does to a call made again while the first one's episode begins.
LOSES_THE_FIRST_ANSWER = STAND_IN.replace('START', """

async def start(request, response):
    calls.append(request)
    if len(calls) <= 2:
        await Future()  # never done: this answer is lost
    response.success, response.message = False, 'already starting'
    print(f'call {len(calls)} answered', flush=True)
    return response

""")

# No answer ever comes, but the episode begins: the executive's first words say so. They
# go out once the transcript has a subscriber, as the executive's do, hundreds of
# milliseconds after the call (published at once, they could precede the match and be lost).
BEGINS_WITHOUT_AN_ANSWER = STAND_IN.replace('START', """

def first_words():
    if calls and not said and transcript.get_subscription_count() > 0:
        said.append(True)
        transcript.publish(String(data='Episode u-hat-1: hat for user u (0 known constraints).'))


said = []
node.create_timer(0.02, first_words)


async def start(request, response):
    calls.append(request)
    await Future()  # never done: this answer is lost
    return response

""")


def serve(script):
    """Start a stand-in start service; return its process once it is ready."""
    server = subprocess.Popen([sys.executable, '-c', script], cwd=ROOT,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              start_new_session=True, env=dict(os.environ, PYTHONUNBUFFERED='1'))
    assert server.stdout.readline().strip() == 'ready'
    return server


def stop(server):
    """Stop the stand-in (SIGKILL if it does not stop: leave no process behind); its output."""
    os.killpg(server.pid, signal.SIGINT)
    try:
        output, _ = server.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        os.killpg(server.pid, signal.SIGKILL)
        output, _ = server.communicate()
    return output


def test_an_episode_seen_to_begin_is_not_started_again():
    """The answer lost, the executive's first words end the wait: no call is made again."""
    observer = Observer(verbose=False, sim_time=False)
    server = None
    try:
        server = serve(BEGINS_WITHOUT_AN_ANSWER)
        began = time.monotonic()
        response = observer.call('executive/start', timeout=20.0, retry_every=3.0,
                                 seen=observer.episode_seen)
        assert response is None and observer.episode_seen()
        assert time.monotonic() - began < 3.0  # before the call would have been made again
    finally:
        observer.close()
        output = stop(server) if server is not None else ''
    assert '1 calls' in output, output


def test_an_episode_is_seen_by_its_first_words_or_its_report():
    """Nothing said yet, or only other words: not seen."""
    observer = Observer(verbose=False, sim_time=False)
    try:
        assert not observer.episode_seen()
        observer.transcript.append((0.0, 'Moving to goal 1/1 (above_head).'))
        assert not observer.episode_seen()
        observer.transcript.append((0.1, 'Episode u-hat-1: hat for user u (0 known constraints).'))
        assert observer.episode_seen()
        observer.transcript.clear()
        observer.report = object()
        assert observer.episode_seen()
    finally:
        observer.close()


def test_a_start_call_made_again_finds_the_episode_the_first_began():
    """Unanswered for ``retry_every`` s, the call is made again; its answer means started."""
    server = serve(LOSES_THE_FIRST_ANSWER)
    observer = Observer(verbose=False, sim_time=False)
    try:
        # Without a retry the lost answer is waited for until the timeout.
        assert observer.call('executive/start', timeout=2.0) is None
        response = observer.call('executive/start', timeout=20.0, retry_every=1.0)
        assert response is not None and response.message == 'already starting'
        assert episode_started(response)
    finally:
        observer.close()
        output = stop(server)
    assert 'call 3 answered' in output and 'call 2 answered' not in output, output


@pytest.mark.parametrize('success, message, started', [
    (True, 'episode u-hat-1 starting', True),
    (False, 'already starting', True),
    (False, 'busy: waiting_for_still', True),
    (False, 'the gripper holds no backpack (dropped): put one in', False),
])
def test_which_answers_to_a_start_call_mean_the_episode_began(success, message, started):
    """A refusal for a reason (an empty gripper) is not taken for a start."""
    class Response:
        pass
    response = Response()
    response.success, response.message = success, message
    assert episode_started(response) is started
    assert not episode_started(None)
