# SPDX-License-Identifier: Apache-2.0
"""
The simulated world of arm_sim: Baxter, the floor, the person's true body and a hat.

The arm is position-controlled and follows trajectories exactly, within its joint velocity
limits. The person is a set of kinematic capsules placed from their true skeleton. The
hat is a real rigid body (a crown of wall segments under a disk, with a brim): held by a
fixed constraint in the right gripper, and once released physics decides where it lands.
"""

import math

from baxter_dressing.core.occupancy import BODY_CAPSULES, body_capsules, HEAD_RADIUS
from baxter_dressing.robot_model import ARM_JOINTS, NEUTRAL_POSITIONS
from baxter_dressing.sim.hat_shape import HAT_HEIGHT, HAT_RADIUS
from baxter_dressing.sim.human_model import BASE_HEIGHT
import numpy as np
import pybullet

HAT_MASS = 0.08
HAT_WALL_SEGMENTS = 12
HOLDING_TORQUE = 500.0  # N m: the joints hold their commanded positions rigidly


def _capsule_frame(start, end):
    """Return (centre, orientation, length) of a capsule from start to end (z along it)."""
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    axis = end - start
    length = float(np.linalg.norm(axis))
    centre = (start + end) / 2.0
    if length < 1e-9:
        return centre, (0.0, 0.0, 0.0, 1.0), 0.0
    z = axis / length
    rotation_axis = np.cross([0.0, 0.0, 1.0], z)
    sine = float(np.linalg.norm(rotation_axis))
    angle = math.atan2(sine, float(z[2]))
    if sine < 1e-9:
        rotation_axis = np.array([1.0, 0.0, 0.0])
    else:
        rotation_axis = rotation_axis / sine
    half = angle / 2.0
    return centre, tuple(rotation_axis * math.sin(half)) + (math.cos(half),), length


class ArmWorld:
    """Baxter, the person and the hat in a DIRECT pybullet client."""

    def __init__(self, urdf_path, time_step=1.0 / 240.0, with_hat=True, arm='right'):
        """Build the world; the dressing arm starts at the SDK's neutral pose."""
        self.client = c = pybullet.connect(pybullet.DIRECT)
        self.time_step = time_step
        pybullet.setGravity(0.0, 0.0, -9.81, physicsClientId=c)
        pybullet.setTimeStep(time_step, physicsClientId=c)
        floor_shape = pybullet.createCollisionShape(pybullet.GEOM_BOX,
                                                    halfExtents=[5.0, 5.0, 0.05],
                                                    physicsClientId=c)
        self.floor = pybullet.createMultiBody(0.0, floor_shape,
                                              basePosition=[0.0, 0.0, -BASE_HEIGHT - 0.05],
                                              physicsClientId=c)
        self.robot = pybullet.loadURDF(str(urdf_path), useFixedBase=True, physicsClientId=c)
        joint_index = {pybullet.getJointInfo(self.robot, i, physicsClientId=c)[1].decode(): i
                       for i in range(pybullet.getNumJoints(self.robot, physicsClientId=c))}
        link_index = {pybullet.getJointInfo(self.robot, i, physicsClientId=c)[12].decode(): i
                      for i in range(pybullet.getNumJoints(self.robot, physicsClientId=c))}
        self.link_names = {index: name for name, index in link_index.items()}
        self.link_names[-1] = 'base'
        self.joint_names = [f'{arm}_{name}' for name in ARM_JOINTS]
        self.all_joint_names = [f'{side}_{name}' for side in ('left', 'right')
                                for name in ARM_JOINTS]
        self.joint_index = joint_index
        self.joints = [joint_index[name] for name in self.joint_names]
        info = [pybullet.getJointInfo(self.robot, i, physicsClientId=c) for i in self.joints]
        self.lower = np.array([item[8] for item in info])
        self.upper = np.array([item[9] for item in info])
        self.velocity_limits = np.array([item[11] for item in info])
        self.tip = link_index[f'{arm}_gripper']
        self.arm_links = {index for name, index in link_index.items()
                          if name.startswith(f'{arm}_')}
        self.hand_links = {link_index[f'{arm}_hand'], link_index[f'{arm}_gripper_base'],
                           self.tip}
        for side in ('left', 'right'):
            for name, value in zip(ARM_JOINTS, NEUTRAL_POSITIONS):
                pybullet.resetJointState(self.robot, joint_index[f'{side}_{name}'], value,
                                         physicsClientId=c)
        for side in ('left', 'right'):
            self._hold([joint_index[f'{side}_{name}'] for name in ARM_JOINTS], NEUTRAL_POSITIONS)
        self.positions = np.array(NEUTRAL_POSITIONS, dtype=float)
        self.person_bodies = []
        self.head_body = None
        self.hat = None
        self.hat_constraint = None
        self.hat_still_since = None
        self.hat_rested = False  # decided on or off the head: it takes a clear move to undo
        if with_hat:
            self._make_hat()
            self.attach_hat()

    def close(self):
        """Disconnect the client."""
        if self.client is not None:
            pybullet.disconnect(self.client)
            self.client = None

    # ------------------------------------------------------------------ the person

    def set_person(self, joints):
        """Place the person's capsules from their true (15, 3) joints in base."""
        c = self.client
        capsules = body_capsules(joints)
        if not self.person_bodies:
            for (start, end, radius), (a, b, _) in zip(capsules, BODY_CAPSULES):
                centre, orientation, length = _capsule_frame(start, end)
                if a == b == 'head':
                    shape = pybullet.createCollisionShape(pybullet.GEOM_SPHERE,
                                                          radius=HEAD_RADIUS, physicsClientId=c)
                else:
                    shape = pybullet.createCollisionShape(pybullet.GEOM_CAPSULE, radius=radius,
                                                          height=max(length, 1e-3),
                                                          physicsClientId=c)
                body = pybullet.createMultiBody(0.0, shape, basePosition=centre.tolist(),
                                                baseOrientation=orientation,
                                                physicsClientId=c)
                pybullet.changeVisualShape(body, -1, rgbaColor=[0.93, 0.76, 0.62, 1.0],
                                           physicsClientId=c)
                if a == b == 'head':
                    self.head_body = body
                self.person_bodies.append(body)
        for body, (start, end, _) in zip(self.person_bodies, capsules):
            centre, orientation, _ = _capsule_frame(start, end)
            pybullet.resetBasePositionAndOrientation(body, centre.tolist(), orientation,
                                                     physicsClientId=c)

    # ------------------------------------------------------------------ the hat

    def _make_hat(self):
        c = self.client
        shapes, positions, orientations, sizes = [], [], [], []
        wall = 2.0 * HAT_RADIUS * math.sin(math.pi / HAT_WALL_SEGMENTS)
        for k in range(HAT_WALL_SEGMENTS):
            angle = 2.0 * math.pi * k / HAT_WALL_SEGMENTS
            shapes.append(pybullet.GEOM_BOX)
            sizes.append([0.004, wall / 2.0 + 0.002, HAT_HEIGHT / 2.0])
            positions.append([HAT_RADIUS * math.cos(angle), HAT_RADIUS * math.sin(angle),
                              HAT_HEIGHT / 2.0])
            orientations.append(pybullet.getQuaternionFromEuler([0.0, 0.0, angle]))
        shapes.append(pybullet.GEOM_BOX)
        sizes.append([HAT_RADIUS, HAT_RADIUS, 0.004])
        positions.append([0.0, 0.0, HAT_HEIGHT])
        orientations.append([0.0, 0.0, 0.0, 1.0])
        shape = pybullet.createCollisionShapeArray(
            shapes, halfExtents=sizes, collisionFramePositions=positions,
            collisionFrameOrientations=orientations, physicsClientId=c)
        self.hat = pybullet.createMultiBody(HAT_MASS, shape, basePosition=[0.5, 0.0, 1.0],
                                            physicsClientId=c)
        pybullet.changeVisualShape(self.hat, -1, rgbaColor=[0.1, 0.3, 0.9, 1.0],
                                   physicsClientId=c)
        pybullet.changeDynamics(self.hat, -1, lateralFriction=0.8, linearDamping=0.2,
                                angularDamping=0.2, physicsClientId=c)
        for link in range(-1, pybullet.getNumJoints(self.robot, physicsClientId=c)):
            pybullet.setCollisionFilterPair(self.robot, self.hat, link, -1, 0,
                                            physicsClientId=c)

    def attach_hat(self, level_tip_orientation=(0.0, 0.7071068, 0.0, 0.7071068)):
        """
        Put the hat in the gripper, its rim centred on the tip.

        The hat hangs level when the tip has ``level_tip_orientation`` (the hat goal's:
        gripper pointing straight out).
        """
        c = self.client
        tip = pybullet.getLinkState(self.robot, self.tip, computeForwardKinematics=True,
                                    physicsClientId=c)
        _, level_inverse = pybullet.invertTransform([0, 0, 0], level_tip_orientation)
        _, hat_orientation = pybullet.multiplyTransforms([0, 0, 0], tip[5], [0, 0, 0],
                                                         level_inverse)
        pybullet.resetBasePositionAndOrientation(self.hat, list(tip[4]), hat_orientation,
                                                 physicsClientId=c)
        self.hat_constraint = pybullet.createConstraint(
            self.robot, self.tip, self.hat, -1, pybullet.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
            [0, 0, 0], childFrameOrientation=list(level_tip_orientation), physicsClientId=c)
        pybullet.changeConstraint(self.hat_constraint, maxForce=50.0, physicsClientId=c)

    def regrip_hat(self):
        """Take the hat, wherever it lies, back into the gripper, still (a new trial)."""
        if self.hat is None:
            return False
        self.release_hat()
        pybullet.resetBaseVelocity(self.hat, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0],
                                   physicsClientId=self.client)
        self.attach_hat()
        return True

    def release_hat(self):
        """Open the gripper: the hat is free."""
        if self.hat_constraint is not None:
            pybullet.removeConstraint(self.hat_constraint, physicsClientId=self.client)
            self.hat_constraint = None
            self.hat_still_since = None
            self.hat_rested = False
            return True
        return False

    def hat_state(self, now, still_for=0.5):
        """Return (state, position) of the hat; ``on_head`` once at rest on the head."""
        if self.hat is None:
            return 'off_head', (0.0, 0.0, 0.0)
        c = self.client
        position, _ = pybullet.getBasePositionAndOrientation(self.hat, physicsClientId=c)
        if self.hat_constraint is not None:
            return 'held', position
        speed = float(np.linalg.norm(pybullet.getBaseVelocity(self.hat,
                                                              physicsClientId=c)[0]))
        # A hat at rest jitters in the physics; once decided, only a clear move undoes it.
        if speed > (0.1 if self.hat_rested else 0.02):
            self.hat_still_since = None
            self.hat_rested = False
            return 'falling', position
        if self.hat_still_since is None:
            self.hat_still_since = now
        if now - self.hat_still_since < still_for:
            return 'falling', position
        touching_head = self.head_body is not None and bool(pybullet.getContactPoints(
            self.hat, self.head_body, physicsClientId=c))
        self.hat_rested = True
        return ('on_head' if touching_head else 'off_head'), position

    # ------------------------------------------------------------------ the arm

    def set_arm(self, positions):
        """Put the dressing arm at ``positions``, still, and hold it there against gravity."""
        self.positions = np.clip(np.asarray(positions, dtype=float), self.lower, self.upper)
        for joint, value in zip(self.joints, self.positions):
            pybullet.resetJointState(self.robot, joint, float(value), physicsClientId=self.client)
        self._hold(self.joints, self.positions)

    def arm_positions(self):
        """Return the dressing arm's joint positions as they are (as a joint state reads)."""
        return np.array([pybullet.getJointState(self.robot, joint, physicsClientId=self.client)[0]
                         for joint in self.joints])

    def hold_where_it_is(self):
        """
        Hold the dressing arm where it is and return those positions.

        A still arm is held by its motors against a person who pushes it (their hand swung
        into the wrist): it stands where it was pushed to, not where it was last put. A
        motion starts from there; put back where it was held first, it went through the
        person (population person_045: the wrist 47 mm in before the motion had begun).
        """
        self.set_arm(self.arm_positions())
        return self.positions.copy()

    def _hold(self, joints, positions):
        pybullet.setJointMotorControlArray(
            self.robot, list(joints), pybullet.POSITION_CONTROL,
            targetPositions=[float(v) for v in positions], forces=[HOLDING_TORQUE] * len(joints),
            physicsClientId=self.client)

    def step(self):
        """Advance physics by one time step."""
        pybullet.stepSimulation(physicsClientId=self.client)

    def all_joint_positions(self):
        """Return the positions of both arms' joints, in all_joint_names order."""
        return [pybullet.getJointState(self.robot, self.joint_index[name],
                                       physicsClientId=self.client)[0]
                for name in self.all_joint_names]

    def tip_pose(self):
        """Return ((x, y, z), (qx, qy, qz, qw)) of the gripper tip in base."""
        state = pybullet.getLinkState(self.robot, self.tip, computeForwardKinematics=True,
                                      physicsClientId=self.client)
        return state[4], state[5]

    def arm_body_distance(self, limit=1.5):
        """
        Return the smallest distance (m) between the dressing arm and the person, up to limit.

        The hand and gripper are left out: they carry the garment onto the person.
        """
        best = limit
        for body in self.person_bodies:
            for point in pybullet.getClosestPoints(self.robot, body, limit,
                                                   physicsClientId=self.client):
                if point[3] in self.arm_links and point[3] not in self.hand_links:
                    best = min(best, point[8])
        return best

    def body_contacts(self):
        """Return the dressing arm's links touching the person, the hand's excluded."""
        touching = set()
        for body in self.person_bodies:
            for point in pybullet.getClosestPoints(self.robot, body, 0.0,
                                                   physicsClientId=self.client):
                if point[3] in self.arm_links and point[3] not in self.hand_links:
                    touching.add(self.link_names[point[3]])
        return touching

    def snapshot(self, width=640, height=480):
        """Return an RGB image (height, width, 3) of the scene, seen from the robot's right."""
        view = pybullet.computeViewMatrix([0.7, -2.4, 0.9], [0.6, 0.0, 0.25], [0, 0, 1])
        projection = pybullet.computeProjectionMatrixFOV(55.0, width / height, 0.05, 8.0)
        _, _, rgba, _, _ = pybullet.getCameraImage(
            width, height, view, projection, renderer=pybullet.ER_TINY_RENDERER,
            physicsClientId=self.client)
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]
