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
