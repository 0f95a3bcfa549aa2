# SPDX-License-Identifier: Apache-2.0
"""
Is the person stopped, moving or lost? (Klee et al., section 3.1).

A body part b is stopped at time t when every sample b_k with k in [t - gamma, t] lies
within epsilon of the newest sample b_t, and the part has been watched for at least gamma.
Once the person is moving, they are not stopped again before gamma has passed: at the onset
of a motion the newest sample is still within epsilon of the older ones for a frame or two,
and without that hysteresis the state would flicker back to stopped (and a verdict or the
arm would act on it) while the person sets off.
Positions are compared in metres (``epsilon``) and orientations by rotation angle in radians
(``angular_epsilon``), since one number cannot weigh metres against quaternion components.
Times are timestamps in seconds, never sample counts, so a changing frame rate does not
change what "stopped" means.

Given the skeleton's joints, the monitor decides stillness from what the camera measures
well: each part is stopped when every joint that places it (``body.PART_JOINTS``) stays
within epsilon of its newest position. A part's orientation is a function of those joints,
so a part whose joints are still has not turned either; but an orientation read off nearly
collinear joints (a straight, hanging arm has no defined roll) swings with joint noise, and
comparing it would call a still person moving for ever.

A depth camera's noise grows with the square of the distance (``DepthNoise``): epsilon is
the least change that counts as motion, and each joint's threshold is raised to
``sigmas`` standard deviations of its own noise where that is more (``joint_epsilons``).
With the Kinect's figures that happens only beyond about 1.7 m from the camera, where
Baxter's arm does not reach; at 2.6 m a fixed 4 cm called a still person moving in half of
all half-second windows, and a verdict then judged a person who had not yet begun.
"""

from collections import deque
from dataclasses import dataclass

from baxter_dressing.core.body import BODY_PARTS, JOINT_INDEX, PART_JOINTS
from baxter_dressing.core.poses import angle_between, position_distance
import numpy as np


@dataclass(frozen=True)
class DepthNoise:
    """
    A depth camera's noise on a joint at depth Z (m): axial a + b (Z - z0)^2, plus jitter.

    The defaults are the Kinect's (Nguyen, Izadi and Lovell 2012: 1.2 + 1.9 (Z - 0.4)^2 mm
    along the lens axis) and a skeleton tracker's own jitter of 3 mm a coordinate.
    ``sigmas`` 0 turns the depth-aware threshold off (epsilon alone).
    """

    axial: float = 0.0012
    growth: float = 0.0019
    nearest: float = 0.4
    jitter: float = 0.003
    sigmas: float = 6.0

    def __post_init__(self):
        """Refuse negative or non-finite figures."""
        values = (self.axial, self.growth, self.nearest, self.jitter, self.sigmas)
        if not all(np.isfinite(values)) or min(values) < 0.0:
            raise ValueError('depth noise figures must be finite and >= 0')

    def sigma(self, depth):
        """Return the standard deviation (m) of a joint coordinate at ``depth`` (m)."""
        depth = np.maximum(np.asarray(depth, dtype=float), self.nearest)
        axial = self.axial + self.growth * (depth - self.nearest) ** 2
        return np.sqrt(axial ** 2 + self.jitter ** 2)


def joint_epsilons(joints, camera_position, camera_axis, epsilon, noise):
    """
    Return each joint's stillness threshold (m): epsilon, or more where its noise is more.

    A sample is compared with the mean of the two newest (PointsStoppedDetector), a
    difference whose noise is sqrt(1.5) times one sample's; the threshold is ``sigmas`` of
    that, so that the noise alone almost never reaches it.
    """
    joints = np.asarray(joints, dtype=float)
    depth = (joints - np.asarray(camera_position, dtype=float)) @ np.asarray(camera_axis, float)
    if noise is None or noise.sigmas <= 0.0:
        return np.full(len(joints), float(epsilon))
    spread = noise.sigmas * np.sqrt(1.5) * noise.sigma(depth)
    return np.maximum(float(epsilon), np.where(np.isfinite(spread), spread, epsilon))


STOPPED = 'stopped'
MOVING = 'moving'
LOST = 'lost'
MOTION_STATES = (STOPPED, MOVING, LOST)


class _Window:
    """Timestamped samples over the last gamma seconds, with one sample proving coverage."""

    def __init__(self, gamma):
        """Keep ``gamma`` seconds of samples."""
        self.gamma = float(gamma)
        self._samples = deque()

    def reset(self):
        """Forget every sample (after the person was lost)."""
        self._samples.clear()

    def add(self, stamp, sample):
        """Add the sample seen at ``stamp`` seconds; raise ValueError if time went backwards."""
        if self._samples and stamp < self._samples[-1][0]:
            raise ValueError(f'timestamp {stamp:.3f} is before the last one '
                             f'{self._samples[-1][0]:.3f}')
        self._samples.append((float(stamp), sample))
        window_start = stamp - self.gamma
        # Keep exactly one sample at or before the window start: it proves coverage.
        while len(self._samples) >= 2 and self._samples[1][0] <= window_start:
            self._samples.popleft()

    def window(self):
        """Return the samples of the last gamma seconds, or None before gamma was covered."""
        if not self._samples:
            return None
        window_start = self._samples[-1][0] - self.gamma
        if self._samples[0][0] > window_start + 1e-9:
            return None
        return [sample for stamp, sample in self._samples if stamp >= window_start - 1e-9]


class StoppedDetector(_Window):
    """The stopped test for one body part over a sliding window of timestamped poses."""

    def __init__(self, gamma, epsilon, angular_epsilon=0.5):
        """Create a detector; ``gamma`` in seconds, ``epsilon`` in metres."""
        if gamma <= 0.0 or epsilon <= 0.0 or angular_epsilon <= 0.0:
            raise ValueError('gamma, epsilon and angular_epsilon must be positive')
        super().__init__(gamma)
        self.epsilon = float(epsilon)
        self.angular_epsilon = float(angular_epsilon)

    def is_stopped(self):
        """Return True when the part has been still (within epsilon) for the last gamma s."""
        window = self.window()
        if window is None:
            return False
        newest = window[-1]
        return all(position_distance(pose, newest) < self.epsilon
                   and angle_between(pose, newest) < self.angular_epsilon for pose in window)


class PointsStoppedDetector(_Window):
    """
    The stopped test on a few points (a part's joints): each within epsilon of where it is.

    "Where it is" is the mean of the newest ``reference_frames`` samples: one frame alone
    carries the tracker's whole jitter, which the comparison would count twice. Averaging
    two frames lags a real motion by half a frame's travel at most.
    """

    reference_frames = 2

    def __init__(self, gamma, epsilon):
        """Create a detector; ``gamma`` in seconds, ``epsilon`` in metres."""
        if gamma <= 0.0 or epsilon <= 0.0:
            raise ValueError('gamma and epsilon must be positive')
        super().__init__(gamma)
        self.epsilon = float(epsilon)
        self.epsilons = None

    def add(self, stamp, points, epsilons=None):
        """
        Add the (k, 3) points seen at ``stamp``; raise ValueError if time went backwards.

        ``epsilons`` (k,) are the points' thresholds now (joint_epsilons), never below
        epsilon; None: epsilon for each.
        """
        super().add(stamp, np.asarray(points, dtype=float))
        self.epsilons = (None if epsilons is None
                         else np.maximum(np.asarray(epsilons, dtype=float), self.epsilon))

    def is_stopped(self):
        """Return True when every point stayed within its epsilon of where it is for gamma s."""
        window = self.window()
        if window is None:
            return False
        window = np.array(window)
        reference = window[-self.reference_frames:].mean(axis=0)
        moved = np.max(np.linalg.norm(window - reference, axis=2), axis=0)
        limit = self.epsilon if self.epsilons is None else self.epsilons
        return bool(np.all(moved < limit))


@dataclass
class MotionUpdate:
    """What the monitor concluded from one frame."""

    state: str
    changed: bool


class MotionMonitor:
    """
    The person's state from every body part: stopped only when all parts are stopped.

    ``lost`` after ``lost_after_frames`` consecutive frames without a valid person, or when
    no valid frame has arrived for ``lost_timeout`` seconds (checked by ``check_timeout``).
    """

    def __init__(self, gamma, epsilon, angular_epsilon=0.5, lost_after_frames=3,
                 lost_timeout=0.2):
        """Create a monitor; see the class docstring for the parameters."""
        self.gamma = float(gamma)
        self.detectors = {
            part: StoppedDetector(gamma, epsilon, angular_epsilon) for part in BODY_PARTS}
        self.joint_detectors = {part: PointsStoppedDetector(gamma, epsilon)
                                for part in BODY_PARTS}
        self.lost_after_frames = int(lost_after_frames)
        self.lost_timeout = float(lost_timeout)
        self.state = LOST
        self._missing_frames = 0
        self._last_valid_stamp = None
        self._moving_since = 0.0

    def _set(self, state):
        changed = state != self.state
        self.state = state
        return MotionUpdate(state, changed)

    def gap(self, stamp):
        """Return the seconds of stamps from the last valid frame to ``stamp`` (0 if none)."""
        if self._last_valid_stamp is None:
            return 0.0
        return max(0.0, float(stamp) - self._last_valid_stamp)

    def update(self, stamp, parts, joints=None, unjudged=(), epsilons=None):
        """
        Feed one valid frame of {body part: Pose}; return the resulting state.

        With ``joints`` (the frame's (15, 3) skeleton) stillness is judged on each part's
        joints, each within its own threshold when ``epsilons`` (15,) are given
        (joint_epsilons); without, on the parts' poses (positions and orientations). Parts
        in ``unjudged`` (hidden from the camera, core/occlusion.py) count as not still.
        A frame more than ``lost_timeout`` after the last one starts the history again, as
        after a loss: the few frames after a gap as long as gamma would otherwise prove a
        person still who walked on through it.
        """
        if self._last_valid_stamp is not None and stamp < self._last_valid_stamp:
            raise ValueError(f'timestamp {stamp:.3f} is before the last one '
                             f'{self._last_valid_stamp:.3f}')
        if self.gap(stamp) > self.lost_timeout:
            self._lose()
        self._missing_frames = 0
        self._last_valid_stamp = stamp
        if joints is None:
            for part, detector in self.detectors.items():
                detector.add(stamp, parts[part])
            detectors = self.detectors.values()
        else:
            joints = np.asarray(joints, dtype=float)
            for part, detector in self.joint_detectors.items():
                rows = [JOINT_INDEX[name] for name in PART_JOINTS[part]]
                detector.add(stamp, joints[rows],
                             None if epsilons is None else np.asarray(epsilons)[rows])
            detectors = self.joint_detectors.values()
        still = not unjudged and all(detector.is_stopped() for detector in detectors)
        if not still and self.state != MOVING:
            self._moving_since = stamp
        if still and self.state == MOVING and stamp - self._moving_since < self.gamma:
            # At the onset of a motion the newest samples are still within epsilon of the
            # older ones, which alone would flicker back to stopped: a motion lasts gamma.
            still = False
        return self._set(STOPPED if still else MOVING)

    def missing(self):
        """Record a frame with nobody tracked (or a rejected frame); return the state."""
        self._missing_frames += 1
        if self._missing_frames >= self.lost_after_frames:
            return self._lose()
        return MotionUpdate(self.state, False)

    def check_timeout(self, now):
        """Declare the person lost when no valid frame arrived for ``lost_timeout`` s."""
        if self._last_valid_stamp is None or now - self._last_valid_stamp > self.lost_timeout:
            return self._lose()
        return MotionUpdate(self.state, False)

    def lose(self):
        """Declare the person lost now and forget the history (bad input, clock jump)."""
        return self._lose()

    def _lose(self):
        for detector in (*self.detectors.values(), *self.joint_detectors.values()):
            detector.reset()
        # A person seen again must be still for gamma before the arm may move.
        self._last_valid_stamp = None
        return self._set(LOST)
