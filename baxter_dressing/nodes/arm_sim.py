# SPDX-License-Identifier: Apache-2.0
"""
arm_sim: pybullet standing in for Baxter, and the clock of a simulated episode.

Follows trajectory_msgs/JointTrajectory on /robot/limb/right/joint_trajectory (an empty
trajectory halts, as with ros2_control's trajectory controller) and publishes
/robot/joint_states. It keeps the duties docs/driver_contract.md gives every arm
driver: it refuses trajectories outside the joint limits or badly formed, caps the joints
at their velocity limits and the gripper at ``max_tip_speed`` whatever the timing asks,
and moves only while it holds fresh permission from vision (``/user/motion`` says
stopped) and from the executive (``/executive/heartbeat``), halting by itself within a
control step when either goes stale for ``supervision_timeout``.

With ``publish_clock`` it steps the world at ``real_time_factor`` times real time and
publishes /clock for every other node. Simulated time must not run ahead of the nodes it
drives: one tick never advances the world by more than ``max_step``, nor further than
``sync_allowance`` ahead of the slowest live node's /dressing/alive stamp (sim/pacing.py: a
tick takes what of its step keeps that lead, and waits only when nothing does; a node heard
but not catching up is waited for at most ``sync_wait`` wall seconds at a time, and one
silent that long is dead, not slow). On a busy machine the achieved real-time factor drops
instead of supervision seeing false silences.
"""

import io
import pathlib
import time

from baxter_dressing.core.occupancy import body_capsules
from baxter_dressing.core.records import (
    encode, GarmentRecord, HatRecord, SafetyRecord, trajectory_id as format_trajectory_id,
    TrajectoryStatusRecord)
from baxter_dressing.core.supervision import Supervisor
from baxter_dressing.core.trajectory import check_trajectory, Follower, TrajectoryError
from baxter_dressing.nodes.common import (
    ALIVE_TOPIC, declare, GuardedNode, LATCHED, RateLimitedLog, RELIABLE, run, SENSOR,
    SENSOR_IN, StartupError, STREAM_IN)
from baxter_dressing.nodes.conversions import (
    duration_seconds, pose_array_to_joints, stamp_seconds)
from baxter_dressing.resources import urdf_path
from baxter_dressing.robot_model import NEUTRAL_POSITIONS, right_arm_capsules
from baxter_dressing.sim.arm_world import ArmWorld
from baxter_dressing.sim.backpack import Backpack, LOOP_RADIUS, SHOULDER_REACH
from baxter_dressing.sim.pacing import ClockPacer
from baxter_dressing.storage.constraint_store import default_database_path
from baxter_dressing.storage.private_files import write_private_path
from baxter_dressing.visualization import scene_markers
from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseArray, PoseStamped
import numpy as np
from rclpy.clock import Clock, ClockType

from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Header, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray


def trajectory_id(message):
    """Return the id of a trajectory: its header stamp as "sec.nanosec"."""
    return format_trajectory_id(message.header.stamp.sec, message.header.stamp.nanosec)


class Execution:
    """One trajectory being followed: its id and its speed-capped follower."""

    def __init__(self, identifier, follower):
        """Follow with ``follower`` (core.trajectory.Follower)."""
        self.id = identifier
        self.follower = follower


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
                                        'Simulated seconds per wall second (with /clock)',
                                        low=0.01, high=100.0)
        physics_rate = declare(self, 'physics_rate', 240.0, 'Physics steps per simulated second',
                               low=10.0, high=10000.0)
        tick_rate = declare(self, 'tick_rate', 100.0, 'World updates per wall second',
                            low=1.0, high=1000.0)
        self.joint_state_period = 1.0 / declare(self, 'joint_state_rate', 100.0,
                                                'Hz (simulated) of /robot/joint_states',
                                                low=1.0, high=1000.0)
        self.safety_period = 1.0 / declare(self, 'safety_rate', 10.0,
                                           'Hz (simulated) of the arm-person distance check',
                                           low=0.1, high=1000.0)
        self.halt_on_motion = declare(self, 'halt_on_motion', True,
                                      'Move only while vision says the person is stopped '
                                      '(false: ignore the person, for arm-only tests)')
        require_heartbeat = declare(self, 'require_heartbeat', True,
                                    'Move only while the heartbeat of the executive is fresh')
        supervision_timeout = declare(
            self, 'supervision_timeout', 0.15,
            'Seconds after the last /user/motion or heartbeat before the arm halts by itself',
            low=0.01, high=5.0)
        self.max_tip_speed = declare(self, 'max_tip_speed', 0.25,
                                     'Gripper speed cap (m/s), ISO 10218-1 reduced speed',
                                     low=0.001, high=2.0)
        self.max_step = declare(self, 'max_step', 0.05,
                                'Most simulated seconds one tick may advance the world',
                                low=0.001, high=1.0)
        self.sync_allowance = declare(
            self, 'sync_allowance', 0.05,
            'With /clock: the most sim seconds the world runs ahead of the slowest live node',
            low=0.001, high=10.0)
        self.sync_wait = declare(self, 'sync_wait', 0.5,
                                 'Most wall seconds the world waits for a lagging node',
                                 low=0.0, high=10.0)
        garment = declare(self, 'garment', 'hat',
                          'What the right gripper holds: hat, backpack or none; a template '
                          'name or path stands for its garment (others: none)')
        garment = pathlib.Path(garment).stem if garment.endswith(('.yaml', '.yml')) else garment
        self.garment = garment if garment in ('hat', 'backpack') else 'none'
        with_hat = self.garment == 'hat'
        snapshot = declare(self, 'snapshot_path', '',
                           'PNG written by ~/snapshot; empty: $ROS_HOME/baxter_dressing/')
        self.goal_tolerance = declare(self, 'goal_tolerance', 0.01,
                                      'Largest joint error (rad) at the end of a success',
                                      low=0.0001, high=1.0)
        if min(self.real_time_factor, physics_rate, tick_rate, supervision_timeout,
               self.max_tip_speed, self.max_step) <= 0.0:
            raise StartupError('real_time_factor, physics_rate, tick_rate, '
                               'supervision_timeout, max_tip_speed and max_step must be '
                               'positive')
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
        self.supervisor = Supervisor(supervision_timeout, require_heartbeat)
        self.min_distance = None
        self.contacts = set()
        self.hat_state = None
        self._complaints = RateLimitedLog(self.get_logger())
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.last_tick = self.started_wall = time.monotonic()
        self.world_due = 0.0  # where the world's time should be after this tick
        self.waiting = False  # the last tick was held back by a lagging node
        # Without /clock the world's time runs with the wall (world_due keeps it within a
        # physics step), from here: stamps then say exactly when positions were reached.
        self.clock_origin = self.get_clock().now().nanoseconds * 1e-9
        self.pacer = ClockPacer(self.real_time_factor if self.publish_clock else 1.0,
                                self.max_step, self.sync_allowance, self.sync_wait)
        self.clock_publisher = (self.create_publisher(ClockMsg, '/clock', 10)
                                if self.publish_clock else None)
        self.joint_publisher = self.create_publisher(JointState, 'robot/joint_states', SENSOR)
        self.status_publisher = self.create_publisher(
            String, 'robot/limb/right/trajectory_status', RELIABLE)
        self.tip_publisher = self.create_publisher(PoseStamped, 'robot/right_gripper/pose',
                                                   SENSOR)
        self.hat_publisher = self.create_publisher(String, 'sim/hat', LATCHED)
        self.garment_publisher = self.create_publisher(String, 'sim/garment', LATCHED)
        self.backpack = Backpack() if self.garment == 'backpack' else None
        self.person_joints = None
        self.garment_state = None
        self.safety_publisher = self.create_publisher(String, 'sim/safety', RELIABLE)
        # As robot_state_publisher does: the URDF, latched, for RViz and Foxglove.
        self.description_publisher = self.create_publisher(String, 'robot_description',
                                                           LATCHED)
        self.description_publisher.publish(String(data=path.read_text(encoding='utf-8')))
        self.scene_publisher = self.create_publisher(MarkerArray, 'sim/markers', SENSOR)
        self.hat_position = None
        self.create_subscription(JointTrajectory, 'robot/limb/right/joint_trajectory',
                                 self.on_trajectory, RELIABLE)
        self.create_subscription(String, 'user/motion', self.on_motion, STREAM_IN)
        self.create_subscription(Header, 'executive/heartbeat', self.on_heartbeat, STREAM_IN)
        self.create_subscription(Header, ALIVE_TOPIC, self.on_alive, STREAM_IN)
        self.create_subscription(PoseArray, 'sim/user/skeleton', self.on_person, SENSOR_IN)
        self.episode_state = 'idle'  # the executive's /dressing/state: ~/reset waits for an end
        self.create_subscription(String, 'dressing/state', self.on_episode_state, LATCHED)
        self.create_service(Trigger, 'robot/limb/right/halt', self.on_halt)
        self.create_service(Trigger, 'robot/right_gripper/release', self.on_release)
        self.create_service(Trigger, '~/reset_hat', self.on_reset_hat)
        self.create_service(Trigger, '~/reset_garment', self.on_reset_garment)
        self.create_service(Trigger, '~/reset', self.on_reset)
        self.create_service(Trigger, '~/snapshot', self.on_snapshot)
        self.create_timer(1.0 / tick_rate, self.on_tick, clock=self.steady)
        self.physics_steps_per_second = physics_rate
        self.get_logger().info(
            f'arm_sim: {path}, '
            + (f'publishing /clock at {self.real_time_factor:g}x real time'
               if self.publish_clock else 'real time, no /clock'))

    def diagnostics(self):
        """Return what the arm does, whether it may move, and how fast the world runs."""
        refusal = self._refusal()
        wall = time.monotonic() - self.started_wall
        values = {'trajectory': self.execution.id if self.execution else 'none',
                  'permission': refusal or 'granted', 'world time (s)': f'{self.sim_time:.1f}',
                  'achieved real-time factor': f'{self.sim_time / max(wall, 1e-6):.2f}',
                  'waited for lagging nodes (s)': f'{self.pacer.waited:.1f}',
                  'waited for each (s)': self.pacer.waited_for_each()}
        moving = 'following a trajectory' if self.execution else 'still'
        return DiagnosticStatus.OK, f'{moving}; {refusal or "may move"}', values

    def on_callback_error(self, what, error):
        """Stop the arm: one of its callbacks failed."""
        self.halt(f'internal error in {what}')

    def on_shutdown(self):
        """Stop the arm and say so: the node is shutting down."""
        self.halt('arm_sim is shutting down')
        if self.publish_clock:
            wall = time.monotonic() - self.started_wall
            self.get_logger().info(
                f'world time {self.sim_time:.1f} s in {wall:.1f} s of wall time; waited '
                f'{self.pacer.waited:.1f} s for lagging nodes ({self.pacer.waited_for_each()})')

    def destroy_node(self):
        """Disconnect pybullet with the node."""
        world = getattr(self, 'world', None)
        if world is not None:
            world.close()
        return super().destroy_node()

    # ------------------------------------------------------------------ time

    def world_seconds(self):
        """Return the world's time on the ROS clock: simulated, or anchored to the wall."""
        return self.sim_time + (0.0 if self.publish_clock else self.clock_origin)

    def stamp(self):
        """Return the world's time as a builtin_interfaces/Time (what positions are at)."""
        seconds = self.world_seconds()
        whole = int(seconds)
        return TimeMsg(sec=whole, nanosec=int((seconds - whole) * 1e9))

    def on_alive(self, message):
        """Note how far a node's clock has come (the world waits for laggards)."""
        try:
            clock = stamp_seconds(message.stamp)
        except ValueError as error:
            self._complaints.warn('alive', f'rejected /dressing/alive: {error}')
            return
        if message.frame_id != self.get_name():
            self.pacer.heard(message.frame_id[:64], clock, time.monotonic())
            if self.waiting:
                # Held back by the slowest node: go on the moment it has caught up, not a
                # tick later (at a factor of 5 a tick is a whole step of the world).
                self.on_tick()

    def on_tick(self):
        """Advance the world by the wall time since the last tick (times the factor)."""
        now = time.monotonic()
        elapsed = now - self.last_tick
        self.last_tick = now
        if self.publish_clock:
            advance = self.pacer.advance(self.sim_time, elapsed, now)
            self.waiting = advance <= 0.0
            if self.waiting:
                return
        else:
            advance = min(self.max_step, elapsed)
        # Whole physics steps toward where time should be; the remainder carries over, so
        # the world's time keeps pace with the wall (times the factor) and never drifts.
        dt = self.world.time_step
        self.world_due = max(self.world_due, self.sim_time) + advance
        steps = int((self.world_due - self.sim_time) / dt + 1e-9)
        for _ in range(steps):
            self._control(dt)
            self.world.step()
            self.sim_time += dt
        if self.publish_clock:
            self.clock_publisher.publish(ClockMsg(clock=self.stamp()))
        if self.sim_time >= self.next_joint_state:
            # On a fixed schedule (not "period after the last"), so the rate is the rate.
            self.next_joint_state = max(self.next_joint_state + self.joint_state_period,
                                        self.sim_time - self.joint_state_period)
            self._publish_state()
        if self.sim_time >= self.next_safety:
            self.next_safety = self.sim_time + self.safety_period
            self._check_safety()
            self._publish_hat()
            self._publish_scene()

    # ------------------------------------------------------------------ the arm

    def _control(self, dt):
        execution = self.execution
        if execution is None:
            return
        refusal = self._refusal()
        if refusal:
            self.halt(refusal)
            return
        follower = execution.follower
        self.world.set_arm(follower.step(dt))
        if follower.finished:
            error = float(np.max(np.abs(follower.positions[-1] - self.world.positions)))
            if error <= self.goal_tolerance:
                self._end('succeeded', '', error)

    def _refusal(self):
        """Return why the arm may not move now ('' when it may)."""
        if not self.halt_on_motion:
            return ''
        return self.supervisor.why_not(self.sim_time)

    def _tip_position(self, positions):
        self.world.set_arm(positions)
        return self.world.tip_pose()[0]

    def _status(self, identifier, status, reason='', error=0.0):
        self.status_publisher.publish(String(data=encode(TrajectoryStatusRecord(
            identifier, status, reason[:900], self.world_seconds(), error))))

    def _end(self, status, reason, error=0.0):
        execution, self.execution = self.execution, None
        self._status(execution.id, status, reason, error)
        self._check_safety()
        self.safety_publisher.publish(String(data=encode(SafetyRecord(
            execution.id, self.min_distance if self.min_distance is not None else -1.0,
            sorted(self.contacts), self.world_seconds()))))
        if status != 'succeeded':
            self.get_logger().info(f'trajectory {execution.id} {status}: {reason}')

    def halt(self, reason):
        """Stop the arm where it is (within one control step)."""
        if self.execution is not None:
            self._end('halted', reason)

    def on_trajectory(self, message):
        """Follow a new trajectory; an empty one halts; a bad one is rejected with why."""
        identifier = trajectory_id(message)
        if not message.points:
            self.halt('empty trajectory')
            return
        try:
            times, positions = check_trajectory(
                message.joint_names,
                [(point.positions, duration_seconds(point.time_from_start))
                 for point in message.points],
                self.world.joint_names, self.world.lower, self.world.upper)
        except TrajectoryError as error:
            self.halt(f'a rejected trajectory replaced it ({error})')
            self._status(identifier, 'rejected', str(error))
            self._complaints.warn('trajectory', f'rejected trajectory {identifier}: {error}')
            return
        refusal = self._refusal()
        if refusal:
            self.halt('a refused trajectory replaced it')
            self._status(identifier, 'rejected', refusal)
            return
        if self.execution is not None:
            self.halt('replaced by a new trajectory')
        # From where the arm is, which a person's push may have moved from where it was held.
        start = self.world.hold_where_it_is()
        follower = Follower(times, positions, start, self.world.velocity_limits,
                            self._tip_position, self.max_tip_speed)
        self.world.set_arm(start)  # the follower's tip-speed probes moved it
        self.execution = Execution(identifier, follower)
        self.min_distance = None
        self.contacts = set()
        self._status(identifier, 'executing')

    def on_motion(self, message):
        """Note vision's word on the person; anything but stopped halts at once."""
        self.supervisor.on_motion(self.sim_time, message.data)
        if self.halt_on_motion and message.data != 'stopped':
            self.halt(f'the person is {str(message.data)[:20]}')

    def on_heartbeat(self, message):
        """Note the executive's heartbeat (its arrival, not its stamp, is what counts)."""
        self.supervisor.on_heartbeat(self.sim_time)

    def on_person(self, message):
        """Place the person's true body."""
        joints = pose_array_to_joints(message)
        if (joints.shape != (15, 3) or not np.all(np.isfinite(joints))
                or np.max(np.abs(joints)) > 10.0):
            self._complaints.warn('person', 'rejected /sim/user/skeleton: need 15 finite '
                                            'joints within 10 m of the base')
            return
        self.world.set_person(joints)
        self.person_joints = joints

    def on_halt(self, request, response):
        """Service: halt now."""
        was_moving = self.execution is not None
        self.halt('halt service')
        response.success = True
        response.message = 'halted' if was_moving else 'the arm was not moving'
        return response

    def on_release(self, request, response):
        """Service: open the gripper (let go of the hat, or of the strap it holds)."""
        if self.backpack is not None:
            side = self.backpack.active
            where = ''
            if side is not None and self.person_joints is not None:
                self.backpack.let_go(self.person_joints)
                if side in self.backpack.shoulder_distance:
                    where = (f' {self.backpack.shoulder_distance[side]:.3f} m from the '
                             f'shoulder (on it within {SHOULDER_REACH:g} m): '
                             f'{self.backpack.states[side]}')
                    self.get_logger().info(f'backpack: let go of the {side} strap{where}')
                self._publish_garment()
            response.success = side is not None
            response.message = (f'let go of the {side} strap{where}' if side is not None
                                else 'the gripper is empty')
            return response
        response.success = self.world.release_hat()
        response.message = 'released the hat' if response.success else 'the gripper is empty'
        return response

    def on_reset_garment(self, request, response):
        """Service: a new garment in the gripper (a hat, or a backpack with both straps)."""
        if self.garment == 'backpack':
            self.backpack = Backpack()
            self._publish_garment()
            response.success, response.message = True, 'a backpack in the gripper'
            return response
        return self.on_reset_hat(request, response)

    def on_episode_state(self, message):
        """Note the executive's state: the world is not reset under a running episode."""
        self.episode_state = message.data[:40]

    def on_reset(self, request, response):
        """
        Service: a new trial in the same world: the arm still at neutral, a new garment.

        Simulation only (the arm is put there, not moved): an evaluation that keeps its nodes
        running between trials begins each one as a fresh world would. Refused while an
        episode runs or the arm follows a trajectory.
        """
        if self.episode_state not in ('idle', 'succeeded', 'failed'):
            response.success = False
            response.message = (f'an episode is running ({self.episode_state}): the world is '
                                f'reset between episodes only')
            return response
        if self.execution is not None:
            response.success = False
            response.message = f'the arm is following trajectory {self.execution.id}'
            return response
        self.world.set_arm(NEUTRAL_POSITIONS)
        if self.garment == 'backpack':
            self.backpack = Backpack()
        elif self.garment == 'hat':
            self.world.regrip_hat()
            self.hat_state = None
        self.min_distance, self.contacts = None, set()
        self._publish_hat()
        self._publish_garment()
        response.success = True
        response.message = f'the arm at neutral, a new {self.garment} in the gripper'
        self.get_logger().info(f'reset: {response.message}')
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
        picture = io.BytesIO()
        Image.fromarray(self.world.snapshot()).save(picture, format='PNG')
        try:  # replaced at once: a reader of the last snapshot never sees half of this one
            write_private_path(self.snapshot_path, picture.getvalue())
        except (OSError, ValueError) as error:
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

    def _publish_garment(self):
        """Publish the garment's ground truth when it changes (/sim/garment)."""
        if self.backpack is not None:
            if self.person_joints is not None:
                self.backpack.update(self.world.tip_pose()[0], self.person_joints)
            state = ', '.join(f'{side} strap {self.backpack.states[side]}'
                              for side in ('right', 'left'))
            worn = self.backpack.worn if self.backpack.active is None else None
            held = self.backpack.states['right'] == 'held'
        elif self.garment == 'hat':
            state = self.hat_state or 'held'
            worn = {'on_head': True, 'off_head': False}.get(state)
            held = state == 'held'
        else:
            state, worn, held = 'no garment', None, None
        if state != self.garment_state:
            self.garment_state = state
            self.garment_publisher.publish(String(data=encode(GarmentRecord(
                self.garment, state, worn, self.world_seconds(), held))))
            if self.garment != 'hat':  # the hat's state is logged with /sim/hat
                self.get_logger().info(f'{self.garment}: {state}')

    def _publish_scene(self):
        """Publish the arm, the person and the garment as markers in base (/sim/markers)."""
        if self.scene_publisher.get_subscription_count() == 0:
            return  # nobody looking: no work
        person = body_capsules(self.person_joints) if self.person_joints is not None else ()
        garment = None
        if self.backpack is not None:
            garment = ('backpack', [loop for loop in self.backpack.loops.values()
                                    if loop is not None], LOOP_RADIUS)
        elif self.garment == 'hat' and self.hat_position is not None:
            garment = ('hat', [self.hat_position], 0.1)
        self.scene_publisher.publish(scene_markers(
            Header(stamp=self.stamp(), frame_id='base'),
            right_arm_capsules(self.world.arm_positions()), person, garment))

    def _publish_hat(self):
        if self.garment != 'hat':
            self._publish_garment()
            return
        state, position = self.world.hat_state(self.sim_time)
        self.hat_position = [float(v) for v in position]
        if state != self.hat_state:
            self.hat_state = state
            self.hat_publisher.publish(String(data=encode(
                HatRecord(state, [float(v) for v in position], self.world_seconds()))))
            self.get_logger().info(f'hat: {state}')
            self._publish_garment()


def main(args=None):
    """Run the arm_sim node."""
    run(ArmSim, args)


if __name__ == '__main__':
    main()
