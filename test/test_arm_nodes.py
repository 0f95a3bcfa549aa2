# SPDX-License-Identifier: Apache-2.0
"""arm_planner and arm_sim over DDS: plans around the person, following, halting, the hat."""

import math
import time

from baxter_dressing.core.body import body_parts_from_skeleton
from baxter_dressing.core.occupancy import occupancy_voxels
from baxter_dressing.core.poses import Pose, PoseGoal
from baxter_dressing.core.records import decode, encode, PlanRequestRecord
from baxter_dressing.core.templates import instantiate, load_template
from baxter_dressing.nodes.common import LATCHED, RELIABLE, SENSOR, STREAM
from baxter_dressing.nodes.conversions import (
    joints_to_pose_array, parts_to_pose_array, points_to_cloud)
from baxter_dressing.planning.scene import PlanningScene
from baxter_dressing.resources import config_path, urdf_path
from baxter_dressing.robot_model import NEUTRAL_POSITIONS
from baxter_dressing.sim.human_model import local_skeleton, skeleton_in_base
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import PoseArray, PoseStamped
from helpers import HELD_AT_THE_HAND, PUSHING_PERSON
import numpy as np
import pytest
from ros_harness import Client, NodeProcess
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import Header, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

pytestmark = pytest.mark.ros
HAT = load_template(config_path('templates', 'hat.yaml'))
ARM = [f'right_{j}' for j in ('s0', 's1', 'e0', 'e1', 'w0', 'w1', 'w2')]


class Stream:
    """A supervision stream, as vision and the executive publish: the last message at 100 Hz."""

    def __init__(self, node, msg_type, topic, first):
        """Publish ``first`` on ``topic`` until told otherwise."""
        self.publisher = node.create_publisher(msg_type, topic, STREAM)
        self.current = first
        node.create_timer(0.01, lambda: self.publisher.publish(self.current))

    def publish(self, message):
        """Publish ``message`` now and from then on."""
        self.current = message
        self.publisher.publish(message)


def person(x, height=1.62):
    """Joints of a person with hips at (x, 0), facing the robot."""
    return skeleton_in_base(local_skeleton(height), (x, 0.0), math.pi)


class ArmSession:
    """arm_sim and arm_planner running; the client plays vision and the executive."""

    def __init__(self, tmp_path, x=0.9, rtf=4.0, planner=None):
        """Start both nodes with a person whose hips are at x; ``planner``: its parameters."""
        # This client's streams tick on the wall clock and, unlike a node, it does not tell
        # the world how far its clock has come (/dressing/alive), so the world never waits
        # for it: the supervision window, in simulated seconds, is scaled by the factor to
        # stay 0.15 s of wall time (at 4, 37 ms of a client's scheduling hiccup halted it).
        self.processes = [
            NodeProcess('arm_sim', {'real_time_factor': rtf,
                                    'supervision_timeout': 0.15 * rtf}, tmp_path),
            NodeProcess('arm_planner', {'reachability_cache': str(tmp_path / 'maps'),
                                        **(planner or {})}, tmp_path)]
        self.client = Client()
        try:
            node = self.client.node
            self.results, self.statuses, self.hats, self.safety = [], [], [], []
            self.joint_states, self.tips, self.clock = [], [], []
            node.create_subscription(String, 'arm_planner/result',
                                     lambda m: self.results.append(decode(m.data)), RELIABLE)
            node.create_subscription(String, 'robot/limb/right/trajectory_status',
                                     lambda m: self.statuses.append(decode(m.data)), RELIABLE)
            node.create_subscription(String, 'sim/hat',
                                     lambda m: self.hats.append(decode(m.data)), LATCHED)
            node.create_subscription(String, 'sim/safety',
                                     lambda m: self.safety.append(decode(m.data)), RELIABLE)
            node.create_subscription(JointState, 'robot/joint_states', self.joint_states.append,
                                     SENSOR)
            node.create_subscription(PoseStamped, 'robot/right_gripper/pose', self.tips.append,
                                     SENSOR)
            node.create_subscription(Clock, '/clock', self.clock.append, 10)
            self.requests = node.create_publisher(String, 'arm_planner/request', RELIABLE)
            self.trajectory = node.create_publisher(
                JointTrajectory, 'robot/limb/right/joint_trajectory', RELIABLE)
            self.motion = Stream(node, String, 'user/motion', String(data='stopped'))
            self.heartbeat = Stream(node, Header, 'executive/heartbeat',
                                    Header(frame_id='executing'))
            self.truth = node.create_publisher(PoseArray, 'sim/user/skeleton', SENSOR)
            self.occupancy = node.create_publisher(PointCloud2, 'user/occupancy', SENSOR)
            self.parts = node.create_publisher(PoseArray, 'user/body_parts', SENSOR)
            assert self.client.spin_until(lambda: self.joint_states and self.hats, 30), \
                self.logs()
            assert self.client.spin_until(
                lambda: self.requests.get_subscription_count() > 0, 20), self.logs()
            self.place(x)
            self.motion.publish(String(data='stopped'))
        except BaseException:
            self.close()
            raise

    def place(self, x):
        """Put the person at x, for the sim (truth) and the planner (occupancy)."""
        self.joints = person(x)
        stamp = self.client.node.get_clock().now().to_msg()
        header = Header(frame_id='base', stamp=stamp)
        for _ in range(3):
            self.truth.publish(joints_to_pose_array(self.joints, 'base', stamp))
            self.occupancy.publish(points_to_cloud(occupancy_voxels(self.joints, 0.04), header))
            self.parts.publish(parts_to_pose_array(body_parts_from_skeleton(self.joints), header))
            self.client.spin_for(0.1)

    def logs(self):
        """Return the nodes' output."""
        return '\n'.join(process.log() for process in self.processes)

    def plan(self, goal, request_id):
        """Ask for a plan and return the result."""
        self.requests.publish(String(data=encode(PlanRequestRecord(
            request_id, {'pose': goal.pose, 'tolerance': list(goal.tolerance)}))))
        assert self.client.spin_until(
            lambda: any(r.id == request_id for r in self.results), 20), self.logs()
        return next(r for r in self.results if r.id == request_id)

    def execute(self, result, sec):
        """Send a plan's points as a JointTrajectory stamped sec; return its id."""
        message = JointTrajectory(joint_names=result.joint_names)
        message.header.stamp.sec = sec
        for point in result.points:
            seconds = point['time']
            message.points.append(JointTrajectoryPoint(
                positions=point['positions'],
                time_from_start=Duration(sec=int(seconds),
                                         nanosec=int((seconds % 1.0) * 1e9))))
        self.client.spin_for(0.1)  # the supervision streams are fresh, as in a live system
        self.trajectory.publish(message)
        return f'{sec}.000000000'

    def status_of(self, identifier, status, timeout=30):
        """Wait for a status of one trajectory; return it or None."""
        self.client.spin_until(lambda: any(
            s.trajectory_id == identifier and s.status == status for s in self.statuses),
            timeout)
        return next((s for s in self.statuses
                     if s.trajectory_id == identifier and s.status == status), None)

    def close(self):
        """Stop everything."""
        self.client.close()
        for process in self.processes:
            process.stop()


@pytest.fixture
def arm(tmp_path):
    """Yield an ArmSession with a 1.62 m person at 0.9 m."""
    session = ArmSession(tmp_path)
    yield session
    session.close()


def test_hat_goal_planned_followed_and_the_hat_rests_on_the_head(arm):
    """Feasible hat goal: path clear of the person, tip within tolerance, hat on the head."""
    (goal,) = instantiate(HAT, body_parts_from_skeleton(arm.joints))
    result = arm.plan(goal, 'p1')
    assert result.feasible, result
    scene = PlanningScene(urdf_path())
    try:
        scene.set_person_joints(arm.joints)
        scene.set_endpoints(result.points[0]['positions'], goal.pose.position)
        assert all(scene.valid(p['positions']) for p in result.points)
        far = [p['positions'] for p in result.points
               if np.linalg.norm(np.asarray(scene.tip_pose(p['positions']).position)
                                 - goal.pose.position) > 0.25]
        assert far and min(scene.clearance_to_person(q) for q in far) > 0.0
    finally:
        scene.close()
    identifier = arm.execute(result, 1)
    status = arm.status_of(identifier, 'succeeded')
    assert status is not None and status.error < 0.01, arm.statuses
    arm.client.spin_for(0.3)
    tip = arm.tips[-1].pose
    reached = Pose((tip.position.x, tip.position.y, tip.position.z),
                   (tip.orientation.x, tip.orientation.y, tip.orientation.z, tip.orientation.w))
    assert goal.satisfied_by(reached), goal.misses(reached)
    safety = next(s for s in arm.safety if s.trajectory_id == identifier)
    assert safety.contacts == [] and safety.min_distance > -0.005
    release = arm.client.node.create_client(Trigger, 'robot/right_gripper/release')
    assert arm.client.call(release, Trigger.Request()).success
    assert arm.client.spin_until(lambda: arm.hats[-1].state in ('on_head', 'off_head'), 30)
    assert arm.hats[-1].state == 'on_head', arm.hats


def test_the_compiled_spheres_backend_plans_a_path_the_arm_follows(tmp_path):
    """collision_backend spheres in the node: a hat plan, valid for pybullet, followed."""
    session = ArmSession(tmp_path, planner={'collision_backend': 'spheres'})
    try:
        (goal,) = instantiate(HAT, body_parts_from_skeleton(session.joints))
        result = session.plan(goal, 'spheres')
        assert result.feasible, (result, session.logs())
        scene = PlanningScene(urdf_path())
        try:
            scene.set_person_joints(session.joints)
            scene.set_endpoints(result.points[0]['positions'], goal.pose.position)
            assert all(scene.valid(p['positions']) for p in result.points)
        finally:
            scene.close()
        identifier = session.execute(result, 1)
        status = session.status_of(identifier, 'succeeded')
        assert status is not None and status.error < 0.01, session.statuses
        assert 'spheres collision checks' in session.logs()
    finally:
        session.close()


def test_out_of_reach_goal_is_infeasible_for_the_right_reason(arm):
    """A person 1.5 m away: the hat goal has no IK solution."""
    arm.place(1.5)
    (goal,) = instantiate(HAT, body_parts_from_skeleton(arm.joints))
    began = time.monotonic()
    result = arm.plan(goal, 'far')
    assert not result.feasible and result.reason == 'no_ik'
    assert time.monotonic() - began < 10


def small_move(arm, sec, offset=0.4, seconds=4.0):
    """Send a slow trajectory moving s0 by offset; return its id."""
    start = arm.joint_states[-1]
    positions = dict(zip(start.name, start.position))
    current = [positions[name] for name in ARM]
    target = list(current)
    target[0] += offset
    message = JointTrajectory(joint_names=ARM)
    message.header.stamp.sec = sec
    message.points.append(JointTrajectoryPoint(positions=target,
                                               time_from_start=Duration(sec=int(seconds))))
    arm.client.spin_for(0.1)  # the supervision streams are fresh, as in a live system
    arm.trajectory.publish(message)
    return f'{sec}.000000000', current, target


def arm_positions(arm):
    """Return the right arm's latest joint positions."""
    positions = dict(zip(arm.joint_states[-1].name, arm.joint_states[-1].position))
    return np.array([positions[name] for name in ARM])


def test_trajectory_followed_and_halt_stops_at_once(arm):
    """A slow move is followed; the halt service stops it within a control step."""
    arm.place(1.5)
    identifier, _, target = small_move(arm, 2, offset=0.3, seconds=2)
    assert arm.status_of(identifier, 'succeeded') is not None, arm.statuses
    arm.client.spin_for(0.2)
    assert np.allclose(arm_positions(arm), target, atol=0.01)
    identifier, current, _ = small_move(arm, 3, offset=-0.6, seconds=8)
    assert arm.status_of(identifier, 'executing') is not None
    arm.client.spin_for(0.5)
    halt = arm.client.node.create_client(Trigger, 'robot/limb/right/halt')
    answer = arm.client.call(halt, Trigger.Request()).message
    assert answer == 'halted', (answer, arm.statuses)
    assert arm.status_of(identifier, 'halted') is not None
    arm.client.spin_for(0.2)
    stopped = arm_positions(arm)
    arm.client.spin_for(0.5)
    assert np.allclose(arm_positions(arm), stopped, atol=1e-6)
    assert not np.allclose(stopped, current, atol=0.01)


def test_a_motion_starts_where_the_person_pushed_the_still_arm_not_in_them(arm):
    """The person's forearm pushes the held arm aside; the next motion starts from there."""
    arm.place(1.5)
    message = JointTrajectory(joint_names=ARM)
    message.header.stamp.sec = 7
    message.points.append(JointTrajectoryPoint(positions=list(HELD_AT_THE_HAND),
                                               time_from_start=Duration(sec=3)))
    arm.client.spin_for(0.1)
    arm.trajectory.publish(message)
    assert arm.status_of('7.000000000', 'succeeded') is not None, arm.statuses
    stamp = arm.client.node.get_clock().now().to_msg()
    for _ in range(5):
        arm.truth.publish(joints_to_pose_array(np.array(PUSHING_PERSON), 'base', stamp))
        arm.client.spin_for(0.1)
    arm.client.spin_for(1.0)
    pushed = arm_positions(arm)
    assert np.max(np.abs(pushed - HELD_AT_THE_HAND)) > 0.05, pushed
    stay, _, _ = small_move(arm, 8, offset=0.0, seconds=1.0)  # hold still where it is
    assert arm.status_of(stay, 'succeeded') is not None, arm.statuses
    assert arm.client.spin_until(lambda: any(r.trajectory_id == stay for r in arm.safety), 10)
    record = next(r for r in arm.safety if r.trajectory_id == stay)
    # Started from where it was held (as before), the wrist was 6 cm inside the forearm.
    assert record.min_distance > -0.005, record


def test_a_reset_between_episodes_puts_the_arm_at_neutral_with_a_new_hat(arm):
    """~/reset: refused while an episode runs or the arm moves; then neutral, still, held."""
    arm.place(1.5)
    identifier, _, target = small_move(arm, 3, offset=0.3, seconds=1)
    assert arm.status_of(identifier, 'succeeded') is not None, arm.statuses
    reset = arm.client.node.create_client(Trigger, 'arm_sim/reset')
    release = arm.client.node.create_client(Trigger, 'robot/right_gripper/release')
    state = arm.client.node.create_publisher(String, 'dressing/state', LATCHED)

    def call(client=reset):
        assert arm.client.spin_until(client.service_is_ready, 10)
        future = client.call_async(Trigger.Request())
        assert arm.client.spin_until(future.done, 10)
        return future.result()
    assert call(release).success  # the hat falls to the floor
    assert arm.client.spin_until(lambda: arm.hats[-1].state != 'held', 10), arm.hats
    state.publish(String(data='executing'))
    arm.client.spin_for(0.3)
    refused = call()
    assert not refused.success and 'an episode is running (executing)' in refused.message
    assert abs(arm_positions(arm)[0] - target[0]) < 0.02  # untouched
    state.publish(String(data='succeeded'))
    arm.client.spin_for(0.3)
    done = call()
    assert done.success, done.message
    arm.client.spin_for(0.3)
    assert np.abs(arm_positions(arm) - np.array(NEUTRAL_POSITIONS)).max() < 0.01
    assert arm.client.spin_until(lambda: arm.hats[-1].state == 'held', 5), arm.hats


def test_person_moving_halts_the_arm_and_blocks_new_motions(arm):
    """Vision saying moving halts the arm and refuses trajectories until stopped."""
    arm.place(1.5)
    identifier, _, _ = small_move(arm, 4, offset=0.5, seconds=8)
    assert arm.status_of(identifier, 'executing') is not None
    arm.motion.publish(String(data='moving'))
    status = arm.status_of(identifier, 'halted')
    assert status is not None and 'moving' in status.reason
    refused, _, _ = small_move(arm, 5)
    status = arm.status_of(refused, 'rejected')
    assert status is not None and 'moving' in status.reason
    arm.motion.publish(String(data='stopped'))
    arm.client.spin_for(0.2)
    accepted, _, _ = small_move(arm, 6, offset=-0.2, seconds=1)
    assert arm.status_of(accepted, 'succeeded') is not None


def test_clock_runs_faster_than_real_time(arm):
    """With real_time_factor 4, /clock advances about 4 s per wall second."""
    arm.client.spin_until(lambda: len(arm.clock) > 5, 5)
    first, began = arm.clock[-1].clock, time.monotonic()
    arm.client.spin_for(1.0)
    last, wall = arm.clock[-1].clock, time.monotonic() - began
    simulated = (last.sec - first.sec) + (last.nanosec - first.nanosec) * 1e-9
    assert 2.0 < simulated / wall < 5.0


def test_plan_request_errors(arm):
    """Malformed requests are logged and dropped; goals stay answerable."""
    arm.requests.publish(String(data='{"schema": "baxter_dressing/plan_request/1"}'))
    goal = PoseGoal(Pose((3.0, 0.0, 0.5), (0, 0, 0, 1)))
    assert not arm.plan(goal, 'nowhere').feasible
    assert 'rejected plan request' in arm.processes[1].log()


def test_the_planner_refuses_to_plan_from_joint_states_that_stopped(tmp_path):
    """A driver gone silent: joint_states_stale, not a path from where the arm was."""
    planner = NodeProcess('arm_planner', {'reachability_cache': str(tmp_path / 'maps'),
                                          'joint_states_timeout': 0.3}, tmp_path)
    client = Client()
    try:
        node = client.node
        results = []
        node.create_subscription(String, 'arm_planner/result',
                                 lambda m: results.append(decode(m.data)), RELIABLE)
        requests = node.create_publisher(String, 'arm_planner/request', RELIABLE)
        states = node.create_publisher(JointState, 'robot/joint_states', SENSOR)
        assert client.spin_until(lambda: requests.get_subscription_count() > 0
                                 and states.get_subscription_count() > 0, 30), planner.log()
        goal = PoseGoal(Pose((0.6, -0.3, 0.3), (0.0, 0.0, 0.0, 1.0)))
        names = [f'right_{joint}' for joint in ('s0', 's1', 'e0', 'e1', 'w0', 'w1', 'w2')]

        def publish(joint_names):
            message = JointState(name=joint_names,
                                 position=[0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0])
            message.header.stamp = node.get_clock().now().to_msg()
            states.publish(message)

        def ask(request_id):
            requests.publish(String(data=encode(PlanRequestRecord(
                request_id, {'pose': goal.pose, 'tolerance': list(goal.tolerance)}))))
            assert client.spin_until(lambda: any(r.id == request_id for r in results), 30), \
                planner.log()
            return next(r for r in results if r.id == request_id)

        for _ in range(10):  # names of another robot's driver: no joint states at all
            publish([name + '_joint' for name in names])
            client.spin_for(0.02)
        assert ask('wrong-names').reason == 'no_joint_states'
        assert 'rejected joint states: no position of right_s0, right_s1' in planner.log()
        for _ in range(10):
            publish(names)
            client.spin_for(0.02)
        fresh = ask('fresh')
        assert fresh.reason != 'joint_states_stale', fresh
        client.spin_for(0.5)  # the driver went silent
        assert ask('silent').reason == 'joint_states_stale'
        assert 'the last /robot/joint_states is' in planner.log()
    finally:
        client.close()
        planner.stop()


def test_a_flood_of_plan_requests_drops_the_oldest_and_answers_the_newest(arm):
    """40 requests at once: at most 16 wait for the worker; the oldest go with a log line."""
    (goal,) = instantiate(HAT, body_parts_from_skeleton(arm.joints))
    for index in range(40):
        arm.requests.publish(String(data=encode(PlanRequestRecord(
            f'flood{index}', {'pose': goal.pose, 'tolerance': list(goal.tolerance)}))))
    assert arm.client.spin_until(lambda: any(r.id == 'flood39' for r in arm.results), 60), \
        arm.logs()
    arm.client.spin_for(0.5)
    answered = {r.id for r in arm.results if r.id.startswith('flood')}
    assert len(answered) < 40
    assert 'requests were waiting for the planner' in arm.processes[1].log()
    assert arm.plan(goal, 'after-the-flood').feasible


def test_a_move_timed_too_fast_is_capped_at_the_gripper_speed(arm):
    """0.8 rad of s0 asked in 1 ms: followed on its path, the gripper never above 0.25 m/s."""
    arm.place(1.5)
    start = arm_positions(arm)
    target = list(start)
    target[0] += 0.8
    message = JointTrajectory(joint_names=ARM)
    message.header.stamp.sec = 8
    message.points.append(JointTrajectoryPoint(positions=target,
                                               time_from_start=Duration(nanosec=1000000)))
    arm.client.spin_for(0.1)
    first = len(arm.tips)
    arm.trajectory.publish(message)
    assert arm.status_of('8.000000000', 'succeeded') is not None, arm.statuses
    samples = [(t.header.stamp.sec + t.header.stamp.nanosec * 1e-9,
                np.array([t.pose.position.x, t.pose.position.y, t.pose.position.z]))
               for t in arm.tips[first:]]
    speeds = [np.linalg.norm(b - a) / (tb - ta) for (ta, a), (tb, b) in
              zip(samples, samples[1:]) if tb > ta]
    assert max(speeds) <= 0.25 * 1.05, max(speeds)
    travelled = sum(np.linalg.norm(b - a) for (_, a), (_, b) in zip(samples, samples[1:]))
    assert travelled > 0.5  # it did go all the way
    arm.client.spin_for(0.2)
    assert np.allclose(arm_positions(arm), target, atol=0.01)


def test_a_map_of_goals_at_the_hands_waits_for_the_hands(arm):
    """The backpack's map needs /user/joints (hands, shoulders): without it 'nobody seen yet'."""
    from baxter_dressing.core.records import ReachabilityRecord, ReachabilityRequestRecord
    maps = []
    node = arm.client.node
    node.create_subscription(String, 'arm_planner/reachability',
                             lambda m: maps.append(decode(m.data, ReachabilityRecord)), LATCHED)
    requests = node.create_publisher(String, 'arm_planner/reachability_request', RELIABLE)
    joints = node.create_publisher(PoseArray, 'user/joints', SENSOR)
    assert arm.client.spin_until(lambda: requests.get_subscription_count() > 0, 10)
    requests.publish(String(data=encode(ReachabilityRequestRecord('before', 'backpack'))))
    assert arm.client.spin_until(lambda: any(m.id == 'before' for m in maps), 20), arm.logs()
    (before,) = [m for m in maps if m.id == 'before']
    assert not before.positions
    assert before.detail.startswith('nobody seen yet with the left hand, left shoulder, '
                                    'right hand, right shoulder'), before
    stamp = node.get_clock().now().to_msg()
    header = Header(frame_id='base', stamp=stamp)
    for _ in range(3):
        joints.publish(joints_to_pose_array(arm.joints, 'base', stamp))
        arm.parts.publish(parts_to_pose_array(body_parts_from_skeleton(arm.joints), header))
        arm.client.spin_for(0.1)
    requests.publish(String(data=encode(ReachabilityRequestRecord('after', 'backpack'))))
    assert arm.client.spin_until(lambda: any(m.id == 'after' for m in maps), 120), arm.logs()
    (after,) = [m for m in maps if m.id == 'after']
    assert after.positions and after.anchor_part == 'torso', after


def test_the_world_runs_no_further_ahead_of_a_node_than_its_allowance(tmp_path):
    """A node whose clock is stuck holds /clock; one that keeps up lets it run at the factor."""
    process = NodeProcess('arm_sim', {'real_time_factor': 5.0, 'halt_on_motion': False},
                          tmp_path)
    client = Client()
    try:
        node = client.node
        clocks = []
        node.create_subscription(Clock, '/clock', lambda m: clocks.append(
            m.clock.sec + m.clock.nanosec * 1e-9), 10)
        alive = node.create_publisher(Header, '/dressing/alive', STREAM)
        assert client.spin_until(lambda: clocks, 30), process.log()

        def say(clock):
            whole = int(clock)
            message = Header(frame_id='stuck_node')
            message.stamp.sec, message.stamp.nanosec = whole, int((clock - whole) * 1e9)
            alive.publish(message)

        stuck = clocks[-1]
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline:
            say(stuck)
            client.spin_for(0.01)
        # Unhindered the world would have run 10 s. Held: the allowance (0.05 s) past the
        # stuck clock (and the ticks before the first word arrived), then one tick (at most
        # 0.05 s) after each 0.5 s of waiting.
        assert clocks[-1] - stuck <= 0.05 + 0.1 + 4 * 0.05, process.log()
        # Keeping up (saying the clock last received), the node lets the world run.
        began, started = clocks[-1], time.monotonic()
        while time.monotonic() - started < 2.0:
            say(clocks[-1])
            client.spin_for(0.005)
        assert clocks[-1] - began > 1.0, process.log()
    finally:
        client.close()
        process.stop()
