# SPDX-License-Identifier: Apache-2.0
"""
Writes the project's Baxter URDF from the published kinematics.

Joint origins, axes, limits, velocities, efforts and masses are those of the public
baxter_description URDF (release 1.2.0) as listed in the project's facts; the collision
model is our own: every arm link is a capsule (a cylinder with a sphere at each end)
from its joint to the next one, slightly fatter than the real link, and the torso,
pedestal and head are boxes and spheres. ``python3 -m baxter_dressing.sim.baxter_urdf``
rewrites ``urdf/baxter.urdf``; a test checks the committed file is up to date.

The head's pan joint is not modelled (the head is fixed facing forward).
"""

import math
import pathlib
import sys

from baxter_dressing.robot_model import (  # noqa: F401 (re-exported for the writer's users)
    ADJACENT_HOPS, ARM_CHAIN, ARM_JOINTS, CAPSULE_RADIUS, FINGERS_SIZE, GRIPPER_TIP_OFFSET,
    HAND_LENGTH, HAND_MASS, HAND_OFFSET, HAND_RADIUS, HEAD_MASS, HEAD_RADIUS, HEAD_SPHERES,
    LINKS_INSIDE_TORSO, MOUNT_XYZ, MOUNT_YAW, NEUTRAL_POSITIONS, PEDESTAL_BOX, PEDESTAL_MASS,
    SCREEN_SIZE, SCREEN_XYZ, TORSO_BOX, TORSO_MASS)
import numpy as np


def _fmt(values):
    return ' '.join(f'{v:.6g}' for v in values)


def _segment_rpy(vector):
    """Return the rpy that turns a cylinder's z axis onto ``vector``."""
    x, y, z = vector
    length = math.sqrt(x * x + y * y + z * z)
    pitch = math.acos(max(-1.0, min(1.0, z / length)))
    yaw = math.atan2(y, x) if abs(pitch) > 1e-9 else 0.0
    return (0.0, pitch, yaw)


def _box(bounds):
    size = tuple(high - low for low, high in bounds)
    centre = tuple((high + low) / 2.0 for low, high in bounds)
    return size, centre


def _box_inertia(mass, size):
    x, y, z = size
    return (mass * (y * y + z * z) / 12.0, mass * (x * x + z * z) / 12.0,
            mass * (x * x + y * y) / 12.0)


def _inertial(mass, xyz, rpy, diagonal):
    ixx, iyy, izz = diagonal
    return (f'    <inertial>\n      <origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/>\n'
            f'      <mass value="{mass:.6g}"/>\n'
            f'      <inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" '
            f'izz="{izz:.6g}"/>\n    </inertial>\n')


def _shape(tag, xyz, rpy, geometry, material=None):
    text = f'    <{tag}>\n      <origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/>\n'
    text += f'      <geometry>{geometry}</geometry>\n'
    if material:
        text += f'      <material name="{material}"/>\n'
    return text + f'    </{tag}>\n'


def _shapes(xyz, rpy, geometry, material):
    return (_shape('visual', xyz, rpy, geometry, material)
            + _shape('collision', xyz, rpy, geometry))


def _capsule_link(name, end, radius, mass, material, inset=0.0):
    """
    Return a link whose collision is a capsule from its origin towards ``end``.

    The capsule's segment stops ``inset`` short of ``end``, so its round cap stands out
    ``radius - inset`` past it.
    """
    end = np.asarray(end, dtype=float)
    length = float(np.linalg.norm(end))
    segment_end = end * (length - inset) / length
    segment = length - inset
    middle = tuple(segment_end / 2.0)
    rpy = _segment_rpy(end)
    body = _shapes(middle, rpy, f'<cylinder radius="{radius}" length="{segment:.6g}"/>',
                   material)
    body += _shapes((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), f'<sphere radius="{radius}"/>', material)
    body += _shapes(tuple(segment_end), (0.0, 0.0, 0.0), f'<sphere radius="{radius}"/>',
                    material)
    inertia = (mass * (3 * radius ** 2 + length ** 2) / 12.0,) * 2 + (mass * radius ** 2 / 2,)
    return (f'  <link name="{name}">\n' + _inertial(mass, tuple(end / 2.0), rpy, inertia)
            + body + '  </link>\n')


def _joint(name, kind, parent, child, xyz, rpy, limits=None):
    text = (f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n'
            f'    <child link="{child}"/>\n'
            f'    <origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/>\n')
    if limits is not None:
        lower, upper, velocity, effort = limits
        text += ('    <axis xyz="0 0 1"/>\n'
                 f'    <limit lower="{lower:.12g}" upper="{upper:.12g}" '
                 f'effort="{effort:.6g}" velocity="{velocity:.6g}"/>\n'
                 '    <dynamics damping="0.7" friction="0.0"/>\n')
    return text + '  </joint>\n'


def _empty_link(name, mass=0.001):
    return (f'  <link name="{name}">\n'
            + _inertial(mass, (0, 0, 0), (0, 0, 0), (1e-6, 1e-6, 1e-6)) + '  </link>\n')


def _arm(side):
    sign = -1.0 if side == 'right' else 1.0
    text = _joint(f'{side}_torso_arm_mount', 'fixed', 'torso', f'{side}_arm_mount',
                  (MOUNT_XYZ[0], sign * MOUNT_XYZ[1], MOUNT_XYZ[2]),
                  (0.0, 0.0, sign * MOUNT_YAW))
    text += _empty_link(f'{side}_arm_mount')
    parent = f'{side}_arm_mount'
    ends = [entry[2] for entry in ARM_CHAIN[1:]] + [HAND_OFFSET]
    for (joint, child, xyz, rpy, lower, upper, velocity, effort, mass), end in zip(
            ARM_CHAIN, ends):
        text += _joint(f'{side}_{joint}', 'revolute', parent, f'{side}_{child}', xyz, rpy,
                       (lower, upper, velocity, effort))
        # The wrist's cap ends at the hand's mounting plate: a cap centred on the plate would
        # stand 6 cm out past it, around the hand, where the real wrist has nothing.
        radius = CAPSULE_RADIUS[child]
        text += _capsule_link(f'{side}_{child}', end, radius, mass, 'red',
                              inset=radius if child == 'wrist' else 0.0)
        parent = f'{side}_{child}'
    text += _joint(f'{side}_hand', 'fixed', f'{side}_wrist', f'{side}_hand', HAND_OFFSET,
                   (0, 0, 0))
    hand_geometry = f'<cylinder radius="{HAND_RADIUS:g}" length="{HAND_LENGTH:g}"/>'
    hand_centre = (0, 0, HAND_LENGTH / 2.0)
    text += (f'  <link name="{side}_hand">\n'
             + _inertial(HAND_MASS, hand_centre, (0, 0, 0), (2e-4, 2e-4, 2e-4))
             + _shapes(hand_centre, (0, 0, 0), hand_geometry, 'grey') + '  </link>\n')
    text += _joint(f'{side}_gripper_base', 'fixed', f'{side}_hand', f'{side}_gripper_base',
                   (0, 0, HAND_LENGTH), (0, 0, 0))
    fingers = f'<box size="{_fmt(FINGERS_SIZE)}"/>'
    fingers_centre = (0, 0, FINGERS_SIZE[2] / 2.0)
    text += (f'  <link name="{side}_gripper_base">\n'
             + _inertial(0.3, fingers_centre, (0, 0, 0), (3e-4, 3e-4, 3e-4))
             + _shapes(fingers_centre, (0, 0, 0), fingers, 'grey') + '  </link>\n')
    text += _joint(f'{side}_gripper', 'fixed', f'{side}_hand', f'{side}_gripper',
                   (0, 0, GRIPPER_TIP_OFFSET), (0, 0, 0))
    text += _empty_link(f'{side}_gripper')
    return text


def urdf_text():
    """Return the whole URDF as text."""
    torso_size, torso_centre = _box(TORSO_BOX)
    pedestal_size, pedestal_centre = _box(PEDESTAL_BOX)
    text = ('<?xml version="1.0"?>\n'
            '<!-- Generated by baxter_dressing.sim.baxter_urdf; do not edit by hand. -->\n'
            '<robot name="baxter">\n'
            '  <material name="red"><color rgba="0.6 0.05 0.05 1"/></material>\n'
            '  <material name="grey"><color rgba="0.3 0.3 0.3 1"/></material>\n'
            '  <material name="black"><color rgba="0.05 0.05 0.05 1"/></material>\n'
            '  <material name="screen"><color rgba="0.2 0.4 0.8 1"/></material>\n')
    text += _empty_link('base')
    text += _joint('base_torso', 'fixed', 'base', 'torso', (0, 0, 0), (0, 0, 0))
    text += (
        '  <link name="torso">\n'
        + _inertial(TORSO_MASS, torso_centre, (0, 0, 0), _box_inertia(TORSO_MASS, torso_size))
        + _shapes(torso_centre, (0, 0, 0), f'<box size="{_fmt(torso_size)}"/>', 'black')
        + '  </link>\n')
    text += _joint('torso_pedestal', 'fixed', 'torso', 'pedestal', (0, 0, 0), (0, 0, 0))
    text += (
        '  <link name="pedestal">\n'
        + _inertial(PEDESTAL_MASS, pedestal_centre, (0, 0, 0),
                    _box_inertia(PEDESTAL_MASS, pedestal_size))
        + _shapes(pedestal_centre, (0, 0, 0), f'<box size="{_fmt(pedestal_size)}"/>', 'grey')
        + '  </link>\n')
    text += _joint('torso_head', 'fixed', 'torso', 'head', (0, 0, 0), (0, 0, 0))
    head = '  <link name="head">\n' + _inertial(
        HEAD_MASS, (0.04, 0.0, 0.75), (0, 0, 0), (0.4 * HEAD_MASS * HEAD_RADIUS ** 2,) * 3)
    for centre in HEAD_SPHERES:
        head += _shapes(centre, (0, 0, 0), f'<sphere radius="{HEAD_RADIUS}"/>', 'black')
    text += head + '  </link>\n'
    text += _joint('head_screen', 'fixed', 'head', 'screen', SCREEN_XYZ, (0, 0, 0))
    text += ('  <link name="screen">\n'
             + _inertial(0.1, (0, 0, 0), (0, 0, 0), (1e-4, 1e-4, 1e-4))
             + _shape('visual', (0, 0, 0), (0, 0, 0), f'<box size="{_fmt(SCREEN_SIZE)}"/>',
                      'screen')
             + '  </link>\n')
    text += _arm('right') + _arm('left')
    return text + '</robot>\n'


def default_path():
    """Return the URDF's path in a source checkout: urdf/baxter.urdf beside the package."""
    return pathlib.Path(__file__).resolve().parents[2] / 'urdf' / 'baxter.urdf'


def main(argv=None):
    """Write the URDF to the path given, or to urdf/baxter.urdf of the checkout."""
    argv = sys.argv[1:] if argv is None else argv
    path = pathlib.Path(argv[0]) if argv else default_path()
    path.write_text(urdf_text(), encoding='utf-8')
    print(f'wrote {path}')


if __name__ == '__main__':
    main()
