# SPDX-License-Identifier: Apache-2.0
"""Conversions between the core's types and ROS messages, in one place."""

from baxter_dressing.core.body import arm_points, BODY_PARTS, SKELETON_JOINTS
from baxter_dressing.core.constraints import MAX_COORDINATE
from baxter_dressing.core.poses import Pose
from geometry_msgs.msg import Pose as PoseMsg
from geometry_msgs.msg import PoseArray
import numpy as np
from sensor_msgs.msg import PointCloud2, PointField


def stamp_seconds(stamp):
    """Return a builtin_interfaces/Time as seconds; ValueError if it is not a valid stamp."""
    if stamp.sec < 0 or not 0 <= stamp.nanosec < 1_000_000_000:
        raise ValueError(f'invalid stamp {stamp.sec}.{stamp.nanosec:09d}: sec must be >= 0 and '
                         f'nanosec below 1e9')
    return stamp.sec + stamp.nanosec * 1e-9


def duration_seconds(duration):
    """Return a builtin_interfaces/Duration in seconds; NaN when nanosec is not below 1e9."""
    if not 0 <= duration.nanosec < 1_000_000_000:
        return float('nan')
    return duration.sec + duration.nanosec * 1e-9


def pose_to_msg(pose):
    """Return a geometry_msgs/Pose of a core Pose."""
    message = PoseMsg()
    message.position.x, message.position.y, message.position.z = pose.position
    (message.orientation.x, message.orientation.y, message.orientation.z,
     message.orientation.w) = pose.orientation
    return message


def msg_to_pose(message):
    """
    Return the core Pose of a geometry_msgs/Pose.

    Raises ValueError unless the position is finite and within MAX_COORDINATE of the origin
    and the orientation is a (nearly) unit quaternion.
    """
    position = (message.position.x, message.position.y, message.position.z)
    orientation = (message.orientation.x, message.orientation.y, message.orientation.z,
                   message.orientation.w)
    if not all(abs(value) <= MAX_COORDINATE for value in position):
        raise ValueError(f'position {position} is not finite or is more than '
                         f'{MAX_COORDINATE:g} m from the origin')
    norm = sum(value * value for value in orientation)
    if not 0.25 <= norm <= 2.25:
        raise ValueError(f'orientation {orientation} is not a unit quaternion')
    return Pose(position, orientation)


def parts_to_pose_array(parts, header):
    """Return body parts as a PoseArray in the order of BODY_PARTS."""
    return PoseArray(header=header, poses=[pose_to_msg(parts[name]) for name in BODY_PARTS])


def pose_array_to_parts(message):
    """Return {body part: Pose} from a /user/body_parts PoseArray; raise ValueError."""
    if len(message.poses) != len(BODY_PARTS):
        raise ValueError(f'expected {len(BODY_PARTS)} body parts, got {len(message.poses)}')
    return {name: msg_to_pose(pose) for name, pose in zip(BODY_PARTS, message.poses)}


def joints_to_pose_array(joints, frame_id, stamp):
    """Return (N, 3) joints as a PoseArray (identity orientations)."""
    message = PoseArray()
    message.header.frame_id = frame_id
    message.header.stamp = stamp
    for joint in joints:
        pose = PoseMsg()
        pose.position.x, pose.position.y, pose.position.z = (float(v) for v in joint)
        pose.orientation.w = 1.0
        message.poses.append(pose)
    return message


def pose_array_to_joints(message):
    """Return the (N, 3) positions of a PoseArray."""
    return np.array([(p.position.x, p.position.y, p.position.z) for p in message.poses],
                    dtype=float).reshape(-1, 3)


def pose_array_to_tracked_joints(message):
    """
    Return the (15, 3) joints of a /user/joints PoseArray; raise ValueError.

    Each position must be finite and within MAX_COORDINATE of the origin.
    """
    if len(message.poses) != len(SKELETON_JOINTS):
        raise ValueError(f'expected {len(SKELETON_JOINTS)} joints, got {len(message.poses)}')
    joints = pose_array_to_joints(message)
    if not np.all(np.abs(joints) <= MAX_COORDINATE):  # also False for NaN
        raise ValueError(f'joint positions are not finite or are more than '
                         f'{MAX_COORDINATE:g} m from the origin')
    return joints


class HandMatcher:
    """
    Put the hands and shoulders of /user/joints beside the body parts of the same frame.

    Vision publishes both with the skeleton's stamp, joints first; the two topics may still
    arrive in either order, so the hands are added to parts within ``tolerance`` s (three
    frames) of the joints: goals are placed only while the person is still, when a hand
    moves less than a centimetre in that time. Older joints (a tracker that stopped
    publishing them) add no hands.
    """

    def __init__(self, tolerance=0.1):
        """Start with no joints."""
        self.tolerance = tolerance
        self.latest = None  # (stamp seconds, (15, 3) joints)

    def joints(self, message):
        """Keep the joints of a /user/joints message; raise ValueError for a malformed one."""
        self.latest = (stamp_seconds(message.header.stamp), pose_array_to_tracked_joints(message))

    def with_hands(self, parts, stamp):
        """Return ``parts`` with the hands of the joints of the same stamp, when there are."""
        if self.latest is None or abs(self.latest[0] - stamp) > self.tolerance:
            return parts
        return {**parts, **arm_points(self.latest[1])}


def points_to_cloud(points, header):
    """Return an (N, 3) array as a PointCloud2 of float32 x, y, z."""
    data = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    cloud = PointCloud2(header=header, height=1, width=len(data), is_bigendian=False,
                        is_dense=True, point_step=12, row_step=12 * len(data))
    cloud.fields = [PointField(name=axis, offset=4 * index, datatype=PointField.FLOAT32,
                               count=1) for index, axis in enumerate('xyz')]
    cloud.data = data.tobytes()
    return cloud


def cloud_to_points(cloud):
    """Return the (N, 3) float x, y, z of a PointCloud2 with float32 x, y, z fields."""
    offsets = {field.name: field.offset for field in cloud.fields
               if field.datatype == PointField.FLOAT32}
    if not {'x', 'y', 'z'} <= set(offsets):
        raise ValueError('the cloud has no float32 x, y, z fields')
    count = cloud.width * cloud.height
    raw = np.frombuffer(bytes(cloud.data), dtype=np.uint8).reshape(count, cloud.point_step)
    columns = [raw[:, offsets[axis]:offsets[axis] + 4].copy().view(np.float32).reshape(-1)
               for axis in 'xyz']
    points = np.stack(columns, axis=1).astype(float)
    return points[np.all(np.isfinite(points), axis=1)]
