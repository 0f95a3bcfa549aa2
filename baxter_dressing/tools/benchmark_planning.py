# SPDX-License-Identifier: Apache-2.0
"""
dressing_benchmark_planning: the arm planner's speed on a fixed, seeded set of goals.

Plans the hat goal from the neutral pose for simulated people of both heights standing and
one seated, on a grid of positions in front of the robot, and prints: the success rate on
goals with an IK solution, median and 95th-percentile planning time of feasible goals, the
time to declare a goal infeasible, state-validity checks per second, path length, and the
reachability map's build time and size. Targets on a two-core machine: median < 50 ms,
p95 < 250 ms, infeasible < 200 ms median, >= 20,000 checks per second.
"""

import argparse
import json
import math
import sys
import time

from baxter_dressing.core.body import body_parts_from_skeleton
from baxter_dressing.core.occupancy import occupancy_voxels
from baxter_dressing.core.templates import instantiate, load_template
from baxter_dressing.planning.planner import plan, PlannerConfig, seed_ompl
from baxter_dressing.planning.reachability import build_map, Grid
from baxter_dressing.planning.scene import PlanningScene
from baxter_dressing.resources import config_path, urdf_path
from baxter_dressing.robot_model import NEUTRAL_POSITIONS
from baxter_dressing.sim.human_model import local_skeleton, skeleton_in_base
import numpy as np

PEOPLE = ((1.62, 'standing'), (1.83, 'standing'), (1.75, 'seated'))


def percentile(values, q):
    """Return the q-th percentile of values, or nan when there are none."""
    return float(np.percentile(values, q)) if values else float('nan')


def run_benchmark(seed=0, repeats=1, time_budget=1.0):
    """Run the benchmark; return a dict of figures."""
    seed_ompl(seed + 1)
    rng = np.random.default_rng(seed)
    scene = PlanningScene(urdf_path())
    template = load_template(config_path('templates', 'hat.yaml'))
    config = PlannerConfig(time_budget=time_budget)
    feasible_times, infeasible_times, lengths, reasons = [], [], [], {}
    attempted = solved = 0
    try:
        for height, posture in PEOPLE:
            local = local_skeleton(height, posture)
            for x in np.arange(0.7, 1.51, 0.1):
                for y in (-0.3, 0.0, 0.3):
                    joints = skeleton_in_base(local, (x, y), math.pi)
                    scene.set_person_joints(joints)
                    (goal,) = instantiate(template, body_parts_from_skeleton(joints))
                    for _ in range(repeats):
                        outcome = plan(scene, NEUTRAL_POSITIONS, goal, config, rng)
                        if outcome.feasible:
                            feasible_times.append(outcome.planning_time)
                            lengths.append(outcome.length)
                            solved += 1
                            attempted += 1
                        else:
                            reasons[outcome.reason] = reasons.get(outcome.reason, 0) + 1
                            infeasible_times.append(outcome.planning_time)
                            attempted += outcome.reason != 'no_ik'
        checks = 20000
        states = rng.uniform(scene.lower, scene.upper, size=(checks, 7))
        scene.set_endpoints(None, None)
        began = time.perf_counter()
        for state in states:
            scene.valid(state, check_limits=False)
        checks_per_second = checks / (time.perf_counter() - began)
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
        'infeasible_median_ms': 1000 * percentile(infeasible_times, 50),
        'infeasible_reasons': reasons,
        'checks_per_second': checks_per_second,
        'path_length_median_rad': percentile(lengths, 50),
        'map_build_s': statistics['seconds'], 'map_cells': statistics['cells'],
        'map_feasible_cells': statistics['feasible'],
    }


def main(argv=None):
    """Print the benchmark's figures (and write them as JSON with --json)."""
    parser = argparse.ArgumentParser(prog='dressing_benchmark_planning',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--repeats', type=int, default=1, help='plans per goal')
    parser.add_argument('--json', help='also write the figures to this file')
    args = parser.parse_args(argv)
    figures = run_benchmark(args.seed, args.repeats)
    rows = [
        ('goals planned', f'{figures["goals"]}'),
        ('goals with an IK solution', f'{figures["goals_with_ik"]}'),
        ('success rate on those', f'{100 * figures["success_rate"]:.1f} %'),
        ('feasible: median planning time', f'{figures["feasible_median_ms"]:.1f} ms'),
        ('feasible: 95th percentile', f'{figures["feasible_p95_ms"]:.1f} ms'),
        ('infeasible: median time to say so', f'{figures["infeasible_median_ms"]:.1f} ms'),
        ('infeasible reasons', json.dumps(figures['infeasible_reasons'])),
        ('validity checks per second', f'{figures["checks_per_second"]:.0f}'),
        ('median path length', f'{figures["path_length_median_rad"]:.2f} rad'),
        ('reachability map (hat, 1.62 m)', f'{figures["map_feasible_cells"]} of '
                                           f'{figures["map_cells"]} cells in '
                                           f'{figures["map_build_s"]:.1f} s'),
    ]
    width = max(len(name) for name, _ in rows)
    for name, value in rows:
        print(f'{name:<{width}}  {value}')
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as stream:
            json.dump(figures, stream, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
