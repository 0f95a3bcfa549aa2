# SPDX-License-Identifier: Apache-2.0
"""
Batched collision checking with spheres and distance grids: thousands of states a millisecond.

The planning scene's rules (scene.py), as batch_collision.py checks them in closed form, with
the robot and the person turned into lookups, as VAMP (Thomason et al., 2024) checks
sphere-approximated robots:

- the dressing arm is a set of spheres that covers its fused capsules, its hand (a
  cylinder) and its fingers (a box): along a capsule of radius r, spheres of radius
  sqrt(r^2 + (s/2)^2) at spacing s cover it, so a sphere clear of something means the link
  is too;
- the robot's fixed parts (torso, pedestal, head, the other arm at rest) are a grid of
  their exact distances, made once per process; a sphere whose centre p lies nearest the
  grid node c is clear by at least D(c) - |p - c| (a distance is 1-Lipschitz), so the
  lookup is never above the true distance;
- the person's voxel columns are a grid of distances to the columns' axes, made when the
  person is set (about 10 ms), looked up the same way; the head is a sphere, measured
  exactly;
- the dressing arm against itself: its capsules against each other in closed form, and a
  sphere around the hand and one around the fingers against them.

Every answer errs the safe way (a test compares with pybullet on thousands of random
states): what the sphere cover adds (SPHERE_SPACING), the grid's node distance (at most
half a cell's diagonal) and ``margin`` are all on the side of "collision". Everything is
float32 arrays laid out components first, (sphere, xyz, state), so each step is one numpy
call on contiguous rows. The person's columns, head and the rules near the motion's ends
are those of BatchCollision, whose set-up this class shares.
"""

import functools
import math

from baxter_dressing.core.occupancy import HEAD_RADIUS as PERSON_HEAD_RADIUS
from baxter_dressing.planning.batch_collision import (
    BatchCollision, box_point_distances, CAPSULE_LINKS, cylinder_point_distances, link_pairs,
    MARGIN)
from baxter_dressing.robot_model import (
    arm_chain_batch, CAPSULE_RADIUS, chain_transforms, FINGERS_SIZE, GRIPPER_TIP_OFFSET,
    HAND_LENGTH, HAND_OFFSET, HAND_RADIUS, HEAD_RADIUS, HEAD_SPHERES, LOWER_LIMITS,
    NEUTRAL_POSITIONS, PEDESTAL_BOX, TORSO_BOX, UPPER_LIMITS)
import numpy as np

GRID_STEP = 0.01  # m between the nodes of the robot's fixed parts' distance grid
SPHERE_SPACING = 0.6  # spheres along a capsule, this many of its radius apart
FINGER_SPHERES = (3, 2)  # spheres across the fingers' box: along the hand's y and z axes
ROUNDING = 1e-4  # m added to every threshold: float32 round-off on coordinates of metres
FAR = np.float32(1.0e3)  # distance where a grid does not reach (sentinel node)
HALF_DIAGONAL = math.sqrt(3.0) / 2.0
# The most nodes of a person's grid (some 3 m x 3 m x 3 m at 2 cm; a person takes 0.3 M).
PERSON_GRID_NODES = 4_000_000


# ---------------------------------------------------------------------- the arm's spheres

def capsule_spheres(length, radius, spacing=SPHERE_SPACING):
    """
    Return (fractions along the segment, sphere radius) of spheres covering a capsule.

    The ends are centres, the rest evenly between, at most ``spacing`` times the radius
    apart; each sphere's radius reaches the capsule's surface midway between two centres.
    """
    count = max(2, int(math.ceil(length / (spacing * radius))) + 1) if length > 0 else 1
    step = length / (count - 1) if count > 1 else 0.0
    return np.linspace(0.0, 1.0, count), math.hypot(radius, step / 2.0)


def _arm_spheres():
    """
    Return the dressing arm's spheres as weights on its chain's points.

    Points (arm_chain_batch's origins, then the hand's x, y and z axes from its origin): 0-6
    the links, 7 the hand, 8 the tip, 9-11 hand origin plus each axis. Returns (weights
    (S, 12), radii (S,), owners (S,): the CAPSULE_LINKS index, 7 the hand, 8 the fingers)
    and the capsules' (start weights, end weights, radii).
    """
    wrist_end = 1.0 - CAPSULE_RADIUS['wrist'] / HAND_OFFSET[2]
    starts, ends, capsule_radii = [], [], []
    for index, link in enumerate(CAPSULE_LINKS):
        start = np.zeros(12)
        start[index] = 1.0
        end = np.zeros(12)
        if index < 6:
            end[index + 1] = 1.0
        else:  # the wrist's capsule ends a radius short of the hand, as capsules.py fuses it
            end[6], end[7] = 1.0 - wrist_end, wrist_end
        starts.append(start)
        ends.append(end)
        capsule_radii.append(CAPSULE_RADIUS[link])
    weights, radii, owners = [], [], []
    lengths = _capsule_lengths()
    for index, (start, end, radius) in enumerate(zip(starts, ends, capsule_radii)):
        fractions, sphere_radius = capsule_spheres(lengths[index], radius)
        for fraction in fractions:
            weights.append((1.0 - fraction) * start + fraction * end)
            radii.append(sphere_radius)
            owners.append(index)

    weights.append(_in_hand(0.0, 0.0, HAND_LENGTH / 2.0))
    radii.append(math.hypot(HAND_RADIUS, HAND_LENGTH / 2.0))
    owners.append(7)
    across, up = FINGER_SPHERES
    half = np.array(FINGERS_SIZE) / 2.0
    piece = np.array([half[0], half[1] / across, half[2] / up])
    for j in range(across):
        for k in range(up):
            y = -half[1] + (2 * j + 1) * piece[1]
            z = HAND_LENGTH + (2 * k + 1) * piece[2]
            weights.append(_in_hand(0.0, y, z))
            radii.append(float(np.linalg.norm(piece)))
            owners.append(8)
    return ((np.array(weights), np.array(radii), np.array(owners)),
            (np.array(starts), np.array(ends), np.array(capsule_radii)))


def _in_hand(x, y, z):
    """Return the chain-point weights of the point (x, y, z) in the hand's frame."""
    point = np.zeros(12)
    point[7], point[9], point[10], point[11] = 1.0 - x - y - z, x, y, z
    return point


def _capsule_lengths():
    """Return the lengths (m) of the dressing arm's seven capsules."""
    origins, _ = arm_chain_batch([NEUTRAL_POSITIONS])
    lengths = [float(np.linalg.norm(origins[i + 1, :, 0] - origins[i, :, 0])) for i in range(6)]
    lengths.append(HAND_OFFSET[2] - CAPSULE_RADIUS['wrist'])
    return lengths


# ---------------------------------------------------------------------- distance grids

class DistanceGrid:
    """
    Distances (m) sampled on a regular grid, looked up as lower bounds.

    ``values`` (fields, nx, ny, nz): one or more fields on the same nodes. The grid must
    reach ``cap`` beyond what it describes, with values capped there, so that a point
    outside it is clear of everything in it (it reads FAR). ``exact`` lower bounds subtract
    each point's own distance to its node; otherwise half a cell's diagonal, the most it
    can be (a little more conservative, a third quicker).
    """

    def __init__(self, low, step, values, exact=True):
        """Wrap ``values`` on nodes ``low + index * step``."""
        # A layer of FAR nodes below the first on each axis: truncation takes a point a
        # little below the grid (and any further below) there.
        values = np.pad(np.asarray(values, dtype=np.float32), ((0, 0), (1, 0), (1, 0), (1, 0)),
                        constant_values=FAR)
        self.low = np.asarray(low, dtype=np.float32) - np.float32(step)
        self.step = float(step)
        self.exact = bool(exact)
        self.shape = tuple(int(n) for n in values.shape[1:])
        self.fields = values.shape[0]
        self.size = int(np.prod(self.shape))
        # A sentinel node after the fields, where points outside the grid look.
        self.values = np.concatenate([values.ravel(), [FAR]]).astype(np.float32)
        self.strides = (np.int32(self.shape[1] * self.shape[2]), np.int32(self.shape[2]))

    def lower_bounds(self, points, field_offsets=0, offset=None):
        """
        Return distances no greater than the true ones at ``points`` (S, 3, N).

        ``field_offsets`` is field index times ``size``, an int or an (S, 1) array (see
        offsets); ``offset`` (3, 1) or (3, N) moves the grid (the person moved after it
        was made), for all points or for each state.
        """
        low = self.low[:, None] if offset is None else self.low[:, None] + offset
        scaled = (points - low) * np.float32(1.0 / self.step)
        # Truncation rounds a non-negative coordinate to the nearest node, and anything
        # below to node 0, of the FAR layer; beyond the grid's far side is outside.
        index = (scaled + np.float32(0.5)).astype(np.int32)
        inside = ((index[:, 0].view(np.uint32) < self.shape[0])
                  & (index[:, 1].view(np.uint32) < self.shape[1])
                  & (index[:, 2].view(np.uint32) < self.shape[2]))
        flat = index[:, 0] * self.strides[0] + index[:, 1] * self.strides[1] + index[:, 2]
        flat += field_offsets
        flat = np.where(inside, flat, np.int32(self.fields * self.size))
        if not self.exact:
            return self.values.take(flat) - np.float32(HALF_DIAGONAL * self.step)
        apart = scaled - index.astype(np.float32)
        away = np.sqrt(np.einsum('sdn,sdn->sn', apart, apart)) * np.float32(self.step)
        return self.values.take(flat) - away

    def offsets(self, fields):
        """Return the (S, 1) field offsets of lower_bounds for field indices (S,)."""
        return (np.asarray(fields, dtype=np.int32) * self.size).reshape(-1, 1)


def _node_ranges(low, step, shape, box_low, box_high):
    """Return index slices of the grid nodes within [box_low, box_high]."""
    first = np.maximum(np.floor((np.asarray(box_low) - low) / step).astype(int), 0)
    last = np.minimum(np.ceil((np.asarray(box_high) - low) / step).astype(int) + 1, shape)
    return tuple(slice(a, b) for a, b in zip(first, last))


def _nodes(low, step, ranges):
    """Return the (K, 3) positions of the grid nodes in ``ranges`` (three slices)."""
    axes = [low[d] + step * np.arange(ranges[d].start, ranges[d].stop) for d in range(3)]
    grid = np.meshgrid(*axes, indexing='ij')
    return np.stack([g.ravel() for g in grid], axis=1)


def _point_segment_distances(points, a, b):
    """Return distances from ``points`` (K, 3) to the segment a-b."""
    direction = b - a
    length_squared = float(direction @ direction)
    t = np.zeros(len(points)) if length_squared == 0.0 else np.clip(
        (points - a) @ direction / length_squared, 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * direction), axis=1)


@functools.lru_cache(maxsize=4)
def static_grids(arm, step, cap):
    """
    Return (DistanceGrid, {frozenset of link names: field index}) of the robot's fixed parts.

    One field per set of fixed links that some link of the dressing arm is checked against
    (link_pairs: the links inside the torso are not checked against it). Each field holds
    the exact distance to the nearest of its links' shapes, up to ``cap``. Made once per
    process for each arm: about a second.
    """
    checker = BatchCollision(arm)
    other = checker.other
    shapes = {}  # link name: (box low, box high, point distance function)
    for index, box in enumerate((TORSO_BOX, PEDESTAL_BOX)):
        centre = checker.box_centres[index]
        half = checker.box_halves[index]
        shapes[('torso', 'pedestal')[index]] = [(centre - half, centre + half, functools.partial(
            _box_distances, centre=centre, half=half))]
    shapes['head'] = [(np.array(c) - HEAD_RADIUS, np.array(c) + HEAD_RADIUS, functools.partial(
        _ball_distances, centre=np.array(c), radius=HEAD_RADIUS)) for c in HEAD_SPHERES]
    for index, link in enumerate(CAPSULE_LINKS):
        a, b = checker.static_starts[index], checker.static_ends[index]
        radius = checker.static_radii[index]
        shapes[f'{other}_{link}'] = [(np.minimum(a, b) - radius, np.maximum(a, b) + radius,
                                      functools.partial(_capsule_distances, a=a, b=b,
                                                        radius=radius))]
    hand_centre, hand_axis = checker.other_hand
    reach = math.hypot(HAND_RADIUS, HAND_LENGTH / 2.0)
    shapes[f'{other}_hand'] = [(hand_centre - reach, hand_centre + reach, functools.partial(
        _cylinder_distances, centre=hand_centre, axis=hand_axis))]
    centre, rotation = checker.box_centres[2], checker.box_rotations[2]
    reach = float(np.linalg.norm(checker.box_halves[2]))
    shapes[f'{other}_gripper_base'] = [(centre - reach, centre + reach, functools.partial(
        _rotated_box_distances, centre=centre, rotation=rotation, half=checker.box_halves[2]))]
    sets = {}
    for a, b in link_pairs():
        for own, fixed in ((a, b), (b, a)):
            if own.startswith(f'{arm}_') and not fixed.startswith(f'{arm}_'):
                sets.setdefault(own, set()).add(fixed)
    fields = sorted({frozenset(names) for names in sets.values()}, key=sorted)
    everything = [entry for entries in shapes.values() for entry in entries]
    low = np.min([entry[0] for entry in everything], axis=0) - cap
    high = np.max([entry[1] for entry in everything], axis=0) + cap
    shape = np.ceil((high - low) / step).astype(int) + 1
    values = np.full((len(fields),) + tuple(shape), cap, dtype=np.float32)
    for name, entries in shapes.items():
        chosen = [index for index, names in enumerate(fields) if name in names]
        for box_low, box_high, distances in entries:
            ranges = _node_ranges(low, step, shape, box_low - cap, box_high + cap)
            measured = distances(_nodes(low, step, ranges)).reshape(
                [r.stop - r.start for r in ranges]).astype(np.float32)
            for index in chosen:
                np.minimum(values[(index,) + ranges], measured, out=values[(index,) + ranges])
    return (DistanceGrid(low, step, values, exact=False),
            {names: i for i, names in enumerate(fields)})


def _box_distances(points, centre, half):
    outside = np.maximum(np.abs(points - centre) - half, 0.0)
    return np.linalg.norm(outside, axis=1)


def _rotated_box_distances(points, centre, rotation, half):
    return box_point_distances(points[None], centre[None], rotation[None], half[None])[0]


def _ball_distances(points, centre, radius):
    return np.linalg.norm(points - centre, axis=1) - radius


def _capsule_distances(points, a, b, radius):
    return _point_segment_distances(points, a, b) - radius


def _cylinder_distances(points, centre, axis):
    return cylinder_point_distances(points[None], centre[None], axis[None],
                                    np.array([HAND_RADIUS]), np.array([HAND_LENGTH / 2.0]))[0]


def person_grid(boxes, voxel_size, cap):
    """
    Return a DistanceGrid of distances to the axes of the person's voxel columns, or None.

    ``boxes`` [(centre, half extents)] as person_columns gives them, on the voxel lattice;
    nodes are half a voxel apart with the columns' axes on nodes, so a node's distance to
    an axis is a table lookup in x and y. Distances are exact up to ``cap``. Voxels spread
    wider than a person (a malformed cloud) get nodes a voxel apart, the bound looser;
    beyond PERSON_GRID_NODES even then, a ValueError says so.
    """
    if not boxes:
        return None
    centres = np.array([centre for centre, _ in boxes], dtype=float)
    halves = np.array([half for _, half in boxes], dtype=float)
    bottoms, tops = centres[:, 2] - halves[:, 2], centres[:, 2] + halves[:, 2]
    for step in (voxel_size / 2.0, voxel_size):
        reach = int(math.ceil(cap / step))
        low = np.array([centres[:, 0].min() - reach * step,
                        centres[:, 1].min() - reach * step, bottoms.min() - cap])
        high = np.array([centres[:, 0].max() + reach * step,
                         centres[:, 1].max() + reach * step, tops.max() + cap])
        shape = np.rint((high - low) / step).astype(int) + 1
        if np.prod(shape) <= PERSON_GRID_NODES:
            break
    else:
        raise ValueError(f"the person's voxels span {np.round(high - low, 1).tolist()} m: "
                         f"more than the spheres backend's grid of {PERSON_GRID_NODES} nodes "
                         'covers')
    squared = np.full(tuple(shape), cap * cap)
    offsets = np.arange(-reach, reach + 1) * step
    across = offsets[:, None] ** 2 + offsets[None, :] ** 2
    columns = np.rint((centres[:, :2] - low[:2]) / step).astype(int)
    heights = low[2] + step * np.arange(shape[2])
    for (i, j), bottom, top in zip(columns, bottoms, tops):
        first = max(int(math.floor((bottom - cap - low[2]) / step)), 0)
        last = min(int(math.ceil((top + cap - low[2]) / step)) + 1, shape[2])
        z = heights[first:last]
        vertical = np.maximum(np.maximum(bottom - z, z - top), 0.0) ** 2
        window = squared[i - reach:i + reach + 1, j - reach:j + reach + 1, first:last]
        np.minimum(window, across[:, :, None] + vertical[None, None, :], out=window)
    return DistanceGrid(low, step, np.sqrt(squared)[None].astype(np.float32))


def _sphere_groups(weights, owners, arm):
    """
    Return the spheres' groups for the compiled checks: (first, centre weights, offsets).

    A group is one owner's spheres (a link's, the hand's, the fingers'), consecutive in
    the sphere arrays: ``first`` (G + 1,) indexes them. Its centre is the mean of their
    chain-point weights (G, 12); ``offsets`` (S,) is each sphere's distance from its
    group's centre (m). Both are fixed in the owner's frame, so the distance is the same in
    every state: it is measured on random states, and a group whose spheres it finds
    moving relative to the centre gets offsets of inf (never judged as a group).
    """
    owners = np.asarray(owners)
    first = np.concatenate([[0], np.flatnonzero(np.diff(owners)) + 1, [len(owners)]])
    if len(np.unique(owners)) != len(first) - 1:
        raise ValueError("each owner's spheres must be consecutive")
    weights = np.asarray(weights, dtype=float)
    centre_weights = np.array([weights[a:b].mean(axis=0) for a, b in zip(first[:-1], first[1:])])
    states = np.random.default_rng(0).uniform(LOWER_LIMITS, UPPER_LIMITS, size=(16, 7))
    origins, hand = arm_chain_batch(np.vstack([NEUTRAL_POSITIONS, states]), arm)
    points = np.concatenate([origins, origins[7][None] + hand], axis=0).reshape(12, -1)
    count = origins.shape[2]
    spheres = (weights @ points).reshape(-1, 3, count)
    centres = (centre_weights @ points).reshape(-1, 3, count)
    group = np.repeat(np.arange(len(first) - 1), np.diff(first))
    distances = np.linalg.norm(spheres - centres[group], axis=1)  # (S, states)
    rigid = np.ptp(distances, axis=1) < 1e-9
    offsets = np.where(rigid, distances.max(axis=1) + 1e-6, np.inf)
    return first.astype(np.int64), centre_weights, offsets


def _same_point(a, b):
    """Return True when a and b are both None or the same point."""
    return (a is None) == (b is None) and (a is None or np.array_equal(np.asarray(a, float), b))


# ---------------------------------------------------------------------- the checker

class SphereCollision(BatchCollision):
    """
    The planning scene's validity rules for many states at once: spheres and grids.

    ``valid``, ``first_invalid`` and ``valid_at`` run compiled (compiled_spheres.py, state by
    state, microseconds each) when numba is there and ``compiled`` is True; the numpy path
    (one batch, about 0.3 ms a call) stays as the reference the tests compare with.
    """

    def __init__(self, arm='right', clearance=0.05, approach_radius=0.2, head_clearance=0.015,
                 margin=MARGIN, grid_step=GRID_STEP):
        """Set up the arm's spheres and the robot's fixed parts' grid (cached per process)."""
        # Imported here: numba takes 0.3 s to import, which only this backend needs.
        from baxter_dressing.planning import compiled_spheres
        self._compiled_checks = compiled_spheres
        self.compiled = compiled_spheres.available()
        (weights, radii, self.sphere_owners), capsules = _arm_spheres()
        self.sphere_weights = weights.astype(np.float32)
        self.sphere_radii = radii.astype(np.float32)
        self.person = None
        super().__init__(arm, clearance, approach_radius, head_clearance, margin)
        self.capsule_weights = np.vstack(capsules[:2]).astype(np.float32)  # starts, then ends
        self._capsule_radii = capsules[2]
        grid_step = float(grid_step)
        if grid_step <= 0.0:
            raise ValueError('grid_step must be > 0')
        cap = float(radii.max()) + margin + ROUNDING + HALF_DIAGONAL * grid_step + 0.01
        self.static, fields = static_grids(arm, grid_step, round(cap, 4))
        owner_links = [f'{arm}_{link}' for link in CAPSULE_LINKS] + [
            f'{arm}_hand', f'{arm}_gripper_base']
        sets = {}
        for a, b in link_pairs():
            for own, fixed in ((a, b), (b, a)):
                if own.startswith(f'{arm}_') and not fixed.startswith(f'{arm}_'):
                    sets.setdefault(own, set()).add(fixed)
        self.sphere_fields = self.static.offsets(
            [fields[frozenset(sets[owner_links[owner]])] for owner in self.sphere_owners])
        self.static_thresholds = (self.sphere_radii + np.float32(margin + ROUNDING))[:, None]
        self._own_pairs()
        self._kernel_arguments = None
        self._rows = None  # the offset and goal rows of a call without its own
        self._limits = np.ascontiguousarray([self.lower, self.upper], dtype=np.float64)
        # The chain-point terms of the spheres, the capsules' ends and the gripper's spheres
        # never change; the kernel's other arguments change with the person and endpoints.
        self._sparse = tuple(compiled_spheres.sparse_terms(weights) for weights in (
            self.sphere_weights, self.capsule_weights, self._own_gripper[0]))
        self._groups = _sphere_groups(weights, self.sphere_owners, self.arm)
        self._sparse += (compiled_spheres.sparse_terms(self._groups[1]),)
        if self.compiled:
            # Compiled (or loaded from numba's cache) now, not inside the first plan's time
            # budget: the first compile on a machine takes seconds.
            self._run_compiled([NEUTRAL_POSITIONS], None, None, False, True)
            self.motion_valid(NEUTRAL_POSITIONS, NEUTRAL_POSITIONS, 1.0)
            self.state_valid(NEUTRAL_POSITIONS)
            self._kernel_arguments = None
            self.checks = 0

    def _own_pairs(self):
        """Index the dressing arm's pairs with itself: capsule pairs, sphere-capsule pairs."""
        own = f'{self.arm}_'
        names = [own + link for link in CAPSULE_LINKS]
        pairs = {tuple(sorted(pair)) for pair in link_pairs()
                 if pair[0].startswith(own) and pair[1].startswith(own)}
        capsule_pairs = sorted((names.index(a), names.index(b)) for a, b in pairs
                               if a in names and b in names)
        # Against its own links the hand and the fingers are a sphere each (around the hand's
        # cylinder, around the fingers' box: 3.5 cm wider than the box at most), not seven.
        half = np.array(FINGERS_SIZE) / 2.0
        self._own_gripper = (np.array([_in_hand(0.0, 0.0, HAND_LENGTH / 2.0),
                                       _in_hand(0.0, 0.0, HAND_LENGTH + half[2])],
                                      dtype=np.float32),
                             np.array([math.hypot(HAND_RADIUS, HAND_LENGTH / 2.0),
                                       float(np.linalg.norm(half))]))
        sphere_pairs = []
        for sphere, link in ((0, own + 'hand'), (1, own + 'gripper_base')):
            sphere_pairs.extend((sphere, names.index(b)) for pair in sorted(pairs)
                                if link in pair for b in pair if b in names)
        self.own_capsule_pairs = np.array(capsule_pairs).reshape(-1, 2)
        self.own_sphere_pairs = np.array(sphere_pairs).reshape(-1, 2)
        # Each capsule lies within half its length plus its radius of its middle; a pair is
        # measured when those spheres come within the margin (squared distances).
        lengths = np.array(_capsule_lengths())
        around = lengths / 2.0 + self._capsule_radii
        spare = self.margin + ROUNDING
        i, j = self.own_capsule_pairs.T
        self._capsule_limits = (self._capsule_radii[i] + self._capsule_radii[j]
                                + spare).astype(np.float32)
        self._capsule_reach = ((around[i] + around[j] + spare) ** 2).astype(np.float32)[:, None]
        s, j = self.own_sphere_pairs.T
        radii = self._own_gripper[1]
        self._sphere_limits = (radii[s] + self._capsule_radii[j] + spare).astype(np.float32)
        self._sphere_reach = ((radii[s] + around[j] + spare) ** 2).astype(np.float32)[:, None]

    def _person_thresholds(self):
        """
        Set the least distance each sphere keeps from a column axis and the head's centre.

        (S, 1) arrays, far from the motion's ends and near them; the columns' without their
        radius (set_person_columns adds it), the head's squared. Near the ends the hand and
        fingers may touch: their thresholds there cannot be missed.
        """
        gripper = (self.sphere_owners >= 7)[:, None]
        base = (self.sphere_radii + np.float32(self.margin + ROUNDING))[:, None]
        self._column_base = (base + np.float32(self.clearance),
                             np.where(gripper, np.float32(-FAR), base))
        head = base + np.float32(PERSON_HEAD_RADIUS)
        self.head_needed = ((head + np.float32(max(self.clearance, self.head_clearance))) ** 2,
                            np.where(gripper, np.float32(-1.0),
                                     (head + np.float32(self.head_clearance)) ** 2))

    def set_person_columns(self, boxes, voxel_size, head):
        """Replace the person with column boxes [(centre, half)] and a head centre."""
        self._kernel_arguments = self._rows = None
        super().set_person_columns(boxes, voxel_size, head)
        cap = (float(self.sphere_radii.max()) + self.column_radius + self.clearance
               + self.margin + ROUNDING + HALF_DIAGONAL * voxel_size / 2.0 + 0.01)
        self.person = person_grid(boxes, voxel_size, cap)
        # The box around the columns' axes: no point nearer an axis than to the box.
        axes = np.array([(centre[0], centre[1], centre[2] + sign * half[2])
                         for centre, half in boxes for sign in (-1.0, 1.0)],
                        dtype=float).reshape(-1, 3)
        self._axes_box = ((axes.min(axis=0), axes.max(axis=0)) if len(axes) else None)
        self._person_thresholds()
        radius = np.float32(self.column_radius)
        self.column_needed = tuple(threshold + radius for threshold in self._column_base)

    def _free(self, states, offsets=None, goals=None):
        """
        Return (N,) True where states inside the limits collide with nothing.

        ``offsets`` (N, 3) moves the person for each state instead of move_person's offset,
        ``goals`` (N, 3) is each state's goal position instead of set_endpoints' (the
        reachability map checks every cell's answers at once).
        """
        origins, hand = arm_chain_batch(states, self.arm, np.float32)
        points = np.empty((12, 3, origins.shape[2]), dtype=np.float32)
        points[:9] = origins
        points[9:] = origins[7] + hand
        count = points.shape[2]
        flat = points.reshape(12, -1)
        centres = (self.sphere_weights @ flat).reshape(-1, 3, count)
        free = np.all(self.static.lower_bounds(centres, self.sphere_fields)
                      >= self.static_thresholds, axis=0)
        free &= ~self._own_collision(flat, centres, count)
        near = np.zeros(count, bool)
        tips = origins[8]
        goals = self.goal_position if goals is None else np.asarray(goals, float).T
        for point in (goals, self.start_position):
            if point is not None:
                point = np.asarray(point, np.float32)
                away = tips - (point[:, None] if point.ndim == 1 else point)
                near |= (away[0] * away[0] + away[1] * away[1] + away[2] * away[2]
                         <= np.float32(self.approach_radius ** 2))
        offset = (self.offset[:, None] if offsets is None
                  else np.asarray(offsets, float).T).astype(np.float32)
        anywhere_near = near.any()
        if self.person is not None:
            far, close = self.column_needed
            needed = np.where(near, close, far) if anywhere_near else far
            free &= np.all(self.person.lower_bounds(centres, 0, offset) >= needed, axis=0)
        if self._head is not None:
            away = centres - (self._head.astype(np.float32)[:, None] + offset)
            far, close = self.head_needed
            needed = np.where(near, close, far) if anywhere_near else far
            free &= np.all(np.einsum('sdn,sdn->sn', away, away) >= needed, axis=0)
        return free

    def set_endpoints(self, start_tip=None, goal_position=None):
        """Say where the tip is at the start and the goal, for the relaxed checks near both."""
        if (_same_point(start_tip, self.start_position)
                and _same_point(goal_position, self.goal_position)):
            return  # as they are: the compiled checks' arguments stand
        self._kernel_arguments = self._rows = None
        super().set_endpoints(start_tip, goal_position)

    def _arguments(self, band=0.0):
        """
        Return compiled_spheres.check_states' arguments after ``check_limits``.

        ``band`` (m) is added to every distance a sphere or capsule must keep (clear_by).
        """
        if self._kernel_arguments is None:
            self._kernel_arguments = {}
        if band in self._kernel_arguments:
            return self._kernel_arguments[band]
        mount, origins = chain_transforms(self.arm)
        wide = functools.partial(np.ascontiguousarray, dtype=np.float64)
        static = self.static
        person = self.person
        head = getattr(self, '_head', None)
        empty = np.zeros(1, dtype=np.float32)
        none = np.zeros(3)
        far = np.zeros(len(self.sphere_radii))
        columns = (self.column_needed if person is not None else (far, far))
        heads = (self.head_needed if head is not None else (far, far))
        start = self.start_position

        def more(distances):
            return wide(distances).ravel() + band

        def more_squared(squares):  # a negative square (touching allowed) stays as it is
            squares = wide(squares).ravel()
            return np.where(squares < 0.0, squares,
                            (np.sqrt(np.maximum(squares, 0.0)) + band) ** 2)

        self._kernel_arguments[band] = (
            wide(mount), wide(origins), wide(HAND_OFFSET), float(GRIPPER_TIP_OFFSET),
            *self._sparse[0], static.values,
            wide(static.low), static.step, np.array(static.shape, dtype=np.int64),
            np.ascontiguousarray(self.sphere_fields.ravel(), dtype=np.int64),
            more(self.static_thresholds),
            *self._sparse[1],
            np.ascontiguousarray(self.own_capsule_pairs, dtype=np.int64),
            more(self._capsule_limits), *self._sparse[2],
            np.ascontiguousarray(self.own_sphere_pairs, dtype=np.int64),
            more(self._sphere_limits), none if start is None else wide(start),
            start is not None, float(self.approach_radius) ** 2,
            empty if person is None else person.values,
            none if person is None else wide(person.low),
            1.0 if person is None else person.step,
            np.ones(3, dtype=np.int64) if person is None else np.array(person.shape,
                                                                       dtype=np.int64),
            person is not None, more(columns[0]), more(columns[1]),
            none if head is None else wide(head), head is not None,
            more_squared(heads[0]), more_squared(heads[1]),
            *self._group_arguments(more(columns[0]), more(columns[1]),
                                   more_squared(heads[0]), more_squared(heads[1])))
        return self._kernel_arguments[band]

    def _group_arguments(self, column_far, column_close, head_far, head_close):
        """
        Return check_states' group arguments for these (banded) per-sphere thresholds.

        A group's threshold is the largest of its spheres' plus their distance from its
        centre; the head's are squares per sphere (negative: touching allowed) and
        distances per group (-inf: none of the group must keep away).
        """
        first, _, offsets = self._groups
        starts = first[:-1]

        def columns(needed):
            return np.maximum.reduceat(needed + offsets, starts)

        def heads(squares):
            distances = np.where(squares < 0.0, -np.inf,
                                 np.sqrt(np.maximum(squares, 0.0)) + offsets)
            return np.maximum.reduceat(distances, starts)

        if getattr(self, '_axes_box', None) is None:
            low, high = np.zeros(3), np.zeros(3)
        else:
            low, high = self._axes_box
        return (first, *self._sparse[3], columns(column_far), columns(column_close),
                heads(head_far), heads(head_close), low, high)

    def move_person(self, offset):
        """Shift the person last set by ``offset`` (m, in base) from where they were set."""
        super().move_person(offset)
        self._rows = None

    def _kernel_rows(self):
        """Return the compiled checks' (1, 3) person offset and goal (NaN: none) rows."""
        if self._rows is None or self._rows[2] is not self.goal_position:
            goal = self.goal_position
            self._rows = (np.asarray(getattr(self, 'offset', np.zeros(3)),
                                     dtype=np.float64).reshape(1, 3),
                          (np.full((1, 3), np.nan) if goal is None
                           else np.asarray(goal, dtype=np.float64).reshape(1, 3)), goal)
        return self._rows[:2]

    def _run_compiled(self, states, offsets, goals, stop_at_first, check_limits, band=0.0):
        """Check ``states`` compiled; return (validity (N,), how many were checked)."""
        states = np.ascontiguousarray(states, dtype=np.float64).reshape(-1, 7)
        if offsets is None or goals is None:
            rows = self._kernel_rows()
            offsets = rows[0] if offsets is None else offsets
            goals = rows[1] if goals is None else goals
        out = np.empty(len(states), dtype=bool)
        checked = self._compiled_checks.check_states(
            states, np.ascontiguousarray(offsets, dtype=np.float64),
            np.ascontiguousarray(goals, dtype=np.float64), stop_at_first, out,
            self._limits, check_limits, *self._arguments(band))
        return out, checked

    def valid(self, states, check_limits=True):
        """
        Return (N,) True where the dressing arm at ``states`` (N, 7) collides with nothing.

        As BatchCollision.valid (NaN or infinite angles never valid), compiled when it can.
        """
        if not self.compiled:
            return super().valid(states, check_limits)
        valid, checked = self._run_compiled(states, None, None, False, bool(check_limits))
        self.checks += checked
        return valid

    def clear_by(self, states, band):
        """
        Return (N,) True where ``states`` are valid with ``band`` (m) to spare on every rule.

        Each sphere and capsule keeps ``band`` more from the robot's fixed parts, the arm's
        own links, the person's columns and head than ``valid`` asks (where the gripper may
        touch, it still may). A state clear by more than the sphere model can err (the
        kinematics' TIP_DISAGREEMENT, float32 round-off) is valid by any exact check of the
        same shapes, which is how the planner spares pybullet's re-check of such states.
        Without numba no state is said to be clear.
        """
        states = np.asarray(states, dtype=float).reshape(-1, 7)
        if not self.compiled:
            return np.zeros(len(states), dtype=bool)  # none spared: every state re-checked
        valid, _ = self._run_compiled(states, None, None, False, True, float(band))
        return valid

    def state_valid(self, state, check_limits=True):
        """Return True when the one state ``state`` (7 joint positions) is valid, as ``valid``."""
        if not self.compiled:
            return bool(self.valid([state], check_limits)[0])
        offsets, goals = self._kernel_rows()
        self.checks += 1
        return bool(self._compiled_checks.check_state(
            np.asarray(state, dtype=np.float64), offsets, goals, self._limits,
            bool(check_limits), *self._arguments()))

    def motion_valid(self, a, b, step):
        """
        Return True when every state from ``a`` to ``b`` (joint positions) is valid.

        The states are a, b and states between at most ``step`` (rad) apart, checked in
        order until one is invalid: one compiled call (first_invalid's verdicts).
        """
        if not self.compiled:
            a = np.asarray(a, dtype=float)
            change = np.asarray(b, dtype=float) - a
            count = max(1, int(math.ceil(math.sqrt(float(change @ change)) / step)))
            return self.first_invalid(a + change * (np.arange(count + 1.0)[:, None] / count)) < 0
        offsets, goals = self._kernel_rows()
        checked, valid = self._compiled_checks.check_motion(
            np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64), float(step),
            offsets, goals, self._limits, *self._arguments())
        self.checks += checked
        return bool(valid)

    def first_invalid(self, states):
        """Return the index of the first invalid state in the sequence, or -1."""
        if not self.compiled:
            return super().first_invalid(states)
        valid, checked = self._run_compiled(states, None, None, True, True)
        self.checks += checked
        return -1 if checked == len(valid) and valid.all() else checked - 1

    def valid_at(self, states, offsets, goals):
        """
        Return (N,) validity of each state with the person moved by its own offset.

        ``offsets`` (N, 3) as move_person's, ``goals`` (N, 3) each state's goal position
        (set_endpoints' goal; the start is set_endpoints' as it is).
        """
        states = np.asarray(states, dtype=float).reshape(-1, 7)
        if self.compiled:
            valid, checked = self._run_compiled(states, np.asarray(offsets, float).reshape(-1, 3),
                                                np.asarray(goals, float).reshape(-1, 3),
                                                False, True)
            self.checks += checked
            return valid
        self.checks += len(states)
        ok = self.within_limits(states)
        if ok.any():
            index = np.flatnonzero(ok)
            ok[index] = self._free(states[index], np.asarray(offsets, float)[index],
                                   np.asarray(goals, float)[index])
        return ok

    def _own_collision(self, flat, centres, count):
        """
        Return (N,) True where the dressing arm meets itself.

        A pair is measured only in the states where the spheres around the two capsules
        (around their middles) or the hand's sphere and the capsule's come within reach.
        """
        ends = (self.capsule_weights @ flat).reshape(2, 7, 3, count)
        middles = (ends[0] + ends[1]) * np.float32(0.5)
        gripper = (self._own_gripper[0] @ flat).reshape(2, 3, count)
        hit = np.zeros(count, bool)
        if len(self.own_capsule_pairs):
            i, j = self.own_capsule_pairs.T
            apart = middles[i] - middles[j]
            k, n = np.nonzero(_dot3(apart, apart) < self._capsule_reach)
            if len(k):
                p = ends[:, i[k], :, n][..., None]  # (K, 2, 3, 1): the capsules' ends
                q = ends[:, j[k], :, n][..., None]
                gaps = _segment_gaps(p[:, 0], p[:, 1], q[:, 0], q[:, 1])
                hit[n[gaps[:, 0] < self._capsule_limits[k]]] = True
        if len(self.own_sphere_pairs):
            i, j = self.own_sphere_pairs.T
            apart = gripper[i] - middles[j]
            k, n = np.nonzero(_dot3(apart, apart) < self._sphere_reach)
            if len(k):
                q = ends[:, j[k], :, n][..., None]
                gaps = _point_gaps(gripper[i[k], :, n][..., None], q[:, 0], q[:, 1])
                hit[n[gaps[:, 0] < self._sphere_limits[k]]] = True
        return hit


def _dot3(a, b):
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]


def _point_gaps(points, a, b):
    """Return distances from points (P, 3, N) to segments a-b (P, 3, N)."""
    direction = b - a
    t = _dot3(points - a, direction) / np.maximum(_dot3(direction, direction), 1e-12)
    t = np.minimum(np.maximum(t, 0.0), 1.0)
    gap = points - a - direction * t[:, None]
    return np.sqrt(_dot3(gap, gap))


def _segment_gaps(p0, p1, q0, q1):
    """Return distances between segments p0-p1 and q0-q1 (P, 3, N), none of zero length."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f = _dot3(d1, d1), _dot3(d2, d2), _dot3(d2, r)
    c, b = _dot3(d1, r), _dot3(d1, d2)
    denominator = a * e - b * b
    parallel = denominator <= 1e-9 * a * e
    s = np.where(parallel, 0.0, np.minimum(np.maximum(
        (b * f - c * e) / np.where(parallel, 1.0, denominator), 0.0), 1.0))
    t = (b * s + f) / e
    t_clamped = np.minimum(np.maximum(t, 0.0), 1.0)
    s = np.where(t == t_clamped, s, np.minimum(np.maximum((b * t_clamped - c) / a, 0.0), 1.0))
    gap = p0 + d1 * s[:, None].astype(p0.dtype) - q0 - d2 * t_clamped[:, None].astype(p0.dtype)
    return np.sqrt(_dot3(gap, gap))
