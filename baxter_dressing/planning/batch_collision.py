# SPDX-License-Identifier: Apache-2.0
"""
Batched collision checking in numpy: the planning scene's validity for many states at once.

The same geometry and rules as scene.py's pybullet checks, in closed form. The arm's links
are the fused capsules (segment and radius), the hand a cylinder, the gripper base (the
fingers) a box; the torso and pedestal are boxes, Baxter's head two spheres, the other arm
rests at neutral. The person is the same vertical capsules around voxel columns and the
same head sphere as the planning scene's. Link pairs are those of collision_pairs, derived
here from the link tree by the same rules (a test compares the two lists).

Capsule against capsule is a segment-segment distance. A segment against a box or a
cylinder minimises the (convex) point-to-shape distance along the segment by sampling and
zooming in, and subtracts what the zoom can have missed (a bound, not an estimate), so the
answer never exceeds the true distance. The few pairs of two boxes or cylinders (the hand
against the torso, pedestal or the other hand) use a capsule enclosing the hand and fingers
instead of the hand itself. Every test fails a state whose distance is below its threshold
plus ``MARGIN``: against pybullet the fast check may say "collision" within that margin of
contact (or of the clearance), never "free" where pybullet sees a collision.

Columns of the person are grouped into clusters with bounding boxes; only the clusters
whose box an arm link's box overlaps are checked exactly.
"""

import math

from baxter_dressing.core.occupancy import HEAD_RADIUS as PERSON_HEAD_RADIUS
from baxter_dressing.robot_model import (
    ADJACENT_HOPS, ARM_CHAIN, arm_frames_batch, CAPSULE_RADIUS, FINGERS_SIZE,
    GRIPPER_TIP_OFFSET, HAND_LENGTH, HAND_OFFSET, HAND_RADIUS, HEAD_RADIUS, HEAD_SPHERES,
    LINKS_INSIDE_TORSO, LOWER_LIMITS, NEUTRAL_POSITIONS, PEDESTAL_BOX, TORSO_BOX,
    UPPER_LIMITS)
import numpy as np

MARGIN = 0.002  # m added to every threshold: pybullet's own tolerance and round-off
ZOOM_SAMPLES, ZOOM_ROUNDS = 17, 3  # a segment's closest parameter to within 1/1024
CLUSTER_CELLS = 3  # voxel columns per side of a cluster
MOTION_CHUNK = 64  # states checked at once along an edge, before looking for a collision
CAPSULE_LINKS = tuple(entry[1] for entry in ARM_CHAIN)
GRIPPER_LINKS = ('hand', 'gripper_base')
FAR = 1.0e3  # m: where padding columns stand
OVERLAP_ENTRIES = 250_000  # (offset, person shape, fixed shape) box tests at once, at most
_ZOOM_FRACTIONS = np.linspace(0.0, 1.0, ZOOM_SAMPLES)


# ---------------------------------------------------------------------- link tree and pairs

def _parents():
    """Return {link name: parent link name} of the URDF's tree."""
    parents = {'base': None, 'torso': 'base', 'pedestal': 'torso', 'head': 'torso',
               'screen': 'head'}
    for side in ('right', 'left'):
        parent = f'{side}_arm_mount'
        parents[parent] = 'torso'
        for link in CAPSULE_LINKS:
            parents[f'{side}_{link}'] = parent
            parent = f'{side}_{link}'
        parents[f'{side}_hand'] = parent
        parents[f'{side}_gripper_base'] = f'{side}_hand'
        parents[f'{side}_gripper'] = f'{side}_hand'
    return parents


def link_pairs():
    """
    Return the sorted (link a, link b) name pairs checked for self-collision.

    The rules of sim/collision_pairs.py on the links with collision shapes: links within
    ADJACENT_HOPS joints of each other are skipped, and so are the links inside the
    torso's envelope against the torso.
    """
    parents = _parents()
    shaped = ['torso', 'pedestal', 'head'] + [
        f'{side}_{link}' for side in ('right', 'left')
        for link in CAPSULE_LINKS + GRIPPER_LINKS]

    def chain(link):
        links = []
        while link is not None:
            links.append(link)
            link = parents[link]
        return links

    pairs = []
    for index, a in enumerate(shaped):
        for b in shaped[index + 1:]:
            chain_a, chain_b = chain(a), chain(b)
            common = next(link for link in chain_a if link in chain_b)
            if chain_a.index(common) + chain_b.index(common) <= ADJACENT_HOPS:
                continue
            if 'torso' in (a, b) and any(
                    name.split('_', 1)[-1] in LINKS_INSIDE_TORSO for name in (a, b)):
                continue
            pairs.append(tuple(sorted((a, b))))
    return sorted(pairs)


# ---------------------------------------------------------------------- distances

# numpy's Python-level wrappers (einsum, clip, take_along_axis, broadcast_to) cost more than
# the arithmetic on the small arrays of an RRT edge: the helpers below call ufuncs directly.

def _dot(a, b):
    # Component by component: a reduction over a last axis of three is numpy's slowest.
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _unit_clip(values):
    return np.minimum(np.maximum(values, 0.0), 1.0)


def segment_distances(p0, p1, q0, q1):
    """
    Return the distances between segments p0-p1 and q0-q1 (arrays broadcasting to (..., 3)).

    Closed form (Ericson, Real-Time Collision Detection, 5.1.9); a segment of zero length is
    a point.
    """
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f = _dot(d1, d1), _dot(d2, d2), _dot(d2, r)
    c, b = _dot(d1, r), _dot(d1, d2)
    tiny = 1e-12
    point_p, point_q = a <= tiny, e <= tiny
    a_safe, e_safe = np.where(point_p, 1.0, a), np.where(point_q, 1.0, e)
    denominator = a * e - b * b
    s = np.where(denominator > tiny * np.maximum(a * e, tiny),
                 _unit_clip((b * f - c * e) / np.where(denominator > 0.0, denominator, 1.0)),
                 0.0)
    t = (b * s + f) / e_safe
    t_clamped = _unit_clip(t)
    s = np.where(t == t_clamped, s, _unit_clip((b * t_clamped - c) / a_safe))
    t = t_clamped
    s = np.where(point_p, 0.0, np.where(point_q, _unit_clip(-c / a_safe), s))
    t = np.where(point_p, np.where(point_q, 0.0, _unit_clip(f / e_safe)),
                 np.where(point_q, 0.0, t))
    gap = (p0 + d1 * s[..., None]) - (q0 + d2 * t[..., None])
    return np.sqrt(_dot(gap, gap))


def box_point_distances(points, centre, rotation, half):
    """
    Return distances from ``points`` (..., K, 3) to boxes (distance 0 inside).

    ``centre`` (..., 3), ``rotation`` (..., 3, 3) with the box's axes as columns, ``half``
    (..., 3) its half extents.
    """
    local = np.matmul(points - centre[..., None, :], rotation)
    outside = np.maximum(np.abs(local) - half[..., None, :], 0.0)
    return np.sqrt(_dot(outside, outside))


def cylinder_point_distances(points, centre, axis, radius, half_length):
    """Return distances from ``points`` (..., K, 3) to solid cylinders (0 inside)."""
    offset = points - centre[..., None, :]
    along = _dot(offset, axis[..., None, :])
    radial = np.sqrt(np.maximum(_dot(offset, offset) - along * along, 0.0))
    out_radial = np.maximum(radial - np.asarray(radius)[..., None], 0.0)
    out_along = np.maximum(np.abs(along) - np.asarray(half_length)[..., None], 0.0)
    return np.hypot(out_radial, out_along)


def segment_shape_distances(p0, p1, point_distances):
    """
    Return a lower bound of the distance from segments p0-p1 (..., 3) to a convex shape.

    ``point_distances(points (..., K, 3))`` gives the distances of points to the shape.
    The distance along a segment is convex in its parameter, so its minimum lies next to
    the best of evenly spaced samples; each round samples that neighbourhood again. The
    result is the best sample less the segment's length times the last spacing, which
    bounds how far the true minimum can lie below it.
    """
    direction = p1 - p0
    low = np.zeros(direction.shape[:-1])
    width = np.ones_like(low)
    for _ in range(ZOOM_ROUNDS):
        t = low[..., None] + width[..., None] * _ZOOM_FRACTIONS
        distances = point_distances(p0[..., None, :] + t[..., None] * direction[..., None, :])
        spacing = width / (ZOOM_SAMPLES - 1)
        centre = low + np.argmin(distances, axis=-1) * spacing
        low = np.maximum(centre - spacing, 0.0)
        width = np.minimum(centre + spacing, 1.0) - low
    return distances.min(axis=-1) - np.sqrt(_dot(direction, direction)) * spacing


# ---------------------------------------------------------------------- the person

def merge_columns(centres, voxel_size):
    """
    Return [(centre, half extents)] boxes covering the voxels, merged along z.

    Vertically adjacent voxels of one (x, y) column become one box, so a person of some
    1,500 voxels becomes a few hundred boxes.
    """
    centres = np.asarray(centres, dtype=float).reshape(-1, 3)
    if len(centres) == 0:
        return []
    cells = np.round(centres / voxel_size - 0.5).astype(int)
    columns = {}
    for i, j, k in cells:
        columns.setdefault((i, j), []).append(k)
    boxes = []
    half = voxel_size / 2.0
    for (i, j), ks in sorted(columns.items()):
        ks = sorted(set(ks))
        run_start = previous = ks[0]
        for k in ks[1:] + [None]:
            if k is not None and k == previous + 1:
                previous = k
                continue
            low, high = run_start * voxel_size, (previous + 1) * voxel_size
            boxes.append((((i + 0.5) * voxel_size, (j + 0.5) * voxel_size, (low + high) / 2),
                          (half, half, (high - low) / 2.0)))
            if k is not None:
                run_start = previous = k
    return boxes


def person_columns(centres, voxel_size, head=None):
    """
    Return (boxes, head): the columns of the person's voxels and the head sphere's centre.

    With ``head``, the voxels of the head above the neck give way to a sphere there (see
    PlanningScene.set_person_voxels); both backends build the person with this.
    """
    centres = np.asarray(centres, dtype=float).reshape(-1, 3)
    if head is not None and len(centres):
        head = np.asarray(head, dtype=float)
        near_head = np.linalg.norm(centres - head, axis=1) < PERSON_HEAD_RADIUS + voxel_size
        centres = centres[~(near_head & (centres[:, 2] > head[2] - PERSON_HEAD_RADIUS / 2.0))]
    else:
        head = None
    return merge_columns(centres, voxel_size), head


class _Clusters:
    """Voxel columns (vertical segments) grouped by x-y blocks, with bounding boxes."""

    def __init__(self, boxes, voxel_size):
        count = len(boxes)
        bottoms = np.array([[c[0], c[1], c[2] - h[2]] for c, h in boxes]).reshape(-1, 3)
        tops = np.array([[c[0], c[1], c[2] + h[2]] for c, h in boxes]).reshape(-1, 3)
        block = CLUSTER_CELLS * max(voxel_size, 1e-6)
        keys = np.floor(bottoms[:, :2] / block).astype(int) if count else np.zeros((0, 2))
        groups = {}
        for index, key in enumerate(map(tuple, keys)):
            groups.setdefault(key, []).append(index)
        size = max([len(members) for members in groups.values()] + [1])
        members = np.full((len(groups), size), count)  # index ``count``: a padding column
        for row, indices in enumerate(groups.values()):
            members[row, :len(indices)] = indices
        far = np.full((1, 3), FAR)
        self.bottoms = np.vstack([bottoms, far])
        self.tops = np.vstack([tops, far])
        self.members = members
        real = members < count
        self.low = np.array([bottoms[m[r]].min(axis=0) for m, r in zip(members, real)]
                            ).reshape(-1, 3)
        self.high = np.array([tops[m[r]].max(axis=0) for m, r in zip(members, real)]
                             ).reshape(-1, 3)


# ---------------------------------------------------------------------- the checker

class BatchCollision:
    """The planning scene's validity rules for many joint states at once, in numpy."""

    def __init__(self, arm='right', clearance=0.05, approach_radius=0.2, head_clearance=0.015,
                 margin=MARGIN):
        """Set up the robot's fixed geometry; the other arm rests at neutral."""
        if min(clearance, approach_radius, head_clearance, margin) < 0.0:
            raise ValueError('clearance, approach_radius, head_clearance and margin must '
                             'be >= 0')
        self.arm = arm
        self.other = 'left' if arm == 'right' else 'right'
        self.clearance = float(clearance)
        self.approach_radius = float(approach_radius)
        self.head_clearance = float(head_clearance)
        self.margin = float(margin)
        self.lower = np.array(LOWER_LIMITS)
        self.upper = np.array(UPPER_LIMITS)
        self.checks = 0
        self.start_position = None
        self.goal_position = None
        self._segment_ends = [np.array(entry[2]) for entry in ARM_CHAIN[1:]] + [
            np.array(HAND_OFFSET) * (1.0 - CAPSULE_RADIUS['wrist'] / HAND_OFFSET[2])]
        self._radii = np.array([CAPSULE_RADIUS[name] for name in CAPSULE_LINKS])
        # One capsule around the hand and the fingers, for pairs of two boxes or cylinders.
        self.cover_radius = max(math.hypot(FINGERS_SIZE[0] / 2.0, FINGERS_SIZE[1] / 2.0),
                                HAND_RADIUS)
        self.cover_ends = (min(HAND_LENGTH, math.sqrt(self.cover_radius ** 2
                                                      - HAND_RADIUS ** 2)),
                           HAND_LENGTH + FINGERS_SIZE[2])
        self.fingers_half = np.array(FINGERS_SIZE) / 2.0
        self._static_shapes()
        self._segment_radii = np.concatenate([self._radii, [self.cover_radius],
                                              self.static_radii])
        self._pairs()
        self._box_halves = np.vstack([self.box_halves, self.fingers_half])
        self._cylinder_radius = np.full(len(self.cylinder_pairs), HAND_RADIUS)
        self._cylinder_half_length = np.full(len(self.cylinder_pairs), HAND_LENGTH / 2.0)
        self.set_person_columns([], 0.04, None)

    # -------------------------------------------------------------- geometry of the arm

    def _arm_shapes(self, frames):
        """
        Return the shapes of an arm at link frames (N, 8, 4, 4).

        (segment starts (N, 8, 3), ends (N, 8, 3): the seven capsules and the cover;
        hand cylinder (centre, axis) (N, 3) each; fingers box (centre (N, 3), rotation
        (N, 3, 3)); the tip (N, 3)).
        """
        rotations, origins = frames[:, :, :3, :3], frames[:, :, :3, 3]
        ends = origins[:, :7] + np.einsum('nkij,kj->nki', rotations[:, :7],
                                          np.array(self._segment_ends))
        hand_rotation, hand_origin = rotations[:, 7], origins[:, 7]
        axis = hand_rotation[:, :, 2]
        cover = [hand_origin + axis * end for end in self.cover_ends]
        starts = np.concatenate([origins[:, :7], cover[0][:, None]], axis=1)
        ends = np.concatenate([ends, cover[1][:, None]], axis=1)
        hand_centre = hand_origin + axis * (HAND_LENGTH / 2.0)
        fingers_centre = hand_origin + axis * (HAND_LENGTH + FINGERS_SIZE[2] / 2.0)
        tip = hand_origin + axis * GRIPPER_TIP_OFFSET
        return starts, ends, (hand_centre, axis), (fingers_centre, hand_rotation), tip

    def _static_shapes(self):
        """Set up the torso, pedestal, head and the other arm at neutral as fixed arrays."""
        frames = arm_frames_batch([NEUTRAL_POSITIONS], self.other)
        starts, ends, (hand_centre, hand_axis), (fingers_centre, fingers_rotation), _ = (
            self._arm_shapes(frames))
        head = np.array(HEAD_SPHERES, dtype=float)
        # Segments: the other arm's seven capsules, its cover, the head's two spheres.
        self.static_starts = np.vstack([starts[0], head])
        self.static_ends = np.vstack([ends[0], head])
        self.static_radii = np.concatenate([self._radii, [self.cover_radius],
                                            [HEAD_RADIUS, HEAD_RADIUS]])
        # Boxes: torso, pedestal, the other arm's fingers.
        boxes = [np.array(TORSO_BOX), np.array(PEDESTAL_BOX)]
        self.box_centres = np.array([box.mean(axis=1) for box in boxes] + [fingers_centre[0]])
        self.box_rotations = np.array([np.eye(3), np.eye(3), fingers_rotation[0]])
        self.box_halves = np.array([(box[:, 1] - box[:, 0]) / 2.0 for box in boxes]
                                   + [self.fingers_half])
        self.other_hand = (hand_centre[0], hand_axis[0])
        # The box around each fixed shape: the segments, the boxes (by their diagonals) and
        # the other hand, in that order.
        reach = np.linalg.norm(self.box_halves, axis=1)[:, None]
        hand_reach = math.hypot(HAND_RADIUS, HAND_LENGTH / 2.0)
        self.fixed_boxes = (
            np.vstack([np.minimum(self.static_starts, self.static_ends)
                       - self.static_radii[:, None], self.box_centres - reach,
                       [self.other_hand[0] - hand_reach]]),
            np.vstack([np.maximum(self.static_starts, self.static_ends)
                       + self.static_radii[:, None], self.box_centres + reach,
                       [self.other_hand[0] + hand_reach]]))

    def _pairs(self):
        """
        Index the pairs of the dressing arm against itself and the robot's fixed parts.

        Segment indices: 0-7 the dressing arm's capsules and cover, 8-15 the other arm's
        capsules and cover, 16-17 the head's spheres. Boxes: 0 torso, 1 pedestal, 2 the
        other arm's fingers, 3 the dressing arm's fingers. Cylinders: 0 the other arm's
        hand, 1 the dressing arm's hand.
        """
        own, other = self.arm, self.other
        segments, boxes, cylinders = {}, {}, {}
        for index, link in enumerate(CAPSULE_LINKS):
            segments[f'{own}_{link}'] = [index]
            segments[f'{other}_{link}'] = [8 + index]
        segments['head'] = [16, 17]
        boxes.update({'torso': 0, 'pedestal': 1, f'{other}_gripper_base': 2,
                      f'{own}_gripper_base': 3})
        cylinders.update({f'{other}_hand': 0, f'{own}_hand': 1})
        covers = {f'{own}_hand': 7, f'{own}_gripper_base': 7, f'{other}_hand': 15,
                  f'{other}_gripper_base': 15}
        capsule_pairs, box_pairs, cylinder_pairs = set(), set(), set()
        static = []
        for a, b in link_pairs():
            if b in segments:
                a, b = b, a  # a segment link first, when there is one
            if a in segments and b in segments:
                found = [('capsule', i, j) for i in segments[a] for j in segments[b]]
            elif a in segments:
                found = [('box', i, boxes[b]) if b in boxes else ('cylinder', i, cylinders[b])
                         for i in segments[a]]
            else:
                # Two boxes or cylinders: the cover of one (the dressing arm's when both have
                # one) against the other's own shape.
                if a not in covers or (b in covers and b.startswith(own)):
                    a, b = b, a
                found = [('box', covers[a], boxes[b]) if b in boxes
                         else ('cylinder', covers[a], cylinders[b])]
            if not (a.startswith(own) or b.startswith(own)):
                static.extend(found)
                continue
            for kind, i, j in found:
                {'capsule': capsule_pairs, 'box': box_pairs,
                 'cylinder': cylinder_pairs}[kind].add((i, j))
        self.capsule_pairs = np.array(sorted(capsule_pairs)).reshape(-1, 2)
        self.box_pairs = np.array(sorted(box_pairs)).reshape(-1, 2)
        self.cylinder_pairs = np.array(sorted(cylinder_pairs)).reshape(-1, 2)
        self.static_pairs = static

    # -------------------------------------------------------------- the person

    def set_person_columns(self, boxes, voxel_size, head):
        """Replace the person with column boxes [(centre, half)] and a head centre."""
        self.voxel_size = float(voxel_size)
        self.column_radius = (math.hypot(boxes[0][1][0], boxes[0][1][1]) if boxes else 0.0)
        self._clusters = _Clusters(boxes, voxel_size)
        self._head = None if head is None else np.asarray(head, dtype=float)
        self.offset = np.zeros(3)

    def set_person_voxels(self, centres, voxel_size, head=None):
        """Replace the person with the voxels at ``centres``, as PlanningScene does."""
        boxes, head = person_columns(centres, voxel_size, head)
        self.set_person_columns(boxes, voxel_size, head)

    def move_person(self, offset):
        """Shift the person last set by ``offset`` (m, in base) from where they were set."""
        self.offset = np.asarray(offset, dtype=float).reshape(3)

    def set_endpoints(self, start_tip=None, goal_position=None):
        """Say where the tip is at the start and the goal, for the relaxed checks near both."""
        self.start_position = None if start_tip is None else np.asarray(start_tip, float)
        self.goal_position = (None if goal_position is None
                              else np.asarray(goal_position, float))

    # -------------------------------------------------------------- validity

    def within_limits(self, states):
        """Return (N,) True where every joint is within its limits (as PlanningScene)."""
        states = np.asarray(states, dtype=float).reshape(-1, 7)
        return np.all((states >= self.lower - 1e-9) & (states <= self.upper + 1e-9), axis=1)

    def tips(self, states):
        """Return the (N, 3) gripper tip positions of the dressing arm."""
        return self._arm_shapes(arm_frames_batch(states, self.arm))[4]

    def static_collision(self):
        """Return True when the robot's fixed parts (the other arm at rest) collide."""
        return bool(np.any(self._pair_distances(
            self.static_starts[None], self.static_ends[None], self.static_radii,
            self.static_pairs)[0] < self.margin))

    def _pair_distances(self, starts, ends, radii, pairs):
        """Return (1, P) surface distances of ``pairs`` [(kind, i, j)] among fixed shapes."""
        centres, rotations, halves = (self.box_centres, self.box_rotations, self.box_halves)
        distances = []
        for kind, i, j in pairs:
            # Fixed segments are those from the other arm's (8) on.
            i = i - 8
            p0, p1 = starts[:, i], ends[:, i]
            if kind == 'capsule':
                value = segment_distances(p0, p1, starts[:, j - 8], ends[:, j - 8]) - radii[j - 8]
            elif kind == 'box':
                value = segment_shape_distances(p0, p1, lambda points: box_point_distances(
                    points, centres[None, j], rotations[None, j], halves[None, j]))
            else:
                centre, axis = self.other_hand
                value = segment_shape_distances(p0, p1, lambda points: (
                    cylinder_point_distances(points, centre[None], axis[None],
                                             np.array([HAND_RADIUS]),
                                             np.array([HAND_LENGTH / 2.0]))))
            distances.append(value - radii[i])
        return np.array(distances).reshape(1, -1)

    def valid(self, states, check_limits=True):
        """
        Return (N,) True where the dressing arm at ``states`` (N, 7) collides with nothing.

        ``check_limits=False`` skips the joint-limit test, for states inside the bounds by
        construction. A state with a NaN or infinite angle is never valid: every distance
        computed from it would compare false, and read as clear.
        """
        states = np.asarray(states, dtype=float).reshape(-1, 7)
        self.checks += len(states)
        ok = (self.within_limits(states) if check_limits
              else np.all(np.isfinite(states), axis=1))
        if not ok.any():
            return ok
        if not ok.all():
            index = np.flatnonzero(ok)
            ok[index] = self._free(states[index])
        else:
            ok = self._free(states)
        return ok

    def first_invalid(self, states):
        """Return the index of the first invalid state in the sequence, or -1."""
        states = np.asarray(states, dtype=float).reshape(-1, 7)
        for first in range(0, len(states), MOTION_CHUNK):
            valid = self.valid(states[first:first + MOTION_CHUNK])
            if not valid.all():
                return first + int(np.argmin(valid))
        return -1

    def _free(self, states):
        """Return (N,) True where states inside the limits collide with nothing."""
        starts, ends, hand, fingers, tips = self._arm_shapes(arm_frames_batch(states, self.arm))
        free = ~self._self_collision(starts, ends, hand, fingers)
        if free.any():
            near = np.zeros(len(states), bool)
            for point in (self.goal_position, self.start_position):
                if point is not None:
                    away = tips - point
                    near |= _dot(away, away) <= self.approach_radius ** 2
            index = np.flatnonzero(free)
            free[index] = ~self._person_collision(
                starts[index], ends[index], (hand[0][index], hand[1][index]),
                (fingers[0][index], fingers[1][index]), near[index])
        return free

    def _self_collision(self, starts, ends, hand, fingers):
        """
        Return (N,) True where the dressing arm meets itself or the robot's fixed parts.

        Each pair is first bounded by the distance of one shape to the middle of the other's
        segment less half its length (cheap, never above the true distance); only pairs
        that bound lets through are measured exactly.
        """
        count = len(starts)
        moving = starts.shape[1]
        all_starts = np.empty((count, moving + len(self.static_starts), 3))
        all_ends = np.empty_like(all_starts)
        all_starts[:, :moving], all_starts[:, moving:] = starts, self.static_starts
        all_ends[:, :moving], all_ends[:, moving:] = ends, self.static_ends
        starts, ends = all_starts, all_ends
        radii = self._segment_radii
        middles = (starts + ends) / 2.0
        reach = np.sqrt(_dot(ends - starts, ends - starts)) / 2.0 + radii
        hit = np.zeros(count, bool)
        i, j = self.capsule_pairs.T
        between = middles[:, i] - middles[:, j]
        gap = np.sqrt(_dot(between, between))
        state, pair = np.nonzero(gap - reach[:, i] - reach[:, j] < self.margin)
        if len(state):
            a, b = i[pair], j[pair]
            distances = segment_distances(starts[state, a], ends[state, a], starts[state, b],
                                          ends[state, b]) - radii[a] - radii[b]
            hit[state[distances < self.margin]] = True
        centres = np.empty((count, 4, 3))
        rotations = np.empty((count, 4, 3, 3))
        centres[:, :3], centres[:, 3] = self.box_centres, fingers[0]
        rotations[:, :3], rotations[:, 3] = self.box_rotations, fingers[1]
        halves = self._box_halves
        i, j = self.box_pairs.T
        bound = box_point_distances(middles[:, i, None], centres[:, j], rotations[:, j],
                                    halves[j])[..., 0] - reach[:, i]
        state, pair = np.nonzero(bound < self.margin)
        if len(state):
            a, b = i[pair], j[pair]
            distances = segment_shape_distances(
                starts[state, a], ends[state, a], lambda points: box_point_distances(
                    points, centres[state, b], rotations[state, b], halves[b])) - radii[a]
            hit[state[distances < self.margin]] = True
        axes = np.empty((count, 2, 3))
        centres = np.empty((count, 2, 3))
        axes[:, 0], axes[:, 1] = self.other_hand[1], hand[1]
        centres[:, 0], centres[:, 1] = self.other_hand[0], hand[0]
        i, j = self.cylinder_pairs.T
        radius, half_length = self._cylinder_radius, self._cylinder_half_length
        bound = cylinder_point_distances(middles[:, i, None], centres[:, j], axes[:, j], radius,
                                         half_length)[..., 0] - reach[:, i]
        state, pair = np.nonzero(bound < self.margin)
        if len(state):
            a, b = i[pair], j[pair]
            distances = segment_shape_distances(
                starts[state, a], ends[state, a], lambda points: cylinder_point_distances(
                    points, centres[state, b], axes[state, b], HAND_RADIUS,
                    HAND_LENGTH / 2.0)) - radii[a]
            hit[state[distances < self.margin]] = True
        return hit

    def _person_distances(self, starts, ends, hand, fingers):
        """
        Return (column, head) distances (N, 9) of the arm's shapes to the person's cores.

        Shapes 0-6 are the capsules (their surfaces), 7 the hand, 8 the fingers; a column's
        core is its axis, the head's its centre. Distances above the largest threshold
        (the column radius plus the clearance) may be left at infinity.
        """
        count = len(starts)
        columns = np.full((count, 9), np.inf)
        heads = np.full((count, 9), np.inf)
        if self._head is not None:
            head = self._head + self.offset
            heads[:, :7] = segment_distances(starts[:, :7], ends[:, :7], head, head) - (
                self._radii)
            heads[:, 7] = cylinder_point_distances(
                head[None, None], hand[0], hand[1], HAND_RADIUS, HAND_LENGTH / 2.0)[:, 0]
            heads[:, 8] = box_point_distances(
                head[None, None], fingers[0], fingers[1], self.fingers_half)[:, 0]
        clusters = self._clusters
        if not len(clusters.members):
            return columns, heads
        reach = self.column_radius + self.clearance + self.margin
        radii = self._segment_radii[:8]
        shape_low = np.minimum(starts, ends) - radii[:, None] - self.offset
        shape_high = np.maximum(starts, ends) + radii[:, None] - self.offset
        # The hand and fingers are boxed by their cover (segment 7), measured exactly below.
        shape_low = np.concatenate([shape_low, shape_low[:, 7:8]], axis=1)
        shape_high = np.concatenate([shape_high, shape_high[:, 7:8]], axis=1)
        inside = ((shape_low[:, :, None] <= clusters.high + reach)
                  & (shape_high[:, :, None] >= clusters.low - reach))
        overlap = inside[..., 0] & inside[..., 1] & inside[..., 2]
        state, shape, cluster = np.nonzero(overlap)
        if not len(state):
            return columns, heads
        members = clusters.members[cluster]  # (M, S)
        bottoms = clusters.bottoms[members] + self.offset
        tops = clusters.tops[members] + self.offset
        distances = np.empty(len(state))
        capsule = shape < 7
        if capsule.any():
            s, k = state[capsule], shape[capsule]
            distances[capsule] = np.min(segment_distances(
                starts[s, k][:, None], ends[s, k][:, None], bottoms[capsule], tops[capsule]),
                axis=1) - self._radii[k]
        hand_size = math.hypot(HAND_RADIUS, HAND_LENGTH / 2.0)
        fingers_size = float(np.linalg.norm(self.fingers_half))
        for index, centres, size in ((7, hand[0], hand_size), (8, fingers[0], fingers_size)):
            chosen = np.flatnonzero(shape == index)
            if not len(chosen):
                continue
            centre = centres[state[chosen]][:, None]
            bound = segment_distances(bottoms[chosen], tops[chosen], centre, centre) - size
            row, column = np.nonzero(bound < reach)
            exact = np.full(bound.shape, np.inf)
            if len(row):
                s = state[chosen][row]
                if index == 7:
                    def point_distances(points):
                        return cylinder_point_distances(points, hand[0][s], hand[1][s],
                                                        HAND_RADIUS, HAND_LENGTH / 2.0)
                else:
                    def point_distances(points):
                        return box_point_distances(points, fingers[0][s], fingers[1][s],
                                                   self.fingers_half)
                exact[row, column] = segment_shape_distances(
                    bottoms[chosen][row, column], tops[chosen][row, column], point_distances)
            distances[chosen] = exact.min(axis=1)
        np.minimum.at(columns, (state, shape), distances)
        return columns, heads

    def _person_collision(self, starts, ends, hand, fingers, near):
        """
        Return (N,) True where the arm meets the person under the planning scene's rules.

        Away from the endpoints every link keeps ``clearance`` from the person and
        max(clearance, head_clearance) from the head; near them (``near``) the hand and
        fingers may touch, and the other links keep out of the person and keep
        ``head_clearance`` from the head.
        """
        columns, heads = self._person_distances(starts, ends, hand, fingers)
        far_column = self.column_radius + self.clearance + self.margin
        far_head = PERSON_HEAD_RADIUS + max(self.clearance, self.head_clearance) + self.margin
        near_column = self.column_radius + self.margin
        near_head = PERSON_HEAD_RADIUS + self.head_clearance + self.margin
        far_hit = np.any((columns < far_column) | (heads < far_head), axis=1)
        near_hit = np.any((columns[:, :7] < near_column) | (heads[:, :7] < near_head), axis=1)
        return np.where(near, near_hit, far_hit)

    def person_clear_of_robot(self):
        """Return True when the person overlaps none of the robot's fixed parts."""
        return bool(self.persons_clear_of_robot(self.offset[None])[0])

    def persons_clear_of_robot(self, offsets):
        """
        Return (K,) True where the person, moved by each offset (K, 3), overlaps no fixed part.

        Only the pairs whose boxes overlap are measured: at most cells of a reachability
        map none do.
        """
        offsets = np.asarray(offsets, dtype=float).reshape(-1, 3)
        clear = np.ones(len(offsets), bool)
        clusters = self._clusters
        real = clusters.members[clusters.members < len(clusters.bottoms) - 1]
        heads = [] if self._head is None else [self._head]
        starts = np.vstack([clusters.bottoms[real]] + heads)
        ends = np.vstack([clusters.tops[real]] + heads)
        radii = np.array([self.column_radius] * len(real) + [PERSON_HEAD_RADIUS] * len(heads))
        if not len(starts) or not len(offsets):
            return clear
        low = np.minimum(starts, ends) - radii[:, None]
        high = np.maximum(starts, ends) + radii[:, None]
        fixed_low, fixed_high = self.fixed_boxes
        # Offsets a chunk at a time: the overlap table and the pairs measured stay below
        # OVERLAP_ENTRIES however many columns a (malformed) cloud has.
        chunk = max(1, OVERLAP_ENTRIES // (len(starts) * len(fixed_low)))
        for first in range(0, len(offsets), chunk):
            shifted = offsets[first:first + chunk]
            overlap = np.all((high[None, :, None] + shifted[:, None, None] >= fixed_low)
                             & (low[None, :, None] + shifted[:, None, None] <= fixed_high),
                             axis=3)
            moved, person, fixed = np.nonzero(overlap)
            gap = self._fixed_gaps(starts[person] + shifted[moved],
                                   ends[person] + shifted[moved], fixed)
            clear[first + moved[gap - radii[person] < 0.0]] = False
        return clear

    def _fixed_gaps(self, a, b, fixed):
        """Return the distances of segments a-b (K, 3) to the fixed shapes ``fixed`` (K,)."""
        gap = np.full(len(fixed), np.inf)
        segments = len(self.static_starts)
        chosen = fixed < segments
        if chosen.any():
            f = fixed[chosen]
            gap[chosen] = segment_distances(a[chosen], b[chosen], self.static_starts[f],
                                            self.static_ends[f]) - self.static_radii[f]
        chosen = (fixed >= segments) & (fixed < segments + len(self.box_centres))
        if chosen.any():
            box = fixed[chosen] - segments
            gap[chosen] = segment_shape_distances(
                a[chosen], b[chosen], lambda points: box_point_distances(
                    points, self.box_centres[box], self.box_rotations[box],
                    self.box_halves[box]))
        chosen = fixed == segments + len(self.box_centres)
        if chosen.any():
            count = int(chosen.sum())
            centre, axis = self.other_hand
            gap[chosen] = segment_shape_distances(
                a[chosen], b[chosen], lambda points: cylinder_point_distances(
                    points, np.broadcast_to(centre, (count, 3)),
                    np.broadcast_to(axis, (count, 3)), np.full(count, HAND_RADIUS),
                    np.full(count, HAND_LENGTH / 2.0)))
        return gap

    def valid_at(self, states, offsets, goals):
        """
        Return (N,) validity of each state with the person moved by its own offset.

        ``offsets`` (N, 3) as move_person's, ``goals`` (N, 3) each state's goal position
        (set_endpoints' goal; the start is set_endpoints' as it is). The states are checked
        in groups of the same offset and goal.
        """
        states = np.asarray(states, dtype=float).reshape(-1, 7)
        keys = np.hstack([np.asarray(offsets, float).reshape(-1, 3),
                          np.asarray(goals, float).reshape(-1, 3)])
        kept = (self.offset.copy(), self.goal_position)
        ok = np.zeros(len(states), bool)
        try:
            for key in np.unique(keys, axis=0):
                group = np.flatnonzero(np.all(keys == key, axis=1))
                self.offset, self.goal_position = key[:3], key[3:]
                ok[group] = self.valid(states[group])
        finally:
            self.offset, self.goal_position = kept
        return ok
