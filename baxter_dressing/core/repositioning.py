# SPDX-License-Identifier: Apache-2.0
"""
Choosing where to ask the person to go, and how to ask (Klee et al., section 3.4).

``select_pose`` samples a new pose for the template's anchor body part (the head for the
hat) from the set of known feasible poses, keeping only those at which the whole person,
moved there, satisfies every active constraint. ``plan_interactions`` turns the move into
requests: x first, then y, then z, then rotation.
"""

from dataclasses import dataclass
import math

from baxter_dressing.core.actions import MotionRequest
from baxter_dressing.core.body import heading
from baxter_dressing.core.constraints import parts_satisfy
from baxter_dressing.core.geometry import wrap_angle
import numpy as np

SELECTION_STRATEGIES = ('nearest', 'uniform')


@dataclass(frozen=True)
class FeasibleSet:
    """
    Known feasible poses of one anchor body part: an (N, 3) array of positions in base.

    ``resolution`` is the grid spacing (m) the set was computed at; a pose whose grid
    neighbours in x and y are all feasible is *interior* and preferred, because the planner
    fails most often at the edge of the reachable space.
    """

    anchor_part: str
    positions: np.ndarray
    resolution: float

    def __post_init__(self):
        positions = np.asarray(self.positions, dtype=float).reshape(-1, 3)
        if not np.all(np.isfinite(positions)):
            raise ValueError('feasible positions must be finite')
        if self.resolution <= 0.0:
            raise ValueError('resolution must be positive')
        object.__setattr__(self, 'positions', positions)

    def interior_mask(self):
        """Return a boolean mask of the positions whose four xy neighbours are feasible."""
        cells = {tuple(key) for key in np.round(self.positions / self.resolution).astype(int)}
        mask = np.zeros(len(self.positions), dtype=bool)
        keys = np.round(self.positions / self.resolution).astype(int)
        for index, (i, j, k) in enumerate(keys):
            mask[index] = all((i + di, j + dj, k) in cells
                              for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)))
        return mask


def moved_whole_body(parts, anchor_part, target_position):
    """Return every body part translated so the anchor part lands on ``target_position``."""
    offset = np.asarray(target_position, dtype=float) - np.asarray(parts[anchor_part].position)
    return {name: pose.translated(offset) for name, pose in parts.items()}


def _nearest_on_the_way(points, moves, target):
    """
    Return, for each of the (n, 3) ``moves``, how near any of ``points`` comes to ``target``.

    Every point goes in a straight line from where it is to where the move puts it, so a
    part that would pass through the target is as near as zero, wherever it ends.
    """
    to_target = np.asarray(target, dtype=float) - points  # (m, 3)
    lengths = np.maximum((moves ** 2).sum(axis=1), 1e-12)  # (n,)
    along = np.clip(np.einsum('nk,mk->nm', moves, to_target) / lengths[:, None], 0.0, 1.0)
    gaps = to_target[None, :, :] - along[:, :, None] * moves[:, None, :]  # (n, m, 3)
    return np.sqrt((gaps ** 2).sum(axis=2)).min(axis=1)


def select_pose(feasible, parts, active, rng, strategy='nearest', min_move=0.08,
                z_weight=3.0, excluded=(), exclusion_radius=0.05, keep_clear=None):
    """
    Pick a target position for the anchor part, or return None when none fits.

    A candidate qualifies when the person moved there satisfies every active constraint,
    it is at least ``min_move`` from where the anchor is now, and it is further than
    ``exclusion_radius`` from every ``excluded`` position (poses that already failed).
    With ``keep_clear`` = (points, clearance), every part and hand of the moved person must
    also stay ``clearance`` from each point (one, or (k, 3)) all the way there, or no nearer
    than the nearest is now: a gripper and wrist holding a garment on the person, who is not
    walked into or past them.
    ``nearest`` picks the qualifying interior pose with the smallest move (z weighted by
    ``z_weight``, since changing height is hard for a seated person); ``uniform`` samples
    uniformly among them, as the paper does. Both fall back to edge poses when no interior
    pose qualifies.
    """
    if strategy not in SELECTION_STRATEGIES:
        raise ValueError(f'unknown selection strategy {strategy!r}; expected one of '
                         f'{", ".join(SELECTION_STRATEGIES)}')
    if len(feasible.positions) == 0:
        return None
    current = np.asarray(parts[feasible.anchor_part].position)
    weights = np.array([1.0, 1.0, z_weight])
    moves = np.sqrt((((feasible.positions - current) * weights) ** 2).sum(axis=1))
    qualifies = np.zeros(len(feasible.positions), dtype=bool)
    excluded = [np.asarray(position, dtype=float) for position in excluded]
    clear = np.ones(len(feasible.positions), dtype=bool)
    seen = np.array([pose.position for pose in parts.values()], dtype=float).reshape(-1, 3)
    seen = seen[np.all(np.isfinite(seen), axis=1)]
    if keep_clear is not None and len(seen):
        held = np.asarray(keep_clear[0], dtype=float).reshape(-1, 3)
        clearance = float(keep_clear[1])
        nearest_now = float(np.linalg.norm(seen[:, None] - held[None], axis=2).min())
        nearest = np.min([_nearest_on_the_way(seen, feasible.positions - current, point)
                          for point in held], axis=0)
        clear = nearest >= min(clearance, nearest_now) - 1e-9
    for index, position in enumerate(feasible.positions):
        if moves[index] < min_move or not clear[index]:
            continue
        if any(np.linalg.norm(position - other) <= exclusion_radius for other in excluded):
            continue
        qualifies[index] = parts_satisfy(
            active, moved_whole_body(parts, feasible.anchor_part, position))
    if not qualifies.any():
        return None
    interior = qualifies & feasible.interior_mask()
    pool = interior if interior.any() else qualifies
    choices = np.flatnonzero(pool)
    if strategy == 'uniform':
        return tuple(feasible.positions[choices[rng.randrange(len(choices))]])
    best = choices[np.argmin(moves[choices])]
    return tuple(feasible.positions[best])


def _rounded(amount, step):
    return round(round(amount / step) * step, 6)


def plan_interactions(anchor_pose, target_position, target_yaw=None, body_part='torso',
                      min_translation=0.04, min_turn_degrees=10.0, step=0.01):
    """
    Return the requests that move the anchor from ``anchor_pose`` to the target.

    Order: x, then y, then z, then rotation. Moves smaller than ``min_translation`` metres
    (or ``min_turn_degrees``) are not asked for; amounts are rounded to ``step`` metres and
    whole degrees.
    """
    requests = []
    current = np.asarray(anchor_pose.position)
    target = np.asarray(target_position, dtype=float)
    for axis, (decrease, increase) in enumerate(
            (('forwards', 'backwards'), ('left', 'right'), ('down', 'up'))):
        delta = float(target[axis] - current[axis])
        amount = _rounded(abs(delta), step)
        if abs(delta) >= min_translation and amount > 0.0:
            requests.append(MotionRequest(increase if delta > 0 else decrease, body_part, amount))
    if target_yaw is not None:
        turn = math.degrees(wrap_angle(target_yaw - heading(anchor_pose)))
        if abs(turn) >= min_turn_degrees:
            requests.append(MotionRequest('turn_left' if turn > 0 else 'turn_right', body_part,
                                          float(round(abs(turn)))))
    return requests
