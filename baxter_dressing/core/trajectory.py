# SPDX-License-Identifier: Apache-2.0
"""
What an arm driver must check and do with a joint trajectory, whatever sent it.

``check_trajectory`` refuses, with the reason, a trajectory that names the wrong joints,
has a wrong number of positions in a point, positions outside the joint limits or not
finite, or times that are negative, not finite or not increasing. ``Follower`` then follows
the trajectory's piecewise-linear path in joint space exactly, but never faster than the
joints' velocity limits nor with the gripper faster than a Cartesian speed limit, however
the trajectory is timed: when a step would be too fast, time along the path slows down
instead of the arm leaving the path (clipping each joint on its own would bend the path
away from the one the planner checked for collisions).
"""

import math

import numpy as np

MAX_POINTS = 10000
MAX_DURATION = 3600.0  # s
LIMIT_SLACK = 1e-6  # rad: a point exactly on a limit, written out in decimal, stays valid


class TrajectoryError(ValueError):
    """A trajectory the arm must not follow; the message says why."""


def check_trajectory(joint_names, points, arm_joints, lower, upper):
    """
    Return (times (N,), positions (N, 7) in ``arm_joints`` order) of a valid trajectory.

    ``points`` is a sequence of (positions, time_from_start seconds). Raise TrajectoryError
    with the reason for anything the arm must not follow.
    """
    names = list(joint_names)
    if len(set(names)) != len(names):
        raise TrajectoryError('joint_names has a name twice')
    missing = [name for name in arm_joints if name not in names]
    if missing:
        raise TrajectoryError(f'joint_names must include {", ".join(arm_joints)}; '
                              f'missing {", ".join(missing)}')
    if len(points) > MAX_POINTS:
        raise TrajectoryError(f'{len(points)} points, more than {MAX_POINTS}')
    order = [names.index(name) for name in arm_joints]
    times = np.empty(len(points))
    positions = np.empty((len(points), len(arm_joints)))
    for index, (values, seconds) in enumerate(points):
        if len(values) != len(names):
            raise TrajectoryError(f'point {index} has {len(values)} positions for '
                                  f'{len(names)} joint names')
        row = np.array([values[i] for i in order], dtype=float)
        if not np.all(np.isfinite(row)):
            raise TrajectoryError(f'point {index} has a position that is not finite')
        outside = np.flatnonzero((row < np.asarray(lower) - LIMIT_SLACK)
                                 | (row > np.asarray(upper) + LIMIT_SLACK))
        if outside.size:
            joint = outside[0]
            raise TrajectoryError(f'point {index}: {arm_joints[joint]} = {row[joint]:.4f} rad '
                                  f'is outside its limits [{lower[joint]:.4f}, '
                                  f'{upper[joint]:.4f}]')
        if not math.isfinite(seconds) or not 0.0 <= seconds <= MAX_DURATION:
            raise TrajectoryError(f'point {index}: time_from_start {seconds:g} s is not in '
                                  f'[0, {MAX_DURATION:g}]')
        if index and seconds <= times[index - 1]:
            raise TrajectoryError(f'point {index}: time_from_start {seconds:g} s is not after '
                                  f'that of the previous point, {times[index - 1]:g} s')
        times[index] = seconds
        positions[index] = np.clip(row, lower, upper)
    return times, positions


def retime(times, positions, start, velocity_limits, tip_position, max_tip_speed=0.25,
           samples=8, margin=1.05):
    """
    Return new times_from_start so that following the trajectory keeps every limit.

    For a controller that follows timing exactly (a ros2_control joint_trajectory_controller
    interpolates between points in time): each segment, from ``start`` through the points,
    lasts at least as long as it asked for, as its slowest joint needs at its velocity
    limit, and as the gripper tip needs at ``max_tip_speed`` over the segment's fastest
    part (the tip's path is sampled ``samples`` times a segment), times ``margin``.
    """
    points = np.vstack([np.asarray(start, dtype=float), np.asarray(positions, dtype=float)])
    asked = np.diff(np.concatenate([[0.0], np.asarray(times, dtype=float)]))
    limits = np.asarray(velocity_limits, dtype=float)
    result, clock = [], 0.0
    for index in range(1, len(points)):
        before, after = points[index - 1], points[index]
        joint_time = float(np.max(np.abs(after - before) / limits))
        tips = np.array([tip_position(before + (after - before) * fraction)
                         for fraction in np.linspace(0.0, 1.0, samples + 1)])
        longest = float(np.max(np.linalg.norm(np.diff(tips, axis=0), axis=1)))
        tip_time = samples * longest / max_tip_speed
        clock += max(float(asked[index - 1]), margin * joint_time, margin * tip_time, 1e-3)
        result.append(clock)
    return np.array(result)


class Follower:
    """
    Follows one checked trajectory from ``start`` within velocity and gripper-speed limits.

    ``tip_position(positions)`` returns the gripper's (x, y, z) for joint positions; the
    path starts at ``start`` and reaches the first point at its time_from_start.
    """

    def __init__(self, times, positions, start, velocity_limits, tip_position,
                 max_tip_speed=0.25):
        """Prepare to follow; nothing moves until ``step``."""
        times = np.asarray(times, dtype=float)
        self.times = np.concatenate([[0.0], times if times[0] > 0.0 else times + 1e-3])
        self.positions = np.vstack([np.asarray(start, dtype=float), positions])
        self.velocity_limits = np.asarray(velocity_limits, dtype=float)
        self.tip_position = tip_position
        self.max_tip_speed = float(max_tip_speed)
        self.progress = 0.0  # time along the trajectory reached so far
        self.current = self.positions[0].copy()
        self.tip = np.asarray(tip_position(self.current), dtype=float)
        self.peak_tip_speed = 0.0

    @property
    def duration(self):
        """Return how long the trajectory takes as it is timed (s)."""
        return float(self.times[-1])

    @property
    def finished(self):
        """Return True once the last point is reached."""
        return self.progress >= self.times[-1]

    def at(self, progress):
        """Return the joint positions at ``progress`` seconds along the trajectory."""
        return np.array([np.interp(progress, self.times, self.positions[:, joint])
                         for joint in range(self.positions.shape[1])])

    def step(self, dt):
        """Advance by at most ``dt`` seconds of the trajectory within the limits; return q."""
        if self.finished or dt <= 0.0:
            return self.current
        advance = min(dt, self.times[-1] - self.progress)
        target = self.at(self.progress + advance)
        for _ in range(4):
            joint_ratio = float(np.max(np.abs(target - self.current)
                                       / (self.velocity_limits * dt)))
            tip = np.asarray(self.tip_position(target), dtype=float)
            tip_ratio = float(np.linalg.norm(tip - self.tip)) / (self.max_tip_speed * dt)
            ratio = max(joint_ratio, tip_ratio)
            if ratio <= 1.0:
                break
            # Too fast: slow time along the path (the path itself is kept).
            advance /= ratio * 1.02
            target = self.at(self.progress + advance)
        else:
            # Still too fast after shrinking (a corner of the path): shorten the step along
            # its own direction; the arm stays within a hair of the path.
            target = self.current + (target - self.current) / max(1.0, ratio)
            tip = np.asarray(self.tip_position(target), dtype=float)
        self.peak_tip_speed = max(self.peak_tip_speed,
                                  float(np.linalg.norm(tip - self.tip)) / dt)
        self.progress += advance
        self.current, self.tip = target, tip
        return target
