# SPDX-License-Identifier: Apache-2.0
"""
A skeleton source written from the driver contract alone (replaces ``skeleton_publisher``).

It publishes ``/skeleton`` (``geometry_msgs/msg/PoseArray``, best effort) at about 30 Hz:
the 15 OpenNI joints of a still, standing person in the contract's order, in frame
``kinect``, stamped with this node's clock, with a little Gaussian noise (a few
millimetres). Only positions carry data; every orientation is the identity.

The person (by default 1.62 m tall, hips at x = 0.9 m, y = 0 in ``base``, facing the
robot, heading pi) is built from fractions of the stature: shoulder height 0.818,
hip height 0.530, head (crown to chin) 0.130, neck 0.052, shoulder width 0.259, hip
width 0.191, upper arm 0.186, forearm 0.146, hand 0.108, thigh 0.245 and shank 0.246,
standing on a floor 0.93 m below ``base``. The arms hang with the elbows bent forward
(30 degrees by default), so the forearms point somewhat toward the robot.

The camera's pose in ``base`` is the parameters ``kinect_translation`` (m) and
``kinect_rpy`` (fixed-axis roll, pitch, yaw in rad); vision must be given the same
values. Neither document states vision's default camera pose, so the default here is
the identity (the ``kinect`` frame coincides with ``base``).

Run it as ``python test/contract_skeleton.py [--ros-args -p name:=value ...]``.
"""

import math
import sys

from geometry_msgs.msg import Pose, PoseArray

import numpy as np

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from std_msgs.msg import Header

JOINTS = ('head', 'neck', 'torso',
          'left_shoulder', 'left_elbow', 'left_hand',
          'right_shoulder', 'right_elbow', 'right_hand',
          'left_hip', 'left_knee', 'left_foot',
          'right_hip', 'right_knee', 'right_foot')

FRACTIONS = {
    'shoulder_height': 0.818,
    'hip_height': 0.530,
    'head': 0.130,
    'neck': 0.052,
    'shoulder_width': 0.259,
    'hip_width': 0.191,
    'upper_arm': 0.186,
    'forearm': 0.146,
    'hand': 0.108,
    'thigh': 0.245,
    'shank': 0.246,
}


def sensor_qos():
    """Return the QoS of the published skeleton: best effort, volatile, keep last 5."""
    return QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE,
                      history=HistoryPolicy.KEEP_LAST, depth=5)


def stream_published_qos():
    """Return the QoS of a published stream: reliable, transient local, keep last 1."""
    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL,
                      history=HistoryPolicy.KEEP_LAST, depth=1)


def rotation_rpy(roll, pitch, yaw):
    """Return the rotation matrix of fixed-axis roll, pitch, yaw (R = Rz Ry Rx, as URDF)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def standing_person(stature, hip_x, hip_y, heading, base_height, elbow_bend):
    """
    Return the 15 joints (15 x 3, metres, in ``base``) of a still, standing person.

    ``stature`` is the height (m), ``(hip_x, hip_y)`` the hip centre in ``base``,
    ``heading`` the yaw of the person's forward direction (pi: facing the robot),
    ``base_height`` how far ``base`` is above the floor (m) and ``elbow_bend`` the angle
    (rad) by which each forearm leaves the vertical toward the person's front.

    Joint placement (the contract does not define the joints' anatomy): ``head`` is the
    middle of the head (half-way from chin to crown), ``neck`` the centre of the
    shoulder line (the base of the neck), ``torso`` half-way between neck and hip
    centre, ``hand`` the middle of the hand along the forearm's line, ``foot`` the
    ankle (the shank's lower end). The upper arms hang vertically.
    """
    f = {name: fraction * stature for name, fraction in FRACTIONS.items()}
    floor = -base_height
    shoulder_z = floor + f['shoulder_height']
    hip_z = floor + f['hip_height']
    head_z = shoulder_z + f['neck'] + 0.5 * f['head']
    # Person frame: x forward (out of the chest), y to the person's left, z up.
    forearm = np.array([math.sin(elbow_bend), 0.0, -math.cos(elbow_bend)])
    joints = {
        'head': np.array([0.0, 0.0, head_z]),
        'neck': np.array([0.0, 0.0, shoulder_z]),
        'torso': np.array([0.0, 0.0, 0.5 * (shoulder_z + hip_z)]),
    }
    for side, sign in (('left', 1.0), ('right', -1.0)):
        shoulder = np.array([0.0, sign * 0.5 * f['shoulder_width'], shoulder_z])
        elbow = shoulder - np.array([0.0, 0.0, f['upper_arm']])
        hip = np.array([0.0, sign * 0.5 * f['hip_width'], hip_z])
        knee = hip - np.array([0.0, 0.0, f['thigh']])
        joints[f'{side}_shoulder'] = shoulder
        joints[f'{side}_elbow'] = elbow
        joints[f'{side}_hand'] = elbow + (f['forearm'] + 0.5 * f['hand']) * forearm
        joints[f'{side}_hip'] = hip
        joints[f'{side}_knee'] = knee
        joints[f'{side}_foot'] = knee - np.array([0.0, 0.0, f['shank']])
    body = np.array([joints[name] for name in JOINTS])
    placed = body @ rotation_rpy(0.0, 0.0, heading).T
    return placed + np.array([hip_x, hip_y, 0.0])


def base_to_camera(points, translation, rpy):
    """Express ``points`` (n x 3, in ``base``) in a camera at ``translation``, ``rpy``."""
    rotation = rotation_rpy(*rpy)
    return (np.asarray(points) - np.asarray(translation)) @ rotation


class ContractSkeleton(Node):
    """The skeleton source node: a still person seen by a fixed camera."""

    def __init__(self):
        """Declare the parameters, build the person and start the 30 Hz stream."""
        super().__init__('contract_skeleton')
        self.declare_parameter('rate', 30.0)
        self.declare_parameter('stature', 1.62)
        self.declare_parameter('hip_position', [0.9, 0.0])
        self.declare_parameter('heading', math.pi)
        self.declare_parameter('base_height', 0.93)
        self.declare_parameter('elbow_bend_deg', 30.0)
        self.declare_parameter('noise', 0.003)
        self.declare_parameter('seed', 0)
        self.declare_parameter('kinect_translation', [0.0, 0.0, 0.0])
        self.declare_parameter('kinect_rpy', [0.0, 0.0, 0.0])
        self.declare_parameter('frame_id', 'kinect')
        self.declare_parameter('tracked', True)
        self.declare_parameter('publish_alive', True)

        value = self._parameter
        rate = value('rate')
        if not 1.0 <= rate <= 100.0:
            raise ValueError('rate must be 1-100 Hz')
        hip = [float(x) for x in value('hip_position')]
        translation = [float(x) for x in value('kinect_translation')]
        rpy = [float(x) for x in value('kinect_rpy')]
        if len(hip) != 2 or len(translation) != 3 or len(rpy) != 3:
            raise ValueError('hip_position needs 2 values, kinect_translation and '
                             'kinect_rpy 3 each')
        if not 0.5 <= value('stature') <= 2.5:
            raise ValueError('stature must be 0.5-2.5 m')
        self._noise = value('noise')
        if not 0.0 <= self._noise <= 0.02:
            raise ValueError('noise must be 0-0.02 m')
        self._frame_id = value('frame_id')
        self._tracked = value('tracked')
        in_base = standing_person(value('stature'), hip[0], hip[1], value('heading'),
                                  value('base_height'), math.radians(value('elbow_bend_deg')))
        self._in_camera = base_to_camera(in_base, translation, rpy)
        self._rng = np.random.default_rng(value('seed'))
        self._last_stamp_ns = None

        self._skeleton = self.create_publisher(PoseArray, '/skeleton', sensor_qos())
        self.create_timer(1.0 / rate, self._on_frame)
        if value('publish_alive'):
            self._alive = self.create_publisher(Header, '/dressing/alive',
                                                stream_published_qos())
            self.create_timer(1.0 / 30.0, self._on_alive)
        head, torso = in_base[0], in_base[2]
        self.get_logger().info(
            f'person {value("stature"):.2f} m, head at {np.round(head, 3).tolist()}, torso at '
            f'{np.round(torso, 3).tolist()} in base; camera at {translation}, rpy {rpy}; '
            f'{rate:g} Hz in frame {self._frame_id!r}')

    def _parameter(self, name):
        """Return the value of parameter ``name``."""
        return self.get_parameter(name).value

    def _stamp_ns(self):
        """
        Return this frame's stamp: now, but always after the previous stamp.

        A small step back of the clock is covered by stepping 1 ns past the previous
        stamp; a step back of more than a second (a restarted clock) is followed, which
        vision takes as a restarted source.
        """
        now_ns = self.get_clock().now().nanoseconds
        last = self._last_stamp_ns
        if last is not None and now_ns <= last and last - now_ns < 1_000_000_000:
            now_ns = last + 1
        self._last_stamp_ns = now_ns
        return now_ns

    def _on_frame(self):
        """Publish one skeleton frame (or an empty one when nobody is tracked)."""
        msg = PoseArray()
        seconds, nanoseconds = divmod(self._stamp_ns(), 1_000_000_000)
        msg.header.stamp.sec = seconds
        msg.header.stamp.nanosec = nanoseconds
        msg.header.frame_id = self._frame_id
        if self._tracked:
            jitter = self._rng.normal(0.0, self._noise, self._in_camera.shape)
            jitter = np.clip(jitter, -3.0 * self._noise, 3.0 * self._noise)
            for x, y, z in self._in_camera + jitter:
                pose = Pose()
                pose.position.x, pose.position.y, pose.position.z = float(x), float(y), float(z)
                pose.orientation.w = 1.0
                msg.poses.append(pose)
        self._skeleton.publish(msg)

    def _on_alive(self):
        """Say on ``/dressing/alive`` that this node runs (frame_id its name)."""
        msg = Header()
        msg.stamp = self.get_clock().now().to_msg()
        msg.frame_id = self.get_name()
        self._alive.publish(msg)


def main(args=None):
    """Run the skeleton source until Ctrl-C or an external shutdown; return the exit code."""
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = ContractSkeleton()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as error:
        print(f'contract_skeleton: {error}', file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
