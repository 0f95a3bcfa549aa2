# SPDX-License-Identifier: Apache-2.0
"""The vision node over DDS with synthetic skeleton streams."""

import json
import math

from baxter_dressing.core.actions import expectations_for, MotionRequest
from baxter_dressing.core.body import SKELETON_JOINTS, transform_joints
from baxter_dressing.core.geometry import matrix_from_quaternion, quaternion_from_matrix
from baxter_dressing.core.records import decode, encode, ExpectationRecord
from baxter_dressing.nodes.common import LATCHED, RELIABLE, SENSOR
from baxter_dressing.nodes.vision import rotation_from_rpy
from baxter_dressing.sim.human_model import local_skeleton, skeleton_in_base
from geometry_msgs.msg import Pose, PoseArray
from helpers import person_parts
import numpy as np
import pytest
import rclpy.duration
from ros_harness import Client, NodeProcess
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

pytestmark = pytest.mark.ros
TRANSLATION = np.array([0.10, 0.0, 0.80])
ROTATION = rotation_from_rpy(0.0, 0.25, 0.0)
FRAME = 1.0 / 30.0


def kinect_joints(x, y=0.0):
    """Joints of a 1.62 m person with hips at (x, y), in the kinect frame."""
    base = skeleton_in_base(local_skeleton(1.62), (x, y), math.pi)
    inverse = quaternion_from_matrix(ROTATION.T)
    return transform_joints(-(ROTATION.T @ TRANSLATION), inverse, base)


class VisionSession:
    """A running vision node, a skeleton publisher and recorders of its outputs."""

    def __init__(self, tmp_path):
        """Start the node with the test's extrinsic and gamma = 0.3 s."""
        self.process = NodeProcess('vision', {
            'kinect_translation': '[0.10, 0.0, 0.80]', 'kinect_rpy': '[0.0, 0.25, 0.0]',
            'gamma': 0.3, 'epsilon': 0.03, 'lost_after_frames': 3, 'lost_timeout': 0.5},
            tmp_path)
        self.client = Client()
        try:
            node = self.client.node
            self.motion, self.verdicts, self.parts, self.clouds = [], [], [], []
            node.create_subscription(String, 'user/motion', self._on_motion, LATCHED)
            node.create_subscription(String, 'vision/verdict',
                                     lambda m: self.verdicts.append(decode(m.data)), RELIABLE)
            node.create_subscription(PoseArray, 'user/body_parts', self.parts.append, SENSOR)
            node.create_subscription(PointCloud2, 'user/occupancy', self.clouds.append, SENSOR)
            self.markers = []
            node.create_subscription(MarkerArray, 'user/markers', self.markers.append, SENSOR)
            self.occlusion = []
            node.create_subscription(String, 'user/occlusion',
                                     lambda m: self.occlusion.append(decode(m.data)), RELIABLE)
            self.skeleton = node.create_publisher(PoseArray, 'skeleton', SENSOR)
            self.expectation = node.create_publisher(String, 'vision/expectation', RELIABLE)
            assert self.client.spin_until(lambda: self.motion == ['lost'], 20), self.process.log()
            assert self.client.spin_until(lambda: self.skeleton.get_subscription_count() > 0, 10)
            self.sent = 0
        except BaseException:
            self.close()
            raise

    def _on_motion(self, message):
        # /user/motion is a stream; these tests look at its changes.
        if not self.motion or self.motion[-1] != message.data:
            self.motion.append(message.data)

    def send(self, joints, frame_id='kinect', stamp=None):
        """Publish one skeleton frame stamped now, then spin one frame period."""
        message = PoseArray()
        message.header.frame_id = frame_id
        message.header.stamp = stamp or self.client.node.get_clock().now().to_msg()
        for joint in joints:
            pose = Pose()
            pose.position.x, pose.position.y, pose.position.z = (float(v) for v in joint)
            pose.orientation.w = 1.0
            message.poses.append(pose)
        self.skeleton.publish(message)
        self.sent += 1
        self.client.spin_for(FRAME)

    def hold(self, x, seconds):
        """Stand still at x for ``seconds``."""
        for _ in range(int(seconds / FRAME)):
            self.send(kinect_joints(x))

    def close(self):
        """Stop everything."""
        self.client.close()
        return self.process.stop()


@pytest.fixture
def vision(tmp_path):
    """Yield a VisionSession."""
    session = VisionSession(tmp_path)
    yield session
    session.close()


def test_stopped_moving_transitions_and_body_parts(vision):
    """Still for gamma: stopped; walking: moving within two frames; parts in base."""
    vision.hold(1.2, 0.6)
    assert vision.client.spin_until(lambda: vision.motion[-1] == 'stopped', 2)
    head = vision.parts[-1].poses[0].position
    assert abs(head.x - 1.2) < 1e-3 and abs(head.y) < 1e-3
    assert vision.parts[-1].header.frame_id == 'base'
    assert vision.clouds and vision.clouds[-1].width > 100
    assert vision.markers and vision.markers[-1].markers[-1].text == 'stopped'
    seen = len(vision.motion)
    # 0.75 m/s: 2.5 cm a frame, so a 3 cm epsilon is exceeded by the second frame.
    for step in range(1, 4):
        vision.send(kinect_joints(1.2 - 0.025 * step))
        if len(vision.motion) > seen:
            break
    assert vision.motion[-1] == 'moving' and step <= 2
    vision.hold(1.125, 0.5)
    assert vision.client.spin_until(lambda: vision.motion[-1] == 'stopped', 2)


def send_expectation(vision, amount):
    """Ask (for vision) the person at 1.2 m to come forwards by ``amount``."""
    parts = person_parts(1.2)
    expected = [{'body_part': e.body_part, 'pose': e.goal.pose, 'tolerance': e.goal.tolerance}
                for e in expectations_for(MotionRequest('forwards', 'torso', amount), parts,
                                          0.06, 0.3)]
    vision.expectation.publish(String(data=encode(
        ExpectationRecord(f'r{amount}', expected, 5.0, 30.0))))
    vision.client.spin_for(0.2)


def walk(vision, start, end, speed=0.6):
    """Walk from start to end at ``speed`` m/s, then stand still for 0.6 s."""
    steps = max(1, int(abs(end - start) / (speed * FRAME)))
    for step in range(1, steps + 1):
        vision.send(kinect_joints(start + (end - start) * step / steps))
    vision.hold(end, 0.6)


def test_expectation_met_and_missed(vision):
    """Coming 0.3 m closer complies; stopping 0.15 m short misses, with the error."""
    vision.hold(1.2, 0.5)
    send_expectation(vision, 0.3)
    walk(vision, 1.2, 0.9)
    assert vision.client.spin_until(lambda: vision.verdicts, 3)
    assert vision.verdicts[-1].outcome == 'complied'
    walk(vision, 0.9, 1.2)
    send_expectation(vision, 0.31)
    walk(vision, 1.2, 1.05)
    assert vision.client.spin_until(lambda: len(vision.verdicts) == 2, 3)
    verdict = vision.verdicts[-1]
    assert verdict.outcome == 'missed'
    assert abs(verdict.misses['head']['x'] - 0.16) < 0.01
    assert abs(verdict.actual['head'].position[0] - 1.05) < 1e-3


def test_bad_input_is_rejected_and_the_node_goes_on(vision):
    """Wrong length, NaN, absurd joints, wrong frame, old stamps, bad JSON: logged, alive."""
    vision.hold(1.2, 0.5)
    good = kinect_joints(1.2)
    vision.send(good[:10])
    nan = good.copy()
    nan[3, 1] = float('nan')
    vision.send(nan)
    far = good.copy()
    far[5] += 4.0
    vision.send(far)
    vision.send(good, frame_id='camera')
    vision.send(good, stamp=vision.client.node.get_clock().now().to_msg().__class__(sec=1))
    vision.expectation.publish(String(data='{"schema": "baxter_dressing/expectation/1"'))
    vision.expectation.publish(String(data=json.dumps({'schema': 'baxter_dressing/request/1'})))
    vision.client.spin_for(0.5)
    assert vision.process.alive()
    vision.hold(1.2, 0.5)
    assert vision.client.spin_until(lambda: vision.motion[-1] == 'stopped', 2)
    log = vision.process.log()
    for reason in ('expected 15 joints', 'NaN', 'further than', "expected 'kinect'",
                   'is not after', 'rejected expectation: invalid JSON',
                   'expected a expectation record'):
        assert reason in log, reason


def hidden(joints, *names):
    """Return a copy of kinect-frame joints with the named ones not tracked (all NaN)."""
    joints = np.array(joints, dtype=float)
    for name in names:
        joints[SKELETON_JOINTS.index(name)] = np.nan
    return joints


def test_partial_skeletons_hidden_joints_held_a_hidden_part_halts(vision):
    """A hand or the head hidden: still stopped, reported; most of the body hidden: lost."""
    vision.hold(1.2, 0.6)
    assert vision.client.spin_until(lambda: vision.motion[-1] == 'stopped', 2)
    for _ in range(12):  # 0.4 s, within the hold
        vision.send(hidden(kinect_joints(1.2), 'right_hand'))
    assert vision.motion[-1] == 'stopped'
    assert vision.client.spin_until(
        lambda: vision.occlusion and vision.occlusion[-1].hidden_joints == ['right_hand'], 2)
    for _ in range(6):  # head and neck behind the hat: judged on the torso, still stopped
        vision.send(hidden(kinect_joints(1.2), 'head', 'neck'))
    assert vision.motion[-1] == 'stopped'
    for _ in range(5):  # 3 joints seen: too little to judge, as good as not tracked
        vision.send(hidden(kinect_joints(1.2), *SKELETON_JOINTS[:12]))
    assert vision.client.spin_until(lambda: vision.motion[-1] == 'lost', 0.2), \
        vision.process.log()[-3000:]
    vision.hold(1.2, 0.7)
    assert vision.client.spin_until(lambda: vision.motion[-1] == 'stopped', 2)
    for _ in range(45):  # 1.5 s: the head hidden for longer than the hold of 1 s
        vision.send(hidden(kinect_joints(1.2), 'head'))
    assert vision.motion[-1] == 'stopped'  # judged from the neck: the hat hides the head
    assert vision.client.spin_until(lambda: vision.occlusion[-1].stale_joints == ['head'], 2)
    vision.send(hidden(kinect_joints(1.2), *SKELETON_JOINTS))  # all hidden: nobody tracked
    # 12 + 6 + 45 valid frames with a joint hidden, counted in the once-a-second record.
    assert vision.client.spin_until(lambda: vision.occlusion[-1].occluded_frames >= 63, 2)
    log = vision.process.log()
    assert 'not seen by the camera: right_hand' in log
    assert 'hidden for more than 1 s: head (judged from the rest of the part)' in log
    assert 'not seen by the camera: head (judged on the rest of the body)' in log
    assert 'too little of the person seen' in log
    assert 'none of its joints is seen, and 3 of 15 joints in all (fewer than 5)' in log
    assert vision.process.alive()


def test_a_tracker_that_never_reports_the_legs_is_followed(vision):
    """Knees and feet never seen (an upper-body tracker): stopped, the legs on the floor."""
    joints = []
    vision.client.node.create_subscription(PoseArray, 'user/joints', joints.append, SENSOR)
    legs = ('left_knee', 'left_foot', 'right_knee', 'right_foot')
    for _ in range(24):
        vision.send(hidden(kinect_joints(1.2), *legs))
    assert vision.client.spin_until(lambda: vision.motion[-1] == 'stopped', 2), \
        vision.process.log()[-3000:]
    assert vision.client.spin_until(
        lambda: vision.occlusion and vision.occlusion[-1].estimated_joints == list(legs), 2)
    truth = skeleton_in_base(local_skeleton(1.62), (1.2, 0.0), math.pi)
    placed = np.array([(p.position.x, p.position.y, p.position.z) for p in joints[-1].poses])
    rows = [SKELETON_JOINTS.index(name) for name in legs]
    assert np.abs(placed[rows] - truth[rows]).max() < 0.03
    assert 'never seen by the camera: left_knee, left_foot, right_knee, right_foot' in \
        vision.process.log()
    for _ in range(5):  # a hip never seen cannot be placed: as good as nobody tracked
        vision.send(hidden(kinect_joints(1.2), 'left_hip', *legs))
    assert vision.motion[-1] == 'stopped'  # the left hip was seen: held where it was
    for _ in range(3):
        vision.send(hidden(kinect_joints(1.2), *SKELETON_JOINTS))
    assert vision.client.spin_until(lambda: vision.motion[-1] == 'lost', 1)
    for _ in range(5):  # after the person was lost, a hip must be seen again first
        vision.send(hidden(kinect_joints(1.2), 'left_hip', *legs))
    assert vision.motion[-1] == 'lost'
    assert 'every joint but the legs must be seen once' in vision.process.log()


def test_lost_when_nobody_is_tracked_or_frames_stop(vision):
    """Empty skeletons, or silence longer than lost_timeout, mean lost."""
    vision.hold(1.2, 0.5)
    assert vision.client.spin_until(lambda: vision.motion[-1] == 'stopped', 2)
    for _ in range(3):
        vision.send([])
    assert vision.client.spin_until(lambda: vision.motion[-1] == 'lost', 1)
    vision.hold(1.2, 0.5)
    assert vision.client.spin_until(lambda: vision.motion[-1] == 'stopped', 2)
    assert vision.client.spin_until(lambda: vision.motion[-1] == 'lost', 2)


def test_frames_after_a_gap_in_their_stamps_do_not_prove_the_person_still(vision):
    """
    Frames arriving on time but with a gap in their stamps: lost, then moving, not stopped.

    A tracker (or this node) that stalls and then delivers frames has no frames of the gap:
    a person who walked through it must not be judged still on the few frames after it.
    """
    def stamped(seconds_ago):
        return (vision.client.node.get_clock().now()
                - rclpy.duration.Duration(seconds=seconds_ago)).to_msg()

    x = 1.2
    for _ in range(int(0.6 / FRAME)):  # 0.7 s behind the clock, within max_age
        vision.send(kinect_joints(x), stamp=stamped(0.7))
    assert vision.client.spin_until(lambda: vision.motion[-1] == 'stopped', 2)
    for _ in range(int(0.6 / FRAME)):  # walking at 0.3 m/s, 0.5 s behind
        x -= 0.3 * FRAME
        vision.send(kinect_joints(x), stamp=stamped(0.5))
    assert vision.motion[-1] == 'moving'
    states_before = len(vision.motion)
    for _ in range(4):  # a 0.5 s jump in the stamps: 1 cm a frame, within epsilon
        x -= 0.3 * FRAME
        vision.send(kinect_joints(x))
    # The states arrive a moment after the frames are sent (seen missing at once in CI).
    assert vision.client.spin_until(lambda: 'lost' in vision.motion[states_before:], 2), (
        vision.motion)
    assert 'stopped' not in vision.motion[states_before:], vision.motion
    assert 'no skeleton frame for' in vision.process.log()
    vision.hold(x, 0.6)
    assert vision.client.spin_until(lambda: vision.motion[-1] == 'stopped', 2)


def test_extrinsic_helper_matches_the_node():
    """The test's kinect transform inverts the node's."""
    joints = kinect_joints(1.0)
    back = transform_joints(TRANSLATION, quaternion_from_matrix(ROTATION), joints)
    assert np.allclose(back, skeleton_in_base(local_skeleton(1.62), (1.0, 0.0), math.pi))
    assert np.allclose(matrix_from_quaternion(quaternion_from_matrix(ROTATION)), ROTATION)
