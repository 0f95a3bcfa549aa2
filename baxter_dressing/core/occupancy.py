# SPDX-License-Identifier: Apache-2.0
"""
The person's body as capsules between skeleton joints, and as occupied voxels.

The arm planner checks the arm against this model (section 3.3: the manipulator represents
the world as a 3D occupancy grid from vision). Radii are generous adult values in metres.
"""

from baxter_dressing.core.body import JOINT_INDEX
import numpy as np

# m: the head as a sphere about vision's head joint (half-width 7.5-10 cm); the planner and
# the simulated world both use it.
HEAD_RADIUS = 0.095
# (from joint, to joint, radius); a joint named twice is a sphere.
BODY_CAPSULES = (
    ('head', 'head', HEAD_RADIUS),
    ('neck', 'head', 0.06),
    ('neck', 'torso', 0.16),
    ('torso', 'hips', 0.16),
    ('left_shoulder', 'right_shoulder', 0.07),
    ('left_shoulder', 'left_elbow', 0.055),
    ('left_elbow', 'left_hand', 0.05),
    ('right_shoulder', 'right_elbow', 0.055),
    ('right_elbow', 'right_hand', 0.05),
    ('left_hip', 'left_knee', 0.08),
    ('left_knee', 'left_foot', 0.06),
    ('right_hip', 'right_knee', 0.08),
    ('right_knee', 'right_foot', 0.06),
)


def _point(joints, name):
    if name == 'hips':
        return (joints[JOINT_INDEX['left_hip']] + joints[JOINT_INDEX['right_hip']]) / 2.0
    return joints[JOINT_INDEX[name]]


def body_capsules(joints):
    """Return [(start, end, radius)] of the body from a (15, 3) joint array."""
    joints = np.asarray(joints, dtype=float)
    return [(_point(joints, a), _point(joints, b), radius) for a, b, radius in BODY_CAPSULES]


def _distance_to_segment(points, start, end):
    segment = end - start
    length_squared = float(segment @ segment)
    if length_squared < 1e-12:
        return np.linalg.norm(points - start, axis=1)
    t = np.clip((points - start) @ segment / length_squared, 0.0, 1.0)
    return np.linalg.norm(points - (start + t[:, None] * segment), axis=1)


def occupancy_voxels(joints, voxel_size):
    """
    Return the (N, 3) centres of the voxels of a grid of ``voxel_size`` the body occupies.

    A voxel is occupied when its centre is within a capsule's radius plus
    (sqrt(3) - 1) / 2 of a voxel: the least that guarantees every point of the body lies in
    an occupied voxel (a voxel's corner is half a diagonal from its centre, its faces half
    an edge). The boxes then stand out from the body by at most half a voxel diagonal more.
    """
    if voxel_size <= 0.0:
        raise ValueError('voxel_size must be positive')
    margin = voxel_size * (np.sqrt(3.0) - 1.0) / 2.0
    occupied = []
    for start, end, radius in body_capsules(joints):
        reach = radius + margin
        low = np.floor((np.minimum(start, end) - reach) / voxel_size).astype(int)
        high = np.ceil((np.maximum(start, end) + reach) / voxel_size).astype(int)
        axes = [np.arange(low[i], high[i] + 1) for i in range(3)]
        cells = np.stack(np.meshgrid(*axes, indexing='ij'), axis=-1).reshape(-1, 3)
        centres = (cells + 0.5) * voxel_size
        inside = _distance_to_segment(centres, start, end) <= reach
        occupied.append(cells[inside])
    cells = np.concatenate(occupied)
    if not len(cells):
        return np.zeros((0, 3))
    # Each row as one integer that sorts as the (x, y, z) tuple does: np.unique of integers
    # is several times quicker than of rows (axis=0), with the same sorted cells.
    low = cells.min(axis=0)
    size = cells.max(axis=0) - low + 1
    shifted = cells - low
    keys = np.unique((shifted[:, 0] * size[1] + shifted[:, 1]) * size[2] + shifted[:, 2])
    cells = np.stack((keys // (size[1] * size[2]), keys // size[2] % size[1], keys % size[2]),
                     axis=1) + low
    return (cells.astype(float) + 0.5) * voxel_size
