# SPDX-License-Identifier: Apache-2.0
"""
executive: the turn-taking dressing episode (Algorithms 1 and 2) over ROS topics.

The algorithm is baxter_dressing.core.executive.Executive; this node turns topics into its
events and its commands into messages, service calls and the screen image.

It is also the commander of the arm: it publishes /executive/heartbeat at a fixed rate, and
the arm driver halts by itself when the heartbeat goes stale (a dead or hung executive).
What the knowledge base has not acknowledged (evidence, episode reports) waits in a durable
outbox and is resent until it is, also after a restart of either node.
"""

import collections
from dataclasses import asdict, fields
import itertools
import time

from baxter_dressing.core.constraints import apply_evidence
from baxter_dressing.core.executive import (
    Abort, AskUser, BodyParts, Constraints, ExecutePlan, ExecutionAccepted, ExecutionFinished,
    Executive, ExecutiveConfig, Fault, Finished, GripperPose, GripperReleased, HaltArm,
    MapResult, Motion, NodeAlive, OpenGripper, PlanGoal, PlanResult, RequestMap, Say,
    SendEvidence, Start, Tick, Verdict)
from baxter_dressing.core.motion import MOTION_STATES
from baxter_dressing.core.phrasing import shown_text
from baxter_dressing.core.records import (
    check_user_id, ConstraintSetRecord, decode, encode, EpisodeReportRecord, EvidenceRecord,
    GarmentRecord, HatRecord, OcclusionRecord, PlanRequestRecord, PlanResultRecord,
    ReachabilityRecord, ReachabilityRequestRecord, RecordError, SafetyRecord, trajectory_id,
    trajectory_id_matches, TrajectoryStatusRecord, VerdictRecord)
from baxter_dressing.core.repositioning import FeasibleSet
from baxter_dressing.core.templates import load_template, TemplateError
from baxter_dressing.display import render_screen
from baxter_dressing.nodes.common import (
    ALIVE_TOPIC, declare, GuardedNode, LATCHED, RateLimitedLog, RELIABLE, run, SENSOR_IN,
    StartupError, STREAM, STREAM_IN)
from baxter_dressing.nodes.conversions import HandMatcher, pose_array_to_parts, stamp_seconds
from baxter_dressing.resources import named_config
from baxter_dressing.robot_model import RIGHT_ARM_JOINTS
from baxter_dressing.storage.constraint_store import default_database_path
from baxter_dressing.storage.outbox import Outbox, OutboxError
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Point, PoseArray, PoseStamped
import numpy as np
from rcl_interfaces.msg import SetParametersResult

from sensor_msgs.msg import Image
from std_msgs.msg import Header, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

RESEND_SECONDS = 2.0        # unacknowledged outbox records: resent this often at first,
RESEND_BACKOFF_SECONDS = 10.0  # then this often after RESEND_WARN_AFTER tries
RESEND_WARN_AFTER = 3
# Simulated seconds the report waits for a released hat to come to rest: one let go of
# a little tilted rocks on the head for up to 6-7 s before it is still (seen in CI).
HAT_SETTLE_SECONDS = 10.0
MAP_RESEND_SECONDS = 3.0
MAP_DEADLINE_SECONDS = 120.0
TICK_RATE = 60.0            # Hz of the state machine's clock (how soon a bound is seen)
HEARTBEAT_EVERY = 2         # ticks: /executive/heartbeat at 30 Hz
MATCH_WAIT = 3.0            # s a request waits for its listeners to be discovered


def goal_markers(goal, frame_id, stamp, target=None, text=''):
    """Return RViz markers: the goal's tolerance box, the chosen pose, the request text."""
    markers = MarkerArray()
    box = Marker(ns='dressing', id=0, type=Marker.CUBE)
    box.header.frame_id, box.header.stamp = frame_id, stamp
    box.pose.position = Point(x=goal.pose.position[0], y=goal.pose.position[1],
                              z=goal.pose.position[2])
    box.pose.orientation.w = 1.0
    box.scale.x, box.scale.y, box.scale.z = (2 * t for t in goal.tolerance[:3])
    box.color.g, box.color.a = 1.0, 0.5
    markers.markers.append(box)
    if target is not None:
        pose = Marker(ns='dressing', id=1, type=Marker.SPHERE)
        pose.header.frame_id, pose.header.stamp = frame_id, stamp
        pose.pose.position = Point(x=float(target[0]), y=float(target[1]), z=float(target[2]))
        pose.pose.orientation.w = 1.0
        pose.scale.x = pose.scale.y = pose.scale.z = 0.08
        pose.color.b, pose.color.a = 1.0, 0.7
        markers.markers.append(pose)
    if text:
        label = Marker(ns='dressing', id=2, type=Marker.TEXT_VIEW_FACING, text=text)
        label.header.frame_id, label.header.stamp = frame_id, stamp
        label.pose.position = Point(x=0.2, y=0.0, z=1.1)
        label.pose.orientation.w = 1.0
        label.scale.z = 0.06
        label.color.r = label.color.g = label.color.b = label.color.a = 1.0
        markers.markers.append(label)
    return markers


def image_message(pixels, stamp):
    """Return a sensor_msgs/Image (rgb8) of an (H, W, 3) uint8 array."""
    height, width, _ = pixels.shape
    return Image(header=Header(stamp=stamp, frame_id='screen'),
                 height=height, width=width, encoding='rgb8', is_bigendian=0, step=3 * width,
                 data=np.ascontiguousarray(pixels).tobytes())


# m: a measured gripper tip further than this from the base on any axis is not Baxter's.
MAX_TIP_DISTANCE = 5.0


class ExecutiveNode(GuardedNode):
    """The dressing executive."""

    NODE_NAME = 'executive'

    def __init__(self):
        """Declare parameters and connect every topic, service and timer."""
        super().__init__(self.NODE_NAME)
        self.template_name = declare(self, 'template', 'hat',
                                     'Dressing template: a name in config/templates or a path')
        self.user_id = declare(self, 'user_id', 'default',
                               'The person being dressed (the knowledge base key)')
        self.auto_start = declare(self, 'auto_start', False,
                                  'Start an episode as soon as the person is seen')
        self.frame_id = declare(self, 'frame_id', 'base', 'Frame of the markers')
        self.language = declare(self, 'language', 'en',
                                "The person's language: Baxter's screen shows each request "
                                'in it (en, de, fr, es; others: English)')
        defaults = ExecutiveConfig()
        config = {}
        descriptions = {
            'position_tolerance': 'Expectation tolerance on position (m)',
            'orientation_tolerance': 'Expectation tolerance on quaternion components',
            'shortfall_threshold': 'Stopping this far (m) short of a request infers a limit',
            'relax_margin': 'Passing a constraint by more than this (m) relaxes it',
            'initial_confidence': 'Confidence of a constraint learned in this episode',
            'selection_strategy': 'nearest (smallest move) or uniform (the paper)',
            'min_move': 'Smallest repositioning worth asking for (m)',
            'max_requests': 'Requests before the episode gives up',
            'max_unanswered': 'Unanswered requests before the episode gives up',
            'max_replans': 'Replans before the episode gives up',
            'max_selection_attempts': 'Draws of the active constraints per new pose',
            'watchdog_timeout': 'Seconds without body parts before the arm halts',
            'supervision_timeout': 'Seconds without /user/motion or the heartbeat of a '
                                   'supervised node before the arm halts',
            'respond_within': 'Seconds the person has to start moving after a request',
            'request_timeout': 'Seconds the person has to finish a request',
            'still_timeout': 'Seconds to wait for the person to hold still before giving up',
            'plan_timeout': 'Seconds to wait for the planner to answer a plan request',
            'plan_attempts': 'Unanswered plan requests in a row before the episode ends',
            'accept_timeout': 'Seconds for the arm driver to report a trajectory executing',
            'execution_margin': 'Seconds past a trajectory duration to wait for its end',
            'driver_attempts': 'Trajectories the driver fails to accept or finish in a row '
                               'before the episode ends',
            'release_timeout': 'Seconds for the gripper to confirm a release',
            'verdict_margin': 'Seconds past request_timeout to wait for the verdict of vision',
            'clock_jump': 'Seconds the clock may go back before the episode ends',
            'retry_delay': 'Seconds before a trajectory the arm refused or stopped is planned '
                           'again',
            'map_timeout': 'Seconds to wait for a reachability map asked again mid-episode',
            'max_map_requests': 'Reachability maps asked again in one episode, at most (0: '
                                'never)',
            'map_point_tolerance': 'A body part or arm point this far (m, on an axis, relative '
                                   'to the anchor) from where it was when the map was made '
                                   'makes a goal out of reach ask for the map again',
            'seed': 'Seed of the constraint activation draws',
        }
        # Applied while the node runs (validated as a whole by ExecutiveConfig), but for the
        # seed, whose draws begin at start-up.
        for name, description in descriptions.items():
            low, high, choices = ExecutiveConfig.bounds(name)
            config[name] = declare(self, name, getattr(defaults, name), description,
                                   read_only=name == 'seed', low=low, high=high,
                                   choices=choices)
        config['supervised_nodes'] = tuple(declare(
            self, 'supervised_nodes', ['arm_planner', 'constraint_kb'],
            'Nodes whose /dressing/alive heartbeat must be fresh for the arm to move '
            '(vision is supervised through its motion stream)', read_only=True))
        outbox_path = declare(self, 'outbox_path', '',
                              'File of records the knowledge base has not acknowledged; '
                              'empty: $ROS_HOME/baxter_dressing/executive_outbox.json',
                              read_only=True)
        try:
            check_user_id(self.user_id)
            self.template = load_template(named_config(self.template_name, 'templates'))
            self.config = ExecutiveConfig(**config)
        except (RecordError, TemplateError, FileNotFoundError, TypeError, ValueError) as error:
            raise StartupError(f'executive not started: {error}') from None
        self.outbox = Outbox(outbox_path or default_database_path().parent
                             / 'executive_outbox.json')
        self.executive = Executive(self.config)
        self.add_on_set_parameters_callback(self.on_parameters)
        self.episode_counter = itertools.count(1)
        self.episode_id = ''
        self.map_detail = ''
        self.map_waiting = None  # a map that came before the person's constraints
        self.plans = {}          # plan request id -> token
        self.plan_results = {}   # token -> PlanResultRecord
        self.trajectories = {}   # trajectory stamp (ns) -> token
        self.resends = {}        # outbox id -> (next resend time, tries)
        self.evidence_counter = itertools.count(1)
        self.events = collections.deque()
        self.unsent = []  # (held since, AskUser) waiting for vision and the person to match
        self.dispatching = False
        self.map_request = None
        self.map_requested_at = 0.0
        self.map_started_at = 0.0
        self.constraints_record = None  # this user's, from constraint_kb
        self.other_constraints = None  # the last of another user's
        self.constraints_behind = False
        self.min_distance = None
        self.contacts = set()
        self.hat_state = None
        self.garment = None  # the simulator's GarmentRecord, if there is a simulator
        self.occlusion = None  # vision's latest OcclusionRecord
        self.occlusion_at_start = None
        self.released = False
        self.report = None
        self.map_refresh = None  # (request id, token, last sent) of a map asked mid-episode
        self.map_started_with = None  # the ReachabilityRecord of the episode under way
        self.report_wait_since = None
        self.last_goal = None
        self.last_target = None
        self._complaints = RateLimitedLog(self.get_logger())
        self.request_publisher = self.create_publisher(String, 'user/request', RELIABLE)
        self.expectation_publisher = self.create_publisher(String, 'vision/expectation',
                                                           RELIABLE)
        self.plan_publisher = self.create_publisher(String, 'arm_planner/request', RELIABLE)
        self.map_request_publisher = self.create_publisher(
            String, 'arm_planner/reachability_request', RELIABLE)
        self.trajectory_publisher = self.create_publisher(
            JointTrajectory, 'robot/limb/right/joint_trajectory', RELIABLE)
        self.heartbeat_publisher = self.create_publisher(Header, 'executive/heartbeat', STREAM)
        self.evidence_publisher = self.create_publisher(String, 'constraints/evidence',
                                                        RELIABLE)
        self.episode_publisher = self.create_publisher(String, 'dressing/episode', LATCHED)
        self.state_publisher = self.create_publisher(String, 'dressing/state', LATCHED)
        self.transcript_publisher = self.create_publisher(String, 'dressing/transcript',
                                                          RELIABLE)
        self.screen_publisher = self.create_publisher(Image, 'robot/xdisplay', LATCHED)
        self.markers_publisher = self.create_publisher(MarkerArray, 'dressing/markers', LATCHED)
        self.hands = HandMatcher()
        self.create_subscription(PoseArray, 'user/joints', self.on_joints, SENSOR_IN)
        self.create_subscription(PoseArray, 'user/body_parts', self.on_body_parts, SENSOR_IN)
        self.create_subscription(String, 'user/motion', self.on_motion, STREAM_IN)
        self.create_subscription(Header, ALIVE_TOPIC, self.on_alive, STREAM_IN)
        self.create_subscription(String, 'arm_planner/result', self.on_plan_result, RELIABLE)
        self.create_subscription(String, 'arm_planner/reachability', self.on_map, LATCHED)
        self.create_subscription(String, 'robot/limb/right/trajectory_status',
                                 self.on_trajectory_status, RELIABLE)
        self.create_subscription(String, 'vision/verdict', self.on_verdict, RELIABLE)
        self.create_subscription(String, 'constraints', self.on_constraints, LATCHED)
        self.create_subscription(String, 'constraints/evidence/ack', self.on_ack, RELIABLE)
        self.create_subscription(String, 'sim/hat', self.on_hat, LATCHED)
        self.create_subscription(String, 'sim/garment', self.on_garment, LATCHED)
        self.create_subscription(String, 'sim/safety', self.on_safety, RELIABLE)
        self.create_subscription(String, 'user/occlusion', self.on_occlusion, RELIABLE)
        # Optional for a driver: where a step's hand must pass is then measured, not planned.
        self.create_subscription(PoseStamped, 'robot/right_gripper/pose', self.on_gripper_pose,
                                 SENSOR_IN)
        self.last_gripper_pose = None  # when the last one was passed on (ROS clock, s)
        self.release_client = self.create_client(Trigger, 'robot/right_gripper/release')
        self.halt_client = self.create_client(Trigger, 'robot/limb/right/halt')
        self.create_service(Trigger, '~/start', self.on_start)
        self.create_service(Trigger, '~/abort', self.on_abort)
        self.ticks = itertools.count()
        self.create_timer(1.0 / TICK_RATE, self.on_tick)
        self._publish_state('idle')
        self.screen_publisher.publish(image_message(
            render_screen('Hello. I am ready to help you dress.'), self._stamp()))
        # A restarted executive: the arm stops, the interrupted episode ends with a reason,
        # and everything the knowledge base has not acknowledged is sent again.
        self._halt_arm('the executive started')
        if self.outbox.problem:
            self.get_logger().error(self.outbox.problem)
        self._end_interrupted_episode()
        for identifier in self.outbox.pending:
            self.resends[identifier] = (self.now(), 0)
        if self.outbox.pending:
            self.get_logger().info(f'{len(self.outbox.pending)} unacknowledged records in the '
                                   f'outbox {self.outbox.path}: resending')

    # ------------------------------------------------------------------ helpers

    def now(self):
        """Return the ROS clock's time in seconds."""
        return self.get_clock().now().nanoseconds * 1e-9

    def _stamp(self):
        return self.get_clock().now().to_msg()

    def _publish_state(self, state):
        self.state_publisher.publish(String(data=state))

    def _decode(self, message, record_type, what):
        try:
            return decode(message.data, record_type)
        except RecordError as error:
            self._complaints.warn(what, f'rejected {what}: {error}')
            return None

    def dispatch(self, event):
        """Feed one event to the state machine and carry out its commands, in order."""
        self.events.append(event)
        if self.dispatching:
            return  # a command's own event (e.g. a refused release) waits its turn
        self.dispatching = True
        try:
            while self.events:
                before = self.executive.state
                for command in self.executive.handle(self.events.popleft()):
                    self.carry_out(command)
                if self.executive.state != before:
                    self._publish_state(self.executive.state)
        finally:
            self.dispatching = False
            self.events.clear()

    def on_parameters(self, parameters):
        """Apply changed tunables at once, or refuse them all with the reason."""
        known = {item.name for item in fields(ExecutiveConfig)}
        changes = {p.name: p.value for p in parameters if p.name in known}
        if not changes:
            return SetParametersResult(successful=True)
        try:
            config = ExecutiveConfig(**{**asdict(self.config), **changes})
        except (TypeError, ValueError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        self.config = self.executive.config = config
        self.get_logger().info('parameters now: ' + ', '.join(
            f'{name} = {value!r}' for name, value in changes.items()))
        return SetParametersResult(successful=True)

    def diagnostics(self):
        """Return the episode's state and what waits for the knowledge base."""
        pending = len(self.outbox.pending)
        level = DiagnosticStatus.OK if pending < 10 else DiagnosticStatus.WARN
        return level, f'{self.executive.state} {self.episode_id}'.strip(), {
            'state': self.executive.state, 'episode': self.episode_id or 'none',
            'unacknowledged records': pending, 'outbox': str(self.outbox.path)}

    def on_callback_error(self, what, error):
        """Stop whatever moves and plan again: one of the callbacks failed."""
        self.dispatch(Fault(self.now(), f'internal error in {what}'))

    def on_shutdown(self):
        """Halt the arm and end a running episode while messages still go out (shutdown)."""
        self._halt_arm('the executive is shutting down')
        if self.executive.state not in ('idle', 'succeeded', 'failed'):
            self.dispatch(Abort(self.now(), 'the executive was shut down'))
        if self.report is not None:
            self._publish_report()

    def _halt_arm(self, reason):
        self.trajectory_publisher.publish(JointTrajectory(joint_names=list(RIGHT_ARM_JOINTS)))
        if self.halt_client.service_is_ready():
            self.halt_client.call_async(Trigger.Request())
        self.trajectories.clear()
        self.get_logger().info(f'halt: {reason}')

    def _end_interrupted_episode(self):
        episode = self.outbox.episode
        if not episode:
            return
        try:
            report = EpisodeReportRecord(
                str(episode['episode_id']), str(episode['user_id']), str(episode['template']),
                False, 'interrupted: the executive stopped during the episode', 0.0, 0, 0, 0,
                0, 0, 0, int(episode.get('goals_total', 0)), 0.0)
            text = encode(report)
            decode(text, EpisodeReportRecord)
        except (KeyError, TypeError, ValueError) as error:
            self.get_logger().error(f'the interrupted episode in the outbox is unreadable '
                                    f'({error}); it is dropped')
        else:
            self.get_logger().warning(f'episode {report.episode_id} was interrupted by a '
                                      f'restart of the executive: reported as failed')
            self._send_report(text, report.episode_id)
        self._outbox_call(self.outbox.end_episode)

    def _outbox_call(self, function, *args):
        try:
            function(*args)
        except OutboxError as error:
            self._complaints.error('outbox', f'{error}: unacknowledged records will be lost '
                                             f'if the executive stops')

    # ------------------------------------------------------------------ starting

    def on_start(self, request, response):
        """Service: begin an episode (asks the planner for the reachability map first)."""
        if self.executive.state not in ('idle', 'succeeded', 'failed'):
            response.success, response.message = False, f'busy: {self.executive.state}'
            return response
        if self.map_request is not None:
            response.success, response.message = False, 'already starting'
            return response
        if self.garment is not None and self.garment.held is False:
            response.success = False
            response.message = (f'the gripper holds no {self.garment.garment} '
                                f'({self.garment.state}): put one in (in simulation: '
                                f'/arm_sim/reset_garment) and start again')
            return response
        # Unique across restarts: the knowledge base keys its history by episode id.
        self.episode_id = (f'{self.user_id}-{self.template.name}-'
                           f'{time.strftime("%Y%m%dT%H%M%S")}-{next(self.episode_counter)}')
        self.map_request = f'{self.episode_id}-map'
        self.map_waiting = None
        self.map_refresh = None
        self.map_started_with = None
        self.occlusion_at_start = self.occlusion
        self.map_started_at = self.now()
        self.map_detail = ''
        self._request_map()
        response.success = True
        response.message = f'episode {self.episode_id} starting'
        self.get_logger().info(response.message)
        return response

    def _request_map_again(self, token):
        # Resent until answered, as the first map; the planner answers a repeated id once.
        request_id = f'{self.episode_id}-map{token}'
        self.map_refresh = (request_id, token, self.now())
        self.map_request_publisher.publish(String(data=encode(ReachabilityRequestRecord(
            request_id, self.template.name))))

    def _request_map(self):
        # Sent again from on_tick until answered: a planner that is not yet connected when
        # the episode starts would otherwise never hear it.
        self.map_requested_at = self.now()
        self.map_request_publisher.publish(String(data=encode(ReachabilityRequestRecord(
            self.map_request, self.template.name))))

    def on_map(self, message):
        """Start the episode once the reachability map arrives."""
        record = self._decode(message, ReachabilityRecord, 'reachability map')
        if record is None:
            return
        if self.map_refresh is not None and record.id == self.map_refresh[0]:
            self._on_map_again(record)
            return
        if record.id != self.map_request:
            return
        if not record.positions:
            self.map_detail = record.detail or 'an empty map'
            if record.detail.startswith('nobody seen'):
                # Asked again from on_tick (the person may be seen soon) until the deadline.
                self._complaints.warn('map', f'no reachability map yet: {self.map_detail}')
                return
            # A map for a person seen, with nowhere to reach: the executive ends the episode
            # with the reason, or first asks a person turned away to face the robot.
        if not self._constraints_known():
            # What the person taught earlier episodes must be known before the first pose
            # is chosen: constraint_kb (its latched /constraints) may start after the map
            # arrives. The episode starts when they come, or fails at the map's deadline.
            self.map_waiting = record
            served = (f' (it serves {self.other_constraints.user_id!r})'
                      if self.other_constraints is not None else '')
            self.map_detail = (f'the map came, but no constraints of user {self.user_id!r} '
                               f'from constraint_kb yet{served}')
            return
        self._begin(record)

    def _on_map_again(self, record):
        """Hand the state machine the map it asked for again (RequestMap) mid-episode."""
        if not record.positions and record.detail.startswith('nobody seen'):
            return  # asked again from on_tick while the state machine waits for it
        token = self.map_refresh[1]
        self.map_refresh = None
        self.get_logger().info(
            f'reachability map asked again: {len(record.positions)} feasible cells '
            f'({"cached" if record.cached else f"built in {record.build_seconds:.1f} s"})'
            + (f': {record.detail}' if record.detail else ''))
        feasible = FeasibleSet(record.anchor_part, np.array(record.positions).reshape(-1, 3),
                               record.resolution)
        self.dispatch(MapResult(self.now(), token, feasible, record.detail))

    def _constraints_known(self):
        return (self.constraints_record is not None
                and self.constraints_record.user_id == self.user_id)

    def _begin(self, record):
        """Start the episode with the map ``record`` and what is known of the person."""
        self.map_request = None
        self.map_waiting = None
        self.map_started_with = record
        feasible = FeasibleSet(record.anchor_part, np.array(record.positions),
                               record.resolution)
        constraints = self._with_pending_evidence(self.constraints_record.constraints)
        self.min_distance, self.contacts, self.report = None, set(), None
        self.released = False
        self.plans.clear()
        self.plan_results.clear()
        self.trajectories.clear()
        self._outbox_call(self.outbox.begin_episode, {
            'episode_id': self.episode_id, 'user_id': self.user_id,
            'template': self.template.name, 'goals_total': len(self.template.goals),
            'started': time.time()})
        self.dispatch(Start(self.now(), self.user_id, self.template, feasible, constraints,
                            self.episode_id,
                            '' if record.positions else record.detail or 'an empty map'))

    def _with_pending_evidence(self, constraints):
        """Return ``constraints`` with this user's unacknowledged evidence applied, in order."""
        for entry in self._pending_evidence():
            try:
                record = decode(entry['data'], EvidenceRecord)
            except RecordError:
                continue
            if record.user_id == self.user_id:
                for item in record.evidence:
                    constraints = apply_evidence(constraints, item,
                                                 self.config.initial_confidence)
        return constraints

    def on_abort(self, request, response):
        """Service: abort the episode (the arm halts); with nothing running, say so."""
        self._halt_arm('abort service')
        if self.map_request is not None:
            self.map_request = None
            self.map_waiting = None
            self._publish_state('failed')
            self._fail_before_start('aborted: abort service')
            response.success, response.message = True, 'aborted the episode while starting'
            return response
        if self.executive.state in ('idle', 'succeeded', 'failed'):
            response.success = False
            response.message = f'no episode is running (state {self.executive.state})'
            return response
        self.dispatch(Abort(self.now(), 'abort service'))
        response.success, response.message = True, f'state {self.executive.state}'
        return response

    # ------------------------------------------------------------------ events

    def on_joints(self, message):
        """Keep vision's joints in ``base``: the hands that goals ``at: hand`` are placed at."""
        try:
            self.hands.joints(message)
        except ValueError as error:
            self._complaints.warn('user joints', f'rejected joints: {error}')

    def on_body_parts(self, message):
        """Take body parts from vision; their freshness is when they arrive, not their stamp."""
        try:
            parts = pose_array_to_parts(message)
        except ValueError as error:
            self._complaints.warn('body parts', f'rejected body parts: {error}')
            return
        parts = self.hands.with_hands(parts, stamp_seconds(message.header.stamp))
        # Vision holds a joint the camera lost where it was last seen: such a hand is there,
        # but not seen (a step's hand passing behind the strap is not seen to stop short).
        hidden = tuple(self.occlusion.hidden_joints) if self.occlusion is not None else ()
        self.dispatch(BodyParts(self.now(), parts, hidden))
        if self.auto_start and self.executive.state == 'idle' and self.map_request is None:
            self.auto_start = False
            self.on_start(None, Trigger.Response())

    def on_gripper_pose(self, message):
        """Take the driver's measured gripper tip (frame base), ten times a second at most."""
        if message.header.frame_id not in ('base', ''):
            self._complaints.warn('gripper pose', 'ignored robot/right_gripper/pose in frame '
                                                  f'{message.header.frame_id[:40]!r}; expected '
                                                  'base')
            return
        position = message.pose.position
        tip = (position.x, position.y, position.z)
        if not all(np.isfinite(tip)) or max(abs(value) for value in tip) > MAX_TIP_DISTANCE:
            self._complaints.warn('gripper pose', 'ignored a robot/right_gripper/pose that is '
                                                  f'not finite or beyond {MAX_TIP_DISTANCE:g} m '
                                                  'of the base (Baxter reaches about 1.3 m)')
            return
        now = self.now()
        if self.last_gripper_pose is not None and 0.0 <= now - self.last_gripper_pose < 0.1:
            return
        self.last_gripper_pose = now
        self.dispatch(GripperPose(now, tip))

    def on_motion(self, message):
        """Take the motion state from vision."""
        if message.data not in MOTION_STATES:
            self._complaints.warn('motion', f'rejected motion state {message.data[:40]!r}')
            return
        self.dispatch(Motion(self.now(), message.data))

    def on_alive(self, message):
        """Note that a node said it is alive (when it arrived is what counts)."""
        self.dispatch(NodeAlive(self.now(), message.frame_id[:64]))

    def on_plan_result(self, message):
        """Take the planner's answer to one of our requests."""
        record = self._decode(message, PlanResultRecord, 'plan result')
        if record is None or record.id not in self.plans:
            return
        token = self.plans.pop(record.id)
        self.plan_results[token] = record
        duration = record.points[-1]['time'] if record.points else 0.0
        self.dispatch(PlanResult(token, record.feasible, record.reason, record.planning_time,
                                 duration))

    def on_trajectory_status(self, message):
        """Take the arm's progress on our trajectories (ids matched by their stamp's value)."""
        record = self._decode(message, TrajectoryStatusRecord, 'trajectory status')
        if record is None:
            return
        stamp = next((stamp for stamp in self.trajectories
                      if trajectory_id_matches(record.trajectory_id, stamp)), None)
        if stamp is None:
            if self.executive.state == 'executing':
                self._complaints.warn('status', f'trajectory status for an unknown trajectory '
                                                f'{record.trajectory_id[:40]!r} '
                                                f'({record.status}); expected one of '
                                                f'{self._trajectory_ids()}')
            return
        if record.status == 'executing':
            self.dispatch(ExecutionAccepted(self.trajectories[stamp]))
            return
        token = self.trajectories.pop(stamp)
        self.dispatch(ExecutionFinished(token, record.status == 'succeeded',
                                        record.reason or record.status))

    def _trajectory_ids(self):
        ids = [trajectory_id(*divmod(stamp, 1_000_000_000)) for stamp in self.trajectories]
        return ', '.join(ids) or 'none'

    def on_verdict(self, message):
        """Take the verdict of vision on a request."""
        record = self._decode(message, VerdictRecord, 'verdict')
        if record is not None:
            self.dispatch(Verdict(self.now(), record))

    def on_constraints(self, message):
        """
        Take the knowledge base's constraints of the current user.

        While evidence the knowledge base has not acknowledged is pending, its constraints
        are behind what this executive already knows (it is down, or has not caught up):
        they are kept and taken once the last pending evidence is acknowledged.
        """
        record = self._decode(message, ConstraintSetRecord, 'constraints')
        if record is None:
            return
        if record.user_id != self.user_id:
            # Another user's (a knowledge base serving someone else, or a stray publisher):
            # named when an episode waits for this user's, never in place of them.
            self.other_constraints = record
            return
        self.constraints_record = record
        if self.map_waiting is not None and self.map_request is not None:
            self._begin(self.map_waiting)
            return
        if self._pending_evidence():
            self.constraints_behind = True
            return
        self.constraints_behind = False
        self.dispatch(Constraints(record.constraints))

    def _pending_evidence(self):
        return [entry for entry in self.outbox.pending.values() if entry['kind'] == 'evidence']

    def on_ack(self, message):
        """Forget an evidence record or report once the knowledge base committed it."""
        identifier = message.data
        if identifier in self.outbox.pending:
            self.resends.pop(identifier, None)
            self._outbox_call(self.outbox.acknowledge, identifier)
            if self.constraints_behind and not self._pending_evidence():
                self.constraints_behind = False
                if self._constraints_known():  # not another user's, taken in since
                    self.dispatch(Constraints(self.constraints_record.constraints))

    def on_hat(self, message):
        """Note where the hat is (simulation only)."""
        record = self._decode(message, HatRecord, 'hat state')
        if record is not None:
            self.hat_state = record.state

    def on_garment(self, message):
        """Note the simulated garment's ground truth (simulation only)."""
        record = self._decode(message, GarmentRecord, 'garment state')
        if record is not None:
            self.garment = record

    def on_occlusion(self, message):
        """Note vision's hidden joints and its counts of frames with joints hidden."""
        record = self._decode(message, OcclusionRecord, 'occlusion record')
        if record is not None:
            self.occlusion = record

    def on_safety(self, message):
        """Note the arm-person distance over a motion (simulation only)."""
        record = self._decode(message, SafetyRecord, 'safety record')
        if record is None:
            return
        if record.min_distance >= 0.0 or record.contacts:
            self.min_distance = (record.min_distance if self.min_distance is None
                                 else min(self.min_distance, record.min_distance))
        self.contacts |= set(record.contacts)

    def on_tick(self):
        """Let time pass: heartbeat, watchdog and bounds, resends, the report waiting."""
        now = self.now()
        if next(self.ticks) % HEARTBEAT_EVERY == 0:
            self.heartbeat_publisher.publish(Header(stamp=self._stamp(),
                                                    frame_id=self.executive.state))
        self.dispatch(Tick(now))
        if self.map_request is not None:
            if now - self.map_started_at > MAP_DEADLINE_SECONDS:
                self.map_request = None
                self._publish_state('failed')
                if self.map_waiting is not None:
                    self.map_waiting = None
                    self._fail_before_start(
                        f'no constraints from constraint_kb within {MAP_DEADLINE_SECONDS:g} s '
                        f'({self.map_detail}): is constraint_kb running, for this user?')
                else:
                    self._fail_before_start(
                        f'no reachability map from arm_planner within '
                        f'{MAP_DEADLINE_SECONDS:g} s '
                        + (f'(its last answer: {self.map_detail})' if self.map_detail
                           else '(no answer: is arm_planner running?)'))
            elif now - self.map_requested_at > MAP_RESEND_SECONDS:
                self._request_map()
        if self.map_refresh is not None:
            pending = self.executive.map_pending
            if pending is None or pending[0] != self.map_refresh[1]:
                self.map_refresh = None  # the state machine gave up waiting for it
            elif now - self.map_refresh[2] > MAP_RESEND_SECONDS:
                self._request_map_again(self.map_refresh[1])
        self._resend(now)
        if self.unsent:
            self._send_requests(now)
        if self.report is not None:
            garment = self.garment
            if garment is not None and garment.garment == self.template.name != 'hat':
                # The last strap let go of; with none let go, the gripper holds it still.
                settled = garment.worn is not None or not self.released
            else:
                # Under load the hat's first state can come after the release: with a
                # simulator publishing /sim/hat, its state is waited for, not taken as absent.
                hat_expected = (self.hat_state is not None
                                or self.count_publishers('sim/hat') > 0)
                settled = (not self.released or not hat_expected
                           or self.hat_state in ('on_head', 'off_head'))
            if settled:
                self._publish_report()
            elif now - self.report_wait_since > HAT_SETTLE_SECONDS:
                self.get_logger().warning(
                    f'episode {self.report.episode_id}: the garment had not settled '
                    f'{HAT_SETTLE_SECONDS:g} s after the episode ended (hat: '
                    f'{self.hat_state}); the report leaves where it ended empty')
                self._publish_report()

    # ------------------------------------------------------------------ commands

    def carry_out(self, command):
        """Turn one command of the state machine into messages and calls."""
        if isinstance(command, PlanGoal):
            request_id = f'{self.episode_id}-plan{command.token}'
            self.plans[request_id] = command.token
            self.last_goal = command.goal
            self.plan_publisher.publish(String(data=encode(PlanRequestRecord(
                request_id, {'pose': command.goal.pose,
                             'tolerance': list(command.goal.tolerance)}))))
            self.markers_publisher.publish(goal_markers(
                command.goal, self.frame_id, self._stamp(), self.last_target))
        elif isinstance(command, RequestMap):
            self.get_logger().info(f'asking arm_planner for the reachability map again: '
                                   f'{command.reason}')
            self._request_map_again(command.token)
        elif isinstance(command, ExecutePlan):
            self._execute(command.token)
        elif isinstance(command, HaltArm):
            self._halt_arm(command.reason)
        elif isinstance(command, OpenGripper):
            self.released = True
            if self.release_client.service_is_ready():
                future = self.release_client.call_async(Trigger.Request())
                future.add_done_callback(self._on_released)
            else:
                self.dispatch(GripperReleased(False, 'the service '
                                                     '/robot/right_gripper/release is not '
                                                     'available'))
        elif isinstance(command, AskUser):
            self.unsent.append((self.now(), command))
            self._send_requests(self.now())
            self.screen_publisher.publish(image_message(
                render_screen(shown_text(command.request, self.language)), self._stamp()))
            if self.last_goal is not None:
                self.markers_publisher.publish(goal_markers(
                    self.last_goal, self.frame_id, self._stamp(), self.last_target,
                    command.request.text))
        elif isinstance(command, SendEvidence):
            identifier = f'{self.episode_id}-ev{next(self.evidence_counter)}'
            text = encode(EvidenceRecord(identifier, self.user_id, command.evidence))
            self._outbox_call(self.outbox.put, identifier, 'evidence', text)
            self.evidence_publisher.publish(String(data=text))
            self.resends[identifier] = (self.now() + RESEND_SECONDS, 1)
        elif isinstance(command, Say):
            self.last_target = self.executive.target
            self.get_logger().info(command.text)
            self.transcript_publisher.publish(String(data=command.text))
        elif isinstance(command, Finished):
            self.unsent.clear()
            self.report = command.report
            self.report_wait_since = self.now()
            self._halt_arm('the episode ended')
            text = ('All done. Thank you!' if command.report.success
                    else 'Sorry, I could not finish. Please ask for help.')
            self.screen_publisher.publish(image_message(render_screen(text), self._stamp()))

    def _send_requests(self, now):
        """
        Send held requests once vision and the person listen (at most MATCH_WAIT later).

        A request published before its subscribers are discovered is lost (volatile QoS;
        latching it would replay an old request to a restarted listener), so it waits for
        them a little; after that it goes out anyway, to whoever listens, and says so.
        """
        listening = (self.expectation_publisher.get_subscription_count() > 0
                     and self.request_publisher.get_subscription_count() > 0)
        for held, command in list(self.unsent):
            if not listening and now - held < MATCH_WAIT:
                continue
            if not listening:
                self.get_logger().warning(
                    f'request {command.request.id}: nobody subscribes to /user/request or '
                    f'/vision/expectation after {MATCH_WAIT:g} s; sending it anyway')
            self.unsent.remove((held, command))
            self.expectation_publisher.publish(String(data=encode(command.expectation)))
            self.request_publisher.publish(String(data=encode(command.request)))

    def _on_released(self, future):
        try:
            response = future.result()
        except Exception as error:  # noqa: B902 (rclpy passes the service's failure on)
            self.dispatch(GripperReleased(False, f'the release call failed: {error}'))
            return
        self.dispatch(GripperReleased(bool(response.success), response.message[:200]))

    def _execute(self, token):
        result = self.plan_results.get(token)
        if result is None:
            self.get_logger().error(f'no plan for token {token}')
            return
        message = JointTrajectory(joint_names=list(result.joint_names))
        message.header.stamp = self._stamp()
        for point in result.points:
            nanoseconds = int(round(point['time'] * 1e9))
            message.points.append(JointTrajectoryPoint(
                positions=point['positions'], time_from_start=Duration(
                    sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)))
        stamp = message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec
        self.trajectories[stamp] = token
        self.trajectory_publisher.publish(message)

    def _resend(self, now):
        """Resend what the knowledge base has not acknowledged: soon at first, then slower."""
        for identifier, (due, tries) in list(self.resends.items()):
            entry = self.outbox.pending.get(identifier)
            if entry is None:
                del self.resends[identifier]
                continue
            if now < due:
                continue
            publisher = (self.evidence_publisher if entry['kind'] == 'evidence'
                         else self.episode_publisher)
            publisher.publish(String(data=entry['data']))
            tries += 1
            if tries == RESEND_WARN_AFTER:
                self.get_logger().warning(
                    f'{entry["kind"]} {identifier} not acknowledged after {tries} tries: kept '
                    f'in the outbox and resent every {RESEND_BACKOFF_SECONDS:g} s '
                    f'(is constraint_kb running?)')
            delay = RESEND_SECONDS if tries < RESEND_WARN_AFTER else RESEND_BACKOFF_SECONDS
            self.resends[identifier] = (now + delay, tries)

    def _send_report(self, text, episode_id):
        """Publish an episode report and keep it until the knowledge base acknowledges it."""
        self._outbox_call(self.outbox.put, episode_id, 'episode', text)
        self.episode_publisher.publish(String(data=text))
        self.resends[episode_id] = (self.now() + RESEND_SECONDS, 1)

    def _fail_before_start(self, reason):
        self.get_logger().error(f'episode {self.episode_id} failed before it started: {reason}')
        report = EpisodeReportRecord(self.episode_id, self.user_id, self.template.name, False,
                                     reason, 0.0, 0, 0, 0, 0, 0, 0, len(self.template.goals),
                                     0.0)
        self._send_report(encode(report), self.episode_id)

    def _publish_report(self):
        report, self.report = self.report, None
        report.min_arm_body_distance = self.min_distance
        if self.map_started_with is not None:
            report.map_cells = len(self.map_started_with.positions)
            report.map_cached = self.map_started_with.cached
            report.map_build_seconds = self.map_started_with.build_seconds
        start, end = self.occlusion_at_start, self.occlusion
        if end is not None:
            if start is None or start.frames > end.frames:  # vision restarted meanwhile
                start = OcclusionRecord([], [], 0, 0)
            report.frames = end.frames - start.frames
            report.occluded_frames = max(0, end.occluded_frames - start.occluded_frames)
        if self.released and self.hat_state in ('on_head', 'off_head'):
            report.hat_on_head = self.hat_state == 'on_head'
            if self.template.name == 'hat' and report.success and not report.hat_on_head:
                report.success = False
                report.reason = 'the hat did not end up on the head'
        garment = self.garment
        if garment is not None and garment.garment == self.template.name:
            report.garment_worn = garment.worn
            if report.success and garment.worn is False:
                report.success = False
                report.reason = f'the {garment.garment} is not on ({garment.state})'
        if self.contacts:
            report.reason += f' (the arm touched the person: {", ".join(sorted(self.contacts))})'
        self._send_report(encode(report), report.episode_id)
        self._outbox_call(self.outbox.end_episode)
        self.get_logger().info(
            f'episode {report.episode_id}: {"success" if report.success else "failure"} '
            f'({report.reason}), {report.duration:.1f} s, {report.interactions} requests')


def main(args=None):
    """Run the executive node."""
    run(ExecutiveNode, args)


if __name__ == '__main__':
    main()
