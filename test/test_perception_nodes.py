# SPDX-License-Identifier: Apache-2.0
"""skeleton_publisher and vision together: requests obeyed or blocked, seen in verdicts."""

from baxter_dressing.core.actions import expectations_for, MotionRequest
from baxter_dressing.core.body import BODY_PARTS
from baxter_dressing.core.poses import Pose
from baxter_dressing.core.records import decode, encode, ExpectationRecord, RequestRecord
from baxter_dressing.nodes.common import LATCHED, RELIABLE, SENSOR
from geometry_msgs.msg import PoseArray
import pytest
from ros_harness import Client, NodeProcess
from std_msgs.msg import String

pytestmark = pytest.mark.ros


class Perception:
    """Both perception nodes running, and a client that asks and listens."""

    def __init__(self, tmp_path, limits='none'):
        """Start skeleton_publisher (1.62 m, hips at 1.4 m) and vision."""
        self.processes = [
            NodeProcess('skeleton_publisher', {'profile': 'standing_162',
                                               'start_override': '1.4,0.0',
                                               'limits_override': limits}, tmp_path),
            NodeProcess('vision', {'gamma': 0.4}, tmp_path)]
        self.client = Client()
        try:
            node = self.client.node
            self.motion, self.verdicts, self.parts = [], [], []
            node.create_subscription(String, 'user/motion',
                                     lambda m: self.motion.append(m.data), LATCHED)
            node.create_subscription(String, 'vision/verdict',
                                     lambda m: self.verdicts.append(decode(m.data)), RELIABLE)
            node.create_subscription(PoseArray, 'user/body_parts', self.parts.append, SENSOR)
            self.requests = node.create_publisher(String, 'user/request', RELIABLE)
            self.expectations = node.create_publisher(String, 'vision/expectation', RELIABLE)
            # The motion state is latched; the body parts stream may match a moment later.
            assert self.client.spin_until(
                lambda: self.motion and self.motion[-1] == 'stopped' and self.parts,
                20), self.logs()
        except BaseException:
            self.close()
            raise

    def logs(self):
        """Return both nodes' output."""
        return '\n'.join(process.log() for process in self.processes)

    def current_parts(self):
        """Return the newest body parts as {name: Pose}."""
        message = self.parts[-1]
        return {name: Pose((p.position.x, p.position.y, p.position.z),
                           (p.orientation.x, p.orientation.y, p.orientation.z,
                            p.orientation.w))
                for name, p in zip(BODY_PARTS, message.poses)}

    def ask(self, request_id, request):
        """Send the expectation to vision and the request to the person."""
        parts = self.current_parts()
        # A message published before its subscriber is matched is lost (volatile): wait.
        assert self.client.spin_until(
            lambda: self.requests.get_subscription_count() > 0
            and self.expectations.get_subscription_count() > 0, 20), self.logs()
        expected = [{'body_part': e.body_part, 'pose': e.goal.pose,
                     'tolerance': e.goal.tolerance}
                    for e in expectations_for(request, parts, 0.06, 0.35)]
        self.expectations.publish(String(data=encode(
            ExpectationRecord(request_id, expected, 8.0, 30.0))))
        self.client.spin_for(0.2)
        self.requests.publish(String(data=encode(RequestRecord(
            request_id, request.action, request.body_part, request.amount, 'test'))))
        assert self.client.spin_until(lambda: self.verdicts, 20), self.logs()
        return self.verdicts[-1]

    def close(self):
        """Stop everything."""
        self.client.close()
        for process in self.processes:
            process.stop()


def test_request_obeyed_seen_as_complied(tmp_path):
    """forwards(0.3) with no limitation: vision says complied, head 0.3 m closer."""
    perception = Perception(tmp_path)
    try:
        start = perception.current_parts()['head'].position[0]
        verdict = perception.ask('r1', MotionRequest('forwards', 'torso', 0.3))
        assert verdict.outcome == 'complied', verdict
        assert verdict.actual['head'].position[0] == pytest.approx(start - 0.3, abs=0.04)
    finally:
        perception.close()


def test_request_blocked_by_a_limitation_stops_short_at_the_limit(tmp_path):
    """head.x > 1.2: asked for 0.3 m, the person stops with the head at 1.2 m: missed."""
    perception = Perception(tmp_path, limits='head.x > 1.2')
    try:
        verdict = perception.ask('r1', MotionRequest('forwards', 'torso', 0.3))
        assert verdict.outcome == 'missed', verdict
        assert verdict.actual['head'].position[0] == pytest.approx(1.2, abs=0.02)
        assert verdict.misses['head']['x'] == pytest.approx(0.1, abs=0.03)
    finally:
        perception.close()


def test_bad_requests_do_not_stop_the_person(tmp_path):
    """A malformed request is logged by the simulated user, which keeps publishing."""
    perception = Perception(tmp_path)
    try:
        # A message published before its subscriber is matched is lost (volatile): wait.
        assert perception.client.spin_until(
            lambda: perception.requests.get_subscription_count() > 0, 20), perception.logs()
        perception.requests.publish(String(data='{"schema": "baxter_dressing/request/1"}'))
        count = len(perception.parts)
        assert perception.client.spin_until(lambda: len(perception.parts) > count + 10, 5)
        assert perception.client.spin_until(
            lambda: 'rejected request' in perception.processes[0].log(), 5), perception.logs()
    finally:
        perception.close()


# An arm pose whose gripper tip is just under the camera's line to the head of a 1.62 m
# person at 0.9 m: the bare arm misses that line by 2 cm, the held hat covers it by 2 cm.
HAT_BEFORE_THE_FACE = (0.482, 0.881, 3.015, 2.618, 1.144, -1.327, -3.012)


def test_the_hat_in_the_gripper_hides_the_head_from_the_kinect(tmp_path):
    """With occlusion, the held hat hides the head; once it is on the head, it does not."""
    import math
    from baxter_dressing.core.body import JOINT_INDEX
    from baxter_dressing.core.records import GarmentRecord
    from baxter_dressing.robot_model import RIGHT_ARM_JOINTS
    from baxter_dressing.nodes.common import SENSOR
    from sensor_msgs.msg import JointState
    node_process = NodeProcess(
        'skeleton_publisher', {'profile': 'standing_162', 'start_override': '0.9,0.0',
                               'limits_override': 'none', 'occlusion': True}, tmp_path,
        extra_args=['--params-file', 'config/kinect.yaml'])
    client = Client()
    try:
        frames = []
        client.node.create_subscription(PoseArray, 'skeleton', frames.append, SENSOR)
        arm = client.node.create_publisher(JointState, 'robot/joint_states', SENSOR)
        garment = client.node.create_publisher(String, 'sim/garment', LATCHED)

        def publish_arm():
            arm.publish(JointState(name=list(RIGHT_ARM_JOINTS),
                                   position=list(HAT_BEFORE_THE_FACE)))
        client.node.create_timer(0.05, publish_arm)

        def head_hidden(count=15):
            """Spin for fresh frames; return the share of them without the head."""
            start = len(frames)
            assert client.spin_until(lambda: len(frames) >= start + count, 10), (
                node_process.log())
            head = [frames[i].poses[JOINT_INDEX['head']].position.x
                    for i in range(start, start + count)]
            return sum(math.isnan(x) for x in head) / count

        assert client.spin_until(lambda: garment.get_subscription_count() > 0, 20), (
            node_process.log())
        client.spin_for(0.5)
        assert head_hidden() == 0.0  # the bare arm: the head is seen
        garment.publish(String(data=encode(GarmentRecord('hat', 'held', None, 0.0, True))))
        client.spin_for(0.3)
        assert head_hidden() == 1.0  # the hat in the gripper: hidden in every frame
        garment.publish(String(data='{"schema": "baxter_dressing/garment/1"}'))
        assert client.spin_until(
            lambda: 'rejected /sim/garment record' in node_process.log(), 5), node_process.log()
        assert head_hidden() == 1.0  # a bad record changes nothing
        garment.publish(String(data=encode(GarmentRecord('hat', 'on_head', True, 1.0, False))))
        client.spin_for(0.3)
        assert head_hidden() == 0.0  # on the head, the hat hides nothing of the joints
        assert node_process.alive()
    finally:
        client.close()
        node_process.stop()
