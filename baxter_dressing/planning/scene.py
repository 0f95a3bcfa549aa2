# SPDX-License-Identifier: Apache-2.0
"""
The planner's world: Baxter and the person in a pybullet DIRECT client of its own.

State validity is a pybullet collision check of the right arm against itself, the torso,
pedestal, head and left arm (the link pairs of collision_pairs), and against the person's
occupancy. The robot is loaded with its capsules fused (see capsules.py). The person is
kept as two sets of compound bodies of capsules around voxel columns: one exact, one
grown by the clearance margin. Far from the goal the arm must clear the grown body; within
``approach_radius`` of the goal (or of where the motion starts) only the exact body counts:
the gripper and hand may touch it (they carry the garment onto the person). The head is a
sphere at vision's head position rather than voxels (see set_person_voxels), and near the
goal the links behind the hand still keep ``head_clearance`` from it.

With ``collision_backend='numpy'`` the same rules are checked by batch_collision.py, in
closed form and for many states at once (``valid_batch``, ``first_invalid``), and with
``'spheres'`` by sphere_collision.py, on spheres and distance grids (compiled with numba,
and IK with them: compiled_ik.py); pybullet stays loaded as the reference
(``valid_reference``), for the other backends' IK and for re-checking paths.
"""

import collections
import math
import pathlib
import tempfile

from baxter_dressing.core.body import JOINT_INDEX
from baxter_dressing.core.geometry import normalize, quaternion_multiply
from baxter_dressing.core.occupancy import HEAD_RADIUS, occupancy_voxels
from baxter_dressing.core.poses import Pose
from baxter_dressing.planning.batch_collision import (  # noqa: F401 (merge_columns re-exported)
    BatchCollision, merge_columns, person_columns)
from baxter_dressing.planning.capsules import fuse_capsules
from baxter_dressing.planning.line_of_sight import occluded_fraction
from baxter_dressing.planning.sphere_collision import SphereCollision
from baxter_dressing.robot_model import ARM_JOINTS, NEUTRAL_POSITIONS, tip_can_reach
from baxter_dressing.sim.collision_pairs import link_names, self_collision_pairs
import numpy as np
import pybullet

GRIPPER_LINKS = ('hand', 'gripper_base')
COMPOUND_LIMIT = 16  # pybullet's most shapes in one compound collision shape
ARM_GROUP, STATIC_GROUP, PERSON_GROUP = 1, 2, 4
REMEMBERED_SOLUTIONS = 64  # recent IK solutions kept as seeds for the next goals
REMEMBERED_SEEDS = 3  # of them tried first, the nearest to the new goal
IK_ROUND = 8  # attempts solved in one call of the compiled IK
COLLISION_BACKENDS = ('numpy', 'pybullet', 'spheres')
ESCAPE_SLACK = 0.001  # m: leaving a contact, a state may be this much deeper (contact noise)
# m: the deepest the arm may be in the robot's own body at a start that is still left
# (set_escape). A compliant arm pushed by the person, or capsules fused a little wider than
# the links, reads a few centimetres; deeper, the joint states are wrong, not the arm.
ESCAPE_ROBOT_DEPTH = 0.05
# m: a path's state that the compiled spheres clear by this much on every rule is not
# re-checked by pybullet (valid_reference_path). It is over twice MARGIN, which covers the
# two kinematics' disagreement (30 um) and float32 round-off already, and within the 1 cm
# the spheres' grids measure beyond their thresholds.
RECHECK_BAND = 0.005


def _same(a, b):
    """Return True when a and b are both None or equal arrays (or numbers)."""
    return (a is None) == (b is None) and (a is None or np.array_equal(a, b))


class PlanningScene:
    """Baxter's right arm and the person, for validity checks, FK and IK."""

    def __init__(self, urdf_path, arm='right', clearance=0.05, approach_radius=0.2,
                 head_clearance=0.015, collision_backend='pybullet'):
        """
        Load the robot into a new DIRECT client; the other arm rests at neutral.

        ``head_clearance`` is what the links behind the hand keep from the head even on the
        final approach: the hat's approach passes the wrist just behind the head, and
        vision's head position is off by millimetres. ``collision_backend`` is 'pybullet'
        or 'numpy' (batch_collision.py: the same rules, batched).
        """
        if min(clearance, approach_radius, head_clearance) < 0.0:
            raise ValueError('clearance, approach_radius and head_clearance must be >= 0')
        if collision_backend not in COLLISION_BACKENDS:
            raise ValueError(f'collision_backend must be one of {", ".join(COLLISION_BACKENDS)}'
                             f', not {collision_backend!r}')
        self.collision_backend = collision_backend
        batched = {'numpy': BatchCollision, 'spheres': SphereCollision}.get(collision_backend)
        self.batch = (None if batched is None
                      else batched(arm, clearance, approach_radius, head_clearance))
        # The compiled spheres backend solves IK compiled too (compiled_ik.py), many seeds
        # a call; the other backends keep pybullet's IK, one seed a call.
        self._compiled_ik = None
        if getattr(self.batch, 'compiled', False):
            from baxter_dressing.planning import compiled_ik
            if compiled_ik.available():
                self._compiled_ik = compiled_ik
                # Compiled now, as the checks are (SphereCollision), not in a plan's budget.
                compiled_ik.solve([(0.6, -0.3, 0.3)], [(0.0, 1.0, 0.0, 0.0)],
                                  [NEUTRAL_POSITIONS], arm)
                compiled_ik.occluding(compiled_ik.chain_points([NEUTRAL_POSITIONS], arm),
                                      (2.0, 0.0, 1.0), [(1.0, 0.0, 0.5)])
        self.client = pybullet.connect(pybullet.DIRECT)
        # This client never renders. pybullet's built-in software renderer would tessellate
        # every capsule made (about 0.15 ms each), most of the cost of setting the person.
        renderer = pybullet.loadPlugin('tinyRendererPlugin', physicsClientId=self.client)
        if renderer >= 0:
            pybullet.unloadPlugin(renderer, physicsClientId=self.client)
        self.arm = arm
        self.clearance = float(clearance)
        self.approach_radius = float(approach_radius)
        self.head_clearance = float(head_clearance)
        c = self.client
        urdf_path = pathlib.Path(urdf_path)
        text, _ = fuse_capsules(urdf_path.read_text(encoding='utf-8'), urdf_path.parent)
        with tempfile.TemporaryDirectory(prefix='baxter_dressing_') as folder:
            fused_path = pathlib.Path(folder) / urdf_path.name
            fused_path.write_text(text, encoding='utf-8')
            self.robot = pybullet.loadURDF(str(fused_path), useFixedBase=True,
                                           flags=pybullet.URDF_USE_SELF_COLLISION,
                                           physicsClientId=c)
        names = link_names(self.robot, c)
        self.link_index = {name: index for index, name in names.items()}
        joint_index = {pybullet.getJointInfo(self.robot, i, physicsClientId=c)[1].decode(): i
                       for i in range(pybullet.getNumJoints(self.robot, physicsClientId=c))}
        self.joint_names = [f'{arm}_{name}' for name in ARM_JOINTS]
        self.joints = [joint_index[name] for name in self.joint_names]
        self.movable = [i for i in range(pybullet.getNumJoints(self.robot, physicsClientId=c))
                        if pybullet.getJointInfo(self.robot, i, physicsClientId=c)[2]
                        != pybullet.JOINT_FIXED]
        info = [pybullet.getJointInfo(self.robot, i, physicsClientId=c) for i in self.joints]
        self.lower = np.array([item[8] for item in info])
        self.upper = np.array([item[9] for item in info])
        self.velocity = np.array([item[11] for item in info])
        self.tip = self.link_index[f'{arm}_gripper']
        self.gripper_links = {self.link_index[f'{arm}_{name}'] for name in GRIPPER_LINKS}
        self.voxel_size = 0.0
        other = 'left' if arm == 'right' else 'right'
        for name, value in zip(ARM_JOINTS, NEUTRAL_POSITIONS):
            pybullet.resetJointState(self.robot, joint_index[f'{other}_{name}'], value,
                                     physicsClientId=c)
        keep = set(self_collision_pairs(self.robot, c))
        for a in names:
            for b in names:
                if a < b and (a, b) not in keep:
                    pybullet.setCollisionFilterPair(self.robot, self.robot, a, b, 0,
                                                    physicsClientId=c)
        # Collision groups: only the dressing arm is checked against the person, so pybullet
        # spends no time on the person against the static torso, pedestal and other arm.
        self.arm_links = {self.link_index[f'{arm}_{name}'] for name in (
            'upper_shoulder', 'lower_shoulder', 'upper_elbow', 'lower_elbow', 'upper_forearm',
            'lower_forearm', 'wrist', 'hand', 'gripper_base', 'gripper')}
        for link in names:
            group, mask = ((ARM_GROUP, ARM_GROUP | STATIC_GROUP | PERSON_GROUP)
                           if link in self.arm_links else (STATIC_GROUP, ARM_GROUP))
            pybullet.setCollisionFilterGroupMask(self.robot, link, group, mask,
                                                 physicsClientId=c)
        self.exact_bodies = set()
        self.grown_bodies = set()
        self.head_body = None
        self._person = None  # the (voxels, voxel size, head) the bodies were made from
        self._placed = {}  # body: its base position as made
        self.remembered = collections.deque(maxlen=REMEMBERED_SOLUTIONS)
        self.checks = 0
        self.reference_checked = 0  # states valid_reference_path gave pybullet
        self.goal_position = None
        self._start_joints = None  # the joints start_position is the tip of
        self.start_position = None
        # (start, radius, depths at the start): near it, no deeper into the person (set_escape)
        self.escape = None

    def goal_settings(self):
        """Return the settings that decide whether a goal is valid, for map cache keys."""
        settings = {'head_clearance': self.head_clearance}
        if self.batch is not None:
            # The numpy check is the stricter by up to its margins: its own maps.
            settings['collision_backend'] = self.collision_backend
        return settings

    def close(self):
        """Disconnect the client."""
        if self.client is not None:
            pybullet.disconnect(self.client)
            self.client = None

    # ------------------------------------------------------------------ the person

    def _bodies(self, boxes, grow):
        """
        Create static bodies covering ``boxes`` [(centre, half extents)], 16 to a body.

        Each voxel column becomes the vertical capsule around it, grown by ``grow``: it
        covers the column (its radius reaches the column's corners) and pybullet checks
        the arm's capsules against it in closed form, where a box needs GJK/EPA.
        """
        c = self.client
        bodies = []
        for first in range(0, len(boxes), COMPOUND_LIMIT):
            chunk = boxes[first:first + COMPOUND_LIMIT]
            shape = pybullet.createCollisionShapeArray(
                [pybullet.GEOM_CAPSULE] * len(chunk),
                radii=[math.hypot(half[0], half[1]) + grow for _, half in chunk],
                lengths=[2.0 * float(half[2]) for _, half in chunk],
                collisionFramePositions=[[float(v) for v in centre] for centre, _ in chunk],
                physicsClientId=c)
            body = pybullet.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=shape,
                                            physicsClientId=c)
            pybullet.setCollisionFilterGroupMask(body, -1, PERSON_GROUP, ARM_GROUP,
                                                 physicsClientId=c)
            bodies.append(body)
        return bodies

    def _sphere(self, centre, radius):
        c = self.client
        shape = pybullet.createCollisionShape(pybullet.GEOM_SPHERE, radius=radius,
                                              physicsClientId=c)
        body = pybullet.createMultiBody(0.0, shape, basePosition=[float(v) for v in centre],
                                        physicsClientId=c)
        pybullet.setCollisionFilterGroupMask(body, -1, PERSON_GROUP, ARM_GROUP,
                                             physicsClientId=c)
        return body

    def set_person_voxels(self, centres, voxel_size, head=None):
        """
        Replace the person with the voxels at ``centres`` (an (N, 3) array in base).

        With ``head`` (its centre), the voxels of the head are replaced by a sphere of
        HEAD_RADIUS there: the garment goes onto the head, so the last centimetres of the
        approach are checked against the head as vision measures it, not against voxels that
        stand out from it by up to half a voxel diagonal. The same person again (as for
        each plan while they stand still) only moves the bodies back into place.
        """
        centres = np.asarray(centres, dtype=float).reshape(-1, 3)
        person = (centres, float(voxel_size), None if head is None else np.asarray(head))
        if self._person is not None and all(map(_same, person, self._person)):
            self.move_person((0.0, 0.0, 0.0))
            return
        self._person = person
        for body in self.exact_bodies | self.grown_bodies:
            pybullet.removeBody(body, physicsClientId=self.client)
        self.voxel_size = float(voxel_size)
        # Only the head's voxels above the neck give way to the sphere: it does not cover the
        # shoulders (person_columns).
        boxes, head = person_columns(centres, voxel_size, head)
        spheres = [] if head is None else [head]
        if self.batch is not None:
            self.batch.set_person_columns(boxes, voxel_size, head)
        # The "exact" head is grown by head_clearance: only the gripper may touch it, and the
        # gripper may touch anything near the goal, so the growth binds the other links only.
        self.head_body = (self._sphere(spheres[0], HEAD_RADIUS + self.head_clearance)
                          if spheres else None)
        self.exact_bodies = set(self._bodies(boxes, 0.0)) | (
            {self.head_body} if spheres else set())
        self.grown_bodies = set(self._bodies(boxes, self.clearance)) | {
            self._sphere(centre, HEAD_RADIUS + max(self.clearance, self.head_clearance))
            for centre in spheres}
        self._placed = {body: pybullet.getBasePositionAndOrientation(
            body, physicsClientId=self.client)[0]
            for body in self.exact_bodies | self.grown_bodies}

    def move_person(self, offset):
        """
        Shift the person last set by ``offset`` (m, in base) from where they were set.

        Creating the bodies costs milliseconds; moving them costs microseconds, so the
        reachability map moves one person from cell to cell.
        """
        if self.batch is not None:
            self.batch.move_person(offset)
        for body, position in self._placed.items():
            pybullet.resetBasePositionAndOrientation(
                body, [float(a) + float(b) for a, b in zip(position, offset)], (0, 0, 0, 1),
                physicsClientId=self.client)

    def person_clear_of_robot(self):
        """Return True when the person overlaps none of the robot's fixed parts."""
        if self.batch is not None:
            return self.batch.person_clear_of_robot()
        return self.person_clear_of_robot_reference()

    def persons_clear_of_robot(self, offsets):
        """Return (K,) person_clear_of_robot with the person moved by each offset (K, 3)."""
        if self.batch is not None:
            return self.batch.persons_clear_of_robot(offsets)
        clear = []
        for offset in np.asarray(offsets, dtype=float).reshape(-1, 3):
            self.move_person(offset)
            clear.append(self.person_clear_of_robot_reference())
        self.move_person((0.0, 0.0, 0.0))
        return np.array(clear, dtype=bool)

    def valid_at(self, states, offsets, goals):
        """
        Return (N,) validity of each state with the person moved by its own offset.

        ``offsets`` (N, 3) as move_person's, ``goals`` (N, 3) each state's goal position (as
        set_endpoints(None, goal)): the reachability map's answers for all its cells at
        once. The person is left at no offset.
        """
        states = np.asarray(states, dtype=float).reshape(-1, len(self.joints))
        offsets = np.asarray(offsets, dtype=float).reshape(-1, 3)
        goals = np.asarray(goals, dtype=float).reshape(-1, 3)
        if self.batch is not None and self.escape is None:
            self.checks += len(states)
            return self.batch.valid_at(states, offsets, goals)
        ok = np.zeros(len(states), bool)
        keys = np.hstack([offsets, goals])
        for key in np.unique(keys, axis=0):  # the person moved once for each cell
            self.move_person(key[:3])
            self.set_endpoints(None, key[3:])
            for index in np.flatnonzero(np.all(keys == key, axis=1)):
                ok[index] = self.valid_reference(states[index])
        self.move_person((0.0, 0.0, 0.0))
        return ok

    def person_clear_of_robot_reference(self):
        """Return person_clear_of_robot as pybullet sees it."""
        for body in self.exact_bodies:
            overlap = self.head_clearance if body == self.head_body else 0.0
            for point in pybullet.getClosestPoints(self.robot, body, 0.0,
                                                   physicsClientId=self.client):
                if point[3] not in self.arm_links and point[8] < -overlap:
                    return False
        return True

    def set_person_joints(self, joints, voxel_size=0.04):
        """Replace the person with the occupancy of a (15, 3) skeleton in base."""
        self.set_person_voxels(occupancy_voxels(joints, voxel_size), voxel_size,
                               head=np.asarray(joints)[JOINT_INDEX['head']])

    # ------------------------------------------------------------------ kinematics

    def set_arm(self, positions):
        """Put the arm at ``positions`` (7 joint angles)."""
        pybullet.resetJointStatesMultiDof(self.robot, self.joints,
                                          [[float(v)] for v in positions],
                                          physicsClientId=self.client)

    def tip_pose(self, positions=None):
        """Return the gripper tip's Pose in base, at ``positions`` or where the arm is."""
        if positions is not None:
            self.set_arm(positions)
        state = pybullet.getLinkState(self.robot, self.tip, computeForwardKinematics=True,
                                      physicsClientId=self.client)
        return Pose(tuple(state[4]), tuple(state[5]))

    def within_limits(self, positions):
        """Return True when every joint is within its limits."""
        positions = np.asarray(positions)
        return bool(np.all(positions >= self.lower - 1e-9) and
                    np.all(positions <= self.upper + 1e-9))

    # ------------------------------------------------------------------ validity

    def set_endpoints(self, start_positions=None, goal_position=None):
        """Say where the motion starts and ends, for the relaxed checks near both."""
        start = None if start_positions is None else np.asarray(start_positions, dtype=float)
        if start is None or not _same(start, self._start_joints):  # else the tip is known
            self.start_position = None if start is None else np.asarray(
                self.tip_pose(start).position)
            self._start_joints = start
        self.goal_position = None if goal_position is None else np.asarray(goal_position)
        if self.batch is not None:
            self.batch.set_endpoints(self.start_position, self.goal_position)

    def set_escape(self, start=None, radius=0.0):
        """
        Let states within ``radius`` rad (every joint) of ``start`` be as deep in contact.

        For a motion that starts in contact: with the person (their hand came through the
        strap under the gripper, or they leaned into the hat), or with the robot's own body
        (the person's arm pushed the compliant arm against the pedestal, or the fused
        capsules overlap a hair where the real links do not). Near that start a state may
        break each margin by no more than the start does, margin by margin (the grown
        person, the exact one, the robot itself), so the first stretch can only slide along
        or leave the contact, never push deeper. Every state further away is checked as
        usual. ``start=None`` ends it.
        """
        if start is None:
            self.escape = None
            return
        start = np.asarray(start, float)
        self.escape = (start, float(radius), self._contact_depths(start))

    def _escaping(self, positions):
        return self.escape is not None and float(np.max(np.abs(
            np.asarray(positions, float) - self.escape[0]))) <= self.escape[1]

    def _contact_depths(self, positions):
        """
        Return (grown, exact, robot): how far (m, >= 0) the arm breaks each margin.

        Only what the usual rules refuse counts (the gripper may touch the exact body near
        the goal or start); ``robot`` is the deepest contact of the arm with the robot
        itself (its other links, torso, pedestal, other arm).
        """
        self.set_arm(positions)
        pybullet.performCollisionDetection(physicsClientId=self.client)
        grown = exact = robot = 0.0
        near = None
        for contact in pybullet.getContactPoints(bodyA=self.robot, physicsClientId=self.client):
            if contact[8] >= 0.0:
                continue
            other = contact[2] if contact[1] == self.robot else contact[1]
            link = contact[3] if contact[1] == self.robot else contact[4]
            if other == self.robot:
                robot = max(robot, -contact[8])
                continue
            if near is None:
                near = self._near_endpoint()
            if other in self.grown_bodies and not near:
                grown = max(grown, -contact[8])
            if other in self.exact_bodies and not (near and link in self.gripper_links):
                exact = max(exact, -contact[8])
        return grown, exact, robot

    def valid_without_person(self, positions):
        """Return True when the arm at ``positions`` collides with nothing but the person."""
        return self.within_limits(positions) and self._contact_depths(positions)[2] == 0.0

    def escapable(self, positions):
        """
        Return True when a start at ``positions`` may be left through set_escape.

        It is within the joint limits, and no deeper than ESCAPE_ROBOT_DEPTH in the robot.
        """
        return (self.within_limits(positions)
                and self._contact_depths(positions)[2] <= ESCAPE_ROBOT_DEPTH)

    def _near_endpoint(self):
        tip = np.asarray(pybullet.getLinkState(self.robot, self.tip,
                                               computeForwardKinematics=True,
                                               physicsClientId=self.client)[4])
        for point in (self.goal_position, self.start_position):
            if point is not None and np.linalg.norm(tip - point) <= self.approach_radius:
                return True
        return False

    def valid(self, positions, check_limits=True):
        """
        Return True when the arm at ``positions`` collides with nothing it must avoid.

        ``check_limits=False`` skips the joint-limit test, for callers (OMPL) whose states
        are inside the bounds by construction.
        """
        if self.batch is not None and not self._escaping(positions):
            self.checks += 1
            if self._compiled_ik is not None:  # the compiled spheres: one state, one call
                return self.batch.state_valid(positions, check_limits)
            return bool(self.batch.valid(positions, check_limits)[0])
        return self.valid_reference(positions, check_limits)

    def valid_batch(self, states, check_limits=True):
        """Return (N,) validity of the states (N, 7), in one batch where the backend can."""
        states = np.asarray(states, dtype=float).reshape(-1, len(self.joints))
        if self.batch is not None and self.escape is None:
            self.checks += len(states)
            return self.batch.valid(states, check_limits)
        if self.batch is not None:
            escaping = np.max(np.abs(states - self.escape[0]), axis=1) <= self.escape[1]
            ok = np.zeros(len(states), dtype=bool)
            if (~escaping).any():
                self.checks += int((~escaping).sum())
                ok[~escaping] = self.batch.valid(states[~escaping], check_limits)
            for index in np.flatnonzero(escaping):  # near an escape: pybullet's depths
                ok[index] = self.valid_reference(states[index], check_limits)
            return ok
        return np.array([self.valid_reference(state, check_limits) for state in states],
                        dtype=bool)

    def first_invalid(self, states):
        """Return the index of the first invalid state of a sequence, or -1 when none is."""
        states = np.asarray(states, dtype=float).reshape(-1, len(self.joints))
        if self.batch is not None and self.escape is not None:
            valid = self.valid_batch(states)
            return -1 if valid.all() else int(np.argmin(valid))
        if self.batch is not None:
            before = self.batch.checks
            index = self.batch.first_invalid(states)
            self.checks += self.batch.checks - before
            return index
        for index, state in enumerate(states):
            if not self.valid_reference(state):
                return index
        return -1

    def motion_valid(self, a, b, step):
        """
        Return True when every state from joint positions ``a`` to ``b`` is valid.

        The states are a, b and those between, evenly spaced at most ``step`` (rad, joint
        space) apart, checked in order until one is invalid; with the compiled spheres they
        are made and checked in one compiled call.
        """
        if self.escape is None and getattr(self.batch, 'compiled', False):
            before = self.batch.checks
            valid = self.batch.motion_valid(a, b, step)
            self.checks += self.batch.checks - before
            return valid
        a = np.asarray(a, dtype=float)
        change = np.asarray(b, dtype=float) - a
        count = max(1, int(math.ceil(math.sqrt(float(change @ change)) / step)))
        return self.first_invalid(a + change * (np.arange(count + 1.0)[:, None] / count)) < 0

    def valid_reference(self, positions, check_limits=True):
        """Return ``valid`` as pybullet sees it, whatever the backend (never for NaN)."""
        self.checks += 1
        if not all(math.isfinite(value) for value in positions):
            return False  # pybullet takes a NaN angle and reports no contact
        if check_limits and not self.within_limits(positions):
            return False
        if self._escaping(positions):
            allowed = self.escape[2]
            return all(depth <= limit + ESCAPE_SLACK
                       for depth, limit in zip(self._contact_depths(positions), allowed))
        return self._contact_depths(positions) == (0.0, 0.0, 0.0)

    def spared(self, states):
        """
        Return (N,) True where the compiled spheres clear ``states`` by RECHECK_BAND.

        Such a state is valid, and valid in pybullet by construction: the spheres cover the
        shapes pybullet checks, closer than the band (and valid while a start in contact is
        being left, which allows more). Without the compiled spheres no state is spared.
        """
        states = np.asarray(states, dtype=float).reshape(-1, len(self.joints))
        clear_by = getattr(self.batch, 'clear_by', None)
        if clear_by is None:
            return np.zeros(len(states), dtype=bool)
        return clear_by(states, RECHECK_BAND)

    def valid_reference_path(self, states, spared=None):
        """
        Return True when pybullet finds every state of ``states`` valid, as valid_reference.

        With the compiled spheres backend, states it clears by RECHECK_BAND on every rule
        (``spared``, computed when not given) are not asked again: the spheres cover the
        same shapes pybullet checks, so such a state is clear in pybullet by construction.
        The rest are; the count of states pybullet checked is ``reference_checked``.
        """
        states = np.asarray(states, dtype=float).reshape(-1, len(self.joints))
        if spared is None:
            spared = self.spared(states)
        for state in states[~np.asarray(spared, dtype=bool)]:
            self.reference_checked += 1
            if not self.valid_reference(state):
                return False
        return True

    def chain_points(self, states):
        """
        Return (N, 9, 3) chain points of ``states`` (compiled_ik.chain_points), or None.

        Only with the compiled backend; otherwise None, and callers compute what they need.
        """
        if self._compiled_ik is None:
            return None
        return self._compiled_ik.chain_points(states, self.arm)

    def occluded_fraction(self, states, camera, targets, points=None):
        """
        Return line_of_sight.occluded_fraction of ``states`` (0 to 1), compiled when it can.

        ``points`` are the states' chain points (chain_points) when the caller has them.
        """
        if self._compiled_ik is None:
            return occluded_fraction(states, camera, targets, self.arm, points)
        if points is None:
            points = self.chain_points(states)
        blocked = self._compiled_ik.occluding(points, camera, targets)
        return float(blocked.mean()) if len(blocked) else 0.0

    def clearance_to_person(self, positions, limit=1.0):
        """Return the smallest distance from the arm to the exact person (m), up to limit."""
        self.set_arm(positions)
        distances = [point[8] + (self.head_clearance if body == self.head_body else 0.0)
                     for body in self.exact_bodies
                     for point in pybullet.getClosestPoints(self.robot, body, limit,
                                                            physicsClientId=self.client)]
        return min([limit] + distances)

    # ------------------------------------------------------------------ inverse kinematics

    def solve_ik(self, goal, rng, attempts=40, wanted=3, seeds=()):
        """
        Return up to ``wanted`` valid joint solutions whose tip pose satisfies ``goal``.

        Target poses are sampled inside the goal's tolerances; each IK run starts from one
        of ``seeds`` (e.g. the current arm), then from the remembered solutions of the
        nearest earlier goals (goals come in runs: the same garment on a person who moved a
        little), then from random configurations. A goal beyond any reach of the arm
        (robot_model.tip_can_reach) has none, found at once.
        """
        tolerance = np.asarray(goal.tolerance)
        if not tip_can_reach(goal.pose.position, float(np.linalg.norm(tolerance[:3])),
                             self.arm):
            return []
        if self._compiled_ik is not None:
            return self._solve_ik_compiled(goal, rng, attempts, wanted, seeds)
        c = self.client
        n = len(self.movable)
        lower = [pybullet.getJointInfo(self.robot, i, physicsClientId=c)[8]
                 for i in self.movable]
        upper = [pybullet.getJointInfo(self.robot, i, physicsClientId=c)[9]
                 for i in self.movable]
        ranges = [high - low for low, high in zip(lower, upper)]
        solutions = []
        pending = []  # IK answers within tolerance, not yet checked for collisions
        seeds = list(seeds) + self._nearest_remembered(goal.pose)
        for attempt in range(attempts):
            seed = (np.asarray(seeds[attempt]) if attempt < len(seeds)
                    else rng.uniform(self.lower, self.upper))
            self.set_arm(seed)
            position = np.asarray(goal.pose.position) + rng.uniform(-0.5, 0.5, 3) * tolerance[:3]
            orientation = goal.pose.orientation
            if attempt:
                wobble = rng.normal(0.0, 0.25 * float(np.min(tolerance[3:])), 3)
                orientation = tuple(normalize(quaternion_multiply(
                    (wobble[0], wobble[1], wobble[2], 1.0), orientation)))
            result = pybullet.calculateInverseKinematics(
                self.robot, self.tip, position.tolist(), list(orientation),
                lowerLimits=lower, upperLimits=upper, jointRanges=ranges,
                restPoses=[0.0] * n, maxNumIterations=100, residualThreshold=1e-4,
                physicsClientId=c)
            candidate = np.array([result[self.movable.index(j)] for j in self.joints])
            candidate = np.clip(candidate, self.lower, self.upper)
            tip = self.tip_pose(candidate)
            if goal.satisfied_by(tip):
                pending.append((candidate, tip))
            # A batched backend checks as many answers at once as solutions are missing.
            missing = wanted - len(solutions) if self.batch is not None else 1
            if len(pending) >= missing or (pending and attempt == attempts - 1):
                self._keep_valid(pending, solutions)
                pending = []
                if len(solutions) >= wanted:
                    break
        return solutions[:wanted]

    def _solve_ik_compiled(self, goal, rng, attempts, wanted, seeds):
        """
        solve_ik with compiled damped least squares, IK_ROUND attempts a call.

        The attempts are solve_ik's (its seeds first, targets sampled inside the tolerances,
        the orientation wobbled after the first), drawn a round at a time; the answers
        within the tolerances on robot_model's kinematics are checked, and the valid ones
        confirmed on pybullet's, as solve_ik's are.
        """
        seeds = list(seeds) + self._nearest_remembered(goal.pose)
        solutions = []
        for first in range(0, attempts, IK_ROUND):
            count = min(IK_ROUND, attempts - first)
            starts = rng.uniform(self.lower, self.upper, size=(count, len(self.joints)))
            for row in range(min(count, len(seeds) - first)):
                starts[row] = seeds[first + row]
            positions, orientations = self._ik_targets(goal, rng, count, aim_first=first == 0)
            answers, _, _, within = self._compiled_ik.solve_for_goal(
                positions, orientations, starts, goal, self.arm, lower=self.lower,
                upper=self.upper)
            if within.any():
                self._keep_confirmed(goal, answers[within], solutions, wanted)
                if len(solutions) >= wanted:
                    break
        return solutions[:wanted]

    def _ik_targets(self, goal, rng, count, aim_first=True):
        """
        Return ``count`` tip targets (positions (N, 3), quaternions (N, 4)) for ``goal``.

        Each is drawn inside the goal's position tolerance, its orientation wobbled by a
        quarter of the tightest angular one; with ``aim_first`` the first is the goal itself.
        """
        tolerance = np.asarray(goal.tolerance, dtype=float)
        positions = (np.asarray(goal.pose.position, dtype=float)
                     + rng.uniform(-0.5, 0.5, (count, 3)) * tolerance[:3])
        wobble = rng.normal(0.0, 0.25 * min(goal.tolerance[3:]), (count, 3))
        # (wobble, 1) * orientation, the Hamilton product, as one matrix product: the
        # orientation's right-multiplication matrix on (x, y, z) plus its column for w = 1.
        bx, by, bz, bw = goal.pose.orientation
        product = np.array([[bw, bz, -by, bx], [-bz, bw, bx, by], [by, -bx, bw, bz],
                            [-bx, -by, -bz, bw]])
        orientations = wobble @ product[:, :3].T + product[:, 3]
        orientations /= np.sqrt(np.einsum('ij,ij->i', orientations, orientations))[:, None]
        if aim_first:
            orientations[0] = goal.pose.orientation
        return positions, orientations

    def _keep_confirmed(self, goal, candidates, solutions, wanted):
        """
        Append valid ``candidates`` (N, 7) to ``solutions`` until there are ``wanted``.

        Each is valid, at least 0.1 rad from the others, and meets ``goal`` on pybullet's
        kinematics too; it is remembered as a seed for later goals.
        """
        valid = self.valid_batch(candidates)
        for candidate in candidates[valid]:
            if len(solutions) >= wanted:
                break
            if any(np.linalg.norm(candidate - other) < 0.1 for other in solutions):
                continue
            tip = self.tip_pose(candidate)
            if goal.satisfied_by(tip):
                solutions.append(candidate)
                self.remembered.append((tip, candidate))

    def solve_ik_near(self, goal, rng, seeds, attempts=3):
        """
        Return, for each of ``seeds``, a valid joint solution of ``goal`` found from it, or None.

        As solve_ik(goal, rng, attempts, 1, seeds=[seed]) for each seed; with the compiled
        backend every seed's attempts are one compiled call, each started from the seed
        (the first aimed at the goal itself, the rest inside its tolerances), so an answer
        stays near its seed.
        """
        if self._compiled_ik is None:
            return [next(iter(self.solve_ik(goal, rng, attempts, 1, seeds=[seed])), None)
                    for seed in seeds]
        tolerance = np.asarray(goal.tolerance)
        if not seeds or not tip_can_reach(goal.pose.position,
                                          float(np.linalg.norm(tolerance[:3])), self.arm):
            return [None] * len(seeds)
        attempts = max(1, int(attempts))
        positions, orientations = self._ik_targets(goal, rng, attempts)
        starts = np.repeat(np.asarray(seeds, dtype=float), attempts, axis=0)
        answers, _, _, within = self._compiled_ik.solve_for_goal(
            np.tile(positions, (len(seeds), 1)), np.tile(orientations, (len(seeds), 1)),
            starts, goal, self.arm, lower=self.lower, upper=self.upper)
        found = []
        for index in range(len(seeds)):
            rows = slice(index * attempts, (index + 1) * attempts)
            solutions = []
            if within[rows].any():
                self._keep_confirmed(goal, answers[rows][within[rows]], solutions, 1)
            found.append(solutions[0] if solutions else None)
        return found

    def _keep_valid(self, candidates, solutions):
        """Append the valid candidates [(joints, tip pose)] distinct from ``solutions``."""
        valid = self.valid_batch([candidate for candidate, _ in candidates])
        for (candidate, tip), ok in zip(candidates, valid):
            if not ok or any(np.linalg.norm(candidate - other) < 0.1 for other in solutions):
                continue
            solutions.append(candidate)
            self.remembered.append((tip, candidate))

    def _nearest_remembered(self, pose):
        """Return the remembered solutions whose tip poses are nearest ``pose``."""
        if not self.remembered:
            return []
        positions = np.array([tip.position for tip, _ in self.remembered])
        orientations = np.array([tip.orientation for tip, _ in self.remembered])
        distance = (np.linalg.norm(positions - np.asarray(pose.position), axis=1)
                    + 1.0 - np.abs(orientations @ np.asarray(pose.orientation)))
        nearest = np.argsort(distance, kind='stable')[:REMEMBERED_SEEDS]
        return [self.remembered[index][1] for index in nearest]


def interpolate(path, max_step):
    """
    Return the path (N, 7) with states inserted so no joint moves more than max_step (rad).

    The waypoints stay, each segment's states evenly spaced between them.
    """
    path = np.asarray(path, dtype=float)
    if len(path) < 2:
        return path[:1].copy()
    changes = np.diff(path, axis=0)
    if not np.all(np.isfinite(changes)):
        raise ValueError('a path to interpolate has a non-finite joint position')
    steps = np.maximum(1, np.ceil(np.max(np.abs(changes), axis=1) / max_step).astype(int))
    # Each segment's states at 1/steps, 2/steps, ... 1 of the way, all segments at once.
    segment = np.repeat(np.arange(len(changes)), steps)
    taken = np.arange(int(steps.sum())) - np.repeat(np.cumsum(steps) - steps, steps) + 1
    inserted = path[segment] + changes[segment] * (taken / steps[segment])[:, None]
    return np.concatenate([path[:1], inserted])
