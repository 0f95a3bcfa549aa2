# SPDX-License-Identifier: Apache-2.0
"""
Every subscribed topic of every node gets a corpus of bad inputs (issue 11).

With all six nodes running and no episode: no node crashes or falls back on its last-resort
callback guard (each input is refused by a check that says why), the arm does not move,
nothing invalid reaches the knowledge base, and an episode afterwards still succeeds.
"""

import math

from bad_inputs import record_corpus, text_corpus
from baxter_dressing.core.constraints import MAX_COORDINATE
from baxter_dressing.core.records import check_user_id
from baxter_dressing.nodes.conversions import joints_to_pose_array
from baxter_dressing.storage.constraint_store import ConstraintStore
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import PoseArray, PoseStamped
import numpy as np
import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, PointCloud2, PointField
from std_msgs.msg import Header, String
from system_harness import System
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

pytestmark = pytest.mark.ros
# Offers everything any subscriber asks for (reliable, transient local, a deep history).
ANY = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
STRING_TOPICS = (
    'vision/expectation', 'arm_planner/result', 'arm_planner/reachability',
    'robot/limb/right/trajectory_status', 'vision/verdict', 'constraints',
    'constraints/evidence/ack', 'sim/hat', 'sim/safety', 'arm_planner/request',
    'arm_planner/reachability_request', 'constraints/evidence', 'dressing/episode',
    'user/request')
ARM = [f'right_{j}' for j in ('s0', 's1', 'e0', 'e1', 'w0', 'w1', 'w2')]


def pose_array(points, frame='kinect', sec=None, nanosec=0, client=None):
    """Return a PoseArray of (x, y, z) points with a given stamp (default: now)."""
    stamp = (client.node.get_clock().now().to_msg() if sec is None
             else Time(sec=sec, nanosec=nanosec))
    return joints_to_pose_array(points, frame, stamp)


def skeleton_corpus(client):
    """Return bad PoseArrays for /skeleton, /user/body_parts, /user/joints, /sim/user/skeleton."""
    now = client.node.get_clock().now().to_msg()
    good = [(1.2, 0.1 * i, 0.3 + 0.05 * i) for i in range(15)]
    nan = [list(p) for p in good]
    nan[4][1] = math.nan
    return [
        pose_array(good[:3], client=client), pose_array(nan, client=client),
        pose_array([(math.inf, 0, 0)] * 15, client=client),
        pose_array([(1e300, -1e300, 1e300)] * 15, client=client),
        pose_array(good, sec=-5, client=client),
        pose_array(good, sec=now.sec + 100000, client=client),
        pose_array(good, sec=1, client=client),
        pose_array(good, frame='x' * 5000, client=client),
        pose_array([(1.0, 0.0, 0.5)] * 20000, client=client),
        pose_array([(1.0, 0.0, 0.5)] * 15, client=client),  # coinciding joints
    ]


def cloud(width, data, fields=True, point_step=12):
    """Return a PointCloud2 with the given declared width and raw data."""
    message = PointCloud2(height=1, width=width, point_step=point_step,
                          row_step=point_step * width, is_dense=True)
    if fields:
        message.fields = [PointField(name=axis, offset=4 * i, datatype=PointField.FLOAT32,
                                     count=1) for i, axis in enumerate('xyz')]
    message.data = data
    return message


def trajectory(names, points, sec=7):
    """Return a JointTrajectory of (positions, seconds) points."""
    message = JointTrajectory(joint_names=names)
    message.header.stamp.sec = sec
    for positions, seconds in points:
        whole = math.floor(seconds)
        message.points.append(JointTrajectoryPoint(
            positions=[float(v) for v in positions],
            time_from_start=Duration(sec=int(whole), nanosec=int((seconds - whole) * 1e9))))
    return message


def trajectory_corpus():
    """Return JointTrajectories the arm must refuse."""
    neutral = [0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0]
    beyond = list(neutral)
    beyond[0] = 2.5
    return [
        trajectory(ARM, [(neutral[:3], 1.0)]),
        trajectory(ARM, [(beyond, 2.0)]),
        trajectory(ARM, [([math.nan] * 7, 2.0)]),
        trajectory(ARM, [(neutral, -1.0)]),
        trajectory(ARM, [(neutral, 2.0), (neutral, 1.0)]),
        trajectory(ARM, [(neutral, 2.0), (neutral, 2.0)]),
        trajectory(ARM[:6] + ['right_s0'], [(neutral, 1.0)]),
        trajectory(['a', 'b'], [([0.0, 0.0], 1.0)]),
        trajectory(ARM, [(neutral, 1.0 + i * 1e-3) for i in range(20000)]),
        trajectory(ARM, [(neutral, 1e9)]),
    ]


def set_parameter(client, node, name, value):
    """Set a string parameter over the parameter service; return the result."""
    service = client.node.create_client(SetParameters, f'/{node}/set_parameters')
    assert client.spin_until(service.service_is_ready, 10)
    request = SetParameters.Request(parameters=[Parameter(name=name, value=ParameterValue(
        type=ParameterType.PARAMETER_STRING, string_value=value))])
    future = service.call_async(request)
    assert client.spin_until(future.done, 10)
    return future.result().results[0]


def matched(client, *publishers):
    """Wait until every publisher reaches a subscriber (a volatile one misses earlier data)."""
    assert client.spin_until(lambda: all(p.get_subscription_count() > 0 for p in publishers),
                             20), [p.topic_name for p in publishers]


def test_bad_inputs_on_every_topic(tmp_path):
    """The corpus on every subscribed topic: no crash, no motion, nothing stored, logged."""
    system = System(tmp_path / 'system', tmp_path / 'maps', start='0.9,0.0', limits='none')
    try:
        client = system.client
        node = client.node
        assert client.spin_until(lambda: len(client.tips) > 5, 60), system.logs()
        first_tip = client.tips[-1][1]
        publishers = {topic: node.create_publisher(String, topic, ANY) for topic in
                      STRING_TOPICS + ('user/motion',)}
        matched(client, *publishers.values())
        for _, text in text_corpus() + record_corpus():
            for publisher in publishers.values():
                publisher.publish(String(data=text))
            client.spin_for(0.02)
        for text in ('running', 'STOPPED', 'x' * 100000, ''):
            publishers['user/motion'].publish(String(data=text))
        arrays = {topic: node.create_publisher(PoseArray, topic, ANY)
                  for topic in ('skeleton', 'user/body_parts', 'user/joints',
                                'sim/user/skeleton')}
        matched(client, *arrays.values())
        for message in skeleton_corpus(client):
            for publisher in arrays.values():
                publisher.publish(message)
            client.spin_for(0.05)
        headers = [node.create_publisher(Header, topic, ANY)
                   for topic in ('executive/heartbeat', 'dressing/alive')]
        matched(client, *headers)
        for header in (Header(frame_id='x' * 100000), Header(stamp=Time(sec=-1)),
                       Header(stamp=Time(sec=2 ** 31 - 1), frame_id='arm_planner')):
            for publisher in headers:
                publisher.publish(header)
        tip = node.create_publisher(PoseStamped, 'robot/right_gripper/pose', ANY)
        matched(client, tip)
        for frame, point in (('base', (math.nan, 0.0, 0.5)), ('base', (1e300, 0.0, 0.5)),
                             ('kinect', (0.8, 0.0, 0.5)), ('x' * 5000, (0.8, 0.0, 0.5))):
            message = PoseStamped()
            message.header.frame_id = frame
            message.pose.position.x, message.pose.position.y, message.pose.position.z = point
            tip.publish(message)
            client.spin_for(0.05)
        joints = node.create_publisher(JointState, 'robot/joint_states', ANY)
        occupancy = node.create_publisher(PointCloud2, 'user/occupancy', ANY)
        arm = node.create_publisher(JointTrajectory, 'robot/limb/right/joint_trajectory', ANY)
        matched(client, joints, occupancy, arm)
        for message in (JointState(name=ARM, position=[math.nan] * 7),
                        JointState(name=ARM * 2, position=[0.1] * 3),
                        JointState(name=['x'] * 10000, position=[1e300] * 10000)):
            joints.publish(message)
        for message in (cloud(100, b'\x00' * 12), cloud(10, b'\x00' * 120, fields=False),
                        cloud(1, np.array([1e30, 0, 0], np.float32).tobytes()),
                        cloud(2, b'\x00' * 24, point_step=0), cloud(10 ** 7, b'')):
            occupancy.publish(message)
            client.spin_for(0.05)
        for message in trajectory_corpus():
            arm.publish(message)
            client.spin_for(0.05)
        refused = set_parameter(client, 'constraint_kb', 'user_id', '../../etc/x')
        assert not refused.successful and 'not a user id' in refused.reason
        client.spin_for(3.0)

        for name in system.processes:
            assert system.alive(name), f'{name} died:\n{system.log(name)[-3000:]}'
        moved = max(np.linalg.norm(position - first_tip) for _, position in client.tips[-50:])
        assert moved < 1e-3, moved
        logs = {name: system.log(name) for name in system.processes}
        for name, log in logs.items():
            assert 'Traceback' not in log, (name, log[-3000:])
            assert 'callback failures' not in log, (name, log[-3000:])
        for name, expected in (
                ('vision', ('rejected skeleton', 'rejected expectation')),
                ('arm_sim', ('rejected trajectory', 'rejected /sim/user/skeleton')),
                ('constraint_kb', ('rejected evidence', 'rejected episode report')),
                ('arm_planner', ('rejected plan request', 'rejected reachability request',
                                 'rejected occupancy', 'rejected joints')),
                ('executive', ('rejected plan result', 'rejected trajectory status',
                               'rejected verdict', 'rejected body parts', 'rejected joints',
                               'ignored a robot/right_gripper/pose')),
                ('skeleton_publisher', ('rejected request',))):
            for text in expected:
                assert text in logs[name], (name, text, logs[name][-3000:])
        with ConstraintStore(tmp_path / 'system' / 'constraints.db', read_only=True) as store:
            assert store.integrity() == 'ok'
            for user in store.users():
                check_user_id(user)
                for constraint in store.constraints(user):
                    assert abs(constraint.value) <= MAX_COORDINATE

        # The system still works: an episode after all that dresses the person.
        response = client.call('executive/start', timeout=30)
        assert response is not None and response.success, system.logs()
        assert client.spin_until(lambda: any(r.success for r in client.reports), 150), (
            client.transcript, system.logs())
    finally:
        system.close()
