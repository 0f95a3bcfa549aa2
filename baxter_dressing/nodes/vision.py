# SPDX-License-Identifier: Apache-2.0
"""
vision: skeletons in, body parts, motion state, occupancy and expectation verdicts out.

A real Kinect tracker can replace the simulated one by publishing /skeleton as
docs/driver_contract.md describes (15 OpenNI joints in a fixed order, frame ``kinect``,
empty when nobody is tracked). Everything the tracker publishes is validated; a bad frame
is rejected with a rate-limited log line and counts as a frame without a person.

/user/motion is a stream: the person's state is published at ``watchdog_rate`` and at once
on every change, so an arm driver that stops hearing it knows vision is gone. Stamps are
checked against the ROS clock (none negative, none from the future or too old, each after
the last); when the clock or the stamps jump back (a restarted simulator), the history is
cleared and the person must be seen still for gamma again, as after a frame stamped more
than ``lost_timeout`` after the last valid one (the person counts as lost in between).

A joint the tracker does not see (all three coordinates NaN) is held where it was last seen
(core/occlusion.py); knees and feet never seen are placed from the hips, on the floor; a
part none of whose joints is seen is judged on the rest of the body; with too little of it
seen the frame counts as one without a person (lost after ``lost_after_frames``). What is
hidden is published on /user/occlusion on every change and once a second.
"""

import math

from baxter_dressing.core.body import (
    BODY_PARTS, body_parts_from_skeleton, SKELETON_JOINTS, SkeletonError, split_tracked,
    transform_joints)
from baxter_dressing.core.geometry import quaternion_from_matrix
from baxter_dressing.core.motion import DepthNoise, joint_epsilons, LOST, MotionMonitor
from baxter_dressing.core.occlusion import OcclusionFiller
from baxter_dressing.core.occupancy import occupancy_voxels
from baxter_dressing.core.records import (
    decode, encode, ExpectationRecord, OcclusionRecord, RecordError)
from baxter_dressing.core.verification import ExpectationWatcher
from baxter_dressing.nodes.common import (
    declare, GuardedNode, RateLimitedLog, RELIABLE, run, SENSOR, SENSOR_IN, StartupError,
    STREAM)
from baxter_dressing.nodes.conversions import (
    joints_to_pose_array, parts_to_pose_array, points_to_cloud, stamp_seconds)
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseArray
import numpy as np
from rclpy.clock import JumpThreshold
from rclpy.duration import Duration
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray


def rotation_from_rpy(roll, pitch, yaw):
    """Return the rotation matrix of fixed-axis roll, pitch, yaw (URDF convention)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch),
                              math.sin(pitch), math.cos(yaw), math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


MAX_WATCHERS = 16  # expectations watched at once; the executive has one open at a time

PART_COLOURS = {'head': (1.0, 0.8, 0.2), 'torso': (0.2, 0.6, 1.0), 'left_arm': (0.3, 0.9, 0.3),
                'right_arm': (0.9, 0.3, 0.9)}


def body_part_markers(parts, header, state):
    """Return RViz markers: an arrow along each part's x axis, and the motion state."""
    markers = MarkerArray()
    for index, name in enumerate(BODY_PARTS):
        marker = Marker(header=header, ns='body_parts', id=index, type=Marker.ARROW)
        pose = parts[name]
        marker.pose.position.x, marker.pose.position.y, marker.pose.position.z = pose.position
        (marker.pose.orientation.x, marker.pose.orientation.y, marker.pose.orientation.z,
         marker.pose.orientation.w) = pose.orientation
        marker.scale.x, marker.scale.y, marker.scale.z = 0.15, 0.03, 0.03
        marker.color.r, marker.color.g, marker.color.b = PART_COLOURS[name]
        marker.color.a = 0.9
        markers.markers.append(marker)
    label = Marker(header=header, ns='body_parts', id=len(BODY_PARTS),
                   type=Marker.TEXT_VIEW_FACING, text=state)
    head = parts['head'].position
    label.pose.position.x, label.pose.position.y, label.pose.position.z = (
        head[0], head[1], head[2] + 0.25)
    label.pose.orientation.w = 1.0
    label.scale.z = 0.08
    label.color.r = label.color.g = label.color.b = label.color.a = 1.0
    markers.markers.append(label)
    return markers


class Vision(GuardedNode):
    """The vision node."""

    NODE_NAME = 'vision'

    def __init__(self):
        """Declare parameters and connect the topics."""
        super().__init__(self.NODE_NAME)
        translation = declare(self, 'kinect_translation', [0.10, 0.0, 0.80],
                              'Position (m) of the kinect frame in base')
        rpy = declare(self, 'kinect_rpy', [0.0, 0.25, 0.0],
                      'Orientation of the kinect frame in base: roll, pitch, yaw (rad)')
        gamma = declare(self, 'gamma', 0.5, 'Seconds a body part must be still to be stopped',
                        low=0.05, high=10.0)
        epsilon = declare(self, 'epsilon', 0.04,
                          'Largest position change (m) over gamma that still counts as still',
                          low=0.001, high=1.0)
        depth_noise = declare(self, 'depth_noise', [0.0012, 0.0019, 0.4],
                              "The camera's axial noise a + b (Z - z0)^2 (m) on a joint at "
                              'depth Z: a, b, z0 (the Kinect: Nguyen et al. 2012)')
        tracker_jitter = declare(self, 'tracker_jitter', 0.003,
                                 "The skeleton tracker's own noise on a joint coordinate (m)",
                                 low=0.0, high=0.5)
        noise_sigmas = declare(self, 'noise_sigmas', 6.0,
                               "A joint's stillness threshold is at least this many standard "
                               'deviations of its noise (0: epsilon alone)', low=0.0, high=100.0)
        lost_frames = declare(self, 'lost_after_frames', 5,
                              'Consecutive frames without a valid person before lost',
                              low=1, high=1000)
        self.lost_timeout = declare(self, 'lost_timeout', 0.15,
                                    'Seconds (ROS clock, by arrival) without a valid frame '
                                    'before lost', low=0.01, high=10.0)
        self.voxel_size = declare(self, 'voxel_size', 0.04, 'Occupancy voxel edge (m)',
                                  low=0.005, high=0.5)
        self.occupancy_every = declare(self, 'occupancy_every_n_frames', 3,
                                       'Publish the occupancy every n valid frames',
                                       low=1, high=100)
        self.base_frame = declare(self, 'base_frame', 'base', 'The robot base frame')
        self.kinect_frame = declare(self, 'kinect_frame', 'kinect',
                                    'The frame skeletons must be in')
        watch_rate = declare(self, 'watchdog_rate', 30.0,
                             'Hz of the /user/motion stream, the lost-tracking and the '
                             'expectation timeout checks', low=1.0, high=1000.0)
        self.future_tolerance = declare(
            self, 'future_tolerance', 0.5,
            'Frames stamped further than this (s) ahead of the ROS clock are rejected',
            low=0.01, high=60.0)
        self.max_age = declare(self, 'max_age', 1.0,
                               'Frames stamped further than this (s) behind the clock are '
                               'rejected as stale', low=0.01, high=60.0)
        self.clock_jump = declare(self, 'clock_jump', 1.0,
                                  'A step back of the clock or the stamps by more than this '
                                  '(s) is a restart: the history is cleared',
                                  low=0.01, high=3600.0)
        occlusion_hold = declare(
            self, 'occlusion_hold', 1.0,
            'Seconds after which a joint the tracker does not see (NaN), held where it was '
            'last seen, is reported stale', low=0.05, high=10.0)
        floor_z = declare(self, 'floor_z', -0.93,
                          'Height (m) of the floor in base_frame (Baxter on its pedestal: '
                          '-0.93); knees and feet never seen are placed on it',
                          low=-5.0, high=5.0)
        estimate_legs = declare(
            self, 'estimate_unseen_legs', True,
            'Place knees and feet the tracker has never seen (a seated or upper-body mode, '
            'feet out of view) from the hips, standing on the floor; false: such a frame '
            'is rejected until every joint has been seen once')
        if len(translation) != 3 or len(rpy) != 3:
            raise StartupError('kinect_translation and kinect_rpy need three numbers each')
        if min(gamma, epsilon, self.voxel_size, watch_rate, self.future_tolerance,
               self.max_age, self.clock_jump) <= 0:
            raise StartupError('gamma, epsilon, voxel_size, watchdog_rate, future_tolerance, '
                               'max_age and clock_jump must be positive')
        self.kinect_translation = np.array(translation, dtype=float)
        self.kinect_quaternion = quaternion_from_matrix(rotation_from_rpy(*rpy))
        self.kinect_axis = rotation_from_rpy(*rpy)[:, 0]  # out of the lens, in base
        self.epsilon = epsilon
        try:
            if len(depth_noise) != 3:
                raise ValueError('depth_noise needs three numbers (a, b, z0)')
            self.noise = DepthNoise(*depth_noise, tracker_jitter, noise_sigmas)
        except ValueError as error:
            raise StartupError(f'depth_noise, tracker_jitter, noise_sigmas: {error}')
        # Stillness from each part's joints (core/motion.py), whatever the posture.
        self.monitor = MotionMonitor(gamma, epsilon, lost_after_frames=lost_frames,
                                     lost_timeout=self.lost_timeout)
        self.filler = OcclusionFiller(occlusion_hold, floor_z if estimate_legs else None)
        self.occluded_frames = 0
        # (hidden, unjudged, stale, inferred, estimated) of the last valid frame
        self.hidden = ((), (), (), (), ())
        self.rejected = 0
        self.valid_frames = 0
        self.last_stamp = None
        self.last_valid_arrival = None
        self.parts = None
        self.watchers = {}
        self._complaints = RateLimitedLog(self.get_logger())
        self.joints_publisher = self.create_publisher(PoseArray, 'user/joints', SENSOR)
        self.parts_publisher = self.create_publisher(PoseArray, 'user/body_parts', SENSOR)
        self.motion_publisher = self.create_publisher(String, 'user/motion', STREAM)
        self.occupancy_publisher = self.create_publisher(PointCloud2, 'user/occupancy', SENSOR)
        self.markers_publisher = self.create_publisher(MarkerArray, 'user/markers', SENSOR)
        self.verdict_publisher = self.create_publisher(String, 'vision/verdict', RELIABLE)
        self.occlusion_publisher = self.create_publisher(String, 'user/occlusion', RELIABLE)
        self.create_timer(1.0, self.publish_occlusion)
        self.create_subscription(PoseArray, 'skeleton', self.on_skeleton, SENSOR_IN)
        self.create_subscription(String, 'vision/expectation', self.on_expectation, RELIABLE)
        self.create_timer(1.0 / watch_rate, self.on_watchdog)
        self._jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(seconds=-self.clock_jump),
                          on_clock_change=False),
            post_callback=self.on_clock_jump)
        self.publish_motion(LOST)

    def now(self):
        """Return the ROS clock's time in seconds."""
        return self.get_clock().now().nanoseconds * 1e-9

    def publish_motion(self, state):
        """Publish the person's motion state (latched)."""
        self.motion_publisher.publish(String(data=state))

    def publish_occlusion(self):
        """Publish what the camera does not see of the person, and the frame counts."""
        hidden_joints, unjudged_parts, stale_joints, inferred, estimated = self.hidden
        self.occlusion_publisher.publish(String(data=encode(OcclusionRecord(
            list(hidden_joints), list(unjudged_parts), self.valid_frames, self.occluded_frames,
            max(self.now(), 0.0), list(stale_joints), list(inferred), list(estimated)))))

    def _note_hidden(self, frame):
        hidden = (frame.hidden_joints, frame.unjudged_parts, frame.stale_joints,
                  frame.inferred_parts, frame.estimated_joints)
        if hidden == self.hidden:
            return
        if frame.estimated_joints != self.hidden[4] and frame.estimated_joints:
            self._complaints.warn(
                f'estimated {frame.estimated_joints}',
                f'never seen by the camera: {", ".join(frame.estimated_joints)}, placed from '
                f'the hips on the floor (the planner avoids them there)', 'info')
        if frame.unjudged_parts:
            self._complaints.warn(
                f'unjudged {frame.unjudged_parts}', 'cannot tell whether the person is still: '
                + '; '.join(f'{part}: {frame.why[part]}' for part in frame.unjudged_parts))
        elif frame.inferred_parts:
            self._complaints.warn(
                f'inferred {frame.inferred_parts}',
                f'not seen by the camera: {", ".join(frame.inferred_parts)} (judged on the '
                f'rest of the body); hidden joints: {", ".join(frame.hidden_joints)}', 'info')
        elif frame.stale_joints:
            self._complaints.warn(
                f'stale {frame.stale_joints}', f'hidden for more than {self.filler.hold:g} s: '
                f'{", ".join(frame.stale_joints)} (judged from the rest of the part)', 'info')
        elif frame.hidden_joints:
            self._complaints.warn(f'hidden {frame.hidden_joints}',
                                  f'not seen by the camera: {", ".join(frame.hidden_joints)}',
                                  'info')
        self.hidden = hidden
        self.publish_occlusion()

    def _reject(self, kind, reason):
        self.rejected += 1
        self._complaints.warn(kind, f'rejected skeleton ({self.rejected} so far): {reason}')
        self._apply(self.monitor.missing())

    def diagnostics(self):
        """Return the person's state, the frames taken and refused, the open expectations."""
        level = DiagnosticStatus.OK if self.monitor.state != LOST else DiagnosticStatus.WARN
        return level, f'the person is {self.monitor.state}', {
            'valid frames': self.valid_frames, 'rejected frames': self.rejected,
            'frames with hidden joints': self.occluded_frames,
            'hidden joints': ', '.join(self.hidden[0]) or 'none',
            'expectations watched': len(self.watchers)}

    def on_callback_error(self, what, error):
        """Declare the person lost (a callback failed): frames must prove them still again."""
        self._apply(self.monitor.lose())

    def on_clock_jump(self, jump):
        """Forget the history: the ROS clock went back (a restarted simulator)."""
        self._restart_history(f'the ROS clock jumped back by '
                              f'{-jump.delta.nanoseconds * 1e-9:.1f} s')

    def _restart_history(self, why):
        self.get_logger().warning(f'{why}: clearing the motion history (the person must be '
                                  f'still for gamma again)')
        self.last_stamp = None
        self.filler.reset()
        self._apply(self.monitor.lose())
        now = self.now()
        for watcher in self.watchers.values():
            watcher.started = now

    def _apply(self, update):
        if update.changed:
            self.publish_motion(update.state)
            if update.state == LOST:
                self.filler.reset()  # where hidden joints were is no longer known
                self.get_logger().warning('person lost from tracking')
                for watcher in self.watchers.values():
                    watcher.update(self.now(), LOST, self.parts)

    def on_skeleton(self, message):
        """Validate one skeleton frame and publish what follows from it."""
        if not message.poses:
            self._apply(self.monitor.missing())
            return
        if message.header.frame_id != self.kinect_frame:
            self._reject('frame', f'frame: expected {self.kinect_frame!r}, got '
                                  f'{message.header.frame_id[:40]!r}')
            return
        if len(message.poses) != len(SKELETON_JOINTS):
            self._reject('length', f'length: expected {len(SKELETON_JOINTS)} joints, got '
                                   f'{len(message.poses)}')
            return
        try:
            stamp = stamp_seconds(message.header.stamp)
        except ValueError as error:
            self._reject('stamp', f'stamp: {error}')
            return
        now = self.now()
        if now > 0.0 and stamp > now + self.future_tolerance:
            self._reject('future', f'stamp {stamp:.3f} is {stamp - now:.3f} s ahead of the '
                                   f'ROS clock (limit {self.future_tolerance:g} s): is the '
                                   f'tracker on the same clock (use_sim_time)?')
            return
        stale = now > 0.0 and stamp < now - self.max_age
        if self.last_stamp is not None and stamp <= self.last_stamp:
            if self.last_stamp - stamp > self.clock_jump and not stale:
                # Stamps went back but agree with the clock: the source restarted.
                self._restart_history(f'skeleton stamps jumped back from '
                                      f'{self.last_stamp:.3f} to {stamp:.3f}')
            else:
                self._reject('order', f'stamp {stamp:.3f} is not after the last '
                                      f'{self.last_stamp:.3f}')
                return
        if stale:
            self._reject('stale', f'stamp {stamp:.3f} is {now - stamp:.3f} s behind the ROS '
                                  f'clock (limit {self.max_age:g} s)')
            return
        gap = self.monitor.gap(stamp)
        if gap > self.lost_timeout and self.monitor.state != LOST:
            # Unseen for longer than lost_timeout (the tracker or this node stalled): the
            # person was lost, whatever the watchdog saw, and must be still for gamma again.
            self._complaints.warn('gap', f'no skeleton frame for {gap:.2f} s of stamps '
                                         f'(limit {self.lost_timeout:g} s): tracking counts '
                                         f'as lost until the person is still again')
            self._apply(self.monitor.lose())
        joints = [(p.position.x, p.position.y, p.position.z) for p in message.poses]
        try:
            joints, tracked = split_tracked(joints)
            if not tracked.any():
                self._apply(self.monitor.missing())  # every joint hidden: nobody tracked
                return
            # A hidden joint's NaN row stays NaN through the transform; no other row mixes.
            frame = self.filler.fill(stamp, transform_joints(
                self.kinect_translation, self.kinect_quaternion, joints), tracked)
            joints_base = frame.joints
            parts = body_parts_from_skeleton(joints_base)
        except (SkeletonError, ValueError) as error:
            self._reject(f'joints {str(error)[:30]}', f'joints: {error}')
            return
        if frame.unjudged_parts:
            # Too little of the person in view to judge them: as good as not tracked.
            self._note_hidden(frame)
            self._reject('too little seen', 'too little of the person seen: ' + '; '.join(
                f'{part}: {frame.why[part]}' for part in frame.unjudged_parts))
            return
        self.filler.accept(stamp, frame)
        self.last_stamp = stamp
        self.last_valid_arrival = now
        self.parts = parts
        self.valid_frames += 1
        if frame.hidden_joints:
            self.occluded_frames += 1  # of the valid frames, as the record says
        self._note_hidden(frame)
        update = self.monitor.update(stamp, parts, joints_base, frame.unjudged_parts,
                                     joint_epsilons(joints_base, self.kinect_translation,
                                                    self.kinect_axis, self.epsilon,
                                                    self.noise))
        self._apply(update)
        header = message.header
        header.frame_id = self.base_frame
        # Joints first: a goal at the hand takes the hands of the parts' own frame.
        self.joints_publisher.publish(joints_to_pose_array(joints_base, self.base_frame,
                                                           header.stamp))
        self.parts_publisher.publish(parts_to_pose_array(parts, header))
        if self.valid_frames % max(1, self.occupancy_every) == 0:
            self.occupancy_publisher.publish(
                points_to_cloud(occupancy_voxels(joints_base, self.voxel_size), header))
            self.markers_publisher.publish(body_part_markers(parts, header, update.state))
        for watcher in list(self.watchers.values()):
            self._publish_verdict(watcher.update(stamp, update.state, parts))

    def on_expectation(self, message):
        """Start watching an expectation; a malformed one is logged and dropped."""
        try:
            record = decode(message.data, ExpectationRecord)
        except RecordError as error:
            self._complaints.warn(f'expectation {str(error)[:40]}',
                                  f'rejected expectation: {error}')
            return
        if record.id not in self.watchers and len(self.watchers) >= MAX_WATCHERS:
            oldest = next(iter(self.watchers))
            del self.watchers[oldest]
            self._complaints.warn('watchers', f'{MAX_WATCHERS} expectations open: dropped the '
                                              f'oldest, {oldest}')
        self.watchers[record.id] = ExpectationWatcher(record, self.now(), self.monitor.state)
        self.get_logger().info(f'watching expectation {record.id} '
                               f'({len(record.expected)} body parts)')

    def _publish_verdict(self, verdict):
        if verdict is None:
            return
        self.watchers.pop(verdict.id, None)
        self.verdict_publisher.publish(String(data=encode(verdict)))
        self.get_logger().info(f'verdict {verdict.id}: {verdict.outcome} {verdict.detail}')

    def on_watchdog(self):
        """Publish the motion stream; declare the person lost when frames stop; time out."""
        now = self.now()
        # Silence is measured by when frames arrive, not by their stamps: a tracker's own
        # latency must not count, and a dead tracker is silent however it stamped.
        if self.monitor.state != LOST and (self.last_valid_arrival is None
                                           or now - self.last_valid_arrival > self.lost_timeout
                                           or now < self.last_valid_arrival - self.clock_jump):
            self._apply(self.monitor.lose())
        self.publish_motion(self.monitor.state)
        for watcher in list(self.watchers.values()):
            self._publish_verdict(watcher.check_time(now, self.parts))


def main(args=None):
    """Run the vision node."""
    run(Vision, args)


if __name__ == '__main__':
    main()
