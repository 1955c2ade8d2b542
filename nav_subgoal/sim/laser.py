"""A SICK-like 2D laser scanner: vectorised ray casting against polygons, circles and grids.

Beams run counter-clockwise from ``angle_min = -fov/2`` (Sec. 2: indices counter-clockwise).
A 360 degree scanner uses the increment 2 pi / N so that its first and last beams do not
coincide; a narrower one spreads N beams over [-fov/2, +fov/2]. Ranges follow REP 117:
+inf = no return within max range, -inf = closer than min range, NaN = dropout (invalid).
"""
from __future__ import annotations

import math

import numpy as np

from nav_subgoal.planner.types import LaserScan, Pose2D
from nav_subgoal.sim.laser_settings import LaserSettings
from nav_subgoal.sim.world import OccupancyGrid, World


class LaserModel:
    """Scan a world from a robot pose, with Gaussian range noise and dropouts (seeded)."""

    def __init__(self, settings: LaserSettings | None = None, seed: int | None = 0):
        self.settings = settings if settings is not None else LaserSettings()
        self.rng = np.random.default_rng(seed)

    def scan(self, world: World, robot_pose: Pose2D, stamp_s: float = 0.0) -> LaserScan:
        """Return the scan seen from ``robot_pose`` (base_link in the world/odom frame)."""
        st = self.settings
        sensor = robot_pose.compose(st.mount)
        true = cast_rays(world, sensor.xy, sensor.yaw_rad + st.angles_rad, st.max_range_m)
        ranges = true.copy()
        hit = np.isfinite(ranges)
        if st.noise_sigma_m > 0.0:
            noise = self.rng.normal(0.0, st.noise_sigma_m, size=ranges.shape)
            ranges[hit] += noise[hit]
        ranges[hit & (ranges > st.max_range_m)] = np.inf
        ranges[hit & (ranges < st.min_range_m)] = -np.inf
        if st.dropout_prob > 0.0:
            ranges[self.rng.random(ranges.shape) < st.dropout_prob] = np.nan
        return LaserScan(angle_min_rad=st.angle_min_rad,
                         angle_increment_rad=st.angle_increment_rad,
                         range_min_m=st.min_range_m, range_max_m=st.max_range_m,
                         ranges_m=ranges, stamp_s=stamp_s, frame_id='laser')


def cast_rays(world: World, origin_xy: np.ndarray, angles_rad: np.ndarray,
              max_range_m: float) -> np.ndarray:
    """Return the exact range along each ray to the first obstacle, +inf beyond max_range_m."""
    origin = np.asarray(origin_xy, dtype=float).reshape(2)
    angles = np.asarray(angles_rad, dtype=float).reshape(-1)
    dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    best = np.full(len(angles), np.inf)
    seg_p, seg_q = world.segments
    if len(seg_p):
        step = np.diff(angles)
        if len(angles) > 2 and step[0] > 0 and np.allclose(step, step[0], rtol=0, atol=1e-9):
            best = np.minimum(best, cast_segments_fan(origin, dirs, float(angles[0]),
                                                      float(step[0]), seg_p, seg_q, max_range_m))
        else:
            best = np.minimum(best, cast_segments(origin, dirs, seg_p, seg_q))
    if len(world.circles):
        best = np.minimum(best, cast_circles(origin, dirs, world.circles))
    if world.grid is not None:
        best = np.minimum(best, cast_grid(world.grid, origin, dirs, max_range_m))
    best[best > max_range_m] = np.inf
    return best


def cast_segments(origin: np.ndarray, dirs: np.ndarray, p: np.ndarray,
                  q: np.ndarray) -> np.ndarray:
    """Return, per ray (N unit directions from origin), the distance to the nearest of M segments.

    Solves O + t D = P + s (Q - P) for all N x M pairs at once; +inf when no segment is hit.
    """
    e = q - p
    wx = p[:, 0] - origin[0]
    wy = p[:, 1] - origin[1]
    dx = dirs[:, 0:1]
    dy = dirs[:, 1:2]
    denom = dx * e[None, :, 1] - dy * e[None, :, 0]
    ok = np.abs(denom) > 1e-12
    safe = np.where(ok, denom, 1.0)
    t = (wx * e[:, 1] - wy * e[:, 0])[None, :] / safe
    s = (wx[None, :] * dy - wy[None, :] * dx) / safe
    valid = ok & (t >= 0.0) & (s >= 0.0) & (s <= 1.0)
    return np.where(valid, t, np.inf).min(axis=1)


def cast_segments_fan(origin: np.ndarray, dirs: np.ndarray, angle0_rad: float,
                      increment_rad: float, p: np.ndarray, q: np.ndarray,
                      max_range_m: float) -> np.ndarray:
    """Return what :func:`cast_segments` returns, for a fan of evenly spaced beams, faster.

    The beams are the unit vectors ``dirs`` at angles angle0 + k * increment (k = 0..n-1).

    Each segment is tested only against the beams inside the angle it subtends from the origin
    (plus one beam of margin each side), and segments farther than max_range_m not at all: the
    (beam, segment) candidate pairs are generated with array arithmetic and the nearest hit per
    beam is reduced with ``np.minimum.at``. The same arithmetic as the brute-force version on the
    same beams, so the same ranges to the last bit.
    """
    n = len(dirs)
    best = np.full(n, np.inf)
    near = _point_segment_distances(origin, p, q) <= max_range_m
    if not near.any():
        return best
    p, q = p[near], q[near]
    a = p - origin
    b = q - origin
    ang_a = np.arctan2(a[:, 1], a[:, 0])
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = np.einsum('ij,ij->i', a, b)
    span = np.abs(np.arctan2(cross, dot))                     # in [0, pi]
    lo = np.where(cross >= 0.0, ang_a, ang_a - span)          # counter-clockwise start
    rel = np.mod(lo - angle0_rad, 2.0 * math.pi)              # in [0, 2 pi)
    two_pi = 2.0 * math.pi
    starts, ends = [], []
    for shift in (0.0, -two_pi):                              # the interval may wrap past 2 pi
        k0 = np.floor((rel + shift) / increment_rad) - 1.0
        k1 = np.ceil((rel + shift + span) / increment_rad) + 2.0
        starts.append(np.clip(k0, 0, n))
        ends.append(np.clip(k1, 0, n))
    start = np.concatenate(starts).astype(np.int64)
    count = np.maximum(np.concatenate(ends).astype(np.int64) - start, 0)
    seg = np.tile(np.arange(len(p)), 2)
    total = int(count.sum())
    if total == 0:
        return best
    seg_of = np.repeat(seg, count)
    first = np.repeat(np.cumsum(count) - count, count)
    beam = np.repeat(start, count) + (np.arange(total) - first)
    dx, dy = dirs[beam, 0], dirs[beam, 1]
    e = (q - p)[seg_of]
    wx = p[seg_of, 0] - origin[0]
    wy = p[seg_of, 1] - origin[1]
    denom = dx * e[:, 1] - dy * e[:, 0]
    ok = np.abs(denom) > 1e-12
    safe = np.where(ok, denom, 1.0)
    t = (wx * e[:, 1] - wy * e[:, 0]) / safe
    u = (wx * dy - wy * dx) / safe
    valid = ok & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
    np.minimum.at(best, beam[valid], t[valid])
    return best


def _point_segment_distances(origin: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Return the distance from one point to each of M segments pq."""
    e = q - p
    w = origin - p
    t = np.clip(np.einsum('ij,ij->i', w, e) / np.maximum(np.einsum('ij,ij->i', e, e), 1e-300),
                0.0, 1.0)
    return np.hypot(w[:, 0] - t * e[:, 0], w[:, 1] - t * e[:, 1])


def cast_circles(origin: np.ndarray, dirs: np.ndarray, circles: np.ndarray) -> np.ndarray:
    """Return, per ray, the distance to the nearest of K circles (x, y, r); 0 from inside one."""
    f = origin[None, :] - circles[:, :2]
    c = np.einsum('ij,ij->i', f, f) - circles[:, 2] ** 2
    b = dirs @ f.T
    disc = b * b - c[None, :]
    root = np.sqrt(np.maximum(disc, 0.0))
    t = -b - root
    t = np.where(c[None, :] < 0.0, 0.0, t)
    valid = (disc >= 0.0) & (t >= 0.0)
    return np.where(valid, t, np.inf).min(axis=1)


def cast_grid(grid: OccupancyGrid, origin: np.ndarray, dirs: np.ndarray,
              max_range_m: float, chunk_cells: int = 8) -> np.ndarray:
    """Return, per ray, the distance to the first occupied cell: a DDA done for all beams at once.

    Every cell a ray enters is entered across a vertical or a horizontal grid line. The rays are
    marched in passes; in each pass every unresolved beam first skips ahead by a lower bound of
    its free distance (from the grid's distance transform), then the crossings of all those
    beams with both families of lines over the next ``chunk_cells`` (doubling each pass) are
    computed together (beams x crossings arrays), the cell entered at each crossing is looked up,
    and the nearest occupied one ends the beam. Cells outside the grid are free.
    """
    h, w = grid.shape
    res = grid.resolution_m
    o = grid.to_cells(origin)[0]
    c, s = math.cos(grid.origin.yaw_rad), math.sin(grid.origin.yaw_rad)
    d = np.stack([c * dirs[:, 0] + s * dirs[:, 1], -s * dirs[:, 0] + c * dirs[:, 1]], axis=1)
    n = len(d)
    ix0, iy0 = int(math.floor(o[0])), int(math.floor(o[1]))
    if 0 <= ix0 < w and 0 <= iy0 < h and grid.occupied[iy0, ix0]:
        return np.zeros(n)
    corners = np.array([[0, 0], [w, 0], [w, h], [0, h]], dtype=float)
    reach = min(max_range_m / res, float(np.hypot(*(corners - o).T).max()))
    flat = grid.padded_flat
    edt = grid.edt_cells
    best = np.full(n, np.inf)
    t0 = np.zeros(n)
    todo = np.arange(n)
    chunk = float(chunk_cells)
    while len(todo):
        dt = d[todo]
        p = o[None, :] + t0[todo, None] * dt
        t0[todo] += _free_distance_cells(edt, p)
        todo = todo[t0[todo] < reach]
        if not len(todo):
            break
        dt = d[todo]
        ot = o[None, :] + t0[todo, None] * dt
        span = np.minimum(chunk, reach - t0[todo])
        jj = np.arange(int(math.ceil(span.max())) + 2, dtype=float)
        hit = np.full(len(todo), np.inf)
        for axis in (0, 1):
            hit = np.minimum(hit, _first_crossing_hit(flat, w, h, ot, dt, axis, span, jj))
        found = np.isfinite(hit)
        best[todo[found]] = t0[todo[found]] + hit[found]
        t0[todo] += span
        todo = todo[~found & (t0[todo] < reach)]
        chunk *= 2.0  # the beams still going are few: longer chunks, fewer passes
    return best * res


def _free_distance_cells(edt: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Return a lower bound, in cells, of the distance from points p to any occupied cell.

    That is the centre-to-centre distance transform less one cell diagonal (p in cell coords).
    """
    h, w = edt.shape
    ix = np.floor(p[:, 0]).astype(np.int64)
    iy = np.floor(p[:, 1]).astype(np.int64)
    inside = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
    out = np.hypot(np.maximum(np.maximum(-p[:, 0], p[:, 0] - w), 0.0),
                   np.maximum(np.maximum(-p[:, 1], p[:, 1] - h), 0.0))
    dist = np.where(inside, edt[np.clip(iy, 0, h - 1), np.clip(ix, 0, w - 1)] - 1.415, out - 1.0)
    return np.maximum(dist, 0.0)


def _first_crossing_hit(flat: np.ndarray, w: int, h: int, o: np.ndarray, d: np.ndarray,
                        axis: int, span: np.ndarray, jj: np.ndarray) -> np.ndarray:
    """Return, per ray, the first crossing (within its span) that enters an occupied cell.

    The lines crossed are x = k (axis 0) or y = k (axis 1); rays start at o (N, 2) and run along
    d (N, 2), in cell units; +inf where no crossing within the span enters an occupied cell.
    """
    other = 1 - axis
    da = d[:, axis]
    oa = o[:, axis]
    forward = da > 0.0
    base = np.floor(oa)
    step = np.where(forward, 1.0, -1.0)
    lines = (base + forward)[:, None] + step[:, None] * jj[None, :]
    moving = da != 0.0
    t = (lines - oa[:, None]) / np.where(moving, da, 1.0)[:, None]
    valid = moving[:, None] & (t >= 0.0) & (t <= span[:, None])
    t = np.where(valid, t, 0.0)
    cell_a = lines - (~forward)[:, None]
    cell_b = np.floor(o[:, other][:, None] + t * d[:, other][:, None])
    ix, iy = (cell_a, cell_b) if axis == 0 else (cell_b, cell_a)
    ix = np.clip(ix + 1.0, 0.0, w + 1.0).astype(np.int64)
    iy = np.clip(iy + 1.0, 0.0, h + 1.0).astype(np.int64)
    occ = valid & flat[iy * (w + 2) + ix]
    return np.where(occ, t, np.inf).min(axis=1)
