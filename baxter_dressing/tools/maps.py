# SPDX-License-Identifier: Apache-2.0
"""
dressing_reachability: build, list and clear the cached reachability maps.

arm_planner builds a map the first time a template is asked for with a person of a new
shape, and keys it by the URDF, the template, the grid, its head clearance and the
person's shape, so a changed URDF or template gets a new map by itself. This command
builds one ahead of time for a user profile's person, with arm_planner's own parameters
(``config/arm_planner.yaml`` or ``--params-file``), rebuilds it with ``--force``, lists
what is cached and clears the cache. Plain Python: no ROS needed.
"""

import argparse
import datetime
import json
import os
import pathlib
import sys

from baxter_dressing.core.body import arm_points
from baxter_dressing.core.occupancy import occupancy_voxels
from baxter_dressing.core.templates import load_template, TemplateError
from baxter_dressing.planning.reachability import (
    build_map, cache_key, CACHE_VERSION, goal_points, Grid, load_cached, person_signature,
    save_cached)
from baxter_dressing.planning.scene import PlanningScene
from baxter_dressing.resources import config_path, named_config, urdf_path
from baxter_dressing.sim.simulated_user import load_profile, ProfileError, SimulatedUser
from baxter_dressing.storage.constraint_store import default_database_path
from baxter_dressing.storage.private_files import PRIVATE_UMASK
import numpy as np
import yaml

EXIT_OK, EXIT_ERROR = 0, 2


def default_cache():
    """Return arm_planner's default cache folder, ``$ROS_HOME/baxter_dressing/reachability``."""
    return default_database_path().parent / 'reachability'


def planner_parameters(path):
    """Return arm_planner's ros__parameters from a parameter file."""
    data = yaml.safe_load(pathlib.Path(path).read_text(encoding='utf-8')) or {}
    try:
        return dict(data['arm_planner']['ros__parameters'])
    except (KeyError, TypeError):
        raise ValueError(f'{path} has no arm_planner: ros__parameters: section') from None


def build(args):
    """Build (or load) the map of one template for one profile's person; print it."""
    parameters = planner_parameters(args.params_file)
    template_path = named_config(args.template, 'templates')
    template = load_template(template_path)
    profile = load_profile(named_config(args.profile, 'users'))
    person = SimulatedUser(profile, np.random.default_rng(0))
    joints = person.resting_joints()
    parts = {**person.body_parts(), **arm_points(joints)}  # for goals at a hand or shoulder
    voxel_size = float(parameters.get('voxel_size', 0.04))
    voxels = occupancy_voxels(joints, voxel_size)
    urdf = pathlib.Path(parameters.get('urdf_path') or urdf_path())
    scene = PlanningScene(urdf, parameters.get('arm', 'right'),
                          float(parameters.get('clearance', 0.05)),
                          float(parameters.get('approach_radius', 0.2)),
                          float(parameters.get('head_clearance', 0.015)),
                          str(parameters.get('collision_backend', 'spheres')))
    try:
        grid = Grid(resolution=float(parameters.get('reachability_resolution', 0.05)))
        signature = person_signature(parts, voxels, template.anchor_part,
                                     goal_points(template))
        key = cache_key(urdf.read_text(encoding='utf-8'),
                        pathlib.Path(template_path).read_text(encoding='utf-8'), grid,
                        scene.goal_settings())
        feasible = None if args.force else load_cached(args.cache, key, signature)
        if feasible is not None:
            print(f'{template.name} for {profile.name}: {len(feasible.positions)} feasible '
                  f'cells, already cached ({key})')
            return EXIT_OK
        rng = np.random.default_rng(int(parameters.get('seed', 0)))
        feasible, statistics = build_map(scene, template, parts, voxels, voxel_size, grid, rng,
                                         int(parameters.get('reachability_ik_attempts', 10)))
    finally:
        scene.close()
    path = save_cached(args.cache, key, signature, feasible, statistics,
                       {'template': template.name})
    print(f'{template.name} for {profile.name}: {statistics["feasible"]} of '
          f'{statistics["cells"]} cells feasible, built in {statistics["seconds"]:.1f} s; '
          f'{path}')
    return EXIT_OK


def cached_maps(folder):
    """Return [(path, data or None)] of the maps in ``folder``, oldest first."""
    paths = sorted(pathlib.Path(folder).glob('reachability-*.json'),
                   key=lambda path: path.stat().st_mtime)
    maps = []
    for path in paths:
        try:
            maps.append((path, json.loads(path.read_text(encoding='utf-8'))))
        except (OSError, ValueError):
            maps.append((path, None))
    return maps


def _metres(value):
    return f'{value:.2f} m' if isinstance(value, (int, float)) else '?'


def list_maps(args):
    """Print the cached maps: what each is of, its size and age."""
    maps = cached_maps(args.cache)
    if not maps:
        print(f'no reachability maps in {args.cache}')
        return EXIT_OK
    for path, data in maps:
        when = datetime.datetime.fromtimestamp(path.stat().st_mtime).strftime('%Y-%m-%d %H:%M')
        if data is None:
            print(f'{path.name}  {when}  unreadable (it will be rebuilt)')
            continue
        about = data.get('about', {})
        person = data.get('person') or about.get('person', {})
        version = data.get('version', CACHE_VERSION)
        stale = '' if version == CACHE_VERSION else f'  stale (version {version}, never used)'
        print(f'{path.name}  {when}  {about.get("template", "?")}, '
              f'{data.get("anchor_part", "?")} at z {_metres(person.get("anchor_z"))}: '
              f'{len(data.get("positions", []))} feasible cells{stale}')
    return EXIT_OK


def clear(args):
    """Delete every cached map, so arm_planner builds each again when next asked."""
    maps = cached_maps(args.cache)
    for path, _ in maps:
        path.unlink()
    for leftover in pathlib.Path(args.cache).glob('reachability-*.tmp'):
        leftover.unlink()
    print(f'removed {len(maps)} reachability maps from {args.cache}')
    return EXIT_OK


def build_parser():
    """Return the argument parser."""
    parser = argparse.ArgumentParser(prog='dressing_reachability',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('--cache', type=pathlib.Path, default=default_cache(),
                        help='the cache folder (default: %(default)s)')
    commands = parser.add_subparsers(dest='command', required=True)
    make = commands.add_parser('build', help="build a profile's map (load it if cached)")
    make.add_argument('--template', default='hat', help='a name in config/templates or a path')
    make.add_argument('--profile', default='standing_162',
                      help='a name in config/users or a path')
    make.add_argument('--force', action='store_true', help='build even if cached')
    make.add_argument('--params-file', default=str(config_path('arm_planner.yaml')),
                      help="arm_planner's parameter file (default: %(default)s)")
    commands.add_parser('list', help='list the cached maps')
    commands.add_parser('clear', help='delete every cached map')
    return parser


def main(argv=None):
    """Run one command; exit 0, or 2 with a message on bad input."""
    args = build_parser().parse_args(argv)
    os.umask(PRIVATE_UMASK)
    command = {'build': build, 'list': list_maps, 'clear': clear}[args.command]
    try:
        return command(args)
    except (OSError, ValueError, ProfileError, TemplateError, yaml.YAMLError) as error:
        print(f'dressing_reachability: {error}', file=sys.stderr)
        return EXIT_ERROR


if __name__ == '__main__':
    sys.exit(main())
