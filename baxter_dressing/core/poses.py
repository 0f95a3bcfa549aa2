# SPDX-License-Identifier: Apache-2.0
"""
Poses and pose goals with per-dimension tolerances (Klee et al., section 3.2).

A pose goal P_i = <x, y, z, qx, qy, qz, qw, TOL> is satisfied by a pose P* when every
dimension d satisfies |P_i,d - P*_d| <= TOL_d.
"""

from dataclasses import dataclass, field
import math

from baxter_dressing.core.geometry import IDENTITY_QUATERNION, normalize
import numpy as np

POSE_DIMENSIONS = ('x', 'y', 'z', 'qx', 'qy', 'qz', 'qw')


def _finite_vector(values, length, what):
    array = np.asarray(values, dtype=float).reshape(-1)
    if array.shape != (length,):
        raise ValueError(f'{what} needs {length} numbers, got {array.size}')
    if not np.all(np.isfinite(array)):
        raise ValueError(f'{what} has a NaN or infinite value: {array.tolist()}')
    return array


@dataclass(frozen=True)
class Pose:
    """A position in metres and a unit orientation quaternion (x, y, z, w) in one frame."""

    position: tuple
    orientation: tuple = IDENTITY_QUATERNION

    def __post_init__(self):
        position = _finite_vector(self.position, 3, 'position')
        orientation = _finite_vector(self.orientation, 4, 'orientation')
        orientation = normalize(orientation)
        object.__setattr__(self, 'position', tuple(float(v) for v in position))
        object.__setattr__(self, 'orientation', tuple(float(v) for v in orientation))

    def as_vector(self):
        """Return the pose as the 7-vector (x, y, z, qx, qy, qz, qw)."""
        return np.array(self.position + self.orientation)

    def translated(self, offset):
        """Return this pose moved by ``offset`` metres, orientation unchanged."""
        return Pose(tuple(np.asarray(self.position) + np.asarray(offset, dtype=float)),
                    self.orientation)


@dataclass(frozen=True)
class PoseGoal:
    """A pose goal: the pose and a tolerance for each of the seven dimensions."""

    pose: Pose
    tolerance: tuple = field(default=(0.02, 0.02, 0.02, 0.1, 0.1, 0.1, 0.1))
    name: str = ''

    def __post_init__(self):
        tolerance = _finite_vector(self.tolerance, len(POSE_DIMENSIONS), 'tolerance')
        if np.any(tolerance < 0.0):
            raise ValueError(f'tolerances must be >= 0, got {tolerance.tolist()}')
        object.__setattr__(self, 'tolerance', tuple(float(v) for v in tolerance))

    def errors(self, actual):
        """
        Return the signed error actual - goal for each dimension.

        q and -q are the same rotation, so the actual quaternion is compared in the sign
        that is closer to the goal's.
        """
        goal_vector = self.pose.as_vector()
        actual_vector = actual.as_vector()
        if np.dot(goal_vector[3:], actual_vector[3:]) < 0.0:
            actual_vector[3:] = -actual_vector[3:]
        return actual_vector - goal_vector

    def misses(self, actual):
        """Return {dimension: signed error} for every dimension out of tolerance."""
        errors = self.errors(actual)
        return {
            name: float(error)
            for name, error, tol in zip(POSE_DIMENSIONS, errors, self.tolerance)
            if abs(error) > tol + 1e-12
        }

    def satisfied_by(self, actual):
        """Return True when ``actual`` is within tolerance in every dimension."""
        return not self.misses(actual)


def position_distance(a, b):
    """Return the Euclidean distance in metres between two poses' positions."""
    return float(np.linalg.norm(np.asarray(a.position) - np.asarray(b.position)))


def angle_between(a, b):
    """Return the rotation angle in radians between two poses' orientations."""
    dot = abs(float(np.dot(a.orientation, b.orientation)))
    return 2.0 * math.acos(min(1.0, dot))
