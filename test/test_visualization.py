# SPDX-License-Identifier: Apache-2.0
"""Scene markers (baxter_dressing/visualization.py) without ROS."""

import math

from baxter_dressing.core.geometry import matrix_from_quaternion
from baxter_dressing.core.occupancy import body_capsules
from baxter_dressing.robot_model import NEUTRAL_POSITIONS, right_arm_capsules
from baxter_dressing.sim.human_model import local_skeleton, skeleton_in_base
from baxter_dressing.visualization import capsule_markers, scene_markers
import numpy as np
from std_msgs.msg import Header
from visualization_msgs.msg import Marker


def test_a_capsule_is_a_cylinder_along_its_axis_and_two_end_spheres():
    """The cylinder's z axis runs from start to end, its length and diameter match."""
    start, end = np.array([0.1, 0.2, 0.3]), np.array([0.4, -0.2, 0.9])
    markers = capsule_markers([(start, end, 0.05)], Header(frame_id='base'), 'test',
                              (1.0, 0.0, 0.0, 1.0))
    cylinder, spheres = markers
    assert cylinder.type == Marker.CYLINDER and spheres.type == Marker.SPHERE_LIST
    q = cylinder.pose.orientation
    axis = matrix_from_quaternion((q.x, q.y, q.z, q.w))[:, 2]
    assert np.allclose(axis, (end - start) / np.linalg.norm(end - start))
    assert math.isclose(cylinder.scale.z, np.linalg.norm(end - start))
    assert math.isclose(cylinder.scale.x, 0.1)
    position = cylinder.pose.position
    assert np.allclose((position.x, position.y, position.z), (start + end) / 2.0)
    assert [(p.x, p.y, p.z) for p in spheres.points] == [tuple(start), tuple(end)]


def test_axes_straight_up_and_down_are_handled():
    """A vertical capsule either way gives a unit quaternion along +-z."""
    for end in ((0.0, 0.0, 1.0), (0.0, 0.0, -1.0)):
        cylinder = capsule_markers([((0.0, 0.0, 0.0), end, 0.02)], Header(), 'v',
                                   (1.0, 1.0, 1.0, 1.0))[0]
        q = cylinder.pose.orientation
        assert math.isclose(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2, 1.0)
        assert np.allclose(matrix_from_quaternion((q.x, q.y, q.z, q.w))[:, 2], end)


def test_the_scene_has_the_arm_the_person_and_the_garment_in_base():
    """Namespaces robot_arm, person and garment_hat; the first marker clears old ones."""
    person = skeleton_in_base(local_skeleton(1.62), (0.9, 0.0), math.pi)
    header = Header(frame_id='base')
    scene = scene_markers(header, right_arm_capsules(NEUTRAL_POSITIONS),
                          body_capsules(person), ('hat', [(0.9, 0.0, 1.0)], 0.1))
    assert scene.markers[0].action == Marker.DELETEALL
    namespaces = {marker.ns for marker in scene.markers[1:]}
    assert namespaces == {'robot_arm', 'person', 'garment_hat'}
    assert all(marker.header.frame_id == 'base' for marker in scene.markers)
    arm = [m for m in scene.markers if m.ns == 'robot_arm' and m.type == Marker.CYLINDER]
    assert len(arm) == len(right_arm_capsules(NEUTRAL_POSITIONS))
    identifiers = [(m.ns, m.id) for m in scene.markers[1:]]
    assert len(identifiers) == len(set(identifiers))
