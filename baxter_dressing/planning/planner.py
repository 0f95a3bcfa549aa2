# SPDX-License-Identifier: Apache-2.0
"""
RRT-Connect in Baxter's 7-DOF joint space (Klee et al., section 3.3), with OMPL.

A pose goal with per-dimension tolerances becomes an IK-sampled goal region: several joint
solutions whose tip pose satisfies the goal. RRT-Connect plans to a pre-goal a little back
along the gripper's axis, and a straight final approach ends the path. The answer is
infeasible when no goal solution exists (``no_ik``), when the start itself is in collision
(``start_invalid``) or when no path is found within the time budget (``no_path``). Paths
are shortened, made dense, and timed within the joints' velocity limits and a gripper
speed limit near the person (ISO 10218-1's 250 mm/s is the reference).

With a batched collision backend (the scene's ``collision_backend`` 'numpy' or 'spheres')
OMPL checks each motion as one batch of its interpolated states (BatchMotionValidator), the
straight line to the pre-goal is tried before RRT-Connect, and the final path is checked by
the backend and, with ``reference_recheck``, by pybullet once more (with the compiled
spheres, only its states that come near something: scene.RECHECK_BAND).
Each outcome carries the seconds spent in each stage (``stages``).
"""

from dataclasses import dataclass, field
import math
import time

from baxter_dressing.core.geometry import matrix_from_quaternion
from baxter_dressing.core.poses import PoseGoal
from baxter_dressing.planning.scene import interpolate
from baxter_dressing.robot_model import TIP_DISAGREEMENT, tip_positions_batch
import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

ou.setLogLevel(ou.LogLevel.LOG_WARN)


@dataclass
class PlanOutcome:
    """What planning to one goal gave."""

    feasible: bool
    reason: str = ''
    positions: list = field(default_factory=list)  # joint waypoints, start first
    times: list = field(default_factory=list)  # seconds from the start of the motion
    planning_time: float = 0.0
    checks: int = 0
    length: float = 0.0  # joint-space path length, rad
    stages: dict = field(default_factory=dict)  # seconds: ik, approach, rrt, shorten, ...
    occluded_fraction: float = -1.0  # of the path's states blocking the camera; -1 unknown
    paths_tried: int = 0  # valid paths planned to choose the clearest view from
    sight_fractions: list = field(default_factory=list)  # each valid path's, in order
    escaped_start: bool = False  # the start was in contact and the path left it


@dataclass
class PlannerConfig:
    """Tunables of the planner; the node fills them from ROS parameters."""

    time_budget: float = 1.0
    approach_distance: float = 0.12  # m: the last stretch runs along the gripper's axis
    ik_attempts: int = 60
    ik_solutions: int = 2
    extension: float = 1.5  # rad: RRT-Connect's longest extension (its range)
    resolution: float = 0.006  # OMPL validity checking resolution, fraction of the space
    max_joint_step: float = 0.05  # rad between timed waypoints
    tip_speed: float = 0.25  # m/s
    velocity_scale: float = 0.8  # of each joint's velocity limit
    reference_recheck: bool = True  # a batched backend's final path is checked by pybullet too
    # Keeping the arm out of the camera's view of the person (the paper's suggestion): a
    # path that blocks it is planned again, up to ``sight_paths`` paths in all while
    # planning has taken less than ``sight_budget`` s, and the clearest one is taken.
    sight_paths: int = 1
    sight_budget: float = 0.1
    # A start in contact (a hand came through the strap under the gripper; the person pushed
    # the arm against the pedestal) is left through states within this many rad of it, on
    # every joint, that go no deeper into the person or the robot than it
    # (PlanningScene.set_escape); 0 refuses such a start (start_invalid).
    escape_radius: float = 0.1


def seed_ompl(seed):
    """Seed OMPL's random number generator (call once, before the first plan)."""
    ou.RNG.setSeed(int(seed))


def time_path(scene, positions, config, tips=None):
    """
    Return the time (s) of each waypoint under the joint and gripper speed limits.

    ``tips`` (N, 3) are the gripper tips at ``positions`` when the caller has them.
    """
    positions = np.asarray(positions, dtype=float)
    # The tips by robot_model's kinematics, all at once; each step is lengthened by what the
    # two ends may differ from the URDF's tips, so the speed holds for pybullet's too.
    if tips is None:
        tips = tip_positions_batch(positions, scene.arm)
    velocity = scene.velocity * config.velocity_scale
    joint_times = np.max(np.abs(np.diff(positions, axis=0)) / velocity, axis=1)
    tip_times = (np.linalg.norm(np.diff(tips, axis=0), axis=1)
                 + 2.0 * TIP_DISAGREEMENT) / config.tip_speed
    steps = np.maximum(np.maximum(joint_times, tip_times), 1e-3)
    return [0.0] + np.cumsum(steps).tolist()


def segment_valid(scene, a, b, step=0.02):
    """Return True when every state on the joint-space segment a-b is valid."""
    a = np.asarray(a, dtype=float)
    change = np.asarray(b, dtype=float) - a
    steps = max(1, int(math.ceil(float(np.max(np.abs(change))) / step)))
    return scene.first_invalid(a + change * (np.arange(steps + 1.0)[:, None] / steps)) < 0


class BatchMotionValidator(ob.MotionValidator):
    """
    OMPL motion checks as one batch of the motion's states, for a batched backend.

    The states are those OMPL's discrete validator would check (every state at the space's
    longest valid segment length, the end included), and the start too: the backend stops
    at the first invalid one.
    """

    def __init__(self, information, scene, dimension):
        """Check motions of ``information``'s space with ``scene``."""
        super().__init__(information)
        # No reference to ``information`` is kept: it owns this validator, and a cycle
        # through OMPL's shared pointers would never be freed.
        self.scene = scene
        self.dimension = dimension
        self.step = information.getStateSpace().getLongestValidSegmentLength()

    def checkMotion(self, start, end, *unused):  # noqa: N802 (OMPL's name)
        """Return True when every state from ``start`` to ``end`` is valid."""
        return self.scene.motion_valid(np.array([start[i] for i in range(self.dimension)]),
                                       np.array([end[i] for i in range(self.dimension)]),
                                       self.step)

    def valid_between(self, a, b):
        """Return True when every state from joint positions ``a`` to ``b`` is valid."""
        return self.scene.motion_valid(a, b, self.step)


def approach_pairs(scene, goal, solutions, config, rng):
    """
    Return [(pre-goal, goal)] joint pairs for a straight final approach.

    The pre-goal is the goal backed off by ``approach_distance`` along the gripper's own
    z axis (the direction it points), solved by IK from the goal solution so the two are
    close; the segment between them must be valid. Planning to the pre-goal keeps the
    search in open space, away from the narrow passage next to the person.
    """
    if config.approach_distance <= 0.0:
        return []
    pointing = matrix_from_quaternion(goal.pose.orientation)[:, 2]
    pre_pose = goal.pose.translated(-config.approach_distance * pointing)
    pre_goal = PoseGoal(pre_pose, goal.tolerance)
    found = scene.solve_ik_near(pre_goal, rng, list(solutions), attempts=3)
    return [(pre, solution) for pre, solution in zip(found, solutions)
            if pre is not None and segment_valid(scene, pre, solution)]


def shorten(information, path):
    """
    Shorten an OMPL path in place by rope shortcutting.

    Valid straight connections between vertices that are not neighbours replace the vertices
    between them. That alone, rather than OMPL's full simplify() or its vertex reduction
    first: on the planning benchmark (spheres) the median path is as short (4.8-5.0 rad
    against 4.7-4.9 with reduceVertices first) for half the shortening time (0.85 ms
    against 1.2-1.6).
    """
    og.PathSimplifier(information).ropeShortcutPath(path)


# Radians a measured start may lie beyond a joint limit and still be planned from (clamped
# to the limit): a position-controlled arm that stopped at a limit reads a hair past it.
START_LIMIT_SLACK = 0.02


def within_limits(scene, start):
    """
    Return ``start`` clamped into the joint limits when it is at most START_LIMIT_SLACK past.

    Further past, it is returned as it is, and the plan is ``start_invalid``.
    """
    start = np.asarray(start, dtype=float)
    lower, upper = np.asarray(scene.lower, dtype=float), np.asarray(scene.upper, dtype=float)
    if np.all(start >= lower - START_LIMIT_SLACK) and np.all(start <= upper + START_LIMIT_SLACK):
        return np.clip(start, lower, upper)
    return start


def plan(scene, start, goal, config, rng, sight=None):
    """
    Plan from joint positions ``start`` to the PoseGoal ``goal``; return a PlanOutcome.

    As _plan; a start in contact (with the person, or a little with the robot's own body:
    PlanningScene.escapable) is left as PlannerConfig's ``escape_radius`` allows
    (``escaped_start`` says so).
    """
    clamped = within_limits(scene, start)
    scene.set_endpoints(clamped, goal.pose.position)  # validity as _plan will judge it
    escape = (config.escape_radius > 0.0 and not scene.valid(clamped)
              and scene.escapable(clamped))
    if not escape:
        return _plan(scene, start, goal, config, rng, sight)
    scene.set_escape(clamped, config.escape_radius)
    try:
        outcome = _plan(scene, start, goal, config, rng, sight)
    finally:
        scene.set_escape(None)
    outcome.escaped_start = True
    return outcome


def _plan(scene, start, goal, config, rng, sight=None):
    """
    Plan from joint positions ``start`` to the PoseGoal ``goal``; return a PlanOutcome.

    ``sight`` is None or (camera, targets) in ``base``: the camera's position and the points
    of the person it must see (head, torso). Then the path's share of states that block
    that view is measured, and with ``config.sight_paths`` > 1 the clearest of several
    valid paths is taken (see PlannerConfig).
    """
    began = time.perf_counter()
    checks_before = scene.checks
    stages = {}
    clock = [began]

    def lap(stage):
        now = time.perf_counter()
        stages[stage] = stages.get(stage, 0.0) + now - clock[0]
        clock[0] = now

    start = within_limits(scene, start)
    scene.set_endpoints(start, goal.pose.position)

    def outcome(feasible, reason='', **extra):
        return PlanOutcome(feasible, reason, planning_time=time.perf_counter() - began,
                           checks=scene.checks - checks_before, stages=stages, **extra)

    if not scene.valid(start):
        return outcome(False, 'start_invalid')
    solutions = scene.solve_ik(goal, rng, config.ik_attempts, config.ik_solutions,
                               seeds=[start])
    lap('ik')
    if not solutions:
        return outcome(False, 'no_ik')
    approaches = approach_pairs(scene, goal, solutions, config, rng)
    lap('approach')
    targets = [pre for pre, _ in approaches] or solutions
    dimension = len(start)
    space = ob.RealVectorStateSpace(dimension)
    bounds = ob.RealVectorBounds(dimension)
    for index in range(dimension):
        bounds.setLow(index, float(scene.lower[index]))
        bounds.setHigh(index, float(scene.upper[index]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    # OMPL asks about single states only before a motion check that covers them too (the
    # batch validator checks a motion's start as well), so with a numpy backend pybullet,
    # quicker for one state, answers those: every state of a path passes both. A compiled
    # backend is quicker still for one state (microseconds), and answers them itself.
    compiled = bool(getattr(scene.batch, 'compiled', False))
    single = (scene.valid_reference if scene.batch is not None and not compiled
              else scene.valid)
    setup.setStateValidityChecker(
        lambda state: single([state[i] for i in range(dimension)], check_limits=False))
    information = setup.getSpaceInformation()
    information.setStateValidityCheckingResolution(config.resolution)
    if scene.batch is not None:
        information.setup()
        validator = BatchMotionValidator(information, scene, dimension)
        information.setMotionValidator(validator)
    start_state = space.allocState()
    for index in range(dimension):
        start_state[index] = float(start[index])
    setup.setStartState(start_state)
    goals = ob.GoalStates(information)
    for solution in targets:
        state = space.allocState()
        for index in range(dimension):
            state[index] = float(solution[index])
        goals.addState(state)
    setup.setGoal(goals)
    planner = og.RRTConnect(information)
    planner.setRange(config.extension)
    setup.setPlanner(planner)
    # With a batched backend the straight line to each target is checked first, as one
    # motion (a fraction of a millisecond): where it is free it is the shortest path there
    # is, and neither RRT-Connect nor shortening is needed.
    straight = None
    if scene.batch is not None:
        straight = next((np.asarray(target, dtype=float) for target in targets
                         if validator.valid_between(start, target)), None)
    lap('setup')
    # (occluded fraction, length, dense path, its chain points or None) of the clearest path
    best = None
    tried = 0
    fractions = []
    while True:
        elapsed = time.perf_counter() - began
        if best is not None and (best[0] <= 0.0 or tried >= config.sight_paths
                                 or elapsed >= config.sight_budget):
            break
        remaining = config.time_budget - elapsed
        if remaining <= 0.0:
            if best is not None:
                break
            return outcome(False, 'no_path')
        if straight is not None:
            waypoints, straight = [np.asarray(start, dtype=float), straight], None
        else:
            setup.clear()
            solved = setup.solve(max(0.02, remaining))
            lap('rrt')
            if not solved or not setup.haveExactSolutionPath():
                if best is not None:
                    break
                return outcome(False, 'no_path')
            path = setup.getSolutionPath()
            shorten(information, path)
            waypoints = [np.array([path.getState(i)[j] for j in range(dimension)])
                         for i in range(path.getStateCount())]
        for pre, final in approaches:
            if np.allclose(waypoints[-1], pre, atol=1e-6):
                waypoints.append(np.asarray(final))
                break
        dense = interpolate(waypoints, config.max_joint_step)
        lap('shorten')
        # OMPL checks motions at ``resolution``; the timed path is checked once more, and a
        # path that fails it is planned again within the budget.
        # States the compiled spheres clear with room to spare are valid in both checks;
        # the rest are checked (all of them with the other backends).
        spared = scene.spared(dense)
        valid = scene.first_invalid(dense[~spared]) < 0
        lap('recheck')
        if valid and scene.batch is not None and config.reference_recheck:
            valid = scene.valid_reference_path(dense, spared)
            lap('reference_recheck')
        if not valid:
            continue
        tried += 1
        length = float(sum(np.linalg.norm(b - a)
                           for a, b in zip(waypoints[:-1], waypoints[1:])))
        occluded = -1.0
        points = scene.chain_points(dense)
        if sight is not None:
            occluded = scene.occluded_fraction(dense, sight[0], sight[1], points)
            fractions.append(occluded)
            lap('line_of_sight')
        if best is None or (occluded, length) < best[:2]:
            best = (occluded, length, dense, points)
        if sight is None:
            break
    occluded, length, dense, points = best
    times = time_path(scene, dense, config, None if points is None else points[:, 8])
    lap('timing')
    return outcome(True, positions=dense.tolist(), times=times,
                   length=length, occluded_fraction=occluded, paths_tried=tried,
                   sight_fractions=fractions)
