# SPDX-License-Identifier: Apache-2.0
"""
caregiver_web: the caregiver's web page (baxter_dressing.caregiver.web) on the ROS graph.

The page is served by aiohttp on its own event loop in a thread; this node feeds it what
the topics say (state, transcript, request, distances, the people of the knowledge base)
and carries out what the page asks: stop (the arm's halt and the executive's abort, both
at once), start (the executive's start) and caregiver edits (a ``caregiver_edit`` record
to constraint_kb, answered on its result topic). The page's requests reach the executor
through a queue and a guard condition, so every ROS call happens on the node's thread
(with ``call_async``).

At the end of each episode it saw run (a report on /dressing/episode after a state that
is not final) it asks arm_sim for a snapshot (``/arm_sim/snapshot``, a moment later, once
the garment has settled) and keeps it as that person's last scene picture in
``scene_directory``, taken only from the file ``snapshot_path`` names (arm_sim's own
``snapshot_path``), never from a path an answer names (baxter_dressing.caregiver.scenes).
Without arm_sim (real hardware) there is no picture.
"""

import asyncio
import concurrent.futures
import json
import math
import queue
import time

from baxter_dressing.caregiver.scenes import SceneError, Scenes
from baxter_dressing.caregiver.web import FINAL_STATES, is_loopback, make_app, WebServer
from baxter_dressing.core.phrasing import shown_text
from baxter_dressing.core.records import (
    decode, EditResultRecord, encode, EpisodeReportRecord, PeopleRecord, RecordError,
    RequestRecord, SafetyRecord)
from baxter_dressing.nodes.common import (
    declare, GuardedNode, LATCHED, RateLimitedLog, RELIABLE, run, SENSOR_IN, StartupError)
from baxter_dressing.nodes.conversions import pose_array_to_parts
from baxter_dressing.storage.constraint_store import default_database_path
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseArray, PoseStamped
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import String
from std_srvs.srv import Trigger

CALL_TIMEOUT = 3.0   # s the page waits for a service or the knowledge base to answer
DISTANCE_PERIOD = 0.2  # s between pushes of the live gripper-to-head distance
RETRY_PERIOD = 0.1   # s between looks for a service not yet discovered
SCENE_DELAY = 1.0    # s after an episode's report before its scene is taken (the hat falls)


class CaregiverWeb(GuardedNode):
    """Serve the caregiver page and carry out its stop, start and edits."""

    NODE_NAME = 'caregiver_web'

    def __init__(self):
        """Declare the parameters, connect the topics, bind the server."""
        super().__init__(self.NODE_NAME)
        self.language = declare(
            self, 'language', 'en',
            "The person's language: the page shows the current request in it, as the voice "
            'says it (en, de, fr, es; others: English)')
        host = declare(self, 'host', '127.0.0.1',
                       'Address to serve on; anything but 127.0.0.1, ::1 or localhost '
                       'needs a token')
        port = declare(self, 'port', 8080, 'TCP port of the page (0: any free port)',
                       low=0, high=65535)
        token = declare(self, 'token', '',
                        'Secret every request must carry (?token= once, then a cookie); '
                        'required when host is not localhost')
        names = declare(self, 'host_names', [''],
                        'Further names the Host header may use (the name of the machine when '
                        'bound elsewhere); the port is added')
        scene_directory = declare(self, 'scene_directory', '',
                                  "Folder of each person's last scene picture (<user_id>.png); "
                                  'empty: $ROS_HOME/baxter_dressing/scenes')
        snapshot = declare(self, 'snapshot_path', '',
                           "The PNG arm_sim's ~/snapshot writes (its snapshot_path), the only "
                           "file a scene is taken from; empty: arm_sim's default")
        if not token and not is_loopback(host):
            raise StartupError(f'caregiver_web not started: bound to {host}, which is not '
                               f'localhost, it needs a token (parameter token)')
        home = default_database_path().parent
        try:
            self.scenes = Scenes(scene_directory or home / 'scenes',
                                 snapshot or home / 'arm_sim_snapshot.png')
        except OSError as error:
            raise StartupError(f'caregiver_web not started: scene_directory: '
                               f'{error.strerror or error}') from None
        self.episode_seen = False  # a state that is not final since the last report
        self.jobs = queue.SimpleQueue()
        self.waiting = {}  # caregiver edit id -> concurrent future of its result
        self.parts = None
        self.tip = None
        self.last_distance_push = 0.0
        self._complaints = RateLimitedLog(self.get_logger())
        self.edit_publisher = self.create_publisher(String, 'constraint_kb/edit', RELIABLE)
        self.create_subscription(String, 'dressing/state', self.on_state, LATCHED)
        self.create_subscription(String, 'dressing/transcript', self.on_transcript, RELIABLE)
        self.create_subscription(String, 'user/request', self.on_request, RELIABLE)
        self.create_subscription(String, 'sim/safety', self.on_safety, RELIABLE)
        self.create_subscription(String, 'dressing/episode', self.on_report, LATCHED)
        self.create_subscription(String, 'constraint_kb/people', self.on_people, LATCHED)
        self.create_subscription(String, 'constraint_kb/edit/result', self.on_edit_result,
                                 RELIABLE)
        self.create_subscription(PoseStamped, 'robot/right_gripper/pose', self.on_tip,
                                 SENSOR_IN)
        self.create_subscription(PoseArray, 'user/body_parts', self.on_body_parts, SENSOR_IN)
        self.trigger_clients = {name: self.create_client(Trigger, service) for name, service in (
            ('halt', 'robot/limb/right/halt'), ('abort', 'executive/abort'),
            ('start', 'executive/start'))}
        self.snapshot_client = self.create_client(Trigger, 'arm_sim/snapshot')
        self.wake = self.create_guard_condition(self._guard(self.on_jobs, 'page requests'))
        self.server = WebServer(host, port)
        try:
            self.port = self.server.start(lambda hub, bound: make_app(
                hub, self, host, bound, token, [name for name in names if name],
                scenes=self.scenes))
        except OSError as error:
            raise StartupError(f'caregiver_web not started: cannot serve on {host}:{port}: '
                               f'{error.strerror or error}') from None
        for user_id, version in self.scenes.versions().items():
            self.server.post('scene', (user_id, version))
        shown = host if ':' not in host else f'[{host}]'
        self.get_logger().info(f'caregiver page on http://{shown}:{self.port}/'
                               + (' (token required)' if token else ''))

    def destroy_node(self):
        """Stop serving with the node."""
        server = getattr(self, 'server', None)
        if server is not None:
            server.stop()
        return super().destroy_node()

    def diagnostics(self):
        """Return where the page is served and how many pages listen."""
        return DiagnosticStatus.OK, f'serving on port {self.port}', {
            'port': self.port, 'pages open': len(self.server.hub.listeners)}

    # ------------------------------------------------------------------ topics -> page

    def _decode(self, message, record_type, what):
        try:
            return decode(message.data, record_type)
        except RecordError as error:
            self._complaints.warn(what, f'dropped a {what}: {error}')
            return None

    def on_state(self, message):
        """Pass the episode's state on."""
        state = message.data[:40]
        self.episode_seen = self.episode_seen or state not in FINAL_STATES
        self.server.post('state', state)

    def on_transcript(self, message):
        """Pass a transcript line on."""
        self.server.post('transcript', message.data[:400])

    def on_request(self, message):
        """Pass the current request on, in the words of the screen and the voice."""
        record = self._decode(message, RequestRecord, 'request')
        if record is not None:
            self.server.post('request', (shown_text(record, self.language), record.id))

    def on_safety(self, message):
        """Pass the last motion's arm-body distance on (simulation)."""
        record = self._decode(message, SafetyRecord, 'safety record')
        if record is not None and record.min_distance >= 0.0:
            self.server.post('distance', record.min_distance)

    def on_report(self, message):
        """Pass the last episode's report on."""
        record = self._decode(message, EpisodeReportRecord, 'episode report')
        if record is None:
            return
        self.server.post('report', {'success': record.success, 'reason': record.reason,
                                    'duration': record.duration,
                                    'interactions': record.interactions})
        if self.episode_seen:  # not the latched report of an episode before this node
            self.episode_seen = False
            self._after(SCENE_DELAY, lambda: self._take_scene(record.user_id))

    def _take_scene(self, user_id):
        """Ask arm_sim for a snapshot of the scene, for ``user_id``'s last scene picture."""
        if not self.snapshot_client.service_is_ready():
            self._complaints.warn('scene', 'no scene picture: /arm_sim/snapshot is not '
                                           'available (not a simulation?)', level='info')
            return
        call = self.snapshot_client.call_async(Trigger.Request())
        call.add_done_callback(lambda done: self._keep_scene(user_id, _answer(done)))

    def _keep_scene(self, user_id, answer):
        """Keep arm_sim's snapshot as the person's picture and tell the page."""
        if not answer['success']:
            self._complaints.warn('scene', f'no scene picture: {answer["message"]}')
            return
        try:
            version = self.scenes.keep(user_id, answer['message'])
        except (SceneError, RecordError, OSError) as error:
            self._complaints.warn('scene', f'no scene picture of {user_id}: {error}')
            return
        self.server.post('scene', (user_id, version))

    def on_people(self, message):
        """Pass the knowledge base's people on."""
        record = self._decode(message, PeopleRecord, 'people record')
        if record is not None:
            self.server.post('people', {'current_user': record.current_user,
                                        'people': _json(record.people)})

    def on_body_parts(self, message):
        """Keep the person's head, for the live gripper-to-head distance."""
        try:
            self.parts = pose_array_to_parts(message)
        except ValueError as error:
            self._complaints.warn('parts', f'dropped body parts: {error}')
            return
        self._push_distance()

    def on_tip(self, message):
        """Keep the gripper's position, for the live gripper-to-head distance."""
        position = message.pose.position
        tip = (position.x, position.y, position.z)
        if not all(math.isfinite(value) for value in tip):
            self._complaints.warn('gripper pose', 'ignored a robot/right_gripper/pose that is '
                                                  'not finite')
            return
        self.tip = tip
        self._push_distance()

    def _push_distance(self):
        now = self.get_clock().now().nanoseconds * 1e-9
        if self.parts is None or self.tip is None or 'head' not in self.parts:
            return
        if abs(now - self.last_distance_push) < DISTANCE_PERIOD:
            return
        self.last_distance_push = now
        self.server.post('gripper_to_head', math.dist(self.tip,
                                                      self.parts['head'].position))

    def on_edit_result(self, message):
        """Answer the page that waits for this edit."""
        record = self._decode(message, EditResultRecord, 'edit result')
        if record is not None and record.id in self.waiting:
            _resolve(self.waiting.pop(record.id), record)

    # ------------------------------------------------------------------ page -> ROS

    async def _on_node(self, job, *args):
        """Run ``job(future, *args)`` on the node's thread; return the future's result."""
        future = concurrent.futures.Future()
        self.jobs.put((job, args, future))
        self.wake.trigger()
        return await asyncio.wait_for(asyncio.wrap_future(future), CALL_TIMEOUT + 1.0)

    def on_jobs(self):
        """Start every job the page queued (on the executor's thread)."""
        while True:
            try:
                job, args, future = self.jobs.get_nowait()
            except queue.Empty:
                return
            job(future, *args)

    async def stop(self):
        """Halt the arm and abort the episode (the page's stop button)."""
        answers = await self._on_node(self._call_all, ('halt', 'abort'))
        halted = answers['halt']['success']
        message = ('arm halted' if halted else f'arm not halted: {answers["halt"]["message"]}')
        message += f'; episode: {answers["abort"]["message"]}'
        return {'success': halted, 'message': message, 'answers': answers}

    async def start(self):
        """Start an episode (the page's start button)."""
        answers = await self._on_node(self._call_all, ('start',))
        return {'success': answers['start']['success'],
                'message': f'start: {answers["start"]["message"]}'}

    async def edit(self, record):
        """Send a caregiver edit to constraint_kb and return its EditResultRecord."""
        try:
            return await self._on_node(self._send_edit, record)
        except asyncio.TimeoutError:
            return EditResultRecord(record.id, False,
                                    'constraint_kb did not answer: is it running?')

    def _send_edit(self, future, record):
        self.waiting[record.id] = future
        self.edit_publisher.publish(String(data=encode(record)))
        self.get_logger().info(f'caregiver edit {record.id} by {record.who!r}: '
                               f'{record.action} for {record.user_id}')

        def expire():
            if self.waiting.pop(record.id, None) is not None:
                _resolve(future, EditResultRecord(
                    record.id, False, 'constraint_kb did not answer: is it running?'))
        self._after(CALL_TIMEOUT, expire)

    def _call_all(self, future, names):
        """Call Trigger services at once; resolve ``future`` with {name: answer}."""
        answers = {}

        def answered(name, answer):
            answers[name] = answer
            if len(answers) == len(names):
                _resolve(future, answers)

        deadline = time.monotonic() + CALL_TIMEOUT
        for name in names:
            self._call_when_ready(self.trigger_clients[name],
                                  lambda answer, name=name: answered(name, answer), deadline)
        self.get_logger().info(f'page asked for {", ".join(names)}')

    def _call_when_ready(self, client, answered, deadline):
        """Call ``client`` now if its service is there, else retry until ``deadline``."""
        if client.service_is_ready():
            call = client.call_async(Trigger.Request())
            call.add_done_callback(lambda done: answered(_answer(done)))
            return
        if time.monotonic() >= deadline:
            answered({'success': False, 'message': f'{client.srv_name} is not available'})
            return
        self._after(RETRY_PERIOD, lambda: self._call_when_ready(client, answered, deadline))

    def _after(self, seconds, callback):
        """Run ``callback`` once, ``seconds`` of wall time from now (whatever the ROS clock)."""
        timer = None

        def once():
            timer.cancel()
            self.destroy_timer(timer)
            callback()
        timer = self.create_timer(seconds, once, clock=Clock(clock_type=ClockType.STEADY_TIME))


def _answer(done):
    try:
        response = done.result()
    except Exception as error:  # noqa: B902 (rclpy passes the service's failure on)
        return {'success': False, 'message': f'the call failed: {error}'}
    return {'success': bool(response.success), 'message': response.message[:300]}


def _resolve(future, value):
    if not future.done():
        future.set_result(value)


def _json(people):
    """Return the people of a PeopleRecord as JSON-ready data (constraints as dicts)."""
    return json.loads(encode(PeopleRecord('x', people)))['people']


def main(args=None):
    """Run the caregiver_web node."""
    # The page's thread wakes the executor through a guard condition, which rclpy's
    # EventsExecutor does not support: this node keeps the standard one.
    run(CaregiverWeb, args, SingleThreadedExecutor)


if __name__ == '__main__':
    main()
