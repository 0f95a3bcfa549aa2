# SPDX-License-Identifier: Apache-2.0
"""
The reachability map: the paper's set of known feasible poses (section 3.4).

For a template and a person, the map holds the positions of the template's anchor body part
(the head for the hat), on a grid in x and y at the person's own anchor height, from which
every goal of the template has two distinct collision-free IK solutions in the planner's
own model (one lucky solution marks a cell the planner will not reliably use). The
person, as vision sees them (occupancy voxels and body parts), is moved to each cell.

Maps are cached on disk under a key of the URDF, the template, the grid and the planning
scene's settings that decide a goal's validity (its head clearance), so a change to any of
them rebuilds the map. Each map also records the shape of the person it was built for (the
anchor's height, the body's extent and the arm points, relative to the anchor); a cached map
serves a person whose shape is within ``SIGNATURE_TOLERANCE`` of it. Tolerances, not rounding:
a person seen with the camera's noise near a rounding boundary would otherwise miss their
own map every other run and get one built from another noisy view.
"""

from dataclasses import asdict, dataclass
import hashlib
import json
import pathlib
import time

from baxter_dressing.core.body import ARM_POINTS
from baxter_dressing.core.repositioning import FeasibleSet
from baxter_dressing.core.templates import instantiate
from baxter_dressing.storage.private_files import write_private_file
import numpy as np

CACHE_VERSION = 6

# How far (m) a person may differ from the person a map was built for and still use it: the
# anchor's height, each bound of the body's extent, each coordinate of an arm point.
SIGNATURE_TOLERANCE = {'anchor_z': 0.025, 'extent': 0.1, 'points': 0.05}


@dataclass(frozen=True)
class Grid:
    """Where the map looks: x and y ranges of the anchor part in base (m), and the spacing."""

    x_min: float = 0.4
    x_max: float = 1.4
    y_min: float = -0.6
    y_max: float = 0.5
    resolution: float = 0.05

    def cells(self, z):
        """Return the (N, 3) cell centres at height z."""
        xs = np.arange(self.x_min, self.x_max + 1e-9, self.resolution)
        ys = np.arange(self.y_min, self.y_max + 1e-9, self.resolution)
        return np.array([(x, y, z) for x in xs for y in ys])


def person_signature(parts, voxels, anchor_part, points=()):
    """
    Return the shape of the person (m, to the millimetre) relative to the anchor part.

    ``points``: the arm points the template's goals are placed at (``at: hand``, ``at:
    shoulder``; see ``goal_points``): where the hands are held (hanging, bent, crossed)
    decides where those goals are, and the person's build where the shoulders are. Other
    points are not part of the shape: the hat's map does not depend on them.
    """
    anchor = np.asarray(parts[anchor_part].position, dtype=float)
    relative = np.asarray(voxels, dtype=float).reshape(-1, 3) - anchor
    extent = (np.round(relative.min(axis=0), 3).tolist() + np.round(relative.max(axis=0), 3)
              .tolist()) if len(relative) else []
    signature = {'anchor_z': round(float(anchor[2]), 3), 'extent': extent}
    named = {name: np.round(np.asarray(parts[name].position, dtype=float) - anchor, 3).tolist()
             for name in sorted(set(points) & set(parts))}
    if named:
        signature['points'] = named
    return signature


def goal_points(template):
    """Return the arm points (right_hand, left_shoulder...) the template's goals are at."""
    names = {name for names in ARM_POINTS.values() for name in names.values()}
    return sorted({goal.point for goal in template.goals} & names)


def signature_distance(built_for, seen):
    """
    Return how far ``seen`` is from ``built_for`` in tolerances (<= 1 matches), or None.

    None when the two cannot be compared: another set of arm points or a missing extent.
    """
    try:
        if len(built_for['extent']) != len(seen['extent']) or set(
                built_for.get('points', {})) != set(seen.get('points', {})):
            return None
        deviations = [abs(float(built_for['anchor_z']) - float(seen['anchor_z']))
                      / SIGNATURE_TOLERANCE['anchor_z']]
        deviations += [abs(float(a) - float(b)) / SIGNATURE_TOLERANCE['extent']
                       for a, b in zip(built_for['extent'], seen['extent'])]
        for name, point in seen.get('points', {}).items():
            deviations += [abs(float(a) - float(b)) / SIGNATURE_TOLERANCE['points']
                           for a, b in zip(built_for['points'][name], point, strict=True)]
    except (KeyError, TypeError, ValueError):
        return None
    return max(deviations)


def cache_key(urdf_text, template_text, grid, scene_settings=None):
    """
    Return the cache key (hex) of the maps of a template; ``scene_settings`` is a dict.

    The person is not in the key: ``load_cached`` picks among the key's maps by shape.
    """
    text = json.dumps({'version': CACHE_VERSION, 'urdf': hashlib.sha256(
        urdf_text.encode()).hexdigest(), 'template': hashlib.sha256(
        template_text.encode()).hexdigest(), 'grid': asdict(grid),
        'scene': scene_settings or {}}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def build_map(scene, template, parts, voxels, voxel_size, grid, rng, ik_attempts=20,
              stop=None):
    """
    Return (FeasibleSet, statistics) for ``template`` and this person.

    ``stop()`` is asked before each cell: True abandons the map, which returns (None,
    statistics), so that a node shutting down does not wait for seconds of IK.
    """
    began = time.perf_counter()
    anchor = np.asarray(parts[template.anchor_part].position)
    voxels = np.asarray(voxels).reshape(-1, 3)
    feasible = []
    cells = grid.cells(float(anchor[2]))
    # Neighbouring cells have neighbouring solutions: IK seeded from a neighbour's solution
    # succeeds where random seeds rarely do (the sweep goes along y, then x).
    found = {}
    scene.set_person_voxels(voxels, voxel_size, head=parts['head'].position)
    for cell in cells:
        if stop is not None and stop():
            scene.move_person((0.0, 0.0, 0.0))
            return None, {'cells': len(cells), 'feasible': len(feasible), 'stopped': True,
                          'seconds': time.perf_counter() - began}
        offset = cell - anchor
        moved = {name: pose.translated(offset) for name, pose in parts.items()}
        scene.move_person(offset)
        if not scene.person_clear_of_robot():
            continue  # the person cannot stand inside the pedestal
        key = tuple(np.round(cell[:2] / grid.resolution).astype(int))
        seeds = [solution for dx, dy in ((0, -1), (-1, 0), (-1, -1), (-1, 1))
                 for solution in found.get((key[0] + dx, key[1] + dy), [])]
        reachable = True
        solutions = []
        for goal in instantiate(template, moved):
            scene.set_endpoints(None, goal.pose.position)
            # Two distinct solutions, not one lucky one: a cell the planner can use reliably.
            goal_solutions = scene.solve_ik(goal, rng, attempts=ik_attempts + len(seeds),
                                            wanted=2, seeds=seeds)
            if len(goal_solutions) < 2:
                reachable = False
                break
            solutions = solutions or goal_solutions
        if reachable:
            feasible.append(cell)
            found[key] = solutions
    scene.move_person((0.0, 0.0, 0.0))
    statistics = {'cells': len(cells), 'feasible': len(feasible),
                  'seconds': time.perf_counter() - began}
    return FeasibleSet(template.anchor_part, np.array(feasible).reshape(-1, 3),
                       grid.resolution), statistics


def _map_files(cache_dir, key):
    return sorted(pathlib.Path(cache_dir).glob(f'reachability-{key}-*.json'))


def load_cached(cache_dir, key, signature):
    """
    Return the cached FeasibleSet of ``key`` built for the person nearest ``signature``.

    Only maps whose person is within ``SIGNATURE_TOLERANCE`` count; None when there is none.
    Unreadable files are passed over (the map is then built again and written beside them).
    """
    best, best_distance = None, None
    for path in _map_files(cache_dir, key):
        try:
            data = json.loads(path.read_text(encoding='utf-8'))
            distance = signature_distance(data['person'], signature)
            if distance is None or distance > 1.0 or (
                    best_distance is not None and distance >= best_distance):
                continue
            best = FeasibleSet(data['anchor_part'], np.array(
                data['positions'], dtype=float).reshape(-1, 3), float(data['resolution']))
            best_distance = distance
        except (OSError, ValueError, KeyError, TypeError):
            continue
    return best


def save_cached(cache_dir, key, signature, feasible, statistics, about=None):
    """
    Write the map of ``key`` for the person of ``signature`` (atomically); return its path.

    ``about`` says what it is of, for people (the template's name).
    """
    person = hashlib.sha256(json.dumps(signature, sort_keys=True).encode()).hexdigest()[:12]
    # A map is keyed by the shape of a person: private, like everything about them.
    return write_private_file(cache_dir, f'reachability-{key}-{person}.json', json.dumps({
        'version': CACHE_VERSION, 'about': about or {}, 'person': signature,
        'anchor_part': feasible.anchor_part, 'resolution': feasible.resolution,
        'positions': feasible.positions.tolist(), 'statistics': statistics}), replace=True)
