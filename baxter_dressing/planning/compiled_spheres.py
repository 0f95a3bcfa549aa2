# SPDX-License-Identifier: Apache-2.0
"""
The spheres backend's checks compiled with numba: microseconds a state, one state or many.

sphere_collision.SphereCollision checks a batch with some 200 numpy calls, about 0.3 ms
whatever the batch's size, so a planner asking for one state at a time (OMPL's validity
checker, its motion validator) gains nothing from it. This module checks the same rules,
state by state, in one compiled loop that stops at the first rule a state breaks:

1. every joint finite and within its limits (when asked);
2. the arm's chain of frames (robot_model.arm_chain_batch's, in float64);
3. each sphere against the robot's fixed parts' grid (a lower bound, as DistanceGrid's);
4. the arm against itself: capsule pairs in closed form, the hand's and the fingers'
   spheres against capsules;
5. each sphere against the person's columns' grid (exact lower bound) and the head, with
   the thresholds near the motion's ends where the tip is within the approach radius.

The grids, weights and thresholds are SphereCollision's own arrays, so both give the same
verdicts up to float32 round-off, which ROUNDING already covers (a test compares them on
random states). numba compiles the loop the first time it runs in a process (a few
seconds) and keeps it in its cache (``NUMBA_CACHE_DIR``, else beside this file or in the
user's cache): later processes load it in a fraction of a second. Without numba
(``available()`` False) SphereCollision keeps its numpy path.
"""

import math

import numpy as np

try:
    import numba
except ImportError:  # pragma: no cover (numba is in requirements.txt)
    numba = None

FAR = 1.0e3  # what a point outside a grid reads (sphere_collision.FAR)


def available():
    """Return True when numba can compile the checks here."""
    return numba is not None


def compiled(function):
    """Return ``function`` compiled by numba (cached on disk, without the GIL), if numba is."""
    if numba is None:
        return function
    return numba.njit(cache=True, nogil=True)(function)


def inlined(function):
    """Return ``function`` compiled to be inlined into the compiled functions calling it."""
    # Inlined into the loop: a call that passes arrays costs reference counting each time,
    # which made placing the 44 spheres ten times dearer than the arithmetic.
    if numba is None:
        return function
    return numba.njit(inline='always')(function)


@inlined
def _grid_bound(values, low, step, shape, base, x, y, z, exact):  # pragma: no cover
    """Return a lower bound of a grid's distance at (x, y, z); ``base`` is a field offset."""
    inverse = 1.0 / step  # hoisted out of the loop once inlined
    sx = (x - low[0]) * inverse
    sy = (y - low[1]) * inverse
    sz = (z - low[2]) * inverse
    # As DistanceGrid's truncation: from -1 to 0 a point is on the grid's FAR layer (node 0),
    # at -1 or below, or at the far side or beyond, outside. Tested in floats first, so that
    # a point very far away is never converted to an integer.
    fx, fy, fz = sx + 0.5, sy + 0.5, sz + 0.5
    if (not (fx > -1.0 and fy > -1.0 and fz > -1.0) or fx >= shape[0] or fy >= shape[1]
            or fz >= shape[2]):
        return FAR
    ix, iy, iz = int(fx), int(fy), int(fz)
    value = values[base + (ix * shape[1] + iy) * shape[2] + iz]
    if not exact:
        return value - 0.8660254037844386 * step
    dx, dy, dz = sx - ix, sy - iy, sz - iz
    return value - math.sqrt(dx * dx + dy * dy + dz * dz) * step


@inlined
def chain(q, mount, origins, hand_offset, tip_offset, points, axes, rotation,
          fixed):  # pragma: no cover
    """
    Write the arm's chain at joint positions ``q`` (7,), as robot_model.arm_chain_batch.

    ``points`` (12, 3): each joint's link origin (0-6), the hand (7), the gripper tip (8),
    and the hand plus each of its axes (9-11); ``axes`` (7, 3) each joint's axis;
    ``rotation`` ends as the hand's (its columns the hand's axes); ``fixed`` is scratch.
    """
    for i in range(3):
        for k in range(3):
            rotation[i, k] = mount[i, k]
    tx, ty, tz = mount[0, 3], mount[1, 3], mount[2, 3]
    for j in range(7):
        ox, oy, oz = origins[j, 0, 3], origins[j, 1, 3], origins[j, 2, 3]
        tx += rotation[0, 0] * ox + rotation[0, 1] * oy + rotation[0, 2] * oz
        ty += rotation[1, 0] * ox + rotation[1, 1] * oy + rotation[1, 2] * oz
        tz += rotation[2, 0] * ox + rotation[2, 1] * oy + rotation[2, 2] * oz
        for i in range(3):
            for k in range(3):
                fixed[i, k] = (rotation[i, 0] * origins[j, 0, k]
                               + rotation[i, 1] * origins[j, 1, k]
                               + rotation[i, 2] * origins[j, 2, k])
        cosine, sine = math.cos(q[j]), math.sin(q[j])
        # The joint turns about its own z: columns x and y mix, z (its axis) stays.
        for i in range(3):
            rotation[i, 0] = fixed[i, 0] * cosine + fixed[i, 1] * sine
            rotation[i, 1] = fixed[i, 1] * cosine - fixed[i, 0] * sine
            rotation[i, 2] = fixed[i, 2]
            axes[j, i] = fixed[i, 2]
        points[j, 0], points[j, 1], points[j, 2] = tx, ty, tz
    for i in range(3):
        points[7, i] = (points[6, i] + rotation[i, 0] * hand_offset[0]
                        + rotation[i, 1] * hand_offset[1] + rotation[i, 2] * hand_offset[2])
        points[8, i] = points[7, i] + rotation[i, 2] * tip_offset
        for k in range(3):
            points[9 + k, i] = points[7, i] + rotation[i, k]


def sparse_terms(weights, most=4):
    """
    Return (indices, weights) (R, most) of the non-zero weights of each row of ``weights``.

    A sphere or an end of a capsule is a combination of at most a few chain points; looping
    over those alone is most of what makes the compiled check quick.
    """
    weights = np.asarray(weights, dtype=np.float64)
    indices = np.zeros((len(weights), most), dtype=np.int64)
    values = np.zeros((len(weights), most), dtype=np.float64)
    for row, line in enumerate(weights):
        nonzero = np.flatnonzero(line)
        if len(nonzero) > most:
            raise ValueError(f'row {row} combines {len(nonzero)} points (at most {most})')
        indices[row, :len(nonzero)] = nonzero
        values[row, :len(nonzero)] = line[nonzero]
    return indices, values


@inlined
def _place(points, indices, weights, out):  # pragma: no cover
    """Write each row's combination of the chain points into out (R, 3)."""
    for row in range(indices.shape[0]):
        x = y = z = 0.0
        for k in range(indices.shape[1]):
            w = weights[row, k]
            if w != 0.0:
                i = indices[row, k]
                x += w * points[i, 0]
                y += w * points[i, 1]
                z += w * points[i, 2]
        out[row, 0], out[row, 1], out[row, 2] = x, y, z


@inlined
def _point_segment(px, py, pz, ends, a, b):  # pragma: no cover
    """Return the distance from (px, py, pz) to the segment ends[a]-ends[b]."""
    ax, ay, az = ends[a, 0], ends[a, 1], ends[a, 2]
    dx, dy, dz = ends[b, 0] - ax, ends[b, 1] - ay, ends[b, 2] - az
    length = max(dx * dx + dy * dy + dz * dz, 1e-12)
    t = ((px - ax) * dx + (py - ay) * dy + (pz - az) * dz) / length
    t = min(max(t, 0.0), 1.0)
    gx, gy, gz = px - ax - dx * t, py - ay - dy * t, pz - az - dz * t
    return math.sqrt(gx * gx + gy * gy + gz * gz)


@inlined
def _segment_segment(ends, i0, i1, j0, j1):  # pragma: no cover
    """Return the distance between segments ends[i0]-ends[i1] and ends[j0]-ends[j1]."""
    d1x, d1y, d1z = ends[i1, 0] - ends[i0, 0], ends[i1, 1] - ends[i0, 1], ends[i1, 2] - ends[i0, 2]
    d2x, d2y, d2z = ends[j1, 0] - ends[j0, 0], ends[j1, 1] - ends[j0, 1], ends[j1, 2] - ends[j0, 2]
    rx, ry, rz = ends[i0, 0] - ends[j0, 0], ends[i0, 1] - ends[j0, 1], ends[i0, 2] - ends[j0, 2]
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    c = d1x * rx + d1y * ry + d1z * rz
    b = d1x * d2x + d1y * d2y + d1z * d2z
    denominator = a * e - b * b
    s = 0.0
    if denominator > 1e-9 * a * e:
        s = min(max((b * f - c * e) / denominator, 0.0), 1.0)
    t = (b * s + f) / e
    t_clamped = min(max(t, 0.0), 1.0)
    if t != t_clamped:
        s = min(max((b * t_clamped - c) / a, 0.0), 1.0)
    gx = rx + d1x * s - d2x * t_clamped
    gy = ry + d1y * s - d2y * t_clamped
    gz = rz + d1z * s - d2z * t_clamped
    return math.sqrt(gx * gx + gy * gy + gz * gz)


@compiled
def check_states(states, offsets, goals, stop_at_first, out, limits, check_limits,
                 mount, origins, hand_offset, tip_offset, sphere_indices, sphere_weights,
                 static_values, static_low, static_step, static_shape, static_bases,
                 static_needed, end_indices, end_weights, capsule_pairs, capsule_limits,
                 gripper_indices, gripper_weights, sphere_pairs, sphere_limits, start,
                 has_start, approach, person_values, person_low, person_step, person_shape,
                 has_person, column_far, column_close, head, has_head, head_far,
                 head_close, group_first, group_indices, group_weights, group_far,
                 group_close, group_head_far, group_head_close, box_low,
                 box_high):  # pragma: no cover
    """
    Write each state's validity into ``out`` (N,) and return how many were checked.

    ``offsets`` and ``goals`` are (N, 3) or (1, 3) (the same for every state); a goal of
    NaN is no goal. With ``stop_at_first`` the loop ends at the first invalid state. The
    rules are taken cheapest and likeliest to fail first, and a state stops at the first
    it breaks.

    The person's rules are taken a group of spheres at a time (one link's: ``group_first``
    (G + 1,) indexes the spheres, ``group_indices`` and ``group_weights`` place each
    group's centre). A group whose centre is far enough from the box around the columns'
    axes (``box_low``, ``box_high``) and from the head keeps every one of its spheres clear
    of both, whatever the grid reads: ``group_far`` and ``group_close`` are the largest of
    its spheres' thresholds plus their distance from the centre (fixed in the link), and
    ``group_head_far`` and ``group_head_close`` the same for the head, as distances (-inf:
    no sphere of it must keep away). Its spheres are not looked up one by one.
    """
    count = states.shape[0]
    spheres = sphere_indices.shape[0]
    points = np.empty((12, 3))
    centres = np.empty((spheres, 3))
    ends = np.empty((end_indices.shape[0], 3))
    gripper = np.empty((gripper_indices.shape[0], 3))
    rotation = np.empty((3, 3))
    fixed = np.empty((3, 3))
    axes = np.empty((7, 3))
    bounds = np.empty(spheres)
    group_centres = np.empty((group_indices.shape[0], 3))
    checked = 0
    for n in range(count):
        checked += 1
        out[n] = False
        ok = True
        for j in range(7):
            value = states[n, j]
            if not math.isfinite(value):
                ok = False
            elif check_limits and (value < limits[0, j] - 1e-9 or value > limits[1, j] + 1e-9):
                ok = False
        if not ok:
            if stop_at_first:
                return checked
            continue
        chain(states[n], mount, origins, hand_offset, tip_offset, points, axes, rotation,
              fixed)
        # The robot's fixed parts. Its grid is tens of megabytes: every sphere's lookup is
        # made before any is compared, so that the memory reads overlap.
        _place(points, sphere_indices, sphere_weights, centres)
        for s in range(spheres):
            bounds[s] = _grid_bound(static_values, static_low, static_step, static_shape,
                                    static_bases[s], centres[s, 0], centres[s, 1],
                                    centres[s, 2], False)
        for s in range(spheres):
            if bounds[s] < static_needed[s]:
                ok = False
                break
        # The arm against itself.
        if ok:
            _place(points, end_indices, end_weights, ends)
            half = end_indices.shape[0] // 2
            for p in range(capsule_pairs.shape[0]):
                i, j = capsule_pairs[p, 0], capsule_pairs[p, 1]
                if _segment_segment(ends, i, half + i, j, half + j) < capsule_limits[p]:
                    ok = False
                    break
        if ok:
            _place(points, gripper_indices, gripper_weights, gripper)
            half = end_indices.shape[0] // 2
            for p in range(sphere_pairs.shape[0]):
                g, j = sphere_pairs[p, 0], sphere_pairs[p, 1]
                if _point_segment(gripper[g, 0], gripper[g, 1], gripper[g, 2], ends, j,
                                  half + j) < sphere_limits[p]:
                    ok = False
                    break
        # The person: columns and head, relaxed near the motion's ends.
        if ok and (has_person or has_head):
            row = n if offsets.shape[0] > 1 else 0
            ox, oy, oz = offsets[row, 0], offsets[row, 1], offsets[row, 2]
            near = False
            goal_row = n if goals.shape[0] > 1 else 0
            if math.isfinite(goals[goal_row, 0]):
                dx = points[8, 0] - goals[goal_row, 0]
                dy = points[8, 1] - goals[goal_row, 1]
                dz = points[8, 2] - goals[goal_row, 2]
                near = dx * dx + dy * dy + dz * dz <= approach
            if has_start and not near:
                dx, dy, dz = points[8, 0] - start[0], points[8, 1] - start[1], (
                    points[8, 2] - start[2])
                near = dx * dx + dy * dy + dz * dz <= approach
            _place(points, group_indices, group_weights, group_centres)
            for g in range(group_indices.shape[0]):
                x = group_centres[g, 0] - ox
                y = group_centres[g, 1] - oy
                z = group_centres[g, 2] - oz
                far_enough = True
                if has_person:
                    dx = max(box_low[0] - x, 0.0, x - box_high[0])
                    dy = max(box_low[1] - y, 0.0, y - box_high[1])
                    dz = max(box_low[2] - z, 0.0, z - box_high[2])
                    needed = group_close[g] if near else group_far[g]
                    far_enough = dx * dx + dy * dy + dz * dz >= needed * needed or needed < 0.0
                if far_enough and has_head:
                    needed = group_head_close[g] if near else group_head_far[g]
                    if needed > 0.0:
                        dx, dy, dz = x - head[0], y - head[1], z - head[2]
                        far_enough = dx * dx + dy * dy + dz * dz >= needed * needed
                if far_enough:
                    continue
                for s in range(group_first[g], group_first[g + 1]):
                    x, y, z = centres[s, 0] - ox, centres[s, 1] - oy, centres[s, 2] - oz
                    if has_person:
                        needed = column_close[s] if near else column_far[s]
                        if _grid_bound(person_values, person_low, person_step, person_shape,
                                       0, x, y, z, True) < needed:
                            ok = False
                            break
                    if has_head:
                        dx, dy, dz = x - head[0], y - head[1], z - head[2]
                        needed = head_close[s] if near else head_far[s]
                        if dx * dx + dy * dy + dz * dz < needed:
                            ok = False
                            break
                if not ok:
                    break
        out[n] = ok
        if stop_at_first and not ok:
            return checked
    return checked


@compiled
def check_motion(a, b, step, offsets, goals, limits, *constants):  # pragma: no cover
    """
    Check the states from ``a`` to ``b`` (7,); return (how many checked, all valid).

    The states are a, b and those between, at most ``step`` apart (rad, joint space): the
    same count and fractions as planner.BatchMotionValidator's, checked as check_states
    does with ``stop_at_first`` and the joint limits (``constants`` are its arguments
    after ``check_limits``). They are taken end first, then by bisection (the middle, the
    quarters, ...), the start last: a motion that is blocked is mostly blocked over a
    stretch of it, found in a few states rather than after every state before it.
    """
    squared = 0.0
    for j in range(7):
        squared += (b[j] - a[j]) * (b[j] - a[j])
    count = max(1, int(math.ceil(math.sqrt(squared) / step)))
    order = np.empty(count + 1, dtype=np.int64)
    order[0] = count
    taken = 1
    # Intervals (low, high) whose states strictly between are not taken yet, oldest first.
    lows = np.empty(2 * count + 1, dtype=np.int64)
    highs = np.empty(2 * count + 1, dtype=np.int64)
    lows[0], highs[0] = 0, count
    first, last = 0, 1
    while first < last:
        low, high = lows[first], highs[first]
        first += 1
        if high - low < 2:
            continue
        middle = (low + high) // 2
        order[taken] = middle
        taken += 1
        lows[last], highs[last] = low, middle
        lows[last + 1], highs[last + 1] = middle, high
        last += 2
    order[taken] = 0
    states = np.empty((count + 1, 7))
    for k in range(count + 1):
        fraction = np.float64(order[k]) / count
        for j in range(7):
            states[k, j] = a[j] + (b[j] - a[j]) * fraction
    out = np.empty(count + 1, dtype=np.bool_)
    checked = check_states(states, offsets, goals, True, out, limits, True, *constants)
    return checked, checked == count + 1 and out[count]


@compiled
def check_state(q, offsets, goals, limits, check_limits, *constants):  # pragma: no cover
    """Return whether the one state ``q`` (7,) is valid, as check_states would say."""
    states = np.empty((1, 7))
    for j in range(7):
        states[0, j] = q[j]
    out = np.empty(1, dtype=np.bool_)
    check_states(states, offsets, goals, True, out, limits, check_limits, *constants)
    return out[0]
