# SPDX-License-Identifier: Apache-2.0
"""
dressing_benchmark_planning: the arm planner's speed on a fixed, seeded set of goals.

Plans the hat goal from the neutral pose for simulated people of both heights standing and
one seated, on a grid of positions in front of the robot, with each collision backend
(numpy, pybullet and spheres, each in a process of its own: run after the other two in one
process, the spheres' median was 0.5 ms higher), and prints: the success rate on goals with
an IK solution, median and 95th-percentile planning time of feasible goals, the median time
of each stage (IK, the approach's pre-goal, RRT-Connect, shortening, re-checking, pybullet's
re-check of a batched backend's path, time-parameterization), the time to declare a goal
infeasible, IK on its own, state checks per second one at a time and in batches, path
length, and the reachability map's build time and size. Targets on a two-core machine
(issue 16): median <= 5 ms, p95 <= 30 ms, >= 500,000 state checks per second in batches,
the 1.62 m person's map in < 0.5 s.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

from baxter_dressing.bringup_description import camera_pose
from baxter_dressing.core.body import body_parts_from_skeleton
from baxter_dressing.core.occupancy import occupancy_voxels
from baxter_dressing.core.templates import instantiate, load_template
from baxter_dressing.planning.planner import plan, PlannerConfig, seed_ompl
from baxter_dressing.planning.reachability import build_map, Grid
from baxter_dressing.planning.scene import COLLISION_BACKENDS, PlanningScene
from baxter_dressing.resources import config_path, urdf_path
from baxter_dressing.robot_model import NEUTRAL_POSITIONS
from baxter_dressing.sim.human_model import local_skeleton, skeleton_in_base
import numpy as np

PEOPLE = ((1.62, 'standing'), (1.83, 'standing'), (1.75, 'seated'))
STAGES = ('ik', 'approach', 'setup', 'rrt', 'shorten', 'recheck', 'reference_recheck',
          'line_of_sight', 'timing')
SINGLE_CHECKS, BATCH_CHECKS = 5000, 20000
BATCH_SIZES = (20, 1000)  # an RRT-Connect edge; a large batch


def percentile(values, q):
    """Return the q-th percentile of values, or nan when there are none."""
    return float(np.percentile(values, q)) if len(values) else float('nan')


def goals():
    """Yield (joints, hat goal) of the benchmark's people and places."""
    template = load_template(config_path('templates', 'hat.yaml'))
    for height, posture in PEOPLE:
        local = local_skeleton(height, posture)
        for x in np.arange(0.7, 1.51, 0.1):
            for y in (-0.3, 0.0, 0.3):
                joints = skeleton_in_base(local, (x, y), math.pi)
                (goal,) = instantiate(template, body_parts_from_skeleton(joints))
                yield joints, goal


def sight_of(joints):
    """Return (camera, targets): config/kinect.yaml's camera and this person's head, torso."""
    camera, _, _ = camera_pose(config_path('kinect.yaml'))
    parts = body_parts_from_skeleton(joints)
    return (np.array(camera, dtype=float),
            np.array([parts['head'].position, parts['torso'].position], dtype=float))


def checks_per_second(scene, rng):
    """Return {'single': ..., 'batch <n>': ...} state checks per second, random states."""
    scene.set_person_joints(skeleton_in_base(local_skeleton(1.62), (0.9, 0.0), math.pi))
    scene.set_endpoints(None, None)
    figures = {}
    states = rng.uniform(scene.lower, scene.upper, size=(SINGLE_CHECKS, 7))
    began = time.perf_counter()
    for state in states:
        scene.valid(state, check_limits=False)
    figures['single'] = SINGLE_CHECKS / (time.perf_counter() - began)
    for size in BATCH_SIZES:
        states = rng.uniform(scene.lower, scene.upper, size=(BATCH_CHECKS, 7))
        began = time.perf_counter()
        for first in range(0, BATCH_CHECKS, size):
            scene.valid_batch(states[first:first + size], check_limits=False)
        figures[f'batch {size}'] = BATCH_CHECKS / (time.perf_counter() - began)
    return figures


def run_backend(backend, seed=0, repeats=1, time_budget=1.0, sight_paths=1):
    """Run the benchmark with one collision backend (OMPL seeded before); return figures."""
    rng = np.random.default_rng(seed)
    scene = PlanningScene(urdf_path(), collision_backend=backend)
    template = load_template(config_path('templates', 'hat.yaml'))
    config = PlannerConfig(time_budget=time_budget, sight_paths=sight_paths)
    feasible_times, infeasible_times, lengths, reasons = [], [], [], {}
    blocked = []
    stages = {stage: [] for stage in STAGES}
    ik_found, ik_none = [], []
    attempted = solved = 0
    try:
        for joints, goal in goals():
            scene.set_person_joints(joints)
            for _ in range(repeats):
                outcome = plan(scene, NEUTRAL_POSITIONS, goal, config, rng, sight_of(joints))
                if outcome.feasible:
                    feasible_times.append(outcome.planning_time)
                    blocked.append(outcome.occluded_fraction)
                    lengths.append(outcome.length)
                    for stage in STAGES:
                        stages[stage].append(outcome.stages.get(stage, 0.0))
                    solved += 1
                    attempted += 1
                else:
                    reasons[outcome.reason] = reasons.get(outcome.reason, 0) + 1
                    infeasible_times.append(outcome.planning_time)
                    attempted += outcome.reason != 'no_ik'
            # IK on its own: the planner's call, for the same goal once more.
            scene.set_endpoints(NEUTRAL_POSITIONS, goal.pose.position)
            began = time.perf_counter()
            found = scene.solve_ik(goal, rng, config.ik_attempts, config.ik_solutions,
                                   seeds=[NEUTRAL_POSITIONS])
            (ik_found if found else ik_none).append(time.perf_counter() - began)
        checks = checks_per_second(scene, rng)
        joints = skeleton_in_base(local_skeleton(1.62), (1.3, 0.0), math.pi)
        feasible, statistics = build_map(
            scene, template, body_parts_from_skeleton(joints), occupancy_voxels(joints, 0.05),
            0.05, Grid(), rng)
    finally:
        scene.close()
    return {
        'goals': len(feasible_times) + len(infeasible_times),
        'goals_with_ik': attempted, 'solved': solved,
        'success_rate': solved / attempted if attempted else float('nan'),
        'feasible_median_ms': 1000 * percentile(feasible_times, 50),
        'feasible_p95_ms': 1000 * percentile(feasible_times, 95),
        'stage_median_ms': {stage: 1000 * percentile(values, 50)
                            for stage, values in stages.items()},
        'infeasible_median_ms': 1000 * percentile(infeasible_times, 50),
        'infeasible_reasons': reasons,
        'ik_alone_median_ms': {'solved': 1000 * percentile(ik_found, 50),
                               'unsolved': 1000 * percentile(ik_none, 50)},
        'checks_per_second': checks,
        'path_length_median_rad': percentile(lengths, 50),
        'sight_paths': sight_paths,
        'view_blocked_median': percentile(blocked, 50),
        'view_blocked_mean': float(np.mean(blocked)) if blocked else float('nan'),
        'map_build_s': statistics['seconds'], 'map_cells': statistics['cells'],
        'map_feasible_cells': statistics['feasible'],
    }


def rows(figures):
    """Return [(name, value text)] of one backend's figures."""
    stage = figures['stage_median_ms']
    checks = figures['checks_per_second']
    return [
        ('goals planned', f'{figures["goals"]}'),
        ('goals with an IK solution', f'{figures["goals_with_ik"]}'),
        ('success rate on those', f'{100 * figures["success_rate"]:.1f} %'),
        ('feasible: median planning time', f'{figures["feasible_median_ms"]:.1f} ms'),
        ('feasible: 95th percentile', f'{figures["feasible_p95_ms"]:.1f} ms'),
    ] + [(f'  stage median: {name}', f'{stage[name]:.2f} ms') for name in STAGES] + [
        ('infeasible: median time to say so', f'{figures["infeasible_median_ms"]:.1f} ms'),
        ('infeasible reasons', json.dumps(figures['infeasible_reasons'])),
        ('IK alone: median, goal solved', f'{figures["ik_alone_median_ms"]["solved"]:.1f} ms'),
        ('IK alone: median, no solution',
         f'{figures["ik_alone_median_ms"]["unsolved"]:.1f} ms'),
    ] + [(f'state checks per second, {name}', f'{value:.0f}') for name, value in
         checks.items()] + [
        ('median path length', f'{figures["path_length_median_rad"]:.2f} rad'),
        (f'view of head and torso blocked (clearest of {figures["sight_paths"]}): median',
         f'{100 * figures["view_blocked_median"]:.1f} % of the path'),
        ('  mean', f'{100 * figures["view_blocked_mean"]:.1f} % of the path'),
        ('reachability map (hat, 1.62 m)', f'{figures["map_feasible_cells"]} of '
                                           f'{figures["map_cells"]} cells in '
                                           f'{figures["map_build_s"]:.2f} s'),
    ]


def run_isolated(backend, args):
    """Return run_backend's figures for ``backend``, measured in a process of its own."""
    with tempfile.TemporaryDirectory(prefix='baxter_dressing_benchmark_') as folder:
        path = os.path.join(folder, 'figures.json')
        completed = subprocess.run(
            [sys.executable, '-m', 'baxter_dressing.tools.benchmark_planning', '--backend',
             backend, '--seed', str(args.seed), '--repeats', str(args.repeats),
             '--sight-paths', str(args.sight_paths), '--json', path],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if completed.returncode != 0:
            raise SystemExit(f'dressing_benchmark_planning: the {backend} backend failed:\n'
                             f'{completed.stderr[-3000:]}')
        with open(path, encoding='utf-8') as stream:
            return json.load(stream)[backend]


def main(argv=None):
    """Print the benchmark's figures (and write them as JSON with --json)."""
    parser = argparse.ArgumentParser(prog='dressing_benchmark_planning',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--repeats', type=int, default=1, help='plans per goal')
    parser.add_argument('--backend', choices=COLLISION_BACKENDS + ('all', 'both'),
                        default='all', help='collision backend(s) to measure (default all; '
                        'both is the old name of all)')
    parser.add_argument('--sight-paths', type=int, default=1,
                        help='valid paths planned at most for the clearest camera view '
                             '(arm_planner uses 3; 1, the default, measures planning alone)')
    parser.add_argument('--json', help='also write the figures to this file')
    args = parser.parse_args(argv)
    backends = (COLLISION_BACKENDS if args.backend in ('all', 'both')
                else (args.backend,))
    # On shared cores the figures depend on what else runs: the load is printed with them.
    load_before = os.getloadavg()[0]
    if args.sight_paths < 1:
        parser.error('--sight-paths must be at least 1')
    if len(backends) > 1:
        figures = {backend: run_isolated(backend, args) for backend in backends}
    else:
        seed_ompl(args.seed + 1)  # once: OMPL's generator cannot be seeded again
        figures = {backends[0]: run_backend(backends[0], args.seed, args.repeats,
                                            sight_paths=args.sight_paths)}
    load_after = os.getloadavg()[0]
    table = {backend: rows(values) for backend, values in figures.items()}
    names = [name for name, _ in table[backends[0]]]
    width = max(len(name) for name in names)
    print(f'{"":<{width}}  ' + '  '.join(f'{backend:>28}' for backend in backends))
    for index, name in enumerate(names):
        print(f'{name:<{width}}  ' + '  '.join(
            f'{table[backend][index][1]:>28}' for backend in backends))
    print(f'load average (1 min) at the start and the end: {load_before:.1f}, '
          f'{load_after:.1f} on {os.cpu_count()} cores')
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as stream:
            json.dump({**figures, 'load_average': [load_before, load_after]}, stream,
                      indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
