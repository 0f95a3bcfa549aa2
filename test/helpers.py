# SPDX-License-Identifier: Apache-2.0
"""Shared builders for the ROS-free tests."""

import math

from baxter_dressing.core.body import arm_points, body_parts_from_skeleton
from baxter_dressing.sim.human_model import local_skeleton, skeleton_in_base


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
