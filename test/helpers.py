# SPDX-License-Identifier: Apache-2.0
"""Shared builders for the ROS-free tests."""

import math

from baxter_dressing.core.body import arm_points, body_parts_from_skeleton
from baxter_dressing.core.occupancy import occupancy_voxels
from baxter_dressing.sim.collision_pairs import self_collision_pairs
from baxter_dressing.sim.human_model import local_skeleton, skeleton_in_base
import numpy as np
import pybullet


def person_points(x=0.9, y=0.0, heading_angle=math.pi, height=1.62, posture='standing'):
    """Body parts, hands and shoulders (for goals at them) in base, as person_parts places."""
    joints = skeleton_in_base(local_skeleton(height, posture), (x, y), heading_angle)
    return {**body_parts_from_skeleton(joints), **arm_points(joints)}


def person_parts(x=0.9, y=0.0, heading_angle=math.pi, height=1.62, posture='standing'):
    """Body parts in base of a person whose hips are at (x, y), facing the robot."""
    return body_parts_from_skeleton(
        skeleton_in_base(local_skeleton(height, posture), (x, y), heading_angle))


# Population person_045 (1.68 m) just after putting the right hand through the strap with an
# overshoot: the forearm lies where Baxter's wrist is when it holds the strap at the hand
# (HELD_AT_THE_HAND, the right arm's s0-w2): the still arm is pushed out of the way.
PUSHING_PERSON = (
    (1.069, -0.121, 0.643), (1.069, -0.121, 0.491), (1.069, -0.121, 0.226),
    (1.03, -0.336, 0.446), (1.03, -0.336, 0.133), (1.03, -0.336, -0.203),
    (1.108, 0.093, 0.446), (0.944, 0.093, 0.179), (0.737, 0.093, -0.086),
    (1.042, -0.279, -0.039), (1.042, -0.279, -0.451), (1.042, -0.279, -0.864),
    (1.1, 0.037, -0.039), (1.1, 0.037, -0.451), (1.1, 0.037, -0.864))
HELD_AT_THE_HAND = (1.538, -0.269, -0.48, 1.006, -0.197, 0.256, 0.939)


# ---------------------------------------------------------------- collision backends

def facing_joints(x, y=0.0, height=1.62, posture='standing'):
    """Joints of a person whose hips are at (x, y), facing the robot."""
    return skeleton_in_base(local_skeleton(height, posture), (x, y), math.pi)


def set_scene_person(scene, joints):
    """Give a planning scene (every checker) the person's voxels and head; return the head."""
    head = body_parts_from_skeleton(joints)['head'].position
    scene.set_person_voxels(occupancy_voxels(joints, 0.04), 0.04, head=head)
    return np.asarray(head)


def pybullet_gap(scene, state):
    """Return pybullet's smallest distance (m) to breaking a rule of valid(), up to 0.1 m."""
    scene.set_arm(state)
    client = scene.client
    gap = 0.1
    for a, b in self_collision_pairs(scene.robot, client):
        if a in scene.arm_links or b in scene.arm_links:
            for point in pybullet.getClosestPoints(scene.robot, scene.robot, 0.1, a, b,
                                                   physicsClientId=client):
                gap = min(gap, point[8])
    near = scene._near_endpoint()
    for body in (scene.exact_bodies if near else scene.grown_bodies):
        for point in pybullet.getClosestPoints(scene.robot, body, 0.1, physicsClientId=client):
            if point[3] in scene.arm_links and not (near and point[3] in scene.gripper_links):
                gap = min(gap, point[8])
    return gap


def compare_with_pybullet(scene, x, near_goal, count=1500):
    """
    Return (pybullet passes, the batched backend's stricter states) on random states.

    The person stands at x; near_goal puts the goal 10 cm above their head. Asserts that
    the backend passes no state pybullet rejects and that both kinds of state are there.
    """
    head = set_scene_person(scene, facing_joints(x))
    scene.set_endpoints(None, head + (0.0, 0.0, 0.1) if near_goal else None)
    states = np.random.default_rng(int(x * 10) + near_goal).uniform(
        scene.lower, scene.upper, size=(count, 7))
    reference = np.array([scene.valid_reference(state) for state in states])
    fast = scene.valid_batch(states)
    assert not np.any(fast & ~reference)
    assert 200 < reference.sum() < 1400
    return int(reference.sum()), states[~fast & reference]
