# SPDX-License-Identifier: Apache-2.0
"""
ros2_control_bridge: the driver contract in front of a ros2_control trajectory controller.

A ros2_control ``joint_trajectory_controller`` takes ``trajectory_msgs/JointTrajectory`` on
its ``~/joint_trajectory`` topic (an empty one stops it) and the joint state broadcaster
publishes ``/joint_states``; neither speaks the dressing package's driver contract (JSON
trajectory statuses, Trigger halt and release, supervision). This node does, toward the
dressing nodes, and drives the controller:

- it refuses what the contract refuses (``core.trajectory.check_trajectory``);
- it re-times what it forwards so that the controller, which follows timing exactly,
  keeps the joint velocity limits and 0.25 m/s at the gripper (``core.trajectory.retime``);
- it moves the arm only with fresh permission (``core.supervision``) and stops the
  controller (an empty trajectory) within one control step when it is lost;
- it reports ``executing``, then ``succeeded`` once the joint states reach the last point
  (within ``goal_tolerance``) or ``halted``;
- it republishes ``/joint_states`` as ``/robot/joint_states`` and forwards the release to a
  gripper's Trigger service, if one is configured.
"""

import time

from baxter_dressing.core.records import (
    encode, trajectory_id as format_trajectory_id, TrajectoryStatusRecord)
from baxter_dressing.core.supervision import Supervisor
from baxter_dressing.core.trajectory import check_trajectory, retime, TrajectoryError
from baxter_dressing.nodes.common import (
    declare, GuardedNode, RateLimitedLog, RELIABLE, run, SENSOR, SENSOR_IN, StartupError,
    STREAM_IN)
from baxter_dressing.nodes.conversions import duration_seconds
from baxter_dressing.robot_model import (
    LOWER_LIMITS, MAX_TIP_SPEED, RIGHT_ARM_JOINTS, tip_position, UPPER_LIMITS,
    VELOCITY_LIMITS)
from builtin_interfaces.msg import Duration
import numpy as np
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from std_msgs.msg import Header, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint


class Active:
    """The trajectory the controller is following: its id, end and when it was sent."""

    def __init__(self, identifier, final, duration, sent):
        """Remember what was forwarded."""
        self.id = identifier
        self.final = final
        self.duration = duration
        self.sent = sent


class Ros2ControlBridge(GuardedNode):
    """The driver contract on one side, a joint_trajectory_controller on the other."""

    NODE_NAME = 'ros2_control_bridge'

    def __init__(self):
        """Declare parameters and connect both sides."""
        super().__init__(self.NODE_NAME)
        controller_topic = declare(
            self, 'controller_topic', '/joint_trajectory_controller/joint_trajectory',
            'The trajectory topic of the controller', read_only=True)
        joint_states_topic = declare(self, 'joint_states_topic', '/joint_states',
                                     'Where the controller side publishes joint states',
                                     read_only=True)
        gripper_service = declare(self, 'gripper_service', '',
                                  'A std_srvs/Trigger service that opens the gripper; empty: '
                                  'no gripper (the release answers false)', read_only=True)
        timeout = declare(self, 'supervision_timeout', 0.15,
                          'Seconds after the last /user/motion or heartbeat before a halt',
                          low=0.01, high=5.0)
        require_heartbeat = declare(self, 'require_heartbeat', True,
                                    'Move only while the heartbeat of the executive is fresh')
        self.max_tip_speed = declare(self, 'max_tip_speed', MAX_TIP_SPEED,
                                     'Gripper speed cap (m/s) the re-timing keeps',
                                     low=0.001, high=2.0)
        self.goal_tolerance = declare(self, 'goal_tolerance', 0.02,
                                      'Largest joint error (rad) at the end of a success',
                                      low=0.0001, high=1.0)
        self.goal_time = declare(self, 'goal_time', 2.0,
                                 'Seconds past the end of a trajectory for the controller to '
                                 'reach it before it counts as halted', low=0.0, high=60.0)
        rate = declare(self, 'control_rate', 100.0, 'Hz of the supervision and progress check',
                       low=1.0, high=1000.0)
        if min(timeout, self.max_tip_speed, self.goal_tolerance, self.goal_time, rate) <= 0:
            raise StartupError('supervision_timeout, max_tip_speed, goal_tolerance, goal_time '
                               'and control_rate must be positive')
        self.supervisor = Supervisor(timeout, require_heartbeat)
        self.positions = None
        self.active = None
        self._complaints = RateLimitedLog(self.get_logger())
        self.controller = self.create_publisher(JointTrajectory, controller_topic, RELIABLE)
        self.joint_publisher = self.create_publisher(JointState, 'robot/joint_states', SENSOR)
        self.status_publisher = self.create_publisher(
            String, 'robot/limb/right/trajectory_status', RELIABLE)
        self.create_subscription(JointState, joint_states_topic, self.on_joint_states,
                                 SENSOR_IN)
        self.create_subscription(JointTrajectory, 'robot/limb/right/joint_trajectory',
                                 self.on_trajectory, RELIABLE)
        self.create_subscription(String, 'user/motion', self.on_motion, STREAM_IN)
        self.create_subscription(Header, 'executive/heartbeat', self.on_heartbeat, STREAM_IN)
        self.create_service(Trigger, 'robot/limb/right/halt', self.on_halt)
        self.gripper = self.create_client(Trigger, gripper_service) if gripper_service else None
        # A coroutine: the executor runs other callbacks while it awaits the gripper.
        self.create_service(Trigger, 'robot/right_gripper/release', self.on_release)
        self.create_timer(1.0 / rate, self.on_control)
        self.get_logger().info(f'ros2_control bridge: contract <-> {controller_topic}, '
                               f'{joint_states_topic}')

    def now(self):
        """Return the ROS clock's time in seconds."""
        return self.get_clock().now().nanoseconds * 1e-9

    def on_callback_error(self, what, error):
        """Stop the controller: one of the callbacks failed."""
        self.halt(f'internal error in {what}')

    def on_shutdown(self):
        """Stop the controller: the bridge is shutting down."""
        self.halt('the bridge is shutting down')

    # ------------------------------------------------------------------ the contract side

    def _status(self, identifier, status, reason='', error=0.0):
        self.status_publisher.publish(String(data=encode(TrajectoryStatusRecord(
            identifier, status, reason[:900], max(0.0, self.now()), error))))

    def halt(self, reason):
        """Stop the controller where the arm is; the running trajectory ends halted."""
        self.controller.publish(JointTrajectory(joint_names=list(RIGHT_ARM_JOINTS)))
        if self.active is not None:
            active, self.active = self.active, None
            self._status(active.id, 'halted', reason)
            self.get_logger().info(f'trajectory {active.id} halted: {reason}')

    def on_joint_states(self, message):
        """Keep the arm's positions and pass the joint states on as /robot/joint_states."""
        positions = dict(zip(message.name, message.position))
        if not all(name in positions for name in RIGHT_ARM_JOINTS):
            self._complaints.warn('joints', 'joint states without the seven right-arm joints')
            return
        values = np.array([positions[name] for name in RIGHT_ARM_JOINTS], dtype=float)
        if not np.all(np.isfinite(values)):
            self._complaints.warn('joints', 'joint states with positions that are not finite')
            return
        self.positions = values
        self.joint_publisher.publish(message)

    def on_motion(self, message):
        """Note vision's word on the person; anything but stopped halts at once."""
        self.supervisor.on_motion(self.now(), message.data)
        if message.data != 'stopped':
            self.halt(f'the person is {message.data[:20]}')

    def on_heartbeat(self, message):
        """Note the executive's heartbeat (its arrival is what counts)."""
        self.supervisor.on_heartbeat(self.now())

    def on_trajectory(self, message):
        """Check, re-time and forward a trajectory; an empty one stops the controller."""
        identifier = format_trajectory_id(message.header.stamp.sec, message.header.stamp.nanosec)
        if not message.points:
            self.halt('empty trajectory')
            return
        try:
            times, positions = check_trajectory(
                message.joint_names,
                [(point.positions, duration_seconds(point.time_from_start))
                 for point in message.points],
                RIGHT_ARM_JOINTS, LOWER_LIMITS, UPPER_LIMITS)
        except TrajectoryError as error:
            self.halt(f'a rejected trajectory replaced it ({error})')
            self._status(identifier, 'rejected', str(error))
            self._complaints.warn('trajectory', f'rejected trajectory {identifier}: {error}')
            return
        refusal = self.supervisor.why_not(self.now())
        if not refusal and self.positions is None:
            refusal = 'no joint states from the controller yet'
        if refusal:
            self.halt('a refused trajectory replaced it')
            self._status(identifier, 'rejected', refusal)
            return
        if self.active is not None:
            self.halt('replaced by a new trajectory')
        timed = retime(times, positions, self.positions, VELOCITY_LIMITS, tip_position,
                       self.max_tip_speed)
        forward = JointTrajectory(joint_names=list(RIGHT_ARM_JOINTS))
        for row, seconds in zip(positions, timed):
            nanoseconds = int(round(seconds * 1e9))
            forward.points.append(JointTrajectoryPoint(
                positions=[float(v) for v in row], time_from_start=Duration(
                    sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)))
        self.controller.publish(forward)
        self.active = Active(identifier, positions[-1], float(timed[-1]), time.monotonic())
        self._status(identifier, 'executing')

    def on_control(self):
        """Halt without permission; report a trajectory's end from the joint states."""
        if self.active is None:
            return
        refusal = self.supervisor.why_not(self.now())
        if refusal:
            self.halt(refusal)
            return
        elapsed = time.monotonic() - self.active.sent
        if elapsed < self.active.duration or self.positions is None:
            return
        error = float(np.max(np.abs(self.positions - self.active.final)))
        if error <= self.goal_tolerance:
            active, self.active = self.active, None
            self._status(active.id, 'succeeded', '', error)
        elif elapsed > self.active.duration + self.goal_time:
            self.halt(f'the controller did not reach the last point (error {error:.3f} rad '
                      f'{self.goal_time:g} s after its time)')

    def on_halt(self, request, response):
        """Service: stop now."""
        was_moving = self.active is not None
        self.halt('halt service')
        response.success = True
        response.message = 'halted' if was_moving else 'the arm was not moving'
        return response

    async def on_release(self, request, response):
        """Service: open the gripper through its own Trigger service, if there is one."""
        if self.gripper is None:
            response.success, response.message = False, 'no gripper_service configured'
            return response
        if not self.gripper.service_is_ready():
            response.success, response.message = False, 'the gripper service is not available'
            return response
        answer = await self.gripper.call_async(Trigger.Request())
        response.success, response.message = answer.success, answer.message
        return response


def main(args=None):
    """Run the ros2_control bridge."""
    # Its release service is a coroutine (it awaits the gripper's), which the EventsExecutor
    # of this rclpy does not run (ros2/rclpy#1473, fixed later): the standard executor.
    run(Ros2ControlBridge, args, SingleThreadedExecutor)


if __name__ == '__main__':
    main()
