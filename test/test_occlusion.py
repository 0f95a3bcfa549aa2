# SPDX-License-Identifier: Apache-2.0
"""Partial skeletons (core/occlusion.py) and the simulated Kinect's view (sim/occlusion.py)."""

import math

from baxter_dressing.core.body import (
    body_parts_from_skeleton, estimate_legs, JOINT_INDEX, LEG_JOINTS, SkeletonError,
    split_tracked)
from baxter_dressing.core.motion import MotionMonitor, MOVING, STOPPED
from baxter_dressing.core.occlusion import OcclusionFiller
from baxter_dressing.robot_model import NEUTRAL_POSITIONS, right_arm_capsules, tip_position
from baxter_dressing.sim.human_model import (
    BASE_HEIGHT, local_skeleton, shape_arms, skeleton_in_base)
from baxter_dressing.sim.occlusion import hidden_joints
import numpy as np
import pytest

FRAME = 1.0 / 30.0


def person(x=0.9):
    """Return the joints of a 1.62 m person facing the robot, hips at (x, 0), in base."""
    return skeleton_in_base(local_skeleton(1.62), (x, 0.0), math.pi)


def hide(joints, *names):
    """Return a copy with the named joints NaN, as a tracker reports them."""
    joints = np.array(joints, dtype=float)
    for name in names:
        joints[JOINT_INDEX[name]] = np.nan
    return joints


def test_a_joint_with_all_coordinates_nan_is_not_tracked():
    """All three NaN: hidden; one NaN or an infinity: a malformed frame."""
    joints, tracked = split_tracked(hide(person(), 'right_hand'))
    assert not tracked[JOINT_INDEX['right_hand']] and tracked.sum() == 14
    one_nan = person()
    one_nan[JOINT_INDEX['head'], 1] = np.nan
    with pytest.raises(SkeletonError, match='head'):
        split_tracked(one_nan)
    infinite = hide(person(), 'left_hand')
    infinite[JOINT_INDEX['left_hand']] = np.inf
    with pytest.raises(SkeletonError, match='left_hand'):
        split_tracked(infinite)
    with pytest.raises(SkeletonError, match='15 joints'):
        split_tracked(person()[:14])


def test_hidden_joints_are_held_where_last_seen():
    """A joint hidden for less than the hold keeps its last position; nothing is unjudged."""
    filler = OcclusionFiller(hold=1.0)
    seen = person()
    frame = filler.fill(0.0, *split_tracked(seen))
    filler.accept(0.0, frame)
    moved = person() + [0.01, 0.0, 0.0]
    frame = filler.fill(0.5, *split_tracked(hide(moved, 'right_hand', 'right_elbow')))
    assert frame.hidden_joints == ('right_elbow', 'right_hand')
    assert frame.unjudged_parts == ()
    assert np.allclose(frame.joints[JOINT_INDEX['right_hand']],
                       seen[JOINT_INDEX['right_hand']])
    assert np.allclose(frame.joints[JOINT_INDEX['head']], moved[JOINT_INDEX['head']])
    body_parts_from_skeleton(frame.joints)  # a whole skeleton again


def test_a_wholly_hidden_part_is_judged_on_the_rest_while_enough_is_seen():
    """Head and neck behind a hat: judged on the rest; with 4 joints seen: unjudged."""
    filler = OcclusionFiller(hold=1.0)
    filler.accept(0.0, filler.fill(0.0, *split_tracked(person())))
    head = filler.fill(0.1, *split_tracked(hide(person(), 'head', 'neck')))
    assert head.unjudged_parts == () and head.inferred_parts == ('head',)
    side = filler.fill(0.1, *split_tracked(hide(
        person(), 'neck', 'torso', 'left_shoulder', 'right_shoulder', 'left_hip', 'right_hip',
        'left_elbow', 'left_hand', 'left_knee')))  # an arm halted in front of the person
    assert side.inferred_parts == ('torso', 'left_arm') and side.unjudged_parts == ()
    little = filler.fill(0.1, *split_tracked(hide(
        person(), 'neck', 'torso', 'left_shoulder', 'right_shoulder', 'left_hip', 'right_hip',
        'left_elbow', 'left_hand', 'left_knee', 'right_knee', 'right_foot')))
    assert little.unjudged_parts == ('torso', 'left_arm')
    assert 'fewer than 5' in little.why['torso']
    assert head.stale_joints == ()
    # The hat over the head hides the head joint for long: judged from the neck.
    long = filler.fill(1.5, *split_tracked(hide(person(), 'head')))
    assert long.unjudged_parts == () and long.stale_joints == ('head',)


def test_a_joint_never_seen_cannot_be_placed():
    """After a reset (the person was lost) a hidden joint must be seen again first."""
    filler = OcclusionFiller(hold=1.0)
    with pytest.raises(SkeletonError, match='head'):
        filler.fill(0.0, *split_tracked(hide(person(), 'head')))
    filler.accept(0.0, filler.fill(0.0, *split_tracked(person())))
    filler.reset()
    with pytest.raises(SkeletonError, match='not seen since tracking began: head'):
        filler.fill(0.1, *split_tracked(hide(person(), 'head')))


LEGS = tuple(JOINT_INDEX[name] for name in LEG_JOINTS)


@pytest.mark.parametrize('height, posture', [(1.45, 'standing'), (1.62, 'standing'),
                                             (2.0, 'standing'), (1.55, 'seated'),
                                             (1.75, 'seated'), (1.95, 'seated')])
@pytest.mark.parametrize('heading', [math.pi, math.pi / 2, 2.5])
def test_legs_never_seen_are_placed_near_where_the_simulated_people_have_them(
        height, posture, heading):
    """Standing and seated people of any stature and heading: knees and feet within 3 cm."""
    truth = skeleton_in_base(shape_arms(local_skeleton(height, posture), 'hanging'),
                             (0.9, -0.1), heading)
    placed = estimate_legs(hide(truth, *LEG_JOINTS), LEG_JOINTS, floor_z=-BASE_HEIGHT)
    errors = np.linalg.norm(placed[list(LEGS)] - truth[list(LEGS)], axis=1)
    assert errors.max() < 0.03, dict(zip(LEG_JOINTS, errors.round(3)))
    assert np.allclose(np.delete(placed, LEGS, axis=0), np.delete(truth, LEGS, axis=0))
    body_parts_from_skeleton(placed)  # a valid skeleton: bones apart, near the torso


def test_a_floor_set_wrong_never_puts_a_foot_metres_away():
    """floor_z 5 m too low: the feet stop a long shank below the knees; the frame is valid."""
    truth = skeleton_in_base(local_skeleton(1.62), (0.9, 0.0), math.pi)
    placed = estimate_legs(hide(truth, *LEG_JOINTS), LEG_JOINTS, floor_z=-BASE_HEIGHT - 5.0)
    for side in ('left', 'right'):
        knee, foot = placed[JOINT_INDEX[f'{side}_knee']], placed[JOINT_INDEX[f'{side}_foot']]
        assert 0.0 < knee[2] - foot[2] <= 1.5 * 0.246 * 1.62 + 0.02
    body_parts_from_skeleton(placed)  # every joint within 1.5 m of the torso


def test_a_seen_knee_or_foot_is_kept_and_the_other_placed_from_it():
    """A foot seen places the knee on the two-link bend; a knee seen puts the foot below it."""
    truth = skeleton_in_base(local_skeleton(1.75, 'seated'), (0.9, 0.0), math.pi)
    knee, foot = JOINT_INDEX['left_knee'], JOINT_INDEX['left_foot']
    no_knee = estimate_legs(truth, ('left_knee',), floor_z=-BASE_HEIGHT)
    assert np.allclose(no_knee[foot], truth[foot])
    # The simulated seated person's shank reaches the floor, 7 cm longer than a shank.
    assert np.linalg.norm(no_knee[knee] - truth[knee]) < 0.08
    no_foot = estimate_legs(truth, ('left_foot',), floor_z=-BASE_HEIGHT)
    assert np.allclose(no_foot[knee], truth[knee])
    assert np.linalg.norm(no_foot[foot] - truth[foot]) < 0.03
    with pytest.raises(ValueError, match='only leg joints'):
        estimate_legs(truth, ('left_hip',), floor_z=-BASE_HEIGHT)


def test_legs_never_seen_are_estimated_when_the_floor_is_known():
    """An upper-body tracker: frames pass with the legs estimated, never stale; the rest held."""
    filler = OcclusionFiller(hold=1.0, floor_z=-BASE_HEIGHT)
    upper_body = hide(person(), *LEG_JOINTS)
    frame = filler.fill(0.0, *split_tracked(upper_body))
    assert frame.estimated_joints == LEG_JOINTS and frame.unjudged_parts == ()
    assert np.isfinite(frame.joints).all()
    filler.accept(0.0, frame)
    later = filler.fill(5.0, *split_tracked(hide(person(0.95), *LEG_JOINTS)))
    assert later.stale_joints == () and later.estimated_joints == LEG_JOINTS
    knee = JOINT_INDEX['right_knee']
    assert np.isclose(later.joints[knee, 0] - frame.joints[knee, 0], 0.05)  # with the hips
    # Once a knee is seen, it is held where last seen like any joint, not estimated again.
    filler.accept(5.0, filler.fill(5.0, *split_tracked(hide(person(), 'left_foot'))))
    held = filler.fill(5.1, *split_tracked(hide(person(1.2), *LEG_JOINTS)))
    assert held.estimated_joints == ('left_foot',)
    assert np.allclose(held.joints[knee], person()[knee])
    with pytest.raises(SkeletonError, match='hips must|right_hip'):
        OcclusionFiller(hold=1.0, floor_z=-BASE_HEIGHT).fill(
            0.0, *split_tracked(hide(person(), 'right_hip', 'left_foot')))
    with pytest.raises(SkeletonError, match='left_foot'):  # the floor unknown: as before
        OcclusionFiller(hold=1.0).fill(0.0, *split_tracked(hide(person(), 'left_foot')))


def test_nothing_is_remembered_until_accepted():
    """A frame that fails a later check does not move the held joints."""
    filler = OcclusionFiller(hold=1.0)
    first = person()
    filler.accept(0.0, filler.fill(0.0, *split_tracked(first)))
    filler.fill(0.1, *split_tracked(person() + 5.0))  # rejected later, never accepted
    frame = filler.fill(0.2, *split_tracked(hide(person(), 'right_hand')))
    assert np.allclose(frame.joints[JOINT_INDEX['right_hand']],
                       first[JOINT_INDEX['right_hand']])


def monitor_run(frames, unjudged_from=None):
    """Feed still frames (some parts unjudged from a frame on); return the states."""
    monitor = MotionMonitor(0.3, 0.03, lost_after_frames=5, lost_timeout=0.15)
    states = []
    for index, joints in enumerate(frames):
        stamp = index * FRAME
        unjudged = ('right_arm',) if unjudged_from is not None and index >= unjudged_from \
            else ()
        update = monitor.update(stamp, body_parts_from_skeleton(joints), joints, unjudged)
        states.append(update.state)
    return states


def test_an_unjudged_part_counts_as_moving_and_the_person_is_still_again_after():
    """Still: stopped; a part that cannot be judged: moving at once (the arm halts)."""
    frames = [person()] * 40
    states = monitor_run(frames, unjudged_from=20)
    assert states[19] == STOPPED
    assert states[20] == MOVING and set(states[20:]) == {MOVING}


def test_an_arm_between_the_camera_and_a_joint_hides_it():
    """A capsule across the line of sight hides; behind the joint or beside it, not."""
    camera = np.array([0.0, 0.0, 0.0])
    joints = np.array([[1.0, 0.0, 0.0], [1.0, 0.8, 0.0], [0.3, 0.0, 0.0]])
    across = [(np.array([0.5, -0.2, 0.0]), np.array([0.5, 0.2, 0.0]), 0.05)]
    assert hidden_joints(joints, camera, across).tolist() == [True, False, False]
    behind = [(np.array([1.3, -0.2, 0.0]), np.array([1.3, 0.2, 0.0]), 0.05)]
    assert not hidden_joints(joints, camera, behind).any()
    touching = [(np.array([0.98, -0.2, 0.0]), np.array([0.98, 0.2, 0.0]), 0.05)]
    assert not hidden_joints(joints[:1], camera, touching).any()


def test_the_arm_capsules_follow_the_kinematics():
    """The chain ends at the gripper tip; at the neutral pose it hides nobody at 0.9 m."""
    capsules = right_arm_capsules(NEUTRAL_POSITIONS)
    assert np.allclose(capsules[-1][1], tip_position(NEUTRAL_POSITIONS))
    assert all(0.04 <= radius <= 0.09 for _, _, radius in capsules)
    assert not hidden_joints(person(), (0.10, 0.0, 0.80), capsules).any()


def test_a_gripper_held_in_front_of_the_face_hides_the_head():
    """The tip on the line from the camera to the head hides the head joint."""
    head = person()[JOINT_INDEX['head']]
    camera = np.array([0.10, 0.0, 0.80])
    point = camera + 0.6 * (head - camera)
    capsules = [(point + [0.0, -0.3, 0.0], point, 0.06)]
    hidden = hidden_joints(person(), camera, capsules)
    assert hidden[JOINT_INDEX['head']]


def test_the_held_hat_hides_what_is_behind_it():
    """The hat, rim on the tip and level, is a disc of its radius and height above the tip."""
    from baxter_dressing.core.geometry import matrix_from_quaternion
    from baxter_dressing.sim.hat_shape import HAT_HEIGHT, HAT_RADIUS
    from baxter_dressing.sim.occlusion import garment_capsules, HAT_LEVEL_TIP
    assert garment_capsules(None, np.eye(4)) == []
    tip = np.eye(4)
    tip[:3, :3] = matrix_from_quaternion(HAT_LEVEL_TIP)
    tip[:3, 3] = (0.5, 0.0, 0.5)
    hat = garment_capsules('hat', tip)
    for start, end, radius in hat:
        assert radius == pytest.approx(HAT_HEIGHT / 2.0)
        assert start[2] == pytest.approx(0.5 + HAT_HEIGHT / 2.0) == end[2]  # level, crown up
        assert np.linalg.norm(end - start) / 2.0 + radius == pytest.approx(HAT_RADIUS)
    camera = np.array([0.0, 0.0, 0.54])
    joints = np.array([[1.0, 0.0, 0.54],    # straight behind the crown: hidden
                       [1.0, 0.0, 0.75],    # well above the hat: seen
                       [1.0, 0.16, 0.54]])  # beside it (the ray passes 8 cm off centre)
    assert hidden_joints(joints, camera, hat).tolist() == [True, False, True]
    beside = np.array([[1.0, 0.25, 0.54]])
    assert not hidden_joints(beside, camera, hat).any()


def test_a_strap_hides_what_is_behind_its_band_not_its_loop():
    """The strap hangs to its loop; through the loop's opening a hand is still seen."""
    from baxter_dressing.sim.backpack import LOOP_DROP, LOOP_RADIUS
    from baxter_dressing.sim.occlusion import garment_capsules
    tip = np.eye(4)
    tip[:3, 3] = (0.7, -0.3, 0.2)
    strap = garment_capsules('strap', tip)
    loop_centre = np.array([0.7, -0.3, 0.2 - LOOP_DROP])
    camera = np.array([0.0, -0.3, 0.2 - LOOP_DROP])
    through = loop_centre + (0.3, 0.0, 0.0)  # seen through the opening
    behind_band = loop_centre + (0.3, LOOP_RADIUS, 0.0)
    behind_strap = np.array([1.0, -0.3, 0.2 - LOOP_DROP / 3.0])
    camera_level = [camera, camera + (0.0, LOOP_RADIUS, 0.0),
                    np.array([0.0, -0.3, 0.2 - LOOP_DROP / 3.0])]
    for joint, eye, expected in zip((through, behind_band, behind_strap), camera_level,
                                    (False, True, True)):
        assert hidden_joints([joint], eye, strap).tolist() == [expected]
    with pytest.raises(ValueError, match='unknown held garment'):
        garment_capsules('scarf', tip)


def test_what_the_gripper_holds_comes_from_the_garment_record():
    """The hat while held; a strap while held or being pulled up the arm; else nothing."""
    from baxter_dressing.core.records import GarmentRecord
    from baxter_dressing.sim.occlusion import held_garment
    cases = [(('hat', 'held'), 'hat'), (('hat', 'falling'), None), (('hat', 'on_head'), None),
             (('backpack', 'right strap held, left strap waiting'), 'strap'),
             (('backpack', 'right strap threaded, left strap waiting'), 'strap'),
             (('backpack', 'right strap on_shoulder, left strap held'), 'strap'),
             (('backpack', 'right strap on_shoulder, left strap on_shoulder'), None),
             (('backpack', 'right strap loose, left strap waiting'), None),
             (('none', 'no garment'), None)]
    for (garment, state), expected in cases:
        assert held_garment(GarmentRecord(garment, state)) == expected, state
