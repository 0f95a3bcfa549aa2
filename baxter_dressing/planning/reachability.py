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
from baxter_dressing.planning import batch_ik
from baxter_dressing.robot_model import NEUTRAL_POSITIONS, tip_can_reach
from baxter_dressing.storage.private_files import write_private_file
import numpy as np

CACHE_VERSION = 7
# IK rounds of the map: the first from the neutral pose, then from neighbouring cells'
# solutions; (seeds from there at most, random seeds) a goal of a cell in each round.
MAP_ROUNDS = ((1, 2), (4, 1), (4, 1))
MAP_IK_ITERATIONS = 40
DISTINCT = 0.1  # rad: two solutions this far apart (norm) are distinct, as solve_ik's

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

    The person is moved to each cell; a cell where they would overlap the robot, or where
    a goal is beyond any reach of the arm, is out. IK for every goal of the other cells is
    solved at once (batch_ik), in rounds: first from the neutral pose and random seeds,
    then from the solutions of neighbouring cells (neighbouring cells have neighbouring
    solutions). Each goal needs two distinct valid solutions, checked by the scene with the
    person in that cell. ``ik_attempts`` is the most IK runs (seeds) a goal of a cell gets
    in all. ``stop()`` is asked between steps: True abandons the map, which returns (None,
    statistics), so that a node shutting down does not wait for it.
    """
    began = time.perf_counter()
    anchor = np.asarray(parts[template.anchor_part].position)
    voxels = np.asarray(voxels).reshape(-1, 3)
    cells = grid.cells(float(anchor[2]))
    scene.set_person_voxels(voxels, voxel_size, head=parts['head'].position)
    scene.set_endpoints(None, None)  # each answer is judged near its own goal (valid_at)

    def abandoned():
        scene.move_person((0.0, 0.0, 0.0))
        return None, {'cells': len(cells), 'feasible': 0, 'stopped': True,
                      'seconds': time.perf_counter() - began}

    keys = [tuple(np.round(cell[:2] / grid.resolution).astype(int)) for cell in cells]
    if stop is not None and stop():
        return abandoned()
    offsets = cells - anchor
    clear = scene.persons_clear_of_robot(offsets)  # the person cannot stand in the pedestal
    goals = {}  # cell index: its goals
    for index in np.flatnonzero(clear):
        moved = {name: pose.translated(offsets[index]) for name, pose in parts.items()}
        cell_goals = instantiate(template, moved)
        if all(tip_can_reach(goal.pose.position, float(np.linalg.norm(goal.tolerance[:3])),
                             scene.arm) for goal in cell_goals):
            goals[index] = cell_goals
    solutions = {(index, number): [] for index, cell_goals in goals.items()
                 for number in range(len(cell_goals))}
    tried = dict.fromkeys(solutions, 0)
    by_key = {keys[index]: index for index in goals}
    for number_of_round, (seeds_of_round, random_seeds) in enumerate(MAP_ROUNDS):
        if stop is not None and stop():
            return abandoned()
        pending = [entry for entry, found in solutions.items() if len(found) < 2]
        if not pending:
            break
        rows, owners = [], []
        for index, number in pending:
            left = ik_attempts - tried[(index, number)]
            seeds = [np.asarray(NEUTRAL_POSITIONS)] if not number_of_round else [
                solution for dx in (-1, 0, 1) for dy in (-1, 0, 1)
                for solution in solutions.get((by_key.get(
                    (keys[index][0] + dx, keys[index][1] + dy), -1), number), [])]
            seeds = (seeds[:seeds_of_round] + list(rng.uniform(
                scene.lower, scene.upper, size=(random_seeds, 7))))[:max(left, 0)]
            tried[(index, number)] += len(seeds)
            rows.extend(seeds)
            owners.extend([(index, number)] * len(seeds))
        if not rows:
            break
        cell_goals = [goals[index][number] for index, number in owners]
        answers = batch_ik.solve([goal.pose.position for goal in cell_goals],
                                 [goal.pose.orientation for goal in cell_goals],
                                 np.array(rows), scene.arm, MAP_IK_ITERATIONS,
                                 lower=scene.lower, upper=scene.upper)
        good = batch_ik.satisfied(answers, cell_goals, scene.arm)
        chosen = np.flatnonzero(good)
        valid = scene.valid_at(answers[chosen], offsets[[owners[i][0] for i in chosen]],
                               [cell_goals[i].pose.position for i in chosen])
        for i in chosen[valid]:
            found = solutions[owners[i]]
            if all(np.linalg.norm(answers[i] - other) >= DISTINCT for other in found):
                found.append(answers[i])
    feasible = [cells[index] for index, cell_goals in goals.items()
                if all(len(solutions[(index, number)]) >= 2
                       for number in range(len(cell_goals)))]
    scene.move_person((0.0, 0.0, 0.0))
    scene.set_endpoints(None, None)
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
