# SPDX-License-Identifier: Apache-2.0
"""Fusing cylinder-and-spheres links into capsules keeps the robot's shape."""

import pathlib
import xml.etree.ElementTree as ElementTree

from baxter_dressing.planning.capsules import fuse_capsules
from baxter_dressing.resources import urdf_path
import numpy as np
import pybullet

LINK = """<robot name="r">
  <link name="capsule">
    <collision><origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.2"/></geometry></collision>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry></collision>
    <collision><origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry></collision>
  </link>
  <link name="one_cap">
    <collision><origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.2"/></geometry></collision>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry></collision>
    <visual><geometry><mesh filename="meshes/one_cap.stl"/></geometry></visual>
  </link>
</robot>"""


def test_only_cylinders_with_both_caps_are_fused():
    """A cylinder with a sphere at each end becomes one capsule; one cap is left alone."""
    text, count = fuse_capsules(LINK, '/robot')
    assert count == 1
    root = ElementTree.fromstring(text)
    capsule, one_cap = root.findall('link')
    (shape,) = capsule.findall('collision')
    assert shape.find('geometry/capsule').attrib == {'radius': '0.05', 'length': '0.2'}
    assert shape.find('origin').get('xyz') == '0 0 0.1'
    assert len(one_cap.findall('collision')) == 2
    assert one_cap.find('visual/geometry/mesh').get('filename') == str(
        pathlib.Path('/robot') / 'meshes/one_cap.stl')


def test_the_fused_robot_has_the_same_shape(tmp_path):
    """
    Distances from both robots to probe points agree within pybullet's margins.

    pybullet pads a cylinder by a collision margin of about 1 mm that a capsule has not.
    """
    original = urdf_path()
    text, count = fuse_capsules(original.read_text(encoding='utf-8'))
    assert count == 14  # seven capsule links an arm
    fused = tmp_path / 'fused.urdf'
    fused.write_text(text, encoding='utf-8')
    distances = []
    for path in (original, fused):
        client = pybullet.connect(pybullet.DIRECT)
        try:
            robot = pybullet.loadURDF(str(path), useFixedBase=True, physicsClientId=client)
            probe_shape = pybullet.createCollisionShape(pybullet.GEOM_SPHERE, radius=0.01,
                                                        physicsClientId=client)
            probe = pybullet.createMultiBody(0.0, probe_shape, physicsClientId=client)
            points = np.random.default_rng(1).uniform((-0.2, -1.2, -0.3), (1.2, 1.2, 0.9),
                                                      size=(300, 3))
            measured = []
            for point in points:
                pybullet.resetBasePositionAndOrientation(probe, point.tolist(), (0, 0, 0, 1),
                                                         physicsClientId=client)
                closest = pybullet.getClosestPoints(robot, probe, 0.5, physicsClientId=client)
                measured.append(min([0.5] + [p[8] for p in closest]))
            distances.append(np.array(measured))
        finally:
            pybullet.disconnect(client)
    assert np.sum(distances[0] < 0.5) > 50  # the probes do come near the robot
    assert np.max(np.abs(distances[0] - distances[1])) < 1.5e-3
    assert np.median(np.abs(distances[0] - distances[1])) < 1e-6
