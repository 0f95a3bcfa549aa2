# SPDX-License-Identifier: Apache-2.0
"""
executive: the turn-taking dressing episode (Algorithms 1 and 2) over ROS topics.

The algorithm is baxter_dressing.core.executive.Executive; this node turns topics into its
events and its commands into messages, service calls and the screen image.
"""

import itertools

from baxter_dressing.core.executive import (
    Abort, AskUser, BodyParts, Constraints, ExecutePlan, ExecutionFinished, Executive,
    ExecutiveConfig, Finished, HaltArm, Motion, OpenGripper, PlanGoal, PlanResult, Say,
    SendEvidence, Start, Tick, Verdict)
from baxter_dressing.core.motion import MOTION_STATES
from baxter_dressing.core.records import (
    ConstraintSetRecord, decode, encode, EpisodeReportRecord, EvidenceRecord, HatRecord,
    PlanRequestRecord, PlanResultRecord, ReachabilityRecord, ReachabilityRequestRecord,
    RecordError, SafetyRecord, TrajectoryStatusRecord, VerdictRecord)
from baxter_dressing.core.repositioning import FeasibleSet
from baxter_dressing.core.templates import load_template, TemplateError
from baxter_dressing.display import render_screen
from baxter_dressing.nodes.common import (
    declare, LATCHED, RateLimitedLog, RELIABLE, run, SENSOR, StartupError)
from baxter_dressing.nodes.conversions import pose_array_to_parts
from baxter_dressing.resources import named_config
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, PoseArray
import numpy as np

from sensor_msgs.msg import Image
from std_msgs.msg import Header, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

EVIDENCE_RESEND_SECONDS = 2.0
HAT_SETTLE_SECONDS = 6.0
MAP_RESEND_SECONDS = 3.0
MAP_DEADLINE_SECONDS = 120.0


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
            'respond_within': 'Seconds the person has to start moving after a request',
            'request_timeout': 'Seconds the person has to finish a request',
            'seed': 'Seed of the constraint activation draws',
        }
        for name, description in descriptions.items():
            config[name] = declare(self, name, getattr(defaults, name), description)
        try:
            self.template = load_template(named_config(self.template_name, 'templates'))
            self.config = ExecutiveConfig(**config)
        except (TemplateError, FileNotFoundError, TypeError, ValueError) as error:
            raise StartupError(f'executive not started: {error}') from None
        self.executive = Executive(self.config)
        self.episode_counter = itertools.count(1)
        self.episode_id = ''
        self.plans = {}          # plan request id -> token
        self.plan_results = {}   # token -> PlanResultRecord
        self.trajectories = {}   # trajectory id -> token
        self.pending_evidence = {}  # evidence id -> (message, sent at, tries)
        self.map_request = None
        self.map_requested_at = 0.0
        self.map_started_at = 0.0
        self.constraints_record = None
        self.min_distance = None
        self.contacts = set()
        self.hat_state = None
        self.released = False
        self.report = None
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
        self.evidence_publisher = self.create_publisher(String, 'constraints/evidence',
                                                        RELIABLE)
        self.episode_publisher = self.create_publisher(String, 'dressing/episode', LATCHED)
        self.state_publisher = self.create_publisher(String, 'dressing/state', LATCHED)
        self.transcript_publisher = self.create_publisher(String, 'dressing/transcript',
                                                          RELIABLE)
        self.screen_publisher = self.create_publisher(Image, 'robot/xdisplay', LATCHED)
        self.markers_publisher = self.create_publisher(MarkerArray, 'dressing/markers', LATCHED)
        self.create_subscription(PoseArray, 'user/body_parts', self.on_body_parts, SENSOR)
        self.create_subscription(String, 'user/motion', self.on_motion, LATCHED)
        self.create_subscription(String, 'arm_planner/result', self.on_plan_result, RELIABLE)
        self.create_subscription(String, 'arm_planner/reachability', self.on_map, LATCHED)
        self.create_subscription(String, 'robot/limb/right/trajectory_status',
                                 self.on_trajectory_status, RELIABLE)
        self.create_subscription(String, 'vision/verdict', self.on_verdict, RELIABLE)
        self.create_subscription(String, 'constraints', self.on_constraints, LATCHED)
        self.create_subscription(String, 'constraints/evidence/ack', self.on_ack, RELIABLE)
        self.create_subscription(String, 'sim/hat', self.on_hat, LATCHED)
        self.create_subscription(String, 'sim/safety', self.on_safety, RELIABLE)
        self.release_client = self.create_client(Trigger, 'robot/right_gripper/release')
        self.halt_client = self.create_client(Trigger, 'robot/limb/right/halt')
        self.create_service(Trigger, '~/start', self.on_start)
        self.create_service(Trigger, '~/abort', self.on_abort)
        self.create_timer(0.1, self.on_tick)
        self._publish_state('idle')
        self.screen_publisher.publish(image_message(
            render_screen('Hello. I am ready to help you dress.'), self._stamp()))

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
        """Feed one event to the state machine and carry out its commands."""
        before = self.executive.state
        for command in self.executive.handle(event):
            self.carry_out(command)
        if self.executive.state != before:
            self._publish_state(self.executive.state)

    # ------------------------------------------------------------------ starting

    def on_start(self, request, response):
        """Service: begin an episode (asks the planner for the reachability map first)."""
        if self.executive.state not in ('idle', 'succeeded', 'failed'):
            response.success, response.message = False, f'busy: {self.executive.state}'
            return response
        if self.map_request is not None:
            response.success, response.message = False, 'already starting'
            return response
        self.episode_id = f'{self.user_id}-{self.template.name}-{next(self.episode_counter)}'
        self.map_request = f'{self.episode_id}-map'
        self.map_started_at = self.now()
        self._request_map()
        response.success = True
        response.message = f'episode {self.episode_id} starting'
        self.get_logger().info(response.message)
        return response

    def _request_map(self):
        # Sent again from on_tick until answered: a planner that is not yet connected when
        # the episode starts would otherwise never hear it.
        self.map_requested_at = self.now()
        self.map_request_publisher.publish(String(data=encode(ReachabilityRequestRecord(
            self.map_request, self.template_name))))

    def on_map(self, message):
        """Start the episode once the reachability map arrives."""
        record = self._decode(message, ReachabilityRecord, 'reachability map')
        if record is None or record.id != self.map_request:
            return
        if not record.positions:
            # Asked again from on_tick (the person may not be seen yet) until the deadline.
            self._complaints.warn('map', f'no reachability map yet: {record.detail or "empty"}')
            return
        self.map_request = None
        feasible = FeasibleSet(record.anchor_part, np.array(record.positions),
                               record.resolution)
        constraints = (self.constraints_record.constraints
                       if self.constraints_record is not None
                       and self.constraints_record.user_id == self.user_id else [])
        self.min_distance, self.contacts, self.report = None, set(), None
        self.released = False
        self.plans.clear()
        self.plan_results.clear()
        self.trajectories.clear()
        self.dispatch(Start(self.now(), self.user_id, self.template, feasible, constraints,
                            self.episode_id))

    def on_abort(self, request, response):
        """Service: abort the episode (the arm halts)."""
        self.dispatch(Abort(self.now(), 'abort service'))
        response.success, response.message = True, f'state {self.executive.state}'
        return response

    # ------------------------------------------------------------------ events

    def on_body_parts(self, message):
        """Take body parts from vision."""
        try:
            parts = pose_array_to_parts(message)
        except ValueError as error:
            self._complaints.warn('body parts', f'rejected body parts: {error}')
            return
        stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
        self.dispatch(BodyParts(stamp, parts))
        if self.auto_start and self.executive.state == 'idle' and self.map_request is None:
            self.auto_start = False
            self.on_start(None, Trigger.Response())

    def on_motion(self, message):
        """Take the motion state from vision."""
        if message.data not in MOTION_STATES:
            self._complaints.warn('motion', f'rejected motion state {message.data!r}')
            return
        self.dispatch(Motion(self.now(), message.data))

    def on_plan_result(self, message):
        """Take the planner's answer to one of our requests."""
        record = self._decode(message, PlanResultRecord, 'plan result')
        if record is None or record.id not in self.plans:
            return
        token = self.plans.pop(record.id)
        self.plan_results[token] = record
        self.dispatch(PlanResult(token, record.feasible, record.reason, record.planning_time))

    def on_trajectory_status(self, message):
        """Take the arm's progress on our trajectories."""
        record = self._decode(message, TrajectoryStatusRecord, 'trajectory status')
        if record is None or record.trajectory_id not in self.trajectories:
            return
        if record.status == 'executing':
            return
        token = self.trajectories.pop(record.trajectory_id)
        self.dispatch(ExecutionFinished(token, record.status == 'succeeded',
                                        record.reason or record.status))

    def on_verdict(self, message):
        """Take the verdict of vision on a request."""
        record = self._decode(message, VerdictRecord, 'verdict')
        if record is not None:
            self.dispatch(Verdict(self.now(), record))

    def on_constraints(self, message):
        """Take the knowledge base's constraints of the current user."""
        record = self._decode(message, ConstraintSetRecord, 'constraints')
        if record is None or record.user_id != self.user_id:
            return
        self.constraints_record = record
        self.dispatch(Constraints(record.constraints))

    def on_ack(self, message):
        """Forget an evidence record once the knowledge base committed it."""
        self.pending_evidence.pop(message.data, None)

    def on_hat(self, message):
        """Note where the hat is (simulation only)."""
        record = self._decode(message, HatRecord, 'hat state')
        if record is not None:
            self.hat_state = record.state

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
        """Let time pass: the watchdog, evidence resends, the report waiting for the hat."""
        now = self.now()
        self.dispatch(Tick(now))
        if self.map_request is not None:
            if now - self.map_started_at > MAP_DEADLINE_SECONDS:
                self.get_logger().error(f'no reachability map within {MAP_DEADLINE_SECONDS:g} s')
                self.map_request = None
                self._publish_state('failed')
                self.episode_publisher.publish(String(data=encode(EpisodeReportRecord(
                    self.episode_id, self.user_id, self.template.name, False,
                    'no reachability map: is anybody in view?', 0.0, 0, 0, 0, 0, 0, 0,
                    len(self.template.goals), 0.0))))
            elif now - self.map_requested_at > MAP_RESEND_SECONDS:
                self._request_map()
        for identifier, (message, sent, tries) in list(self.pending_evidence.items()):
            if now - sent > EVIDENCE_RESEND_SECONDS:
                if tries >= 3:
                    self.get_logger().error(f'evidence {identifier} not acknowledged by the '
                                            f'knowledge base after {tries} tries')
                    del self.pending_evidence[identifier]
                else:
                    self.evidence_publisher.publish(message)
                    self.pending_evidence[identifier] = (message, now, tries + 1)
        if self.report is not None:
            settled = not self.released or self.hat_state in ('on_head', 'off_head', None)
            if settled or now - self.report_wait_since > HAT_SETTLE_SECONDS:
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
        elif isinstance(command, ExecutePlan):
            self._execute(command.token)
        elif isinstance(command, HaltArm):
            self.trajectory_publisher.publish(JointTrajectory(
                joint_names=[f'right_{j}' for j in ('s0', 's1', 'e0', 'e1', 'w0', 'w1', 'w2')]))
            if self.halt_client.service_is_ready():
                self.halt_client.call_async(Trigger.Request())
            self.trajectories.clear()
            self.get_logger().info(f'halt: {command.reason}')
        elif isinstance(command, OpenGripper):
            self.released = True
            if self.release_client.service_is_ready():
                self.release_client.call_async(Trigger.Request())
            else:
                self.get_logger().error('the gripper release service is not available')
        elif isinstance(command, AskUser):
            self.expectation_publisher.publish(String(data=encode(command.expectation)))
            self.request_publisher.publish(String(data=encode(command.request)))
            self.screen_publisher.publish(image_message(render_screen(command.request.text),
                                                        self._stamp()))
            if self.last_goal is not None:
                self.markers_publisher.publish(goal_markers(
                    self.last_goal, self.frame_id, self._stamp(), self.last_target,
                    command.request.text))
        elif isinstance(command, SendEvidence):
            identifier = f'{self.episode_id}-ev{len(self.pending_evidence)}-{self.now():.3f}'
            message = String(data=encode(EvidenceRecord(identifier, self.user_id,
                                                        command.evidence)))
            self.evidence_publisher.publish(message)
            self.pending_evidence[identifier] = (message, self.now(), 1)
        elif isinstance(command, Say):
            self.last_target = self.executive.target
            self.get_logger().info(command.text)
            self.transcript_publisher.publish(String(data=command.text))
        elif isinstance(command, Finished):
            self.report = command.report
            self.report_wait_since = self.now()
            text = ('All done. Thank you!' if command.report.success
                    else 'Sorry, I could not finish. Please ask for help.')
            self.screen_publisher.publish(image_message(render_screen(text), self._stamp()))

    def _execute(self, token):
        result = self.plan_results.get(token)
        if result is None:
            self.get_logger().error(f'no plan for token {token}')
            return
        message = JointTrajectory(joint_names=list(result.joint_names))
        message.header.stamp = self._stamp()
        for point in result.points:
            seconds = point['time']
            message.points.append(JointTrajectoryPoint(
                positions=point['positions'], time_from_start=Duration(
                    sec=int(seconds), nanosec=int(round((seconds % 1.0) * 1e9)) % 1000000000)))
        identifier = f'{message.header.stamp.sec}.{message.header.stamp.nanosec:09d}'
        self.trajectories[identifier] = token
        self.trajectory_publisher.publish(message)

    def _publish_report(self):
        report, self.report = self.report, None
        report.min_arm_body_distance = self.min_distance
        if self.released and self.hat_state in ('on_head', 'off_head'):
            report.hat_on_head = self.hat_state == 'on_head'
            if self.template.name == 'hat' and report.success and not report.hat_on_head:
                report.success = False
                report.reason = 'the hat did not end up on the head'
        if self.contacts:
            report.reason += f' (the arm touched the person: {", ".join(sorted(self.contacts))})'
        self.episode_publisher.publish(String(data=encode(report)))
        self.get_logger().info(
            f'episode {report.episode_id}: {"success" if report.success else "failure"} '
            f'({report.reason}), {report.duration:.1f} s, {report.interactions} requests')


def main(args=None):
    """Run the executive node."""
    run(ExecutiveNode, args)


if __name__ == '__main__':
    main()
