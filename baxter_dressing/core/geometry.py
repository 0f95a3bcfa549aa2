# SPDX-License-Identifier: Apache-2.0
"""Small rigid-body helpers: quaternions (x, y, z, w order, as in ROS) and frames."""

import math

import numpy as np

IDENTITY_QUATERNION = (0.0, 0.0, 0.0, 1.0)


def normalize(vector):
    """Return ``vector`` scaled to unit length; raise ValueError for a zero vector."""
    vector = np.asarray(vector, dtype=float)
    # math.hypot of a short vector costs a fraction of np.linalg.norm's call.
    norm = math.hypot(*vector) if vector.ndim == 1 else float(np.linalg.norm(vector))
    if not math.isfinite(norm) or norm < 1e-12:
        raise ValueError(f'cannot normalize vector {vector.tolist()}')
    return vector / norm


def quaternion_from_matrix(rotation):
    """Return the unit quaternion (x, y, z, w) of a 3x3 rotation matrix, with w >= 0."""
    m = np.asarray(rotation, dtype=float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    q = normalize(q)
    return canonical_quaternion(q)


def matrix_from_quaternion(quaternion):
    """Return the 3x3 rotation matrix of a quaternion (x, y, z, w)."""
    x, y, z, w = normalize(quaternion)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def canonical_quaternion(quaternion):
    """Return the representative of q and -q with w >= 0 (both are the same rotation)."""
    q = np.asarray(quaternion, dtype=float)
    return -q if q[3] < 0.0 else q


def quaternion_multiply(a, b):
    """Return the Hamilton product a * b of two (x, y, z, w) quaternions."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ])


def quaternion_from_yaw(yaw):
    """Return the quaternion of a rotation by ``yaw`` radians about +z."""
    return np.array([0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)])


def yaw_of_quaternion(quaternion):
    """Return the heading (rotation about +z, radians) of the frame's x axis."""
    rotation = matrix_from_quaternion(quaternion)
    return math.atan2(rotation[1, 0], rotation[0, 0])


def frame_from_axes(primary_z, secondary_y):
    """
    Rotation whose z axis is ``primary_z`` and whose y axis lies toward ``secondary_y``.

    The y axis is ``secondary_y`` with its component along z removed; x completes a
    right-handed frame. Raises ValueError when the two directions are parallel.
    """
    z_axis = normalize(primary_z)
    y_axis = np.asarray(secondary_y, dtype=float)
    y_axis = normalize(y_axis - np.dot(y_axis, z_axis) * z_axis)
    # y x z written out: np.cross costs some 15 us on two 3-vectors, vision does 4 a frame.
    x_axis = np.array([y_axis[1] * z_axis[2] - y_axis[2] * z_axis[1],
                       y_axis[2] * z_axis[0] - y_axis[0] * z_axis[2],
                       y_axis[0] * z_axis[1] - y_axis[1] * z_axis[0]])
    return np.column_stack([x_axis, y_axis, z_axis])


def wrap_angle(angle):
    """Wrap an angle in radians to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def transform_point(translation, quaternion, point):
    """Apply the transform (translation, rotation) to a point."""
    return np.asarray(translation, dtype=float) + matrix_from_quaternion(quaternion) @ np.asarray(
        point, dtype=float)
