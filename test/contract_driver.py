# SPDX-License-Identifier: Apache-2.0
"""
A kinematic driver for Baxter's right arm, written from the driver contract alone.

It replaces ``arm_sim`` by keeping ``docs/driver_contract.md``: it publishes
``/robot/joint_states``, follows (or refuses) ``/robot/limb/right/joint_trajectory``,
reports every trajectory on ``/robot/limb/right/trajectory_status`` as a
``baxter_dressing/trajectory_status/1`` JSON record, serves ``/robot/limb/right/halt``
and ``/robot/right_gripper/release``, and moves only while ``/user/motion`` says
``stopped`` and ``/executive/heartbeat`` is fresh (both within 0.15 s by arrival).

The arm is ideal and position-controlled: it is exactly where the driver puts it. A
trajectory is followed on its piecewise-linear joint-space path at its own timing or
slower: each control step is shortened, along the path, until no joint exceeds its
velocity limit and the gripper tip (``right_gripper``) moves no faster than the cap.

The contract gives no arm geometry, so the tip speed uses the kinematic chain of the
public baxter_description 1.2.0 URDF (the release the contract names for the joint
limits) with the contract's own tip offset of 0.120 m past ``right_hand``; parameter
``tip_speed_method`` chooses between the exact forward kinematics (``fk``, the default)
and a geometry bound that needs no joint angles (``lever``: the sum over joints of the
joint's step times the longest lever from its axis to the tip).

Run it as ``python test/contract_driver.py [--ros-args -p name:=value ...]``. It uses
the wall clock unless the node parameter ``use_sim_time`` is set.
"""

import json
import math
import sys

import numpy as np

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from sensor_msgs.msg import JointState

from std_msgs.msg import Header, String

from std_srvs.srv import Trigger

from trajectory_msgs.msg import JointTrajectory

RIGHT_JOINTS = ('right_s0', 'right_s1', 'right_e0', 'right_e1',
                'right_w0', 'right_w1', 'right_w2')
LEFT_JOINTS = ('left_s0', 'left_s1', 'left_e0', 'left_e1',
               'left_w0', 'left_w1', 'left_w2')
LOWER = np.array([-1.70168, -2.147, -3.05418, -0.05, -3.059, -1.5708, -3.059])
UPPER = np.array([1.70168, 1.047, 3.05418, 2.618, 3.059, 2.094, 3.059])
VELOCITY_LIMIT = np.array([1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0])
NEUTRAL = (0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0)

LIMIT_SLACK = 1e-6
MAX_POINTS = 10000
MAX_TIME_NS = 3600 * 1_000_000_000
MAX_REASON = 1000
STATUS_SCHEMA = 'baxter_dressing/trajectory_status/1'

HALF_PI = math.pi / 2.0
# (xyz, rpy, index of the revolute joint about the child's z axis or None for a fixed joint),
# from baxter_description 1.2.0 (urdf/baxter.urdf): torso -> right_arm_mount -> ... ->
# right_hand. The last link, right_hand -> right_gripper, is added from the tip offset.
RIGHT_ARM_CHAIN = (
    ((0.024645, -0.219645, 0.118588), (0.0, 0.0, -0.7854), None),
    ((0.055695, 0.0, 0.011038), (0.0, 0.0, 0.0), 0),
    ((0.069, 0.0, 0.27035), (-HALF_PI, 0.0, 0.0), 1),
    ((0.102, 0.0, 0.0), (HALF_PI, 0.0, HALF_PI), 2),
    ((0.069, 0.0, 0.26242), (-HALF_PI, -HALF_PI, 0.0), 3),
    ((0.10359, 0.0, 0.0), (HALF_PI, 0.0, HALF_PI), 4),
    ((0.01, 0.0, 0.2707), (-HALF_PI, -HALF_PI, 0.0), 5),
    ((0.115975, 0.0, 0.0), (HALF_PI, 0.0, HALF_PI), 6),
    ((0.0, 0.0, 0.11355), (0.0, 0.0, 0.0), None),
)


def sensor_qos():
    """Return the QoS of the published sensor streams: best effort, volatile, last 5."""
    return QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE,
                      history=HistoryPolicy.KEEP_LAST, depth=5)


def stream_subscribed_qos():
    """Return the QoS of a subscription to a stream: best effort, volatile, last 10."""
    return QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE,
                      history=HistoryPolicy.KEEP_LAST, depth=10)


def stream_published_qos():
    """Return the QoS of a published stream: reliable, transient local, last 1."""
    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL,
                      history=HistoryPolicy.KEEP_LAST, depth=1)


def reliable_qos():
    """Return the QoS of commands and records: reliable, volatile, last 100."""
    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE,
                      history=HistoryPolicy.KEEP_LAST, depth=100)


def trajectory_id(stamp):
    """
    Return a trajectory's id: its header stamp in exact decimal seconds.

    The contract accepts decimal seconds for the padded ``sec.nanosec`` form; the text
    is exact (integer arithmetic, no float rounding) with trailing zeros dropped but at
    least one fractional digit: 12 s + 500000000 ns is ``12.5``, 12 s + 5 ns is
    ``12.000000005`` and 12 s is ``12.0``.
    """
    total = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
    sign = '-' if total < 0 else ''
    seconds, nanoseconds = divmod(abs(total), 1_000_000_000)
    fraction = f'{nanoseconds:09d}'.rstrip('0') or '0'
    return f'{sign}{seconds}.{fraction}'


def clip_reason(reason):
    """Return a reason shortened to the record's bound of 1000 characters."""
    reason = str(reason)
    if len(reason) <= MAX_REASON:
        return reason
    return reason[:MAX_REASON - 3] + '...'


def _rotation(roll, pitch, yaw):
    """Return the rotation matrix of fixed-axis roll, pitch, yaw (as in URDF)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


class RightArmKinematics:
    """Forward kinematics of Baxter's right gripper tip (``right_gripper``) in ``base``."""

    def __init__(self, tip_offset):
        """Build the chain with the tip ``tip_offset`` metres past right_hand along its z."""
        self._origins = []
        self._joint_of = []
        tip_link = ((0.0, 0.0, tip_offset), (0.0, 0.0, 0.0), None)
        for xyz, rpy, joint in RIGHT_ARM_CHAIN + (tip_link,):
            origin = np.eye(4)
            origin[:3, :3] = _rotation(*rpy)
            origin[:3, 3] = xyz
            self._origins.append(origin)
            self._joint_of.append(joint)
        # Longest lever from each joint's axis to the tip, whatever the joint angles: the
        # sum of the link offsets from that joint to the tip (triangle inequality).
        lengths = [float(np.linalg.norm(xyz)) for xyz, _, _ in RIGHT_ARM_CHAIN[1:]]
        lengths.append(abs(tip_offset))
        self.levers = np.array([sum(lengths[j + 1:]) for j in range(7)])

    def tip(self, q):
        """Return the tip position in ``base`` (m) for the seven joint angles ``q`` (rad)."""
        transform = np.eye(4)
        for origin, joint in zip(self._origins, self._joint_of):
            transform = transform @ origin
            if joint is not None:
                c, s = math.cos(q[joint]), math.sin(q[joint])
                rotated = transform[:3, :2].copy()
                transform[:3, 0] = c * rotated[:, 0] + s * rotated[:, 1]
                transform[:3, 1] = -s * rotated[:, 0] + c * rotated[:, 1]
        return transform[:3, 3].copy()


class JointPath:
    """
    A piecewise-linear joint-space path with the fastest time each segment allows.

    Segment ``k`` runs from ``waypoints[k]`` to ``waypoints[k + 1]``; it takes at least the
    trajectory's own time for it and at least the time every joint needs at its velocity
    limit. The position on the path is ``(segment, fraction)``.
    """

    def __init__(self, waypoints, times, velocity_limits):
        """Build the path from ``waypoints`` (n x 7) reached at ``times`` (n, seconds)."""
        self.waypoints = np.asarray(waypoints, dtype=float)
        times = np.asarray(times, dtype=float)
        steps = np.abs(np.diff(self.waypoints, axis=0))
        needed = np.max(steps / velocity_limits, axis=1) if len(steps) else np.zeros(0)
        self.durations = np.maximum(np.diff(times), needed)

    @property
    def segments(self):
        """Return the number of segments."""
        return len(self.durations)

    def position(self, segment, fraction):
        """Return the joint angles at ``(segment, fraction)``."""
        if segment >= self.segments:
            return self.waypoints[-1].copy()
        start = self.waypoints[segment]
        return start + fraction * (self.waypoints[segment + 1] - start)

    def advance(self, segment, fraction, budget):
        """
        Advance along the path by ``budget`` seconds at the fastest the segments allow.

        Return the new ``(segment, fraction)`` and the joint configurations passed, from
        the start through every waypoint crossed to the end, so the caller can measure
        what the gripper tip does on the way.
        """
        configs = [self.position(segment, fraction)]
        while segment < self.segments:
            duration = self.durations[segment]
            remaining = (1.0 - fraction) * duration
            if remaining <= budget:
                budget -= remaining
                segment += 1
                fraction = 0.0
                configs.append(self.waypoints[segment].copy())
                continue
            fraction += budget / duration
            configs.append(self.position(segment, fraction))
            break
        return segment, fraction, configs


class ActiveTrajectory:
    """A trajectory being followed: its id, its path and where the arm is on it."""

    def __init__(self, identifier, path):
        """Start at the beginning of ``path``."""
        self.identifier = identifier
        self.path = path
        self.segment = 0
        self.fraction = 0.0


class TrajectoryRefused(ValueError):
    """A trajectory that breaks the contract; the message is the reason."""


def parse_trajectory(msg, slack=LIMIT_SLACK):
    """
    Check a non-empty trajectory and return its right-arm positions and times.

    Return ``(positions, times)``: an n x 7 array in the order of ``RIGHT_JOINTS`` and the
    ``time_from_start`` of each point in seconds. Raise ``TrajectoryRefused`` with the
    reason when a name is missing or doubled, a point has the wrong number of positions,
    a position is not finite or lies outside the limits, a time is negative, not
    increasing or above 3600 s, or there are more than 10000 points.
    """
    names = list(msg.joint_names)
    seen = set()
    for name in names:
        if name in seen:
            raise TrajectoryRefused(f'joint {name!r} is named twice')
        seen.add(name)
    missing = [name for name in RIGHT_JOINTS if name not in seen]
    if missing:
        raise TrajectoryRefused(f'joint_names lacks {", ".join(missing)}')
    if len(msg.points) > MAX_POINTS:
        raise TrajectoryRefused(f'{len(msg.points)} points, more than {MAX_POINTS}')
    columns = [names.index(name) for name in RIGHT_JOINTS]
    positions = np.empty((len(msg.points), 7))
    times = np.empty(len(msg.points))
    previous_ns = None
    for index, point in enumerate(msg.points):
        values = np.asarray(point.positions, dtype=float)
        if len(values) != len(names):
            raise TrajectoryRefused(
                f'point {index} has {len(values)} positions for {len(names)} joint names')
        if not np.all(np.isfinite(values)):
            raise TrajectoryRefused(f'point {index} has a position that is not finite')
        row = values[columns]
        outside = np.nonzero((row < LOWER - slack) | (row > UPPER + slack))[0]
        if len(outside):
            joint = int(outside[0])
            raise TrajectoryRefused(
                f'point {index}: {RIGHT_JOINTS[joint]} = {row[joint]:.6f} rad lies outside '
                f'its limits [{LOWER[joint]}, {UPPER[joint]}]')
        stamp_ns = (int(point.time_from_start.sec) * 1_000_000_000
                    + int(point.time_from_start.nanosec))
        if stamp_ns < 0:
            raise TrajectoryRefused(f'point {index}: time_from_start is negative')
        if stamp_ns > MAX_TIME_NS:
            raise TrajectoryRefused(f'point {index}: time_from_start is above 3600 s')
        if previous_ns is not None and stamp_ns <= previous_ns:
            raise TrajectoryRefused(
                f'point {index}: time_from_start does not increase from point {index - 1}')
        previous_ns = stamp_ns
        positions[index] = row
        times[index] = stamp_ns * 1e-9
    return positions, times


class ContractDriver(Node):
    """The kinematic right-arm driver node (replaces ``arm_sim``)."""

    def __init__(self):
        """Declare the parameters, check them and open every topic and service."""
        super().__init__('contract_driver')
        self.declare_parameter('control_rate', 100.0)
        self.declare_parameter('supervision_timeout', 0.15)
        self.declare_parameter('max_tip_speed', 0.25)
        self.declare_parameter('tip_speed_margin', 0.95)
        self.declare_parameter('tip_speed_method', 'fk')
        self.declare_parameter('tip_offset', 0.120)
        self.declare_parameter('velocity_scale', 0.99)
        self.declare_parameter('goal_tolerance', 0.01)
        self.declare_parameter('max_step', 0.05)
        self.declare_parameter('start_positions', list(NEUTRAL))
        self.declare_parameter('publish_left_arm', False)
        self.declare_parameter('left_positions', list(NEUTRAL))
        self.declare_parameter('publish_alive', True)
        self.declare_parameter('alive_rate', 30.0)

        value = self._parameter
        rate = value('control_rate')
        if not 50.0 <= rate <= 100.0:
            raise ValueError('control_rate must be 50-100 Hz (joint states go out each step)')
        self._timeout_ns = int(value('supervision_timeout') * 1e9)
        if not 0.0 < value('supervision_timeout') <= 0.15:
            raise ValueError('supervision_timeout must be in (0, 0.15] s')
        self._tip_cap = value('max_tip_speed') * value('tip_speed_margin')
        if not 0.0 < self._tip_cap <= 0.25:
            raise ValueError('max_tip_speed * tip_speed_margin must be in (0, 0.25] m/s')
        self._tip_method = value('tip_speed_method')
        if self._tip_method not in ('fk', 'lever'):
            raise ValueError("tip_speed_method must be 'fk' or 'lever'")
        scale = value('velocity_scale')
        if not 0.0 < scale <= 1.0:
            raise ValueError('velocity_scale must be in (0, 1]')
        self._velocity_limits = VELOCITY_LIMIT * scale
        self._goal_tolerance = value('goal_tolerance')
        self._max_step = value('max_step')
        if not 0.0 < self._max_step <= 0.1:
            raise ValueError('max_step must be in (0, 0.1] s')
        start = np.asarray(value('start_positions'), dtype=float)
        if start.shape != (7,) or not np.all(np.isfinite(start)) or np.any(
                start < LOWER) or np.any(start > UPPER):
            raise ValueError('start_positions must be 7 finite angles within the limits')
        self._publish_left = value('publish_left_arm')
        self._left = [float(x) for x in value('left_positions')]
        if len(self._left) != 7:
            raise ValueError('left_positions must have 7 angles')
        if not 1.0 <= value('alive_rate') <= 100.0:
            raise ValueError('alive_rate must be 1-100 Hz')

        self._kinematics = RightArmKinematics(value('tip_offset'))
        self._q = start
        self._tip = self._kinematics.tip(self._q)
        self._active = None
        self._holding = True
        self._last_tick_ns = None
        self._motion = None           # (text, arrival in ns on this node's clock)
        self._heartbeat_ns = None     # arrival in ns on this node's clock
        self._permitted = None

        self._joint_states = self.create_publisher(
            JointState, '/robot/joint_states', sensor_qos())
        self._status = self.create_publisher(
            String, '/robot/limb/right/trajectory_status', reliable_qos())
        self.create_subscription(JointTrajectory, '/robot/limb/right/joint_trajectory',
                                 self._on_trajectory, reliable_qos())
        self.create_subscription(String, '/user/motion', self._on_motion,
                                 stream_subscribed_qos())
        self.create_subscription(Header, '/executive/heartbeat', self._on_heartbeat,
                                 stream_subscribed_qos())
        self.create_service(Trigger, '/robot/limb/right/halt', self._on_halt)
        self.create_service(Trigger, '/robot/right_gripper/release', self._on_release)
        self.create_timer(1.0 / rate, self._on_tick)
        if value('publish_alive'):
            self._alive = self.create_publisher(Header, '/dressing/alive',
                                                stream_published_qos())
            self.create_timer(1.0 / value('alive_rate'), self._on_alive)
        self.get_logger().info(
            f'right arm at {np.round(self._q, 3).tolist()}, control {rate:g} Hz, '
            f'tip cap {self._tip_cap:.3f} m/s ({self._tip_method}), supervision '
            f'{value("supervision_timeout"):g} s')

    def _parameter(self, name):
        """Return the value of parameter ``name``."""
        return self.get_parameter(name).value

    def _now_ns(self):
        """Return this node's clock in nanoseconds (wall clock unless use_sim_time)."""
        return self.get_clock().now().nanoseconds

    # Supervision -------------------------------------------------------------------------

    def _on_motion(self, msg):
        """Remember the person's motion state and when it arrived."""
        self._motion = (msg.data, self._now_ns())

    def _on_heartbeat(self, msg):
        """Remember when the executive's heartbeat arrived (its content is for logs)."""
        del msg
        self._heartbeat_ns = self._now_ns()

    def permission(self, now_ns):
        """
        Return ``(permitted, reason)``: may the arm move at ``now_ns``.

        Both the last ``/user/motion`` (saying ``stopped``) and the last heartbeat must
        have arrived at most the supervision timeout ago on this node's clock. An arrival
        stamped after ``now_ns`` (the clock went back) counts as stale.
        """
        if self._motion is None:
            return False, 'no motion state from vision yet'
        text, arrival = self._motion
        age = now_ns - arrival
        if age < 0 or age > self._timeout_ns:
            return False, f'no motion state from vision for {max(age, 0) * 1e-9:.2f} s'
        if text != 'stopped':
            if text == 'moving':
                return False, 'the person is moving'
            if text == 'lost':
                return False, 'the person is lost'
            return False, f'the person is not known to be stopped (motion says {text[:40]!r})'
        if self._heartbeat_ns is None:
            return False, 'no heartbeat from the executive yet'
        age = now_ns - self._heartbeat_ns
        if age < 0 or age > self._timeout_ns:
            return False, f'no heartbeat from the executive for {max(age, 0) * 1e-9:.2f} s'
        return True, ''

    # Statuses ----------------------------------------------------------------------------

    def _send_status(self, identifier, status, reason='', error=0.0):
        """Publish one trajectory_status record."""
        record = {
            'schema': STATUS_SCHEMA,
            'trajectory_id': identifier,
            'status': status,
            'reason': clip_reason(reason),
            'stamp': self._now_ns() * 1e-9,
            'error': float(error),
        }
        msg = String()
        msg.data = json.dumps(record, allow_nan=False)
        self._status.publish(msg)

    def _halt_active(self, reason):
        """Stop now; the running trajectory, if any, ends ``halted``. Return if one ran."""
        active = self._active
        if active is None:
            return False
        self._active = None
        self._send_status(active.identifier, 'halted', reason)
        self.get_logger().info(f'trajectory {active.identifier} halted: {reason}')
        return True

    # Commands ----------------------------------------------------------------------------

    def _on_trajectory(self, msg):
        """Follow, refuse or (when empty) stop, as the contract says."""
        try:
            self._handle_trajectory(msg)
        except Exception as error:  # a bad input must never stop the driver
            self.get_logger().error(f'trajectory dropped: {error!r}',
                                    throttle_duration_sec=1.0)

    def _handle_trajectory(self, msg):
        """Do the work of ``_on_trajectory``."""
        if len(msg.points) == 0:
            self._halt_active('empty trajectory')
            return
        identifier = trajectory_id(msg.header.stamp)
        try:
            positions, times = parse_trajectory(msg)
            permitted, reason = self.permission(self._now_ns())
            if not permitted:
                raise TrajectoryRefused(reason)
        except TrajectoryRefused as refusal:
            reason = str(refusal)
            self._halt_active(f'stopped because a new trajectory was refused: {reason}')
            self._send_status(identifier, 'rejected', reason)
            self.get_logger().warning(f'trajectory {identifier} rejected: {reason}',
                                      throttle_duration_sec=1.0)
            return
        self._halt_active('replaced by a new trajectory')
        waypoints = np.vstack([self._q[np.newaxis, :], positions])
        path = JointPath(waypoints, np.concatenate([[0.0], times]), self._velocity_limits)
        self._active = ActiveTrajectory(identifier, path)
        self._send_status(identifier, 'executing')
        self.get_logger().info(
            f'trajectory {identifier}: {len(times)} points over {times[-1]:.2f} s')

    def _on_halt(self, request, response):
        """Stop within this control step."""
        del request
        was_moving = self._halt_active('the halt service was called')
        response.success = True
        response.message = 'halted' if was_moving else 'the arm was not moving'
        return response

    def _on_release(self, request, response):
        """Open the gripper: it lets go of the garment the first time only."""
        del request
        if self._holding:
            self._holding = False
            response.success = True
            response.message = 'released the garment'
        else:
            response.success = False
            response.message = 'the gripper held nothing'
        self.get_logger().info(f'release: {response.message}')
        return response

    # Control -----------------------------------------------------------------------------

    def _on_tick(self):
        """One control step: supervise, advance the arm, publish the joint states."""
        try:
            now_ns = self._now_ns()
            if self._last_tick_ns is None or now_ns < self._last_tick_ns:
                dt = 0.0
            else:
                dt = min((now_ns - self._last_tick_ns) * 1e-9, self._max_step)
            self._last_tick_ns = now_ns
            permitted, reason = self.permission(now_ns)
            if permitted != self._permitted:
                self._permitted = permitted
                self.get_logger().info('motion permitted' if permitted
                                       else f'motion not permitted: {reason}')
            if self._active is not None:
                if permitted:
                    self._advance(dt)
                else:
                    self._halt_active(reason)
            self._publish_joint_states(now_ns)
        except Exception as error:  # stop rather than move on an internal error
            self.get_logger().error(f'control step failed: {error!r}',
                                    throttle_duration_sec=1.0)
            try:
                self._halt_active(f'internal error of the driver: {error!r}')
            finally:
                self._active = None

    def _tip_travel(self, configs):
        """Return how far the gripper tip travels through ``configs`` (an upper bound)."""
        travel = 0.0
        if self._tip_method == 'lever':
            for before, after in zip(configs[:-1], configs[1:]):
                travel += float(np.dot(np.abs(after - before), self._kinematics.levers))
            return travel
        previous_tip = self._tip
        for before, after in zip(configs[:-1], configs[1:]):
            pieces = max(1, int(math.ceil(float(np.max(np.abs(after - before))) / 0.02)))
            for piece in range(1, pieces + 1):
                tip = self._kinematics.tip(before + (after - before) * (piece / pieces))
                travel += float(np.linalg.norm(tip - previous_tip))
                previous_tip = tip
        return travel

    def _advance(self, dt):
        """Move along the running trajectory for ``dt`` seconds within every speed cap."""
        active = self._active
        if dt <= 0.0:
            return
        allowed = self._tip_cap * dt
        budget = dt
        for _ in range(30):
            segment, fraction, configs = active.path.advance(
                active.segment, active.fraction, budget)
            travel = self._tip_travel(configs)
            if travel <= allowed:
                break
            budget *= max(0.05, 0.95 * allowed / travel)
        else:
            return  # no step short enough was found: stay where the arm is this step
        self._q = np.clip(configs[-1], LOWER, UPPER)
        self._tip = self._kinematics.tip(self._q)
        active.segment, active.fraction = segment, fraction
        if segment >= active.path.segments:
            self._active = None
            error = float(np.max(np.abs(self._q - active.path.waypoints[-1])))
            if error <= self._goal_tolerance:
                self._send_status(active.identifier, 'succeeded', error=error)
                self.get_logger().info(f'trajectory {active.identifier} succeeded')
            else:
                self._send_status(active.identifier, 'halted',
                                  f'ended {error:.4f} rad from the last point')

    def _publish_joint_states(self, now_ns):
        """Publish the joint angles, stamped with this node's clock."""
        msg = JointState()
        seconds, nanoseconds = divmod(now_ns, 1_000_000_000)
        msg.header.stamp.sec = seconds
        msg.header.stamp.nanosec = nanoseconds
        names = list(RIGHT_JOINTS)
        positions = [float(x) for x in self._q]
        if self._publish_left:
            names = list(LEFT_JOINTS) + names
            positions = self._left + positions
        msg.name = names
        msg.position = positions
        self._joint_states.publish(msg)

    def _on_alive(self):
        """Say on ``/dressing/alive`` that this node runs (frame_id its name)."""
        msg = Header()
        msg.stamp = self.get_clock().now().to_msg()
        msg.frame_id = self.get_name()
        self._alive.publish(msg)

    def shutdown_halt(self):
        """Stop the arm before the node goes away (the running trajectory ends halted)."""
        self._halt_active('the driver is shutting down')


def main(args=None):
    """Run the driver until Ctrl-C or an external shutdown; return the exit code."""
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = ContractDriver()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as error:
        print(f'contract_driver: {error}', file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            try:
                node.shutdown_halt()
            except Exception:  # the context may already be shut down
                pass
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
