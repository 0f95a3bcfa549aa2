# SPDX-License-Identifier: Apache-2.0
"""
arm_planner: OMPL RRT-Connect for Baxter's right arm around the person, and the map.

Plan requests come as JSON on /arm_planner/request and are answered on /arm_planner/result
with a timed joint trajectory (or the reason it is infeasible). The person is the latest
/user/occupancy; the start is the latest /robot/joint_states unless the request gives one.
Reachability maps for a template are built for the person now seen, or loaded from the
cache, on /arm_planner/reachability_request. A request names a template; the planner knows
those of the package's config/templates and the one its operator gave at start-up (the
``template`` parameter), and never reads a file a message names.

Planning and maps run one at a time on a worker thread of the node's own, with what the
callbacks last received copied when the request came; the executor thread only takes
messages in. So the node is spun like every other (BAXTER_DRESSING_EXECUTOR), not by a
MultiThreadedExecutor, whose every wake-up costs about a millisecond of CPU: the planner
hears /robot/joint_states at 100 Hz and vision's frames at 30 Hz (both times the real-time
factor in simulation).
"""

import collections
import math
import pathlib
import threading

from baxter_dressing.core.poses import PoseGoal
from baxter_dressing.core.records import (
    decode, encode, PlanRequestRecord, PlanResultRecord, ReachabilityRecord,
    ReachabilityRequestRecord, RecordError)
from baxter_dressing.core.templates import load_template, TemplateError
from baxter_dressing.nodes.common import (
    declare, GuardedNode, LATCHED, RateLimitedLog, RELIABLE, run, SENSOR_IN, StartupError)
from baxter_dressing.nodes.conversions import (
    cloud_to_points, HandMatcher, pose_array_to_parts, stamp_seconds)
from baxter_dressing.planning.planner import plan, PlannerConfig, seed_ompl
from baxter_dressing.planning.reachability import (
    build_map, cache_key, goal_points, Grid, load_cached, person_signature, save_cached)
from baxter_dressing.planning.scene import COLLISION_BACKENDS, PlanningScene
from baxter_dressing.resources import config_path, named_config, urdf_path
from baxter_dressing.storage.constraint_store import default_database_path
from geometry_msgs.msg import PoseArray
import numpy as np
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import String


HEAD_FRAMES = 15  # half a second of frames
HEAD_STILL_DISTANCE = 0.03  # m between frames: the head moved, start the average again
MAX_OCCUPANCY_POINTS = 200_000
MAX_COORDINATE = 5.0  # m: nothing the arm can meet is further from the base
MAX_MAP_ANSWERS = 32  # repeated map requests answered from memory
# Requests waiting for the worker at most; a flood drops the oldest, as a keep-last reader
# would (the executive asks again for what it still needs).
MAX_WAITING_REQUESTS = 16
WORKER_STOP_SECONDS = 3.0  # s a plan or map under way is waited for at shutdown


def load_templates(extra=''):
    """
    Return {name: (Template, YAML text)}: config/templates, and ``extra`` (a name or path).

    Raise StartupError naming the file when one cannot be read.
    """
    paths = sorted(config_path('templates').glob('*.yaml'))
    if extra:
        paths.append(named_config(extra, 'templates'))
    templates = {}
    for path in paths:
        try:
            template = load_template(path)
            templates[template.name] = (template, pathlib.Path(path).read_text('utf-8'))
        except (TemplateError, OSError, UnicodeDecodeError) as error:
            raise StartupError(f'arm planner not started: template {path}: {error}') from None
    return templates


class ArmPlanner(GuardedNode):
    """The arm planner node."""

    NODE_NAME = 'arm_planner'

    def __init__(self):
        """Load the robot model and connect the topics."""
        super().__init__(self.NODE_NAME)
        urdf = declare(self, 'urdf_path', '', 'Baxter URDF; empty: the one in the package')
        arm = declare(self, 'arm', 'right', 'The arm that dresses', choices=('right', 'left'))
        clearance = declare(self, 'clearance', 0.05,
                            'Margin (m) kept from the person except near the goal',
                            low=0.0, high=0.5)
        approach = declare(self, 'approach_radius', 0.2,
                           'Within this distance (m) of the goal or start the margin is off',
                           low=0.0, high=1.0)
        head_clearance = declare(
            self, 'head_clearance', 0.015,
            'Margin (m) the links behind the hand keep from the head, even at the goal',
            low=0.0, high=0.2)
        backend = declare(self, 'collision_backend', 'spheres',
                          'Collision checks: spheres (spheres and distance grids, compiled '
                          'with numba; the default), pybullet (the reference) or numpy (the '
                          'same rules batched, in closed form)',
                          choices=COLLISION_BACKENDS)
        self.config = PlannerConfig(
            time_budget=declare(self, 'time_budget', 1.0, 'Seconds to find a path',
                                low=0.01, high=60.0),
            ik_attempts=declare(self, 'ik_attempts', 60, 'IK tries per goal', low=1, high=10000),
            tip_speed=declare(self, 'tip_speed', 0.25,
                              'Gripper speed limit (m/s); ISO 10218-1 reduced speed',
                              low=0.01, high=1.0),
            velocity_scale=declare(self, 'velocity_scale', 0.8,
                                   'Fraction of the joint velocity limits used',
                                   low=0.01, high=1.0),
            reference_recheck=declare(self, 'reference_recheck', True,
                                      'With a batched backend (numpy, spheres), pybullet '
                                      'checks the final path once more (with the compiled '
                                      'spheres, its states within 5 mm of a rule)'),
            sight_paths=declare(self, 'sight_paths', 3,
                                'Valid paths planned at most to take the one that blocks '
                                "the camera's view of head and torso least (1: the first)",
                                low=1, high=50),
            sight_budget=declare(self, 'sight_budget', 0.1,
                                 'Seconds of planning after which no further path is tried '
                                 'for a clearer view', low=0.0, high=60.0),
            escape_radius=declare(self, 'escape_radius', 0.1,
                                  'From a start touching the person, or up to 5 cm into the '
                                  "robot's own body, states within this many rad of it on "
                                  'every joint may go no deeper into either than it; 0: '
                                  'start_invalid',
                                  low=0.0, high=0.5))
        camera = declare(self, 'kinect_translation', [0.10, 0.0, 0.80],
                         "The camera's position in base (m), from config/kinect.yaml: the "
                         'view of the person that paths keep clear')
        if len(camera) != 3 or not all(math.isfinite(v) for v in camera):
            raise StartupError('arm planner not started: kinect_translation needs three '
                               'finite numbers')
        self.camera = np.array(camera, dtype=float)
        self.voxel_size = declare(self, 'voxel_size', 0.04, 'Edge (m) of /user/occupancy voxels',
                                  low=0.005, high=0.5)
        self.joint_states_timeout = declare(
            self, 'joint_states_timeout', 0.5,
            'Seconds (ROS clock, by arrival) after which the last /robot/joint_states is too '
            'old to plan from: the plan is refused as joint_states_stale', low=0.01,
            high=60.0)
        cache = declare(self, 'reachability_cache', '',
                        'Folder of cached maps; empty: $ROS_HOME/baxter_dressing/reachability')
        resolution = declare(self, 'reachability_resolution', 0.05, 'Map grid spacing (m)',
                             low=0.01, high=0.5)
        self.map_ik_attempts = declare(self, 'reachability_ik_attempts', 10,
                                       'IK tries per map cell', low=1, high=1000)
        seed = declare(self, 'seed', 0, 'Seed of IK sampling and of OMPL', low=0,
                       high=2 ** 31 - 1)
        extra_template = declare(self, 'template', '',
                                 'A template (name or YAML path) to know besides those in '
                                 'config/templates; read at start-up only', read_only=True)
        self.templates = load_templates(extra_template)
        self.grid = Grid(resolution=resolution)
        self.cache_dir = (pathlib.Path(cache) if cache
                          else default_database_path().parent / 'reachability')
        self.urdf = pathlib.Path(urdf) if urdf else urdf_path()
        try:
            seed_ompl(seed + 1)
            self.scene = PlanningScene(self.urdf, arm, clearance, approach, head_clearance,
                                       backend)
        except ValueError as error:
            raise StartupError(f'arm planner not started: {error}') from None
        except Exception as error:  # pybullet raises plain errors for a bad URDF
            raise StartupError(f'arm planner not started: cannot load {self.urdf}: '
                               f'{error}') from None
        self.rng = np.random.default_rng(seed)
        self.map_answers = {}
        self.heads = collections.deque(maxlen=HEAD_FRAMES)
        self.joint_positions = None
        self.joint_states_at = None  # ROS time the last usable /robot/joint_states arrived
        self.voxels = None
        self.parts = None
        self._complaints = RateLimitedLog(self.get_logger())
        self._requests = collections.deque()  # (what, job) for the worker, oldest first
        self._requests_changed = threading.Condition()
        self._stopping = False
        self.result_publisher = self.create_publisher(String, 'arm_planner/result', RELIABLE)
        self.map_publisher = self.create_publisher(String, 'arm_planner/reachability', LATCHED)
        self.create_subscription(JointState, 'robot/joint_states', self.on_joint_states,
                                 SENSOR_IN)
        self.create_subscription(PointCloud2, 'user/occupancy', self.on_occupancy, SENSOR_IN)
        self.hands = HandMatcher()
        self.create_subscription(PoseArray, 'user/joints', self.on_joints, SENSOR_IN)
        self.create_subscription(PoseArray, 'user/body_parts', self.on_body_parts, SENSOR_IN)
        self.create_subscription(String, 'arm_planner/request', self.on_request, RELIABLE)
        self.create_subscription(String, 'arm_planner/reachability_request',
                                 self.on_reachability_request, RELIABLE)
        self._worker = threading.Thread(target=self._work, name='arm_planner worker',
                                        daemon=True)
        self._worker.start()
        self.get_logger().info(f'arm planner for the {arm} arm, {self.urdf}, '
                               f'{backend} collision checks')
        if backend == 'spheres' and not getattr(self.scene.batch, 'compiled', False):
            self.get_logger().warning(
                'numba cannot be imported: the spheres backend runs its numpy path, about '
                '100 ms a plan; install numba (requirements.txt) or set collision_backend '
                'to pybullet')

    def destroy_node(self):
        """Stop the worker (a plan under way may finish), then disconnect pybullet."""
        worker = getattr(self, '_worker', None)
        if worker is not None:
            with self._requests_changed:
                self._stopping = True
                self._requests.clear()
                self._requests_changed.notify()
            worker.join(WORKER_STOP_SECONDS)
        scene = getattr(self, 'scene', None)
        if scene is not None and (worker is None or not worker.is_alive()):
            scene.close()  # else the worker still uses it: the process's exit frees it
        return super().destroy_node()

    # ------------------------------------------------------------------ the worker

    def _submit(self, what, job):
        """Queue ``job()`` for the worker; ``what`` names it in the log."""
        with self._requests_changed:
            if len(self._requests) >= MAX_WAITING_REQUESTS:
                dropped, _ = self._requests.popleft()
                self._complaints.warn('queue', f'dropped {dropped}: {MAX_WAITING_REQUESTS} '
                                               f'requests were waiting for the planner')
            self._requests.append((what, job))
            self._requests_changed.notify()

    def _work(self):
        """Run the queued jobs one at a time until the node stops."""
        while True:
            with self._requests_changed:
                while not self._requests and not self._stopping:
                    self._requests_changed.wait()
                if self._stopping:
                    return
                what, job = self._requests.popleft()
            # Guarded as a callback is: a job that raises is logged, and the worker goes on.
            self._guard(job, what)()

    def _now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def on_joint_states(self, message):
        """Keep the arm's latest joint positions (finite ones of every joint it plans)."""
        positions = dict(zip(message.name, message.position))
        missing = [name for name in self.scene.joint_names if name not in positions]
        if missing:
            self._complaints.warn('joint names', f'rejected joint states: no position of '
                                                 f'{", ".join(missing)} (names and positions '
                                                 f'must pair up; got {len(message.name)} '
                                                 f'names, {len(message.position)} positions)')
            return
        values = [positions[name] for name in self.scene.joint_names]
        if not np.all(np.isfinite(values)) or np.max(np.abs(values)) > 2 * np.pi:
            self._complaints.warn('joints', 'rejected joint states: positions not finite '
                                            'or beyond 2 pi')
            return
        self.joint_positions = values
        self.joint_states_at = self._now()

    def on_occupancy(self, message):
        """Keep the person's latest occupancy."""
        try:
            if message.width * message.height > MAX_OCCUPANCY_POINTS:
                raise ValueError(f'{message.width * message.height} points, more than '
                                 f'{MAX_OCCUPANCY_POINTS}')
            voxels = cloud_to_points(message)
            if voxels.size and np.max(np.abs(voxels)) > MAX_COORDINATE:
                raise ValueError(f'points more than {MAX_COORDINATE:g} m from the base')
            self.voxels = voxels
        except ValueError as error:
            self._complaints.warn('occupancy', f'rejected occupancy: {error}')

    def on_joints(self, message):
        """Keep vision's joints in ``base``: the hands that goals ``at: hand`` are placed at."""
        try:
            self.hands.joints(message)
        except ValueError as error:
            self._complaints.warn('user joints', f'rejected joints: {error}')

    def on_body_parts(self, message):
        """Keep the latest body parts, and the head averaged while it is still."""
        try:
            self.parts = self.hands.with_hands(pose_array_to_parts(message),
                                               stamp_seconds(message.header.stamp))
        except ValueError as error:
            self._complaints.warn('body parts', f'rejected body parts: {error}')
            return
        head = np.asarray(self.parts['head'].position)
        if self.heads and np.linalg.norm(head - self.heads[-1]) > HEAD_STILL_DISTANCE:
            self.heads.clear()
        self.heads.append(head)

    def head_estimate(self):
        """
        Return the head's position: the mean of its recent frames while it is still.

        One frame is off by about a centimetre of tracker noise; the wrist passes within a
        centimetre of the head on the final approach, so the planner averages.
        """
        if not self.heads:
            return None
        return np.mean(self.heads, axis=0)

    def _answer(self, record):
        self._publish(self.result_publisher, record)

    def _publish(self, publisher, record):
        if not self._stopping:  # a plan that ends after shutdown began goes unsaid
            publisher.publish(String(data=encode(record)))

    def on_request(self, message):
        """Check a plan request; the worker plans it with what is known now."""
        try:
            request = decode(message.data, PlanRequestRecord)
            goal = PoseGoal(request.goal['pose'], tuple(request.goal['tolerance']))
        except (RecordError, ValueError) as error:
            self._complaints.warn('request', f'rejected plan request: {error}')
            return
        start = request.start or self.joint_positions
        if start is None:
            self._answer(PlanResultRecord(request.id, False, 'no_joint_states'))
            return
        age = None if request.start else self._now() - self.joint_states_at
        if age is not None and abs(age) > self.joint_states_timeout:
            # Planned from where the arm was, a path's first segment from where it is now
            # would go unchecked: a driver that stopped publishing is not planned for.
            self._complaints.warn('stale joints', f'refused plan {request.id}: the last '
                                                  f'/robot/joint_states is {age:.2f} s old '
                                                  f'(limit {self.joint_states_timeout:g} s)')
            self._answer(PlanResultRecord(request.id, False, 'joint_states_stale'))
            return
        if len(start) != len(self.scene.joints):
            self._answer(PlanResultRecord(request.id, False, 'start_invalid'))
            return
        voxels, head, parts = self.voxels, self.head_estimate(), self.parts
        self._submit(f'plan request {request.id}',
                     lambda: self._plan(request, goal, start, voxels, head, parts))

    def _plan(self, request, goal, start, voxels, head, parts):
        """Plan one request (on the worker) and publish the result."""
        if voxels is not None:
            self.scene.set_person_voxels(voxels, self.voxel_size, head)
        config = self.config
        if request.time_budget > 0.0:
            config = PlannerConfig(**{**config.__dict__, 'time_budget': request.time_budget})
        sight = None
        if parts is not None:
            sight = (self.camera, np.array([
                parts['head'].position if head is None else head,
                parts['torso'].position], dtype=float))
        outcome = plan(self.scene, start, goal, config, self.rng, sight)
        view = (f', {outcome.occluded_fraction:.0%} of it blocking the camera view of the '
                f'person (clearest of {outcome.paths_tried})'
                if outcome.feasible and outcome.occluded_fraction >= 0.0 else '')
        if outcome.escaped_start:
            view += '; it starts touching the person and leaves the contact first'
        self.get_logger().info(
            f'plan {request.id}: {"feasible" if outcome.feasible else outcome.reason} in '
            f'{outcome.planning_time * 1000:.0f} ms ({outcome.checks} checks){view}')
        self._answer(PlanResultRecord(
            request.id, outcome.feasible, outcome.reason, outcome.planning_time,
            list(self.scene.joint_names),
            [{'positions': p, 'time': t} for p, t in zip(outcome.positions, outcome.times)],
            outcome.length, outcome.checks))

    def on_reachability_request(self, message):
        """Check a map request; the worker answers it for the person now seen."""
        try:
            request = decode(message.data, ReachabilityRequestRecord)
        except RecordError as error:
            self._complaints.warn('reachability', f'rejected reachability request: {error}')
            return
        parts, voxels = self.parts, self.voxels
        self._submit(f'reachability request {request.id}',
                     lambda: self._map(request, parts, voxels))

    def _map(self, request, parts, voxels):
        """Publish the reachability map of a template for ``parts`` (on the worker)."""
        if request.template not in self.templates:
            self._complaints.warn('template', f'rejected reachability request: no template '
                                              f'named {request.template!r} (known: '
                                              f'{", ".join(sorted(self.templates))})')
            self._publish(self.map_publisher, ReachabilityRecord(
                request.id, 'head', self.grid.resolution, [],
                detail=f'unknown template {request.template!r}'))
            return
        template, template_text = self.templates[request.template]
        if request.id in self.map_answers:
            # A repeated request (the executive resends until it hears an answer).
            self._publish(self.map_publisher, self.map_answers[request.id])
            return
        if parts is None or voxels is None:
            self._publish(self.map_publisher, ReachabilityRecord(
                request.id, template.anchor_part, self.grid.resolution, [],
                detail='nobody seen yet'))
            return
        unseen = sorted({goal.point for goal in template.goals} - set(parts))
        if unseen:
            # A goal at a hand, and no /user/joints from vision yet: asked again like this.
            self._publish(self.map_publisher, ReachabilityRecord(
                request.id, template.anchor_part, self.grid.resolution, [],
                detail=f'nobody seen yet with the {", ".join(unseen).replace("_", " ")} '
                       f'(/user/joints)'))
            return
        signature = person_signature(parts, voxels, template.anchor_part,
                                     goal_points(template))
        key = cache_key(self.urdf.read_text(), template_text, self.grid,
                        self.scene.goal_settings())
        feasible = load_cached(self.cache_dir, key, signature)
        cached = feasible is not None
        seconds = 0.0
        if not cached:
            feasible, statistics = build_map(self.scene, template, parts, voxels,
                                             self.voxel_size, self.grid, self.rng,
                                             self.map_ik_attempts,
                                             stop=lambda: self._stopping)
            if feasible is None:
                return  # the node is stopping: the map is left unmade and uncached
            seconds = statistics['seconds']
            try:
                save_cached(self.cache_dir, key, signature, feasible, statistics,
                            {'template': template.name})
            except OSError as error:
                self.get_logger().warning(f'reachability map not cached: {error}')
        self.get_logger().info(f'reachability of {template.name}: {len(feasible.positions)} '
                               f'feasible cells ({"cached" if cached else f"{seconds:.1f} s"})')
        detail = '' if len(feasible.positions) else (
            f'no place on the map where the {template.name} goals can be reached for this '
            f'person (their body is in the way of every approach)')
        answer = ReachabilityRecord(request.id, feasible.anchor_part, feasible.resolution,
                                    feasible.positions.tolist(), seconds, cached, detail)
        self.map_answers[request.id] = answer
        while len(self.map_answers) > MAX_MAP_ANSWERS:
            del self.map_answers[next(iter(self.map_answers))]
        self._publish(self.map_publisher, answer)


def main(args=None):
    """Run the arm_planner node; planning has its own worker thread."""
    run(ArmPlanner, args)


if __name__ == '__main__':
    main()
