# SPDX-License-Identifier: Apache-2.0
"""
Inverse kinematics for many goals at once: damped least squares on the batched kinematics.

The reachability map asks for two IK solutions at each of hundreds of cells. pybullet
solves one goal a call (about 1 ms, most of the map's time); here every cell and every seed
is one row of the same arrays, and each iteration is a few dozen numpy calls for all of
them: the tip's position and orientation errors, the geometric Jacobian from each joint's
axis, and a damped least-squares step (J^T (J J^T + damping^2 I)^-1 e), clipped to the
joint limits. ``satisfied`` tells which answers meet their PoseGoal's tolerances, as
PoseGoal.satisfied_by does, on the same kinematics (robot_model: within TIP_DISAGREEMENT
of the URDF's).
"""

from baxter_dressing.core.geometry import matrix_from_quaternion
from baxter_dressing.robot_model import arm_chain_batch, LOWER_LIMITS, UPPER_LIMITS
import numpy as np

ORIENTATION_WEIGHT = 0.3  # m an orientation error of one radian weighs as
DAMPING = 0.05
MAX_STEP = 0.5  # rad: the most a joint moves in one iteration
ITERATIONS = 60
CONVERGED = 1e-5  # m (or weighted rad): a row this close to its target stops iterating
# An answer counts as within a tolerance with this much to spare: the planner checks the
# goal again with pybullet's kinematics, which differ by micrometres.
SPARE_POSITION, SPARE_QUATERNION = 1e-4, 1e-3


def quaternions_from_matrices(rotations):
    """Return the (N, 4) unit quaternions (x, y, z, w), w >= 0, of rotations (N, 3, 3)."""
    m = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    m00, m11, m22 = m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]
    # Each row takes the one of the four classic formulas with the largest divisor.
    candidates = np.stack([
        np.stack([1 + m00 - m11 - m22, m[:, 0, 1] + m[:, 1, 0], m[:, 0, 2] + m[:, 2, 0],
                  m[:, 2, 1] - m[:, 1, 2]], axis=1),
        np.stack([m[:, 0, 1] + m[:, 1, 0], 1 - m00 + m11 - m22, m[:, 1, 2] + m[:, 2, 1],
                  m[:, 0, 2] - m[:, 2, 0]], axis=1),
        np.stack([m[:, 0, 2] + m[:, 2, 0], m[:, 1, 2] + m[:, 2, 1], 1 - m00 - m11 + m22,
                  m[:, 1, 0] - m[:, 0, 1]], axis=1),
        np.stack([m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0], m[:, 1, 0] - m[:, 0, 1],
                  1 + m00 + m11 + m22], axis=1),
    ], axis=1)  # (N, 4 formulas, 4 components)
    pick = np.argmax(np.stack([m00 - m11 - m22, m11 - m00 - m22, m22 - m00 - m11,
                               m00 + m11 + m22], axis=1), axis=1)
    q = candidates[np.arange(len(m)), pick]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.where(q[:, 3:4] < 0.0, -q, q)


def solve(positions, orientations, seeds, side='right', iterations=ITERATIONS,
          lower=LOWER_LIMITS, upper=UPPER_LIMITS):
    """
    Return (N, 7) joint positions moved from ``seeds`` toward each row's tip pose.

    ``positions`` (N, 3) and ``orientations`` (N, 4, quaternions x, y, z, w) are the
    gripper tip's targets in ``base``; ``seeds`` (N, 7). Whether an answer is good enough
    is for ``satisfied`` to say.
    """
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    targets = np.array([matrix_from_quaternion(q) for q in np.asarray(
        orientations, dtype=float).reshape(-1, 4)]).reshape(-1, 3, 3)
    target_columns = targets.transpose(2, 1, 0)  # (column, component, N)
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    q = np.clip(np.asarray(seeds, dtype=float).reshape(-1, 7), lower, upper)
    damping = np.eye(6) * DAMPING ** 2
    # Rows still moving; a row whose tip is within CONVERGED of its target is left alone.
    active = np.arange(len(q))
    for iteration in range(iterations):
        origins, hand, axes = arm_chain_batch(q[active], side, axes=True)
        tip = origins[8]
        count = len(active)
        error = np.empty((6, count))
        error[:3] = positions[active].T - tip
        # Half the sum of each current axis crossed with its target: the rotation's axis
        # times the sine of its angle, for the angles IK meets.
        error[3:] = 0.5 * ORIENTATION_WEIGHT * sum(
            np.cross(hand[k], target_columns[k][:, active], axis=0) for k in range(3))
        if iteration % 10 == 9:
            moving = np.max(np.abs(error), axis=0) > CONVERGED
            active, error = active[moving], error[:, moving]
            origins, hand, axes = origins[:, :, moving], hand[:, :, moving], axes[:, :, moving]
            tip, count = origins[8], len(active)
            if not count:
                break
        jacobian = np.empty((7, 6, count))
        jacobian[:, :3] = np.cross(axes, tip[None] - origins[:7], axis=1)
        jacobian[:, 3:] = ORIENTATION_WEIGHT * axes
        jacobian = jacobian.transpose(2, 1, 0)  # (N, 6, 7)
        square = jacobian @ jacobian.transpose(0, 2, 1) + damping
        step = (jacobian.transpose(0, 2, 1) @ np.linalg.solve(square, error.T[:, :, None]))[
            :, :, 0]
        largest = np.max(np.abs(step), axis=1, keepdims=True)
        step *= np.minimum(1.0, MAX_STEP / np.maximum(largest, 1e-12))
        q[active] = np.clip(q[active] + step, lower, upper)
    return q


def tip_poses(states, side='right'):
    """Return ((N, 3) tip positions, (N, 4) tip quaternions) of joint states (N, 7)."""
    origins, hand = arm_chain_batch(states, side)
    return origins[8].T, quaternions_from_matrices(hand.transpose(2, 1, 0))


def satisfied(states, goals, side='right', poses=None):
    """
    Return (N,) True where the tip at ``states`` (N, 7) meets ``goals`` (N PoseGoals).

    ``poses`` are the tip's (positions, quaternions) at ``states`` when the caller has them
    (compiled_ik.solve_with_tips); else they are computed. One goal may stand for all rows.
    """
    positions, quaternions = tip_poses(states, side) if poses is None else poses
    count = len(positions)
    wanted = np.array([goal.pose.as_vector() for goal in goals]).reshape(-1, 7)
    tolerance = np.array([goal.tolerance for goal in goals]).reshape(-1, 7)
    if len(wanted) == 1 and count > 1:
        wanted, tolerance = np.repeat(wanted, count, axis=0), np.repeat(tolerance, count, axis=0)
    flip = np.sum(quaternions * wanted[:, 3:], axis=1) < 0.0
    quaternions = np.where(flip[:, None], -quaternions, quaternions)
    spare = np.array([SPARE_POSITION] * 3 + [SPARE_QUATERNION] * 4)
    errors = np.abs(np.hstack([positions, quaternions]) - wanted)
    return np.all(errors <= tolerance - spare, axis=1)
