"""A literal reference implementation of the planner's equations, for tests and benchmarks.

Written from the paper (Zuo & Chen: eq. 1-9, Sec. 5, Alg. 1-2) and ../shared/paper-notes.md,
not from the vectorised core: every function is a plain loop over points with the math
module, lists and floats. It is slow on purpose; ``test_core_reference.py`` checks that the
core agrees with it, and ``benchmarks/bench_planner.py`` measures the core's speed-up over it.

Readings (the same choices the notes and the core's docstrings state):
- eq. 1-3: returns are transformed into the odom frame with the sensor's mounting pose; only
  finite readings with range_min <= r_i < range_max are points (a reading equal to range_max
  is the scanner's "no echo"); a negative angle_increment is reversed so that the points run
  counter-clockwise; a scan is a full circle when N * delta >= 2 pi - delta / 2, i.e. the
  beam after the last one falls on the first within half a step.
- eq. 2: u_i = max(0, min(r_i * delta + extra, |C O_i| - r)) with delta = |angle_increment|.
- eq. 4: consecutive points with |O_i O_i+1| < rho + u_i + u_i+1 share a boundary; on a full
  circle the last and first points are consecutive too.
- lanes: O is in Gamma([AB], R) iff its distance to the segment (ray, for an open lane) is < R.
  A point whose expanded circle passes through C (eq. 2's second term) is not in the lane of a
  path leaving C away from it: its distance is exactly r + u_i (see ``ref_unsafe``).
- eq. 8: HitObst is the unsafe point whose signed projection on CG is smallest (first in index
  order on a tie).
- exits: tangent half-angle asin(R / d), left = counter-clockwise, E = T + eps (T - O) / R;
  a boundary's left exit is the point exit with the most counter-clockwise bearing, bearings
  unwrapped along the boundary's counter-clockwise points (right: most clockwise). A point
  inside its own circle (d <= R, contact) takes the limit d -> R: half-angle pi / 2, T = C.
  Our narrow-gap rule moves a boundary's exit back toward its circle when it lies inside
  another circle (``ref_gap_margin``).
"""
from __future__ import annotations

import math

import numpy as np

from nav_subgoal.planner.params import RANGE_NOISE_SIGMAS

LEFT = 1
RIGHT = -1


class RefOPF:
    """The obstacle point field as plain lists, counter-clockwise (eq. 3)."""

    def __init__(self):
        self.beams = []      # index of each point's beam in the original message
        self.xs = []         # O_i in the odom frame
        self.ys = []
        self.ranges = []     # r_i as measured
        self.dists = []      # |C O_i|
        self.us = []         # u_i of eq. 2
        self.through_c = []  # the second term of eq. 2 decides u_i: r + u_i = |C O_i| exactly
        self.cx = 0.0        # C
        self.cy = 0.0
        self.delta = 0.0
        self.full_circle = False
        self.radius = 0.0    # r
        self.gap_margins = {}  # (point, side, eps) -> the narrow-gap margin of its exit
        self.cells = None      # (eps, cell size, {cell: point indices}) for ref_gap_margin

    def __len__(self):
        return len(self.xs)

    def expanded(self, i):
        """Return r + u_i."""
        return self.radius + self.us[i]


# -- eq. 1-3 and eq. 2 ---------------------------------------------------------------------

def ref_noise_terms(params):
    """Return (k sigma, contact radius - r, epsilon + k sigma) of the range-noise model."""
    radius = params.body_radius_m + params.safety_clearance_m
    margin = RANGE_NOISE_SIGMAS * params.range_noise_sigma_m
    contact = radius - margin
    if contact < params.body_radius_m:
        contact = params.body_radius_m
    return margin, contact - radius, params.exit_clearance_m + margin


def ref_uncertainty(range_m, distance_m, delta, radius, margin=0.0, floor=0.0):
    """Eq. 2 extended: min(r_i delta + k sigma, |C O_i| - r), at least ``floor`` (<= 0)."""
    angular = range_m * delta + margin
    safety = distance_m - radius
    u = angular if angular < safety else safety
    return u if u > floor else floor


def ref_obstacle_points(scan, pose, params):
    """Eq. 1-3: the valid returns of ``scan`` taken with base_link at ``pose``, ccw."""
    radius = params.body_radius_m + params.safety_clearance_m
    ranges = [float(v) for v in scan.ranges_m]
    n = len(ranges)
    inc = float(scan.angle_increment_rad)
    delta = abs(inc)
    # The sensor in the odom frame: pose * mount.
    c, s = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
    sx = pose.x_m + c * params.laser_x_m - s * params.laser_y_m
    sy = pose.y_m + s * params.laser_x_m + c * params.laser_y_m
    syaw = pose.yaw_rad + params.laser_yaw_rad
    # Counter-clockwise order of the beams: reversed when the increment is negative.
    order = list(range(n)) if inc >= 0.0 else list(range(n - 1, -1, -1))
    opf = RefOPF()
    opf.cx, opf.cy = float(pose.x_m), float(pose.y_m)
    opf.delta = delta
    opf.radius = radius
    opf.full_circle = n > 2 and n * delta >= 2.0 * math.pi - 0.5 * delta
    for j in order:
        r_j = ranges[j]
        if r_j == -math.inf:
            r_j = float(scan.range_min_m)  # REP 117 "too close": at range_min at the nearest
        if math.isnan(r_j) or math.isinf(r_j):
            continue  # REP 117: NaN invalid, +inf no return
        if not scan.range_min_m <= r_j < scan.range_max_m:
            continue
        theta = syaw + scan.angle_min_rad + inc * j
        x = sx + r_j * math.cos(theta)
        y = sy + r_j * math.sin(theta)
        d = math.hypot(x - opf.cx, y - opf.cy)
        opf.beams.append(j)
        opf.xs.append(x)
        opf.ys.append(y)
        opf.ranges.append(r_j)
        opf.dists.append(d)
        margin, floor, _eps = ref_noise_terms(params)
        u = ref_uncertainty(r_j, d, delta, radius, margin, floor)
        opf.us.append(u)
        opf.through_c.append(floor <= d - radius <= r_j * delta + margin)
    return opf


# -- eq. 4: the boundaries -----------------------------------------------------------------

def _adjacent_pairs(opf):
    """Yield (i, i+1) for the consecutive points, and (last, first) on a full circle."""
    n = len(opf)
    for i in range(n - 1):
        yield i, i + 1
    if opf.full_circle and n > 0:
        yield n - 1, 0


def _joined(opf, rho, i, j):
    gap = math.hypot(opf.xs[j] - opf.xs[i], opf.ys[j] - opf.ys[i])
    return gap < rho + opf.us[i] + opf.us[j]


def ref_partition_margin(opf, rho):
    """Return min | |O_i O_i+1| - (rho + u_i + u_i+1) | over the adjacent pairs (inf if none)."""
    margin = math.inf
    for i, j in _adjacent_pairs(opf):
        gap = math.hypot(opf.xs[j] - opf.xs[i], opf.ys[j] - opf.ys[i])
        margin = min(margin, abs(gap - (rho + opf.us[i] + opf.us[j])))
    return margin


def ref_boundaries(opf, rho):
    """Eq. 4: the boundaries as lists of OPF indices, each in counter-clockwise order.

    The list is ordered by each boundary's lowest point index. On a full circle a boundary
    that runs over the wrap starts at its first point after the break (its tail of high
    indices, then the low ones); an unbroken ring starts at point 0.
    """
    n = len(opf)
    if n == 0:
        return []
    runs = [[0]]
    for i in range(n - 1):
        if _joined(opf, rho, i, i + 1):
            runs[-1].append(i + 1)
        else:
            runs.append([i + 1])
    if opf.full_circle and len(runs) > 1 and _joined(opf, rho, n - 1, 0):
        last = runs.pop()
        runs[0] = last + runs[0]
    runs.sort(key=min)
    return runs


# -- Sec. 3: lanes, eq. 7-8: HitObst, eq. 9: match ----------------------------------------

def ref_lane_distance(px, py, ax, ay, bx, by, open_lane=False):
    """Return the distance from P to the segment [AB] (to the ray [AB when open)."""
    abx, aby = bx - ax, by - ay
    apx, apy = px - ax, py - ay
    length2 = abx * abx + aby * aby
    if length2 == 0.0:
        return math.hypot(apx, apy)
    t = (apx * abx + apy * aby) / length2
    if t < 0.0:
        t = 0.0
    elif t > 1.0 and not open_lane:
        t = 1.0
    return math.hypot(apx - t * abx, apy - t * aby)


def ref_unsafe(opf, i, sx, sy, open_lane=False):
    """Return True if O_i lies in the lane Gamma([CS], r + u_i) (Sec. 3).

    When the second term of eq. 2 decides u_i, the circle (O_i, r + u_i) passes through C
    (r + u_i = r + |C O_i| - r = |C O_i|). A path that leaves C away from O_i (projection of
    O_i on CS at or behind C) keeps exactly the distance |C O_i| = r + u_i: O_i is on the
    lane's edge, not in it. That is decided here in exact terms, not by rounding.
    """
    if opf.through_c[i]:
        ox, oy = opf.xs[i] - opf.cx, opf.ys[i] - opf.cy
        if ox * (sx - opf.cx) + oy * (sy - opf.cy) <= 0.0:
            return False
    d = ref_lane_distance(opf.xs[i], opf.ys[i], opf.cx, opf.cy, sx, sy, open_lane)
    return d < opf.expanded(i)


def ref_segment_safe(opf, sx, sy, members=None, open_lane=False):
    """Return True if [CS] is safe for every point (or every point of ``members``)."""
    for i in range(len(opf)) if members is None else members:
        if ref_unsafe(opf, i, sx, sy, open_lane):
            return False
    return True


def ref_projection(opf, i, gx, gy):
    """Return the signed Dist(C, Pro(O_i, CG)) of eq. 8."""
    dx, dy = gx - opf.cx, gy - opf.cy
    norm = math.hypot(dx, dy)
    if norm == 0.0:
        return 0.0
    return ((opf.xs[i] - opf.cx) * dx + (opf.ys[i] - opf.cy) * dy) / norm


def ref_hit_obstacle(opf, gx, gy, members=None, open_lane=False):
    """HitObst of eq. 8: the unsafe point with the smallest projection on CG, or None."""
    best, best_projection = None, math.inf
    for i in range(len(opf)) if members is None else sorted(members):
        if ref_unsafe(opf, i, gx, gy, open_lane):
            projection = ref_projection(opf, i, gx, gy)
            if projection < best_projection:
                best, best_projection = i, projection
    return best


def ref_match(opf, boundaries, rho, px, py, u_hat):
    """Eq. 9: the boundaries holding a point with |O_k O^| <= rho + u_k + u^.

    Returns (matching boundary numbers in order, the one whose matching point is nearest O^,
    or None when none matches).
    """
    matching, nearest, nearest_d = [], None, math.inf
    for k, boundary in enumerate(boundaries):
        found = False
        for i in boundary:
            d = math.hypot(opf.xs[i] - px, opf.ys[i] - py)
            if d <= rho + opf.us[i] + u_hat:
                found = True
                if d < nearest_d or (d == nearest_d and k < nearest):
                    nearest, nearest_d = k, d
        if found:
            matching.append(k)
    return matching, nearest


# -- Sec. 5: exits -------------------------------------------------------------------------

def ref_tangent(cx, cy, ox, oy, big_r):
    """Return (bearing of O, half-angle asin(R / d), tangent length |C T|) seen from C."""
    d = math.hypot(ox - cx, oy - cy)
    bearing = math.atan2(oy - cy, ox - cx)
    if d > big_r:
        return bearing, math.asin(big_r / d), math.sqrt(d * d - big_r * big_r)
    return bearing, math.pi / 2.0, 0.0  # C inside the circle (contact): the limit d -> R


def ref_point_exit(cx, cy, ox, oy, big_r, eps, side):
    """Return (E_x, E_y, bearing of T) for the circle (O, R) seen from C (Fig. 5)."""
    bearing, half, tangent = ref_tangent(cx, cy, ox, oy, big_r)
    phi = bearing + side * half
    tx = cx + tangent * math.cos(phi)
    ty = cy + tangent * math.sin(phi)
    ex = tx + eps * (tx - ox) / big_r
    ey = ty + eps * (ty - oy) / big_r
    return ex, ey, phi


def ref_boundary_exit(opf, boundary, eps, side):
    """LeftExit(b) / RightExit(b) and LeftObst / RightObst (Fig. 6).

    Returns (E_x, E_y, OPF index of the point that produces it, unwrapped tangent bearing).
    """
    best_i, best_phi = None, 0.0
    previous_raw = previous = None
    for i in boundary:
        raw, half, _ = ref_tangent(opf.cx, opf.cy, opf.xs[i], opf.ys[i], opf.expanded(i))
        if previous is None:
            unwrapped = raw
        else:
            step = raw - previous_raw
            while step > math.pi:
                step -= 2.0 * math.pi
            while step < -math.pi:
                step += 2.0 * math.pi
            unwrapped = previous + step
        previous_raw, previous = raw, unwrapped
        phi = unwrapped + side * half
        if best_i is None or side * phi > side * best_phi:
            best_i, best_phi = i, phi
    ox, oy, big_r = opf.xs[best_i], opf.ys[best_i], opf.expanded(best_i)
    key = (best_i, side, eps)         # Alg. 1/2 ask for the same exits again: computed once
    if key not in opf.gap_margins:
        tx, ty, _ = ref_point_exit(opf.cx, opf.cy, ox, oy, big_r, 0.0, side)
        opf.gap_margins[key] = ref_gap_margin(opf, tx, ty, (tx - ox) / big_r,
                                              (ty - oy) / big_r, eps)
    margin = opf.gap_margins[key]
    ex, ey, _ = ref_point_exit(opf.cx, opf.cy, ox, oy, big_r, margin, side)
    return ex, ey, best_i, best_phi


def ref_gap_margin(opf, tx, ty, nx, ny, eps, steps=16):
    """Our narrow-gap rule: the margin t of E = T + t n, t in eps / steps .. eps.

    The paper's eps stands unless its exit lies inside another circle, or when no t gives
    a positive clearance. Otherwise t is the first that makes min(t, clearance) largest, E
    being t from its own circle and min_j |E O_j| - (r + u_j) from every circle.
    """
    ex, ey = tx + eps * nx, ty + eps * ny
    # the circles nearer than eps to the paper's exit (the others are at least t from E at
    # every t <= eps) lie in the 3 x 3 cells round E of a grid as wide as the largest R + eps
    if opf.cells is None or opf.cells[0] != eps:
        size = max(opf.expanded(j) for j in range(len(opf))) + eps
        cells = {}
        for j in range(len(opf)):
            cells.setdefault((math.floor(opf.xs[j] / size), math.floor(opf.ys[j] / size)),
                             []).append(j)
        opf.cells = (eps, size, cells)
    _, size, cells = opf.cells
    ix, iy = math.floor(ex / size), math.floor(ey / size)
    clearances = {j: math.hypot(ex - opf.xs[j], ey - opf.ys[j]) - opf.expanded(j)
                  for dx in (-1, 0, 1) for dy in (-1, 0, 1)
                  for j in cells.get((ix + dx, iy + dy), ())}
    near = [j for j, clearance in clearances.items() if clearance < eps - 1e-6]
    if not near or min(clearances[j] for j in near) >= 0.0:
        return eps
    best_t, best = None, -math.inf
    for k in range(1, steps + 1):
        t = eps * k / steps
        ex, ey = tx + t * nx, ty + t * ny
        clearance = t
        for j in near:
            clearance = min(clearance, math.hypot(ex - opf.xs[j], ey - opf.ys[j])
                            - opf.expanded(j))
        if clearance > best:
            best_t, best = t, clearance
    return eps if best <= 0.0 else best_t


# -- Alg. 1 and 2: subgoal-obstacle pairs ------------------------------------------------

def ref_subgoal_pair(opf, boundaries, eps, blocking, side):
    """Algorithm 1 (side LEFT) or 2 (side RIGHT), step by step.

    Returns a dict: closed, subgoal (x, y) or None, obstacle (OPF index) or None, view_ahead,
    blocking_set (boundary numbers in joining order). The Step 7-8 loop stops when it meets a
    boundary a second time (the gap on its near side cannot be threaded) and hands that
    boundary to Steps 10-11; Step 12 keeps O_L of Step 3 when the ray [CS_L misses B.
    """
    other = -side
    in_b = set(boundaries[blocking])                                   # Step 1
    b_set = [blocking]
    out_b = [i for i in range(len(opf)) if i not in in_b]
    view_ahead = False
    ex = ref_boundary_exit(opf, boundaries[blocking], eps, other)      # Step 2
    candidate = (ex[0], ex[1])
    current = blocking
    for _ in range(len(boundaries)):
        ex = ref_boundary_exit(opf, boundaries[current], eps, side)    # Step 3
        s, obstacle = (ex[0], ex[1]), ex[2]
        if not ref_segment_safe(opf, s[0], s[1], in_b):                # Step 4
            if not ref_segment_safe(opf, candidate[0], candidate[1], in_b):  # Step 5
                return dict(closed=True, subgoal=None, obstacle=None, view_ahead=view_ahead,
                            blocking_set=b_set)
            s, view_ahead = candidate, True                            # Step 6
        marked, visited, cycled = None, [], False
        while True:
            hit = ref_hit_obstacle(opf, s[0], s[1], out_b)             # Step 7
            if hit is None:
                break
            marked = next(k for k, b in enumerate(boundaries) if hit in b)
            if marked in visited:
                cycled = True
                break
            visited.append(marked)
            ex = ref_boundary_exit(opf, boundaries[marked], eps, other)  # Step 8
            s, view_ahead = (ex[0], ex[1]), True
        if not cycled and ref_segment_safe(opf, s[0], s[1], in_b):     # Step 9
            if view_ahead:                                             # Step 12
                relocated = ref_hit_obstacle(opf, s[0], s[1], in_b, open_lane=True)
                if relocated is not None:
                    obstacle = relocated
            return dict(closed=False, subgoal=s, obstacle=obstacle, view_ahead=view_ahead,
                        blocking_set=b_set)
        in_b.update(boundaries[marked])                                # Step 10
        out_b = [i for i in out_b if i not in in_b]
        b_set.append(marked)
        current = marked                                               # Step 11
    raise AssertionError('Alg. 1/2 made more passes than there are boundaries')


def ref_planning_cycle(scan, pose, params, goal_xy, side=LEFT):
    """One literal planning cycle: OPF, OBF, blocking boundary along [CG], subgoal pair."""
    rho = params.rho_factor * (params.body_radius_m + params.safety_clearance_m)
    opf = ref_obstacle_points(scan, pose, params)
    boundaries = ref_boundaries(opf, rho)
    hit = ref_hit_obstacle(opf, goal_xy[0], goal_xy[1])
    if hit is None:
        return opf, boundaries, None, None
    blocking = next(k for k, b in enumerate(boundaries) if hit in b)
    pair = ref_subgoal_pair(opf, boundaries, ref_noise_terms(params)[2], blocking, side)
    return opf, boundaries, blocking, pair


# -- Scene helper (input generation only, not part of the reference) ------------------------

def cast_ranges(origin_xy, angles_rad, circles=(), segments=(), max_range_m=math.inf):
    """Ray-cast beams from ``origin_xy`` (numpy; builds test inputs, is not checked itself).

    ``circles`` are (x, y, radius), ``segments`` (x1, y1, x2, y2). Returns the nearest hit
    along each beam, +inf when nothing is hit within ``max_range_m``.
    """
    ang = np.asarray(angles_rad, dtype=float)
    dx, dy = np.cos(ang), np.sin(ang)
    best = np.full(ang.shape, np.inf)
    ox, oy = origin_xy
    for x, y, rad in circles:
        fx, fy = ox - x, oy - y
        b = fx * dx + fy * dy
        disc = b * b - (fx * fx + fy * fy - rad * rad)
        with np.errstate(invalid='ignore'):
            root = np.sqrt(disc)
        for t in (-b - root, -b + root):
            ok = (disc >= 0.0) & (t > 0.0)
            best = np.where(ok & (t < best), t, best)
    for x1, y1, x2, y2 in segments:
        ex, ey = x2 - x1, y2 - y1
        den = dx * ey - dy * ex
        with np.errstate(divide='ignore', invalid='ignore'):
            t = ((x1 - ox) * ey - (y1 - oy) * ex) / den
            s = ((x1 - ox) * dy - (y1 - oy) * dx) / den
        ok = (den != 0.0) & (t > 0.0) & (s >= 0.0) & (s <= 1.0)
        best = np.where(ok & (t < best), t, best)
    return np.where(best < max_range_m, best, np.inf)
