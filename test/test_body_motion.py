# SPDX-License-Identifier: Apache-2.0
"""Body parts from skeleton joints and the stopped detector (section 3.1)."""

import math

from baxter_dressing.core.body import (
    BODY_PARTS, body_parts_from_skeleton, heading, JOINT_INDEX, SkeletonError,
    transform_joints, transform_pose)
from baxter_dressing.core.geometry import quaternion_from_yaw
from baxter_dressing.core.motion import LOST, MotionMonitor, MOVING, STOPPED, StoppedDetector
from baxter_dressing.core.poses import Pose
from baxter_dressing.sim.human_model import local_skeleton, skeleton_in_base
import numpy as np
import pytest


def person(x=0.9, y=0.0, heading_angle=math.pi, height=1.62, posture='standing'):
    """Joints of a person in base."""
    return skeleton_in_base(local_skeleton(height, posture), (x, y), heading_angle)


def test_body_parts_positions_and_frames():
    """Head is the head joint; arms the mean of their joints; frames follow the joints."""
    joints = person()
    parts = body_parts_from_skeleton(joints)
    assert set(parts) == set(BODY_PARTS)
    assert np.allclose(parts['head'].position, joints[JOINT_INDEX['head']])
    arm = joints[[JOINT_INDEX['left_shoulder'], JOINT_INDEX['left_elbow'],
                  JOINT_INDEX['left_hand']]].mean(axis=0)
    assert np.allclose(parts['left_arm'].position, arm)
    # Facing the robot: the chest points to -x, the person's left is the robot's -y.
    assert heading(parts['torso']) == pytest.approx(math.pi)
    assert parts['left_arm'].position[1] < 0 < parts['right_arm'].position[1]


def test_heading_follows_the_person():
    """A person turned by 30 degrees has body parts turned by 30 degrees."""
    parts = body_parts_from_skeleton(person(heading_angle=math.pi - math.radians(30)))
    assert heading(parts['head']) == pytest.approx(math.pi - math.radians(30))


@pytest.mark.parametrize('mangle, reason', [
    (lambda j: j[:14], 'expected 15 joints'),
    (lambda j: np.where(np.arange(15)[:, None] == 4, np.nan, j), 'NaN'),
    (lambda j: np.where(np.arange(15)[:, None] == 2, np.inf, j), 'NaN or infinite'),
    (lambda j: j + np.where(np.arange(15)[:, None] == 5, 3.0, 0.0), 'further than'),
    (lambda j: np.zeros((15, 3)), 'degenerate'),
    (lambda j: [['a', 'b', 'c']] * 15, 'not numbers'),
])
def test_bad_skeletons_are_rejected_with_a_reason(mangle, reason):
    """Malformed skeletons raise SkeletonError naming the problem."""
    with pytest.raises(SkeletonError, match=reason):
        body_parts_from_skeleton(mangle(person()))


def test_transforms_between_frames():
    """A pose and joints moved into a parent frame land where expected."""
    q = quaternion_from_yaw(math.pi / 2)
    pose = transform_pose((1, 0, 0), q, Pose((1, 0, 0)))
    assert np.allclose(pose.position, (1, 1, 0))
    assert np.allclose(transform_joints((0, 0, 1), q, [[1, 0, 0]]), [[0, 1, 1]])


def test_stopped_needs_gamma_seconds_of_stillness():
    """Stopped only once samples span gamma and all lie within epsilon of the newest."""
    detector = StoppedDetector(gamma=0.5, epsilon=0.02)
    for k in range(15):
        detector.add(k / 30.0, Pose((1.0, 0.0, 0.0)))
    assert not detector.is_stopped()  # 0.467 s watched
    detector.add(15 / 30.0, Pose((1.0, 0.0, 0.0)))
    assert detector.is_stopped()


def test_stopped_uses_timestamps_not_counts():
    """Ten samples at 2 Hz span 4.5 s; two at 0.1 s do not make gamma = 0.5."""
    detector = StoppedDetector(gamma=0.5, epsilon=0.02)
    detector.add(0.0, Pose((0, 0, 0)))
    detector.add(0.1, Pose((0, 0, 0)))
    assert not detector.is_stopped()
    detector.add(0.6, Pose((0, 0, 0)))
    assert detector.is_stopped()


def test_moving_within_epsilon_rule():
    """A sample further than epsilon from the newest in the window means moving."""
    detector = StoppedDetector(gamma=0.5, epsilon=0.02)
    for k in range(20):
        detector.add(k / 30.0, Pose((0.0, 0.0, 0.0)))
    assert detector.is_stopped()
    detector.add(20 / 30.0, Pose((0.019, 0.0, 0.0)))
    assert detector.is_stopped()
    detector.add(21 / 30.0, Pose((0.021, 0.0, 0.0)))
    assert not detector.is_stopped()
    # Once the old samples leave the window the part is stopped again.
    for k in range(22, 40):
        detector.add(k / 30.0, Pose((0.021, 0.0, 0.0)))
    assert detector.is_stopped()


def test_rotation_counts_as_motion():
    """Turning in place beyond angular_epsilon is moving."""
    detector = StoppedDetector(gamma=0.2, epsilon=0.02, angular_epsilon=0.1)
    for k in range(10):
        detector.add(k / 30.0, Pose((0, 0, 0), tuple(quaternion_from_yaw(0.02 * k))))
    assert not detector.is_stopped()


def test_time_going_backwards_is_refused():
    """A timestamp before the last one raises ValueError."""
    detector = StoppedDetector(gamma=0.5, epsilon=0.02)
    detector.add(1.0, Pose((0, 0, 0)))
    with pytest.raises(ValueError, match='before'):
        detector.add(0.9, Pose((0, 0, 0)))


def test_monitor_transitions_and_loss():
    """The monitor goes lost -> stopped -> moving -> lost as frames come and go."""
    monitor = MotionMonitor(gamma=0.3, epsilon=0.02, lost_after_frames=3, lost_timeout=0.2)
    parts = body_parts_from_skeleton(person())
    assert monitor.state == LOST
    states = [monitor.update(k / 30.0, parts).state for k in range(12)]
    assert states[0] == MOVING and states[-1] == STOPPED
    moved = body_parts_from_skeleton(person(x=0.8))
    assert monitor.update(12 / 30.0, moved).state == MOVING
    assert monitor.missing().state == MOVING
    assert monitor.missing().state == MOVING
    update = monitor.missing()
    assert update.state == LOST and update.changed
    monitor.update(1.0, parts)
    assert monitor.check_timeout(1.1).state == MOVING
    assert monitor.check_timeout(1.25).state == LOST


def test_occupancy_covers_the_body_and_nothing_far():
    """Voxels cover every joint and lie within the capsules (plus half a voxel diagonal)."""
    from baxter_dressing.core.occupancy import body_capsules, occupancy_voxels
    joints = person()
    voxels = occupancy_voxels(joints, 0.05)
    for joint in joints:
        assert np.linalg.norm(voxels - joint, axis=1).min() < 0.05
    assert voxels[:, 2].max() < joints[JOINT_INDEX['head']][2] + 0.10 + 0.05
    assert voxels[:, 0].min() > 0.9 - 0.3 and voxels[:, 0].max() < 0.9 + 0.3
    assert len(body_capsules(joints)) == 13
    with pytest.raises(ValueError):
        occupancy_voxels(joints, 0.0)


def test_no_flicker_back_to_stopped_at_the_onset_of_a_motion():
    """A 2.5 cm jump then 1 cm steps: moving at once and not stopped until gamma passed."""
    monitor = MotionMonitor(gamma=0.3, epsilon=0.03, lost_after_frames=3)
    still = body_parts_from_skeleton(person(x=1.4))
    for k in range(12):
        monitor.update(k / 30.0, still)
    assert monitor.state == STOPPED
    # Noise pushes one frame past epsilon; the next two are back within it of the old ones.
    states = [monitor.update((12 + i) / 30.0, body_parts_from_skeleton(person(x=1.4 - dx))).state
              for i, dx in enumerate((0.031, 0.02, 0.025, 0.04, 0.05, 0.06, 0.07, 0.08))]
    assert states == [MOVING] * 8


def test_a_gap_in_the_frames_is_no_proof_of_stillness():
    """A person walking through a gap of gamma is not stopped on the frames after it."""
    monitor = MotionMonitor(gamma=0.5, epsilon=0.04, lost_after_frames=3, lost_timeout=0.15)

    def frame(t, x):
        joints = person(x=x)
        return monitor.update(t, body_parts_from_skeleton(joints), joints).state

    for k in range(30):
        frame(k / 30.0, 1.45)
    assert monitor.state == STOPPED
    walking = [frame(k / 30.0, 1.45 - 0.3 * (k / 30.0 - 1.0)) for k in range(30, 60)]
    assert walking[-1] == MOVING
    assert monitor.gap(2.2) == pytest.approx(2.2 - 59 / 30.0)
    # Nothing for 0.55 s (a stalled tracker or node), and they walk on at 0.3 m/s: the
    # few frames after the gap are within epsilon of each other, yet they are not still.
    after = [2.55 + k / 30.0 for k in range(12)]
    states = [frame(t, 1.45 - 0.3 * (t - 1.0)) for t in after]
    assert states == [MOVING] * len(states)
    # Standing still again, stopped once gamma has passed.
    final = 1.45 - 0.3 * (after[-1] - 1.0)
    states = [frame(after[-1] + k / 30.0, final) for k in range(1, 20)]
    assert states[-1] == STOPPED and states.index(STOPPED) >= 10  # gamma, less 4 cm of walk
