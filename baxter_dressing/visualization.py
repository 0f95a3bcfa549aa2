# SPDX-License-Identifier: Apache-2.0
"""
RViz and Foxglove markers of the scene: the robot's arm, the person's body, the garment.

Capsules (start, end, radius), the shape the planner and the simulator use for both the
arm (robot_model.right_arm_capsules) and the person (core/occupancy.body_capsules), become
a cylinder and two spheres each, all in one frame (``base``). Plain message building, no
rclpy, so it is tested without ROS.
"""

import math

from geometry_msgs.msg import Point
import numpy as np
from visualization_msgs.msg import Marker, MarkerArray

ROBOT_COLOUR = (0.75, 0.1, 0.1, 1.0)     # Baxter's red
PERSON_COLOUR = (0.95, 0.75, 0.6, 0.6)   # translucent skin
GARMENT_COLOUR = (0.1, 0.3, 0.8, 0.9)


def _quaternion_from_z(direction):
    """Return (x, y, z, w) turning the z axis onto ``direction`` (a cylinder's axis)."""
    z = np.asarray(direction, dtype=float)
    z = z / np.linalg.norm(z)
    axis = np.cross((0.0, 0.0, 1.0), z)
    sine, cosine = float(np.linalg.norm(axis)), float(z[2])
    if sine < 1e-9:
        return (0.0, 0.0, 0.0, 1.0) if cosine > 0.0 else (1.0, 0.0, 0.0, 0.0)
    axis = axis / sine
    half = math.atan2(sine, cosine) / 2.0
    return (*(float(v) * math.sin(half) for v in axis), math.cos(half))


def _marker(header, namespace, identifier, kind, colour):
    marker = Marker(header=header, ns=namespace, id=identifier, type=kind, action=Marker.ADD)
    marker.color.r, marker.color.g, marker.color.b, marker.color.a = colour
    marker.pose.orientation.w = 1.0
    return marker


def capsule_markers(capsules, header, namespace, colour):
    """Return the markers (cylinder and end spheres) of [(start, end, radius)] capsules."""
    markers = []
    spheres = _marker(header, namespace, 0, Marker.SPHERE_LIST, colour)
    for index, (start, end, radius) in enumerate(capsules):
        start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
        length = float(np.linalg.norm(end - start))
        if length > 1e-6:
            cylinder = _marker(header, namespace, index + 1, Marker.CYLINDER, colour)
            middle = (start + end) / 2.0
            cylinder.pose.position.x, cylinder.pose.position.y, cylinder.pose.position.z = (
                float(v) for v in middle)
            (cylinder.pose.orientation.x, cylinder.pose.orientation.y,
             cylinder.pose.orientation.z, cylinder.pose.orientation.w) = _quaternion_from_z(
                end - start)
            cylinder.scale.x = cylinder.scale.y = 2.0 * radius
            cylinder.scale.z = length
            markers.append(cylinder)
        # A sphere list has one scale: the ends are drawn at the largest radius.
        diameter = max(spheres.scale.x, 2.0 * radius)
        spheres.scale.x = spheres.scale.y = spheres.scale.z = diameter
        spheres.points += [Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
                           for p in (start, end)]
    if spheres.points:
        markers.append(spheres)
    return markers


def scene_markers(header, arm_capsules, person_capsules=(), garment=None):
    """
    Return a MarkerArray of the scene in ``header.frame_id``.

    ``garment`` is None or (kind, [(x, y, z), ...], radius): the hat's centre or the
    backpack's strap loops, drawn as spheres.
    """
    markers = MarkerArray()
    markers.markers.append(Marker(header=header, action=Marker.DELETEALL))
    markers.markers += capsule_markers(arm_capsules, header, 'robot_arm', ROBOT_COLOUR)
    markers.markers += capsule_markers(person_capsules, header, 'person', PERSON_COLOUR)
    if garment is not None:
        kind, points, radius = garment
        loops = _marker(header, f'garment_{kind}', 0, Marker.SPHERE_LIST, GARMENT_COLOUR)
        loops.scale.x = loops.scale.y = loops.scale.z = 2.0 * radius
        loops.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in points]
        if loops.points:
            markers.markers.append(loops)
    return markers
