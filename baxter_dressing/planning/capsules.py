# SPDX-License-Identifier: Apache-2.0
"""
Fuse a URDF's cylinder-and-two-spheres collision shapes into pybullet capsules.

Plain URDF has no capsule, so a capsule link is written as a cylinder with a sphere of the
same radius at each end (as urdf/baxter.urdf does). pybullet reads a ``<capsule>`` element
of its own, and checks a capsule against a capsule in closed form where a cylinder needs an
iterative (GJK/EPA) test: the same shape, checked three to four times faster. The planner
loads the fused text; the URDF on disk stays standard for RViz and robot_state_publisher.
"""

import math
import pathlib
import xml.etree.ElementTree as ElementTree

import numpy as np

TOLERANCE = 1e-6  # m: how close a sphere's centre must be to a cylinder's end


def _floats(text, default):
    return [float(v) for v in text.split()] if text else list(default)


def _axis(rpy):
    """Return the z axis of the URDF (fixed-axis roll, pitch, yaw) rotation."""
    roll, pitch, yaw = rpy
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr])


def _shape(collision):
    """Return (kind, origin xyz, rpy, geometry attributes) of a <collision> element."""
    origin = collision.find('origin')
    xyz = _floats(origin.get('xyz') if origin is not None else None, (0.0, 0.0, 0.0))
    rpy = _floats(origin.get('rpy') if origin is not None else None, (0.0, 0.0, 0.0))
    geometry = collision.find('geometry')
    shape = geometry[0] if geometry is not None and len(geometry) else None
    if shape is None:
        return None, xyz, rpy, {}
    return shape.tag, np.array(xyz), rpy, shape.attrib


def fuse_link(link):
    """Replace each cylinder-and-end-spheres group of ``link`` by a capsule; return how many."""
    collisions = link.findall('collision')
    shapes = {id(element): _shape(element) for element in collisions}
    used = set()
    fused = 0
    for cylinder in collisions:
        kind, centre, rpy, attributes = shapes[id(cylinder)]
        if kind != 'cylinder' or id(cylinder) in used:
            continue
        radius, length = float(attributes['radius']), float(attributes['length'])
        half = _axis(rpy) * length / 2.0
        caps = []
        for end in (centre + half, centre - half):
            for sphere in collisions:
                sphere_kind, position, _, sphere_attributes = shapes[id(sphere)]
                if (sphere_kind == 'sphere' and id(sphere) not in used and sphere not in caps
                        and abs(float(sphere_attributes['radius']) - radius) < TOLERANCE
                        and np.linalg.norm(position - end) < TOLERANCE):
                    caps.append(sphere)
                    break
        if len(caps) != 2:
            continue
        for element in [cylinder] + caps:
            used.add(id(element))
            link.remove(element)
        capsule = ElementTree.SubElement(link, 'collision')
        origin = cylinder.find('origin')
        if origin is not None:
            capsule.append(origin)
        geometry = ElementTree.SubElement(capsule, 'geometry')
        ElementTree.SubElement(geometry, 'capsule', radius=f'{radius:.9g}',
                               length=f'{length:.9g}')
        fused += 1
    return fused


def fuse_capsules(urdf_text, directory=None):
    """
    Return (text, count): the URDF with its capsules fused, and how many were.

    With ``directory`` (the original file's folder), relative mesh file names are made
    absolute, so the text still loads from another folder.
    """
    root = ElementTree.fromstring(urdf_text)
    count = sum(fuse_link(link) for link in root.iter('link'))
    if directory is not None:
        for mesh in root.iter('mesh'):
            name = mesh.get('filename', '')
            if name and '://' not in name and not pathlib.PurePath(name).is_absolute():
                mesh.set('filename', str(pathlib.Path(directory) / name))
    return ElementTree.tostring(root, encoding='unicode'), count
