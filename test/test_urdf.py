# SPDX-License-Identifier: Apache-2.0
"""The Baxter URDF: kinematics against the published frames, limits, collision model."""

import itertools
import pathlib

from baxter_dressing.sim.baxter_urdf import ARM_JOINTS, NEUTRAL_POSITIONS, urdf_text
from baxter_dressing.sim.collision_pairs import link_names, self_collision_pairs
import numpy as np
import pybullet
import pytest
import yourdfpy

URDF = pathlib.Path(__file__).resolve().parents[1] / 'urdf' / 'baxter.urdf'
# Frame origins in base with all seven joints at zero (facts: baxter_description 1.2.0).
ZERO_POSE_FRAMES = {
    'right_upper_shoulder': (0.064, -0.259, 0.130),
    'right_lower_shoulder': (0.113, -0.308, 0.400),
    'right_lower_elbow': (0.371, -0.566, 0.331),
    'right_lower_forearm': (0.635, -0.830, 0.321),
    'right_hand': (0.797, -0.992, 0.321),
}
LIMITS = {
    's0': (-1.70167993878, 1.70167993878), 's1': (-2.147, 1.047),
    'e0': (-3.05417993878, 3.05417993878), 'e1': (-0.05, 2.618), 'w0': (-3.059, 3.059),
    'w1': (-1.5707, 2.094), 'w2': (-3.059, 3.059),
}
VELOCITY = {'s0': 1.5, 's1': 1.5, 'e0': 1.5, 'e1': 1.5, 'w0': 4.0, 'w1': 4.0, 'w2': 4.0}


@pytest.fixture(scope='module')
def robot():
    """Load the URDF with yourdfpy."""
    return yourdfpy.URDF.load(str(URDF))


def test_committed_urdf_is_generated():
    """urdf/baxter.urdf is what the generator writes (run it after changing the model)."""
    assert URDF.read_text(encoding='utf-8') == urdf_text()


def test_joint_names_and_limits(robot):
    """Both arms have the seven Baxter joints with the real limits and velocities."""
    assert robot.actuated_joint_names == [f'{side}_{j}' for side in ('right', 'left')
                                          for j in ARM_JOINTS]
    for side, name in itertools.product(('right', 'left'), ARM_JOINTS):
        joint = robot.joint_map[f'{side}_{name}']
        assert joint.type == 'revolute' and np.allclose(joint.axis, (0, 0, 1))
        assert joint.limit.lower == pytest.approx(LIMITS[name][0], abs=1e-4)
        assert joint.limit.upper == pytest.approx(LIMITS[name][1], abs=1e-4)
        assert joint.limit.velocity == VELOCITY[name]


def test_zero_pose_frames_within_a_millimetre(robot):
    """Forward kinematics matches the published frame positions to 1 mm; left mirrors right."""
    robot.update_cfg(dict.fromkeys(robot.actuated_joint_names, 0.0))
    for link, expected in ZERO_POSE_FRAMES.items():
        position = robot.get_transform(link, 'base')[:3, 3]
        assert np.abs(position - expected).max() < 1e-3, link
        mirrored = robot.get_transform(link.replace('right', 'left'), 'base')[:3, 3]
        assert np.abs(mirrored - np.array(expected) * (1, -1, 1)).max() < 1e-3
    tip = robot.get_transform('right_gripper', 'right_hand')[:3, 3]
    assert np.allclose(tip, (0, 0, 0.120))


def test_masses(robot):
    """Link masses are Baxter's."""
    assert robot.link_map['right_upper_shoulder'].inertial.mass == pytest.approx(5.70044)
    assert robot.link_map['torso'].inertial.mass == pytest.approx(35.336)
    assert robot.link_map['right_wrist'].inertial.mass == pytest.approx(0.35093)


@pytest.fixture()
def bullet():
    """Connect a DIRECT pybullet client with the robot loaded; disconnect afterwards."""
    client = pybullet.connect(pybullet.DIRECT)
    body = pybullet.loadURDF(str(URDF), useFixedBase=True, physicsClientId=client)
    yield client, body
    pybullet.disconnect(client)


def _set_arms(client, body, positions):
    names = {pybullet.getJointInfo(body, i, physicsClientId=client)[1].decode(): i
             for i in range(pybullet.getNumJoints(body, physicsClientId=client))}
    for side in ('right', 'left'):
        for joint, value in zip(ARM_JOINTS, positions):
            pybullet.resetJointState(body, names[f'{side}_{joint}'], value,
                                     physicsClientId=client)


def _colliding(client, body):
    return [(a, b) for a, b in self_collision_pairs(body, client)
            if pybullet.getClosestPoints(body, body, 0.0, a, b, physicsClientId=client)]


def test_pybullet_loads_it_with_the_same_kinematics(bullet):
    """Check pybullet agrees with yourdfpy on the gripper tip at the neutral pose."""
    client, body = bullet
    _set_arms(client, body, NEUTRAL_POSITIONS)
    names = {v: k for k, v in link_names(body, client).items()}
    tip = pybullet.getLinkState(body, names['right_gripper'], computeForwardKinematics=True,
                                physicsClientId=client)[4]
    robot = yourdfpy.URDF.load(str(URDF))
    robot.update_cfg({f'{side}_{j}': v for side in ('right', 'left')
                      for j, v in zip(ARM_JOINTS, NEUTRAL_POSITIONS)})
    assert np.allclose(tip, robot.get_transform('right_gripper', 'base')[:3, 3], atol=1e-6)


def test_neutral_pose_is_free_of_self_collision(bullet):
    """At the SDK's neutral pose no checked link pair touches."""
    client, body = bullet
    _set_arms(client, body, NEUTRAL_POSITIONS)
    assert _colliding(client, body) == []


def test_self_collision_is_detected(bullet):
    """Folding the forearm into the torso is caught by the checked pairs."""
    client, body = bullet
    _set_arms(client, body, (0.0, 0.6, 0.0, 2.6, 0.0, 2.0, 0.0))
    names = link_names(body, client)
    hits = {frozenset((names[a], names[b])) for a, b in _colliding(client, body)}
    assert any('torso' in pair or 'pedestal' in pair for pair in hits)


def test_collision_model_covers_the_links(robot):
    """Every moving arm link has collision geometry, at least 6 cm in radius."""
    for side, link in itertools.product(('right', 'left'), (
            'upper_shoulder', 'lower_shoulder', 'upper_elbow', 'lower_elbow', 'upper_forearm',
            'lower_forearm', 'wrist')):
        shapes = robot.link_map[f'{side}_{link}'].collisions
        radii = [shape.geometry.cylinder.radius for shape in shapes if shape.geometry.cylinder]
        assert radii and min(radii) >= 0.06


def test_numpy_tip_kinematics_match_pybullet():
    """robot_model.tip_position agrees with pybullet on the URDF to 0.1 mm everywhere."""
    from baxter_dressing.planning.scene import PlanningScene
    from baxter_dressing.resources import urdf_path
    from baxter_dressing.robot_model import LOWER_LIMITS, tip_position, UPPER_LIMITS
    rng = np.random.default_rng(0)
    scene = PlanningScene(urdf_path())
    try:
        for _ in range(200):
            q = rng.uniform(LOWER_LIMITS, UPPER_LIMITS)
            expected = np.asarray(scene.tip_pose(q).position)
            assert np.linalg.norm(tip_position(q) - expected) < 1e-4
    finally:
        scene.close()
