# SPDX-License-Identifier: Apache-2.0
"""dressing_episode calls the start service again when its answer is lost (Fast DDS race)."""

import os
import pathlib
import signal
import subprocess
import sys

from baxter_dressing.tools.episode import episode_started, Observer
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]

# A start service whose first two answers never come, as when Fast DDS drops the response to a
# call made just after discovery ("failed to send response (timeout)"), and which then
# answers as the executive does to a second call while the first one's episode begins.
LOSES_THE_FIRST_ANSWER = """
import rclpy
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.task import Future
from std_srvs.srv import Trigger

rclpy.init()
node = rclpy.create_node('executive')
calls = []


async def start(request, response):
    calls.append(request)
    if len(calls) <= 2:
        await Future()  # never done: this answer is lost
    response.success, response.message = False, 'already starting'
    print(f'call {len(calls)} answered', flush=True)
    return response


# Reentrant: a call waits (forever) while the next is answered.
node.create_service(Trigger, 'executive/start', start, callback_group=ReentrantCallbackGroup())
executor = SingleThreadedExecutor()
executor.add_node(node)
print('ready', flush=True)
try:
    executor.spin()
except (KeyboardInterrupt, ExternalShutdownException):
    pass
finally:
    rclpy.try_shutdown()
"""


def test_a_start_call_made_again_finds_the_episode_the_first_began():
    """Unanswered for ``retry_every`` s, the call is made again; its answer means started."""
    server = subprocess.Popen([sys.executable, '-c', LOSES_THE_FIRST_ANSWER], cwd=ROOT,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              start_new_session=True, env=dict(os.environ, PYTHONUNBUFFERED='1'))
    observer = Observer(verbose=False, sim_time=False)
    try:
        assert server.stdout.readline().strip() == 'ready'
        # Without a retry the lost answer is waited for until the timeout.
        assert observer.call('executive/start', timeout=2.0) is None
        response = observer.call('executive/start', timeout=20.0, retry_every=1.0)
        assert response is not None and response.message == 'already starting'
        assert episode_started(response)
    finally:
        observer.close()
        os.killpg(server.pid, signal.SIGINT)
        try:
            output, _ = server.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(server.pid, signal.SIGKILL)  # leave no process behind
            output, _ = server.communicate()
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
