# SPDX-License-Identifier: Apache-2.0
"""
arm_sim: pybullet standing in for Baxter, and the clock of a simulated episode.

Follows trajectory_msgs/JointTrajectory on /robot/limb/right/joint_trajectory within the
joint velocity limits (an empty trajectory halts, as with ros2_control's trajectory
controller), publishes /robot/joint_states, and halts by itself whenever vision says the
person is moving or lost. With ``publish_clock`` it steps the world at
``real_time_factor`` times real time and publishes /clock for every other node.
"""

import pathlib
import time

from baxter_dressing.core.records import (
    encode, HatRecord, SafetyRecord, TrajectoryStatusRecord)
from baxter_dressing.nodes.common import (
    declare, LATCHED, RateLimitedLog, RELIABLE, run, SENSOR, StartupError)
from baxter_dressing.nodes.conversions import pose_array_to_joints
from baxter_dressing.resources import urdf_path
from baxter_dressing.sim.arm_world import ArmWorld
from baxter_dressing.storage.constraint_store import default_database_path
from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import PoseArray, PoseStamped
import numpy as np
from rclpy.clock import Clock, ClockType

from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory


def trajectory_id(message):
    """Return the id of a trajectory: its header stamp as "sec.nanosec"."""
    return f'{message.header.stamp.sec}.{message.header.stamp.nanosec:09d}'


class Execution:
    """One trajectory being followed: times and positions, started at ``begin``."""

    def __init__(self, identifier, times, positions, begin, current):
        """Prepend the current position so the arm moves smoothly to the first point."""
        self.id = identifier
        self.times = np.concatenate([[0.0], np.asarray(times, dtype=float)])
        if self.times[1] <= 0.0:
            self.times[1:] += 1e-3
        self.positions = np.vstack([current, positions])
        self.begin = begin

    def target(self, now):
        """Return the commanded joint positions at ``now``."""
        elapsed = now - self.begin
        return np.array([np.interp(elapsed, self.times, self.positions[:, j])
                         for j in range(self.positions.shape[1])])

    def finished(self, now):
        """Return True once the last point's time has passed."""
        return now - self.begin >= self.times[-1]


class ArmSim(GuardedNode):
    """The simulated Baxter arm."""

    NODE_NAME = 'arm_sim'

    def __init__(self):
        """Build the world and start the clock."""
        super().__init__(self.NODE_NAME)
        urdf = declare(self, 'urdf_path', '', 'Baxter URDF; empty: the one in the package')
        self.publish_clock = declare(self, 'publish_clock', True,
                                     'Publish /clock: the world is the time source of the episode')
        self.real_time_factor = declare(self, 'real_time_factor', 1.0,
                                        'Simulated seconds per wall second (with /clock)')
        physics_rate = declare(self, 'physics_rate', 240.0, 'Physics steps per simulated second')
        tick_rate = declare(self, 'tick_rate', 100.0, 'World updates per wall second')
        self.joint_state_period = 1.0 / declare(self, 'joint_state_rate', 100.0,
                                                'Hz (simulated) of /robot/joint_states')
        self.safety_period = 1.0 / declare(self, 'safety_rate', 10.0,
                                           'Hz (simulated) of the arm-person distance check')
        self.halt_on_motion = declare(self, 'halt_on_motion', True,
                                      'Halt when vision reports the person moving or lost, and '
                                      'refuse trajectories until they are stopped')
        with_hat = declare(self, 'hat', True, 'Start with a hat in the right gripper')
        snapshot = declare(self, 'snapshot_path', '',
                           'PNG written by ~/snapshot; empty: $ROS_HOME/baxter_dressing/')
        self.goal_tolerance = declare(self, 'goal_tolerance', 0.01,
                                      'Largest joint error (rad) at the end of a success')
        if self.real_time_factor <= 0.0 or physics_rate <= 0.0 or tick_rate <= 0.0:
            raise StartupError('real_time_factor, physics_rate and tick_rate must be positive')
        self.snapshot_path = (pathlib.Path(snapshot) if snapshot else
                              default_database_path().parent / 'arm_sim_snapshot.png')
        path = pathlib.Path(urdf) if urdf else urdf_path()
        try:
            self.world = ArmWorld(path, 1.0 / physics_rate, with_hat)
        except Exception as error:  # pybullet raises plain errors for a bad URDF
            raise StartupError(f'arm_sim not started: cannot load {path}: {error}') from None
        self.sim_time = 0.0
        self.next_joint_state = 0.0
        self.next_safety = 0.0
        self.execution = None
        self.motion_state = None
        self.min_distance = None
        self.contacts = set()
        self.hat_state = None
        self._complaints = RateLimitedLog(self.get_logger())
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.last_tick = time.monotonic()
        self.clock_publisher = self.create_publisher(ClockMsg, '/clock', 10)
        self.joint_publisher = self.create_publisher(JointState, 'robot/joint_states', SENSOR)
        self.status_publisher = self.create_publisher(
            String, 'robot/limb/right/trajectory_status', RELIABLE)
        self.tip_publisher = self.create_publisher(PoseStamped, 'robot/right_gripper/pose',
                                                   SENSOR)
        self.hat_publisher = self.create_publisher(String, 'sim/hat', LATCHED)
        self.safety_publisher = self.create_publisher(String, 'sim/safety', RELIABLE)
        self.create_subscription(JointTrajectory, 'robot/limb/right/joint_trajectory',
                                 self.on_trajectory, RELIABLE)
        self.create_subscription(String, 'user/motion', self.on_motion, LATCHED)
        self.create_subscription(PoseArray, 'sim/user/skeleton', self.on_person, SENSOR)
        self.create_service(Trigger, 'robot/limb/right/halt', self.on_halt)
        self.create_service(Trigger, 'robot/right_gripper/release', self.on_release)
        self.create_service(Trigger, '~/reset_hat', self.on_reset_hat)
        self.create_service(Trigger, '~/snapshot', self.on_snapshot)
        self.create_timer(1.0 / tick_rate, self.on_tick, clock=self.steady)
        self.physics_steps_per_second = physics_rate
        self.get_logger().info(
            f'arm_sim: {path}, '
            + (f'publishing /clock at {self.real_time_factor:g}x real time'
               if self.publish_clock else 'real time, no /clock'))

    def destroy_node(self):
        """Disconnect pybullet with the node."""
        world = getattr(self, 'world', None)
        if world is not None:
            world.close()
        return super().destroy_node()

    # ------------------------------------------------------------------ time

    def stamp(self):
        """Return the current time as a builtin_interfaces/Time."""
        if not self.publish_clock:
            return self.get_clock().now().to_msg()
        seconds = int(self.sim_time)
        return TimeMsg(sec=seconds, nanosec=int((self.sim_time - seconds) * 1e9))

    def on_tick(self):
        """Advance the world by the wall time since the last tick (times the factor)."""
        now = time.monotonic()
        elapsed = min(0.1, now - self.last_tick)
        self.last_tick = now
        advance = elapsed * (self.real_time_factor if self.publish_clock else 1.0)
        steps = max(1, int(round(advance * self.physics_steps_per_second)))
        dt = self.world.time_step
        for _ in range(steps):
            self._control(dt)
            self.world.step()
            self.sim_time += dt
        if self.publish_clock:
            self.clock_publisher.publish(ClockMsg(clock=self.stamp()))
        if self.sim_time >= self.next_joint_state:
            self.next_joint_state = self.sim_time + self.joint_state_period
            self._publish_state()
        if self.sim_time >= self.next_safety:
            self.next_safety = self.sim_time + self.safety_period
            self._check_safety()
            self._publish_hat()

    # ------------------------------------------------------------------ the arm

    def _control(self, dt):
        execution = self.execution
        if execution is None:
            return
        target = execution.target(self.sim_time)
        limit = self.world.velocity_limits * dt
        step = np.clip(target - self.world.positions, -limit, limit)
        self.world.set_arm(self.world.positions + step)
        if execution.finished(self.sim_time):
            error = float(np.max(np.abs(execution.positions[-1] - self.world.positions)))
            if error <= self.goal_tolerance:
                self._end('succeeded', '', error)

    def _status(self, identifier, status, reason='', error=0.0):
        self.status_publisher.publish(String(data=encode(TrajectoryStatusRecord(
            identifier, status, reason, self.sim_time, error))))

    def _end(self, status, reason, error=0.0):
        execution, self.execution = self.execution, None
        self._status(execution.id, status, reason, error)
        self._check_safety()
        self.safety_publisher.publish(String(data=encode(SafetyRecord(
            execution.id, self.min_distance if self.min_distance is not None else -1.0,
            sorted(self.contacts), self.sim_time))))
        if status != 'succeeded':
            self.get_logger().info(f'trajectory {execution.id} {status}: {reason}')

    def halt(self, reason):
        """Stop the arm where it is (within one control step)."""
        if self.execution is not None:
            self._end('halted', reason)

    def _still(self):
        return not self.halt_on_motion or self.motion_state == 'stopped'

    def on_trajectory(self, message):
        """Follow a new trajectory; an empty one halts."""
        identifier = trajectory_id(message)
        if not message.points:
            self.halt('empty trajectory')
            return
        names = self.world.joint_names
        try:
            order = [list(message.joint_names).index(name) for name in names]
        except ValueError:
            self._status(identifier, 'rejected', f'joint_names must include {names}')
            return
        positions = np.array([[point.positions[i] for i in order] for point in message.points])
        times = [point.time_from_start.sec + point.time_from_start.nanosec * 1e-9
                 for point in message.points]
        if not np.all(np.isfinite(positions)) or np.any(np.diff(times) < 0.0):
            self._status(identifier, 'rejected', 'positions must be finite, times increasing')
            return
        if not self._still():
            self._status(identifier, 'rejected',
                         f'the person is {self.motion_state or "not seen yet"}')
            return
        if self.execution is not None:
            self.halt('replaced by a new trajectory')
        self.execution = Execution(identifier, times, positions, self.sim_time,
                                   self.world.positions.copy())
        self.min_distance = None
        self.contacts = set()
        self._status(identifier, 'executing')

    def on_motion(self, message):
        """Halt when the person moves or is lost (defence in depth)."""
        self.motion_state = message.data
        if self.halt_on_motion and message.data != 'stopped':
            self.halt(f'the person is {message.data}')

    def on_person(self, message):
        """Place the person's true body."""
        joints = pose_array_to_joints(message)
        if joints.shape != (15, 3) or not np.all(np.isfinite(joints)):
            self._complaints.warn('person', 'rejected /sim/user/skeleton: need 15 finite joints')
            return
        self.world.set_person(joints)

    def on_halt(self, request, response):
        """Service: halt now."""
        was_moving = self.execution is not None
        self.halt('halt service')
        response.success = True
        response.message = 'halted' if was_moving else 'the arm was not moving'
        return response

    def on_release(self, request, response):
        """Service: open the gripper."""
        response.success = self.world.release_hat()
        response.message = 'released the hat' if response.success else 'the gripper is empty'
        return response

    def on_reset_hat(self, request, response):
        """Service: put a hat back in the gripper."""
        if self.world.hat is None:
            response.success, response.message = False, 'this world has no hat'
            return response
        if self.world.hat_constraint is None:
            self.world.attach_hat()
        response.success, response.message = True, 'hat in the gripper'
        return response

    def on_snapshot(self, request, response):
        """Service: render the scene to a PNG and answer its path."""
        from PIL import Image
        try:
            self.snapshot_path.parent.mkdir(parents=True, exist_ok=True)
            Image.fromarray(self.world.snapshot()).save(self.snapshot_path)
        except OSError as error:
            response.success, response.message = False, f'snapshot failed: {error}'
            return response
        response.success, response.message = True, str(self.snapshot_path)
        return response

    # ------------------------------------------------------------------ reports

    def _publish_state(self):
        stamp = self.stamp()
        message = JointState()
        message.header.stamp = stamp
        message.name = list(self.world.all_joint_names)
        message.position = [float(v) for v in self.world.all_joint_positions()]
        self.joint_publisher.publish(message)
        position, orientation = self.world.tip_pose()
        tip = PoseStamped()
        tip.header.stamp = stamp
        tip.header.frame_id = 'base'
        tip.pose.position.x, tip.pose.position.y, tip.pose.position.z = position
        (tip.pose.orientation.x, tip.pose.orientation.y, tip.pose.orientation.z,
         tip.pose.orientation.w) = orientation
        self.tip_publisher.publish(tip)

    def _check_safety(self):
        if self.execution is None or not self.world.person_bodies:
            return
        distance = self.world.arm_body_distance()
        self.min_distance = (distance if self.min_distance is None
                             else min(self.min_distance, distance))
        touching = self.world.body_contacts()
        if touching - self.contacts:
            self.get_logger().warning(f'arm touching the person (links {sorted(touching)})')
        self.contacts |= touching

    def _publish_hat(self):
        state, position = self.world.hat_state(self.sim_time)
        if state != self.hat_state:
            self.hat_state = state
            self.hat_publisher.publish(String(data=encode(
                HatRecord(state, [float(v) for v in position], self.sim_time))))
            self.get_logger().info(f'hat: {state}')


def main(args=None):
    """Run the arm_sim node."""
    run(ArmSim, args)


if __name__ == '__main__':
    main()
