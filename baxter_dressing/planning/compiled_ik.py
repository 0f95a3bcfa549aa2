# SPDX-License-Identifier: Apache-2.0
"""
batch_ik's damped least squares, compiled with numba: tens of microseconds an IK answer.

The same iteration as batch_ik.solve (the tip's position and orientation errors, the
geometric Jacobian from each joint's axis, a step J^T (J J^T + damping^2 I)^-1 e capped at
MAX_STEP and clipped to the joint limits), row by row in one compiled loop, with the 6 x 6
system solved by Cholesky. A row stops as soon as its error is within CONVERGED (batch_ik
looks every tenth iteration). PlanningScene.solve_ik uses it with the compiled spheres
backend; ``available()`` says whether numba is there.
"""

import functools
import math

from baxter_dressing.planning.batch_ik import (
    CONVERGED, DAMPING, ITERATIONS, MAX_STEP, ORIENTATION_WEIGHT, SPARE_POSITION,
    SPARE_QUATERNION)
from baxter_dressing.planning.compiled_spheres import (  # noqa: F401 (available re-exported)
    available, chain, compiled, inlined)
from baxter_dressing.planning.line_of_sight import CAPSULE_RADII, EPSILON
from baxter_dressing.robot_model import (
    chain_transforms, GRIPPER_TIP_OFFSET, HAND_OFFSET, LOWER_LIMITS, UPPER_LIMITS)
import numpy as np


@inlined
def _quaternion(m, out, n):  # pragma: no cover
    """Write rotation ``m``'s unit quaternion (x, y, z, w; w >= 0) into out[n]."""
    # batch_ik.quaternions_from_matrices' formulas: the one with the largest divisor.
    m00, m11, m22 = m[0, 0], m[1, 1], m[2, 2]
    choices = (m00 - m11 - m22, m11 - m00 - m22, m22 - m00 - m11, m00 + m11 + m22)
    pick = 0
    for k in range(1, 4):
        if choices[k] > choices[pick]:
            pick = k
    if pick == 0:
        x, y, z, w = (1 + m00 - m11 - m22, m[0, 1] + m[1, 0], m[0, 2] + m[2, 0],
                      m[2, 1] - m[1, 2])
    elif pick == 1:
        x, y, z, w = (m[0, 1] + m[1, 0], 1 - m00 + m11 - m22, m[1, 2] + m[2, 1],
                      m[0, 2] - m[2, 0])
    elif pick == 2:
        x, y, z, w = (m[0, 2] + m[2, 0], m[1, 2] + m[2, 1], 1 - m00 - m11 + m22,
                      m[1, 0] - m[0, 1])
    else:
        x, y, z, w = (m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1],
                      1 + m00 + m11 + m22)
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if w < 0.0:
        norm = -norm
    out[n, 0], out[n, 1], out[n, 2], out[n, 3] = x / norm, y / norm, z / norm, w / norm


@compiled
def _solve_rows(positions, quaternions, seeds, lower, upper, iterations, mount, origins,
                hand_offset, tip_offset, weight, damping, max_step, converged,
                out, tips, tip_quaternions, goal, margins, within):  # pragma: no cover
    """
    Write each row's answer into ``out`` (N, 7); return the iterations run in all.

    ``tips`` (N, 3) and ``tip_quaternions`` (N, 4) receive the tip's pose at each answer;
    ``within`` (N,) whether it lies within ``margins`` (7,) of the pose ``goal`` (7,: x, y,
    z, qx, qy, qz, qw), as batch_ik.satisfied tests it (all False when goal[0] is NaN).
    """
    target = np.empty((3, 3))
    rotation = np.empty((3, 3))
    fixed = np.empty((3, 3))
    points = np.empty((12, 3))
    axes = np.empty((7, 3))
    jacobian = np.empty((6, 7))
    square = np.empty((6, 6))
    error = np.empty(6)
    solution = np.empty(6)
    q = np.empty(7)
    steps = np.empty(7)
    total = 0
    for n in range(positions.shape[0]):
        x, y, z, w = quaternions[n, 0], quaternions[n, 1], quaternions[n, 2], quaternions[n, 3]
        norm = math.sqrt(x * x + y * y + z * z + w * w)
        x, y, z, w = x / norm, y / norm, z / norm, w / norm
        target[0, 0], target[0, 1], target[0, 2] = (1 - 2 * (y * y + z * z), 2 * (x * y - z * w),
                                                    2 * (x * z + y * w))
        target[1, 0], target[1, 1], target[1, 2] = (2 * (x * y + z * w), 1 - 2 * (x * x + z * z),
                                                    2 * (y * z - x * w))
        target[2, 0], target[2, 1], target[2, 2] = (2 * (x * z - y * w), 2 * (y * z + x * w),
                                                    1 - 2 * (x * x + y * y))
        for j in range(7):
            q[j] = min(max(seeds[n, j], lower[j]), upper[j])
        for iteration in range(iterations):
            total += 1
            chain(q, mount, origins, hand_offset, tip_offset, points, axes, rotation, fixed)
            for i in range(3):
                error[i] = positions[n, i] - points[8, i]
            # Half the sum of each axis crossed with its target: the rotation's axis times
            # the sine of its angle.
            ex = ey = ez = 0.0
            for k in range(3):
                ax, ay, az = rotation[0, k], rotation[1, k], rotation[2, k]
                bx, by, bz = target[0, k], target[1, k], target[2, k]
                ex += ay * bz - az * by
                ey += az * bx - ax * bz
                ez += ax * by - ay * bx
            error[3], error[4], error[5] = 0.5 * weight * ex, 0.5 * weight * ey, 0.5 * weight * ez
            largest = 0.0
            for i in range(6):
                largest = max(largest, abs(error[i]))
            if largest <= converged:
                break
            for j in range(7):
                rx, ry, rz = (points[8, 0] - points[j, 0], points[8, 1] - points[j, 1],
                              points[8, 2] - points[j, 2])
                ax, ay, az = axes[j, 0], axes[j, 1], axes[j, 2]
                jacobian[0, j] = ay * rz - az * ry
                jacobian[1, j] = az * rx - ax * rz
                jacobian[2, j] = ax * ry - ay * rx
                jacobian[3, j] = weight * ax
                jacobian[4, j] = weight * ay
                jacobian[5, j] = weight * az
            for a in range(6):
                for b in range(a + 1):
                    total_ab = 0.0
                    for j in range(7):
                        total_ab += jacobian[a, j] * jacobian[b, j]
                    if a == b:
                        total_ab += damping * damping
                    square[a, b] = total_ab
            # Cholesky: square = L L^T (L in the lower triangle), then two substitutions.
            for a in range(6):
                for b in range(a + 1):
                    value = square[a, b]
                    for k in range(b):
                        value -= square[a, k] * square[b, k]
                    if a == b:
                        square[a, a] = math.sqrt(max(value, 1e-300))
                    else:
                        square[a, b] = value / square[b, b]
            for a in range(6):
                value = error[a]
                for k in range(a):
                    value -= square[a, k] * solution[k]
                solution[a] = value / square[a, a]
            for a in range(5, -1, -1):
                value = solution[a]
                for k in range(a + 1, 6):
                    value -= square[k, a] * solution[k]
                solution[a] = value / square[a, a]
            biggest = 0.0
            for j in range(7):
                value = 0.0
                for a in range(6):
                    value += jacobian[a, j] * solution[a]
                steps[j] = value
                biggest = max(biggest, abs(value))
            scale = min(1.0, max_step / max(biggest, 1e-12))
            for j in range(7):
                q[j] = min(max(q[j] + steps[j] * scale, lower[j]), upper[j])
        for j in range(7):
            out[n, j] = q[j]
        # Where the answer puts the tip, for the caller's tolerance test.
        chain(q, mount, origins, hand_offset, tip_offset, points, axes, rotation, fixed)
        for i in range(3):
            tips[n, i] = points[8, i]
        _quaternion(rotation, tip_quaternions, n)
        within[n] = False
        if math.isfinite(goal[0]):
            sign = 1.0
            if (tip_quaternions[n, 0] * goal[3] + tip_quaternions[n, 1] * goal[4]
                    + tip_quaternions[n, 2] * goal[5] + tip_quaternions[n, 3] * goal[6]) < 0.0:
                sign = -1.0
            ok = True
            for i in range(3):
                if not abs(tips[n, i] - goal[i]) <= margins[i]:  # NaN fails
                    ok = False
            for i in range(4):
                if not abs(sign * tip_quaternions[n, i] - goal[3 + i]) <= margins[3 + i]:
                    ok = False
            within[n] = ok
    return total


def solve(positions, orientations, seeds, side='right', iterations=ITERATIONS,
          lower=LOWER_LIMITS, upper=UPPER_LIMITS):
    """
    Return (N, 7) joint positions moved from ``seeds`` toward each row's tip pose.

    As batch_ik.solve: ``positions`` (N, 3) and ``orientations`` (N, 4, quaternions x, y,
    z, w) are the gripper tip's targets in ``base``; ``seeds`` (N, 7). Whether an answer is
    good enough is for batch_ik.satisfied to say.
    """
    return solve_with_tips(positions, orientations, seeds, side, iterations, lower, upper)[0]


def solve_with_tips(positions, orientations, seeds, side='right', iterations=ITERATIONS,
                    lower=LOWER_LIMITS, upper=UPPER_LIMITS):
    """
    Return solve's answers (N, 7) and the tip's pose at each: positions (N, 3), quaternions.

    The quaternions (N, 4: x, y, z, w, w >= 0) and positions are on robot_model's
    kinematics, as batch_ik.tip_poses gives them, for batch_ik.satisfied's ``poses``.
    """
    answers, tips, quaternions, _ = solve_for_goal(positions, orientations, seeds, None, side,
                                                   iterations, lower, upper)
    return answers, tips, quaternions


def solve_for_goal(positions, orientations, seeds, goal, side='right', iterations=ITERATIONS,
                   lower=LOWER_LIMITS, upper=UPPER_LIMITS):
    """
    Return solve_with_tips' answers, positions and quaternions, and which meet ``goal``.

    ``goal`` is a PoseGoal (or None: then no answer is said to meet it); an answer meets it
    as batch_ik.satisfied says, on robot_model's kinematics, in one compiled pass.
    """
    positions = np.ascontiguousarray(positions, dtype=np.float64).reshape(-1, 3)
    orientations = np.ascontiguousarray(orientations, dtype=np.float64).reshape(-1, 4)
    seeds = np.ascontiguousarray(seeds, dtype=np.float64).reshape(-1, 7)
    mount, origins = _chain(side)
    count = len(positions)
    out, tips, quaternions = np.empty((count, 7)), np.empty((count, 3)), np.empty((count, 4))
    within = np.empty(count, dtype=bool)
    if goal is None:
        wanted, margins = np.full(7, np.nan), np.zeros(7)
    else:
        wanted = np.asarray(goal.pose.position + goal.pose.orientation, dtype=np.float64)
        margins = np.asarray(goal.tolerance, dtype=np.float64) - _SPARE
    _solve_rows(positions, orientations, seeds, np.asarray(lower, dtype=np.float64),
                np.asarray(upper, dtype=np.float64), int(iterations), mount, origins,
                _HAND_OFFSET, float(GRIPPER_TIP_OFFSET),
                float(ORIENTATION_WEIGHT), float(DAMPING), float(MAX_STEP), float(CONVERGED),
                out, tips, quaternions, wanted, margins, within)
    return out, tips, quaternions, within


@compiled
def _chain_points(states, mount, origins, hand_offset, tip_offset, out):  # pragma: no cover
    """Write each state's nine chain points (the links' origins, the hand, the tip)."""
    rotation = np.empty((3, 3))
    fixed = np.empty((3, 3))
    points = np.empty((12, 3))
    axes = np.empty((7, 3))
    for n in range(states.shape[0]):
        chain(states[n], mount, origins, hand_offset, tip_offset, points, axes, rotation,
              fixed)
        for p in range(9):
            for i in range(3):
                out[n, p, i] = points[p, i]


def chain_points(states, side='right'):
    """
    Return (N, 9, 3): the seven links' origins, the hand and the gripper tip of each state.

    As line_of_sight.arm_capsules_batch's points (robot_model's kinematics), compiled.
    """
    states = np.ascontiguousarray(states, dtype=np.float64).reshape(-1, 7)
    mount, origins = _chain(side)
    out = np.empty((len(states), 9, 3))
    _chain_points(states, mount, origins, np.asarray(HAND_OFFSET, dtype=np.float64),
                  float(GRIPPER_TIP_OFFSET), out)
    return out


@compiled
def _occluding(points, camera, targets, lengths, radii, epsilon, out):  # pragma: no cover
    """Write occluding's verdicts into ``out`` (N,), closest_between_segments' steps."""
    for n in range(points.shape[0]):
        out[n] = False
        for target in range(targets.shape[0]):
            d1x = targets[target, 0] - camera[0]
            d1y = targets[target, 1] - camera[1]
            d1z = targets[target, 2] - camera[2]
            length = lengths[target]
            for k in range(points.shape[1] - 1):
                d2x = points[n, k + 1, 0] - points[n, k, 0]
                d2y = points[n, k + 1, 1] - points[n, k, 1]
                d2z = points[n, k + 1, 2] - points[n, k, 2]
                rx = camera[0] - points[n, k, 0]
                ry = camera[1] - points[n, k, 1]
                rz = camera[2] - points[n, k, 2]
                a = d1x * d1x + d1y * d1y + d1z * d1z
                e = d2x * d2x + d2y * d2y + d2z * d2z
                f = d2x * rx + d2y * ry + d2z * rz
                c = d1x * rx + d1y * ry + d1z * rz
                b = d1x * d2x + d1y * d2y + d1z * d2z
                a_safe, e_safe = max(a, epsilon), max(e, epsilon)
                denominator = a * e - b * b
                s = 0.0
                if denominator > epsilon:
                    s = min(max((b * f - c * e) / max(denominator, epsilon), 0.0), 1.0)
                t = (b * s + f) / e_safe
                if t < 0.0:
                    s = min(max(-c / a_safe, 0.0), 1.0)
                elif t > 1.0:
                    s = min(max((b - c) / a_safe, 0.0), 1.0)
                t = min(max(t, 0.0), 1.0)
                if a <= epsilon:
                    s = 0.0
                    t = min(max(f / e_safe, 0.0), 1.0)
                if e <= epsilon:
                    t = 0.0
                    s = min(max(-c / a_safe, 0.0), 1.0) if a > epsilon else 0.0
                gx = rx + s * d1x - t * d2x
                gy = ry + s * d1y - t * d2y
                gz = rz + s * d1z - t * d2z
                radius = radii[k]
                if (math.sqrt(gx * gx + gy * gy + gz * gz) < radius
                        and s * length < length - radius):
                    out[n] = True
                    break
            if out[n]:
                break


def occluding(points, camera, targets):
    """
    Return line_of_sight.occluding_states' (N,) verdicts from chain points (N, 9, 3), compiled.

    The same closest approach of each sight line (camera to target) and capsule
    (line_of_sight.closest_between_segments, step by step) and the same test, a state at a
    time, stopping at its first blocking capsule.
    """
    points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 9, 3)
    camera = np.ascontiguousarray(camera, dtype=np.float64).reshape(3)
    targets = np.ascontiguousarray(targets, dtype=np.float64).reshape(-1, 3)
    out = np.empty(len(points), dtype=bool)
    _occluding(points, camera, targets, np.linalg.norm(targets - camera, axis=1),
               CAPSULE_RADII, EPSILON, out)
    return out


_HAND_OFFSET = np.asarray(HAND_OFFSET, dtype=np.float64)
_SPARE = np.array([SPARE_POSITION] * 3 + [SPARE_QUATERNION] * 4)


@functools.lru_cache(maxsize=2)
def _chain(side):
    mount, origins = chain_transforms(side)
    return np.ascontiguousarray(mount), np.ascontiguousarray(origins)
