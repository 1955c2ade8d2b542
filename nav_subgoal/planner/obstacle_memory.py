"""A remembered obstacle field: the obstacle points of past scans, kept in odom (an extension).

The paper's planner forgets each scan (Sec. 2 builds Omega from one scan). This keeps the
returns of every scan as an obstacle point field of its own, so that the subgoal graph
(subgoal_graph.py) can plan over everything seen:

- **Thinning.** One point per square cell of ``params.memory_spacing_m`` (= s, default r / 8),
  in odom. Every return that was seen has its cell's point within s * sqrt(2); along a
  surface the lanes of Sec. 3 can come nearer to the surface than to its remembered points by
  at most the sagitta s^2 / R between two neighbouring cells' points (R = r + u_i).
- **The smallest u kept.** Eq. 2's u_i = min(r_i delta, |C O_i| - r) has an angular term
  that belongs to the observation and a safety term that belongs to the robot's current
  centre C. Each cell keeps the observation with the smallest angular term (the model of
  :func:`obstacle_points.uncertainty` with |C O_i| = inf, so any range-noise term is in it:
  each return's own, rule 9's k sigma / sqrt(n) of the readings it averages); a closer look
  sharpens it (the point keeps its place in its cell, so that nodes and lanes built on it stay
  valid). Each point also keeps the noise term of the reading its place came from
  (``noise_margin_m``), which rule 4's proofs shrink its disc by.
  :meth:`ObstacleMemory.field` recomputes the safety term from the current C, as eq. 2 does.
- **Ray clearing.** A remembered point whose bearing from the sensor lies between two beams
  that both passed beyond it by more than a margin (its own angular term, the beam's at that
  range and the thinning cell) is removed: the scan saw through it. A beam with no return
  (+inf, or a reading at or beyond range_max: REP 117) passed as far as range_max; a NaN or
  otherwise invalid beam passed nowhere, so it clears nothing. The wedge of *both* beams is
  used, not the nearer beam's alone, so that a wall seen at a grazing angle (whose one
  neighbouring beam ends farther than the point) is not cleared.
- **Cost.** Points are stored sorted by a key whose high bits are a coarse cell of
  ``COARSE_CELLS`` x ``COARSE_CELLS`` thinning cells: the points of any set of coarse cells are
  found by binary search, so an update touches the beams and the points within range_max of
  the sensor, vectorised. Inserting and removing points moves the sorted arrays (a memcpy,
  the only O(N) step); the radius bound is applied every ``RADIUS_TRIM_EVERY`` updates.
- **Bound.** Points farther than ``memory_radius_m`` from C are forgotten, and when there are
  more than ``memory_max_points`` the farthest go.
- **Seen space** (rule 17, seen_space.py): the cells the beams crossed, marked from each new
  view of the sensor and forgotten beyond ``memory_radius_m`` with the points; the chain
  search charges an edge for its length outside them.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass
import math

import numpy as np

from nav_subgoal.planner.obstacle_points import (ObstaclePointField, scan_returns, uncertainty,
                                                 uncertainty_from_term)
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.seen_space import SEEN_CELL_FACTOR, SeenSpace
from nav_subgoal.planner.types import LaserScan, Pose2D

COARSE_BITS = 5                   # a coarse cell is 2^5 x 2^5 thinning cells (0.52 m at s = r/8)
COARSE_CELLS = 1 << COARSE_BITS
_AXIS_BITS = 21                   # coarse index range per axis: +-2^20 coarse cells
_OFFSET = 1 << (_AXIS_BITS - 1 + COARSE_BITS)   # shifts thinning indices to non-negative
_FINE_MASK = COARSE_CELLS - 1
RADIUS_TRIM_EVERY = 16            # updates between two passes of the radius bound
ACROSS_MAX_BEAMS = 64             # seen_through(across=True) reads at most this many beams
BUDGET_SLACK = 0.05               # over budget, forget down to (1 - slack) of it at once
SQRT2 = math.sqrt(2.0)
_TINY = 1e-300                    # stands in for a zero segment length (no division by 0)


def angular_term(range_m: np.ndarray, delta_rad: float, params: PlannerParams,
                 noise_m: np.ndarray | None = None) -> np.ndarray:
    """Return eq. 2's first term for returns at range_m: u_i with |C O_i| = inf.

    It belongs to the observation (r_i delta and the parameters' range terms), not to where the
    robot is now; :func:`obstacle_points.uncertainty` is the one model of it. ``noise_m``:
    each return's own noise term (rule 9's k sigma / sqrt(n), ObstaclePointField.noise_margin_m)
    in place of one reading's k sigma.
    """
    range_m = np.asarray(range_m, dtype=float)
    return uncertainty(range_m, np.full(range_m.shape, np.inf), delta_rad, params, noise_m)


def cell_indices(points_xy: np.ndarray, spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the thinning cell (ix, iy) of each point, shifted to be non-negative."""
    ij = np.floor(np.asarray(points_xy, dtype=float) / spacing_m).astype(np.int64) + _OFFSET
    return ij[:, 0], ij[:, 1]


def cell_keys(ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
    """Return the sort key of thinning cells: coarse x, coarse y, then fine x, fine y."""
    cx, cy = ix >> COARSE_BITS, iy >> COARSE_BITS
    return ((cx << (_AXIS_BITS + 2 * COARSE_BITS)) | (cy << (2 * COARSE_BITS))
            | ((ix & _FINE_MASK) << COARSE_BITS) | (iy & _FINE_MASK))


def coarse_keys(cx: np.ndarray, cy: np.ndarray) -> np.ndarray:
    """Return the key of coarse cells (the high bits of :func:`cell_keys`)."""
    return (np.asarray(cx, dtype=np.int64) << _AXIS_BITS) | np.asarray(cy, dtype=np.int64)


def coarse_of(keys: np.ndarray) -> np.ndarray:
    """Return the coarse key of thinning-cell keys."""
    return keys >> (2 * COARSE_BITS)


def lane_sq_distances(px, py, ax, ay, bx, by) -> np.ndarray:
    """Return the squared distance of points (px, py) to segments [A B], broadcast (Sec. 3).

    Any argument may be an array: one segment against many points, many segments against
    one point, or (K, 1) segments against (1, W) points. A segment of length 0 is its point.
    """
    abx, aby = bx - ax, by - ay
    apx, apy = px - ax, py - ay
    length2 = abx * abx + aby * aby
    dot = apx * abx + apy * aby
    if np.ndim(length2) == 0:
        t = dot / length2 if length2 > 0.0 else dot * 0.0
    else:                          # where length2 is 0, dot is 0 too
        t = dot / np.maximum(length2, _TINY)
    t = np.minimum(np.maximum(t, 0.0), 1.0)
    dx = apx - t * abx
    dy = apy - t * aby
    return dx * dx + dy * dy


# lane_prefix_share's t stops this share of [AB] short of the edge, so that rounding (1e-15
# of a squared metre) does not put the prefix's end just inside the point's limit.
PREFIX_ROUNDING = 1e-9


def lane_prefix_share(px, py, limit2, ax, ay, bx, by) -> float:
    """Return the largest t in [0, 1] with no point (px, py) nearer than its limit to [A, P_t].

    P_t = A + t (B - A). The distance from a point to [A, P_t] only falls as t grows: a point
    at perpendicular distance h from line AB, foot at s along it, meets the prefix from
    t = s - sqrt(limit^2 - h^2) / |AB| on, if h < limit, never otherwise (Sec. 3's lane,
    exactly, for every prefix at once). At that t the point lies on the lane's edge, which
    the lane test counts as safe; a point within its limit of A blocks every prefix (t = 0).
    """
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    if length2 <= 0.0 or np.size(px) == 0:
        return 1.0
    apx, apy = px - ax, py - ay
    s = (apx * dx + apy * dy) / length2
    ap2 = apx * apx + apy * apy
    h2 = ap2 - s * s * length2
    at_a = ap2 < limit2                       # within its limit of A: no prefix is safe
    meets = at_a | ((h2 < limit2) & (s > 0.0))
    if not meets.any():
        return 1.0
    t = np.where(at_a[meets], 0.0,
                 s[meets] - np.sqrt(np.maximum(limit2[meets] - h2[meets], 0.0) / length2))
    return float(min(max(t.min() - PREFIX_ROUNDING, 0.0), 1.0))


def dilate_coarse(coarse: np.ndarray) -> np.ndarray:
    """Return the coarse cells and their eight neighbours (sorted, unique)."""
    mask = (1 << _AXIS_BITS) - 1
    cx, cy = coarse >> _AXIS_BITS, coarse & mask
    off = np.array([-1, 0, 1])
    ox, oy = np.meshgrid(off, off)
    return np.unique(coarse_keys((cx[:, None] + ox.ravel()).ravel(),
                                 (cy[:, None] + oy.ravel()).ravel()))


def pairs_near_keys(keys: np.ndarray, spacing_m: float, xy: np.ndarray,
                    reach_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Return (query, index) pairs: each query with every point near it, of sorted cell keys.

    ``keys`` are the sorted :func:`cell_keys` (thinning cell ``spacing_m``) of some points.
    Every point within ``reach_m`` of a query is paired with it, and some farther ones (a
    superset), vectorised: per coarse cell that meets the query's box [xy - reach,
    xy + reach], the points of the thinning columns that meet it (one contiguous run of the
    sorted keys). Queries come out in order (``query`` is non-decreasing).
    """
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if xy.shape[0] == 0 or keys.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    lo_i = np.floor((xy - reach_m) / spacing_m).astype(np.int64) + _OFFSET
    hi_i = np.floor((xy + reach_m) / spacing_m).astype(np.int64) + _OFFSET
    c_lo, c_hi = lo_i >> COARSE_BITS, hi_i >> COARSE_BITS
    span = int((c_hi - c_lo).max()) + 1
    off = np.arange(span, dtype=np.int64)
    cx = c_lo[:, 0, None] + off                              # (Q, span)
    cy = c_lo[:, 1, None] + off
    fx0 = np.maximum(lo_i[:, 0, None] - (cx << COARSE_BITS), 0)
    fx1 = np.minimum(hi_i[:, 0, None] - (cx << COARSE_BITS), _FINE_MASK)
    valid = (cx <= c_hi[:, 0, None])[:, :, None] & (cy <= c_hi[:, 1, None])[:, None, :]
    base = ((cx[:, :, None] << _AXIS_BITS) | cy[:, None, :]) << (2 * COARSE_BITS)
    first = base | (fx0 << COARSE_BITS)[:, :, None]
    after = (base | (fx1 << COARSE_BITS)[:, :, None]) + COARSE_CELLS
    lo = np.searchsorted(keys, first[valid])
    hi = np.searchsorted(keys, after[valid])
    query = np.repeat(np.nonzero(valid)[0], hi - lo)
    return query, _ranges(lo, hi)


@dataclass(frozen=True)
class MemoryUpdate:
    """What one update changed."""

    inserted: int                # points in cells that had none
    sharpened: int               # cells whose point was replaced by a smaller angular term
    cleared: int                 # points removed by ray clearing
    forgotten: int               # points removed by the radius or the budget
    removed_keys: np.ndarray     # thinning-cell keys of every removed point (sorted)
    inserted_keys: np.ndarray    # thinning-cell keys of the points inserted (sorted)
    changed_coarse: np.ndarray   # coarse keys where points were inserted or removed (sorted)
    update_index: int            # the memory's update counter after this update


class ObstacleMemory:
    """Remembered obstacle points in odom, one per thinning cell (see the module docstring)."""

    def __init__(self, params: PlannerParams):
        self._spacing = params.memory_spacing_m
        self._coarse_m = self._spacing * COARSE_CELLS
        self._keys = np.zeros(0, dtype=np.int64)
        self._xy = np.zeros((0, 2))
        self._angular = np.zeros(0)
        self._noise = np.zeros(0)
        self._angular_max: float | None = None
        self._updates = 0
        self._seen = SeenSpace(SEEN_CELL_FACTOR * params.effective_radius_m)
        # per coarse cell, the last update that inserted / removed points there (sorted keys)
        self._stamps = {kind: (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
                        for kind in ('inserted', 'removed')}

    # ----------------------------------------------------------------- state
    @property
    def size(self) -> int:
        """Return the number of remembered points."""
        return int(self._keys.size)

    @property
    def spacing_m(self) -> float:
        """Return the thinning cell s."""
        return self._spacing

    @property
    def coarse_cell_m(self) -> float:
        """Return the side of a coarse cell (the unit of queries and change stamps)."""
        return self._coarse_m

    @property
    def points_xy(self) -> np.ndarray:
        """Return the remembered points (N, 2) in odom (read-only view)."""
        return _read_only(self._xy)

    @property
    def angular_m(self) -> np.ndarray:
        """Return each point's smallest angular term of eq. 2 (r_i delta + range terms)."""
        return _read_only(self._angular)

    @property
    def noise_margin_m(self) -> np.ndarray:
        """Return each point's range noise term: that of the reading its place came from.

        Rule 9's k sigma / sqrt(n) of the return first kept in its cell (one reading's k sigma
        when it was not averaged; 0 when the noise is not told). A sharper look changes the
        angular term, not the point's place, so not this: it bounds how far the kept point
        itself may lie short (rule 4's proofs shrink each disc by it).
        """
        return _read_only(self._noise)

    @property
    def angular_max_m(self) -> float:
        """Return the largest angular term of any remembered point (0 when empty)."""
        if self._angular_max is None:
            self._angular_max = float(self._angular.max()) if self._angular.size else 0.0
        return self._angular_max

    @property
    def keys(self) -> np.ndarray:
        """Return the sorted thinning-cell keys of the points (read-only view)."""
        return _read_only(self._keys)

    @property
    def seen_space(self) -> SeenSpace:
        """Return the cells the beams have crossed (rule 17's seen space)."""
        return self._seen

    @property
    def update_index(self) -> int:
        """Return the number of updates so far (the stamp of the latest change)."""
        return self._updates

    def snapshot(self) -> ObstacleMemory:
        """Return a copy that later updates leave as it is (a search over several cycles).

        Updates replace the arrays, except a sharper angular term, which is written in place:
        that one array is copied, the others are shared.
        """
        frozen = copy.copy(self)
        frozen._angular = self._angular.copy()
        frozen._stamps = dict(self._stamps)
        frozen._seen = self._seen.snapshot()
        return frozen

    def clear(self) -> None:
        """Forget every remembered point (every coarse cell counts as changed)."""
        changed = np.unique(coarse_of(self._keys))
        self._keys = np.zeros(0, dtype=np.int64)
        self._xy = np.zeros((0, 2))
        self._angular = np.zeros(0)
        self._noise = np.zeros(0)
        self._angular_max = None
        self._updates += 1
        self._stamp('removed', changed)
        self._seen.clear()

    # ----------------------------------------------------------------- queries
    def coarse_cells_of(self, points_xy: np.ndarray) -> np.ndarray:
        """Return the coarse key of the coarse cell holding each point."""
        ix, iy = cell_indices(np.asarray(points_xy, dtype=float).reshape(-1, 2), self._spacing)
        return coarse_keys(ix >> COARSE_BITS, iy >> COARSE_BITS)

    def cell_keys_of(self, points_xy: np.ndarray) -> np.ndarray:
        """Return the thinning-cell key of each point (the key its remembered point has)."""
        return cell_keys(*cell_indices(np.asarray(points_xy, dtype=float).reshape(-1, 2),
                                       self._spacing))

    def coarse_centres(self, coarse: np.ndarray) -> np.ndarray:
        """Return the centre (odom) of each coarse cell."""
        mask = (1 << _AXIS_BITS) - 1
        cx, cy = coarse >> _AXIS_BITS, coarse & mask
        x = ((cx << COARSE_BITS) - _OFFSET) * self._spacing + 0.5 * self._coarse_m
        y = ((cy << COARSE_BITS) - _OFFSET) * self._spacing + 0.5 * self._coarse_m
        return np.column_stack((x, y)).astype(float)

    def coarse_cells_near_segment(self, a_xy: np.ndarray, b_xy: np.ndarray,
                                  margin_m: float) -> np.ndarray:
        """Return the coarse keys of every coarse cell within ``margin_m`` of [AB] (a superset).

        The segment is sampled every half coarse cell and each sample's cell is dilated by
        ceil(margin / cell) + 1 cells, which covers the margin and the sampling step.
        """
        a = np.asarray(a_xy, dtype=float)
        b = np.asarray(b_xy, dtype=float)
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        steps = max(1, int(math.ceil(length / (0.5 * self._coarse_m))))
        t = np.linspace(0.0, 1.0, steps + 1)
        samples = a + t[:, None] * (b - a)
        ix, iy = cell_indices(samples, self._spacing)
        cx, cy = ix >> COARSE_BITS, iy >> COARSE_BITS
        k = int(math.ceil(margin_m / self._coarse_m)) + 1
        off = np.arange(-k, k + 1)
        ox, oy = np.meshgrid(off, off)
        keys = coarse_keys((cx[:, None] + ox.ravel()[None, :]).ravel(),
                           (cy[:, None] + oy.ravel()[None, :]).ravel())
        return np.unique(keys)

    def coarse_cells_in_box(self, lo_xy, hi_xy) -> np.ndarray:
        """Return the coarse keys of every coarse cell meeting the box [lo, hi] (sorted)."""
        s = self._spacing
        x0 = (math.floor(lo_xy[0] / s) + _OFFSET) >> COARSE_BITS
        x1 = (math.floor(hi_xy[0] / s) + _OFFSET) >> COARSE_BITS
        y0 = (math.floor(lo_xy[1] / s) + _OFFSET) >> COARSE_BITS
        y1 = (math.floor(hi_xy[1] / s) + _OFFSET) >> COARSE_BITS
        cx = np.arange(x0, x1 + 1, dtype=np.int64)
        cy = np.arange(y0, y1 + 1, dtype=np.int64)
        return ((np.repeat(cx, cy.size) << _AXIS_BITS) | np.tile(cy, cx.size))

    def lane_indices(self, a_xy, b_xy, reach_m: float) -> np.ndarray:
        """Return the indices of the points of every coarse cell within ``reach_m`` of [AB].

        A superset of the points within reach_m of the segment: a cell is taken when its
        centre lies within reach_m + half its diagonal. The cells of one column of coarse
        cells that meet the band round [AB] are contiguous (the band is convex), and so are
        their points in the sorted arrays: one binary search per column.
        """
        if self._keys.size == 0:
            return np.zeros(0, dtype=np.int64)
        cx, lo_y, hi_y = self._lane_columns(a_xy, b_xy, reach_m)
        shift = 2 * COARSE_BITS
        lo = np.searchsorted(self._keys, ((cx << _AXIS_BITS) | lo_y) << shift)
        hi = np.searchsorted(self._keys, (((cx << _AXIS_BITS) | hi_y) + 1) << shift)
        return _ranges(lo, hi)

    def lane_cells(self, a_xy, b_xy, reach_m: float) -> np.ndarray:
        """Return the coarse keys of the cells :meth:`lane_indices` reads (sorted)."""
        cx, lo_y, hi_y = self._lane_columns(a_xy, b_xy, reach_m)
        return _ranges((cx << _AXIS_BITS) | lo_y, ((cx << _AXIS_BITS) | hi_y) + 1)

    def _lane_columns(self, a_xy, b_xy, reach_m: float):
        """Return, per column of coarse cells meeting the band round [AB], its cell rows."""
        ax, ay, bx, by = float(a_xy[0]), float(a_xy[1]), float(b_xy[0]), float(b_xy[1])
        s, size = self._spacing, self._coarse_m
        x0 = (math.floor((min(ax, bx) - reach_m) / s) + _OFFSET) >> COARSE_BITS
        x1 = (math.floor((max(ax, bx) + reach_m) / s) + _OFFSET) >> COARSE_BITS
        y0 = (math.floor((min(ay, by) - reach_m) / s) + _OFFSET) >> COARSE_BITS
        y1 = (math.floor((max(ay, by) + reach_m) / s) + _OFFSET) >> COARSE_BITS
        cx = np.arange(x0, x1 + 1, dtype=np.int64)
        if cx.size * (y1 - y0 + 1) <= 4:
            return cx, np.full(cx.size, y0, dtype=np.int64), np.full(cx.size, y1,
                                                                    dtype=np.int64)
        cy = np.arange(y0, y1 + 1, dtype=np.int64)
        xc = ((cx << COARSE_BITS) - _OFFSET) * s + 0.5 * size
        yc = ((cy << COARSE_BITS) - _OFFSET) * s + 0.5 * size
        limit = reach_m + size * math.sqrt(0.5)
        near = lane_sq_distances(xc[:, None], yc[None, :], ax, ay, bx, by) <= limit * limit
        rows = near.any(axis=1)
        near = near[rows]
        return cx[rows], y0 + np.argmax(near, axis=1), y1 - np.argmax(near[:, ::-1], axis=1)

    def pairs_near(self, xy: np.ndarray, reach_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Return (query, point) index pairs for the points near each query position.

        Every point within ``reach_m`` of a query is paired with it, and some farther ones
        (a superset): see :func:`pairs_near_keys`.
        """
        return pairs_near_keys(self._keys, self._spacing, xy, reach_m)

    def indices_in_coarse(self, coarse: np.ndarray) -> np.ndarray:
        """Return the indices of the points in the given coarse cells (binary search)."""
        coarse = np.asarray(coarse, dtype=np.int64)
        if coarse.size == 0 or self._keys.size == 0:
            return np.zeros(0, dtype=np.int64)
        lo = np.searchsorted(self._keys, coarse << (2 * COARSE_BITS))
        hi = np.searchsorted(self._keys, (coarse + 1) << (2 * COARSE_BITS))
        return _ranges(lo, hi)

    def indices_near_segment(self, a_xy: np.ndarray, b_xy: np.ndarray,
                             margin_m: float) -> np.ndarray:
        """Return the indices of (a superset of) the points within ``margin_m`` of [AB]."""
        return self.indices_in_coarse(self.coarse_cells_near_segment(a_xy, b_xy, margin_m))

    def changed_since(self, coarse: np.ndarray, update_index: int, *, inserted: bool = True,
                      removed: bool = True) -> bool:
        """Return True if points were inserted (or removed) in the coarse cells since a stamp.

        ``update_index`` is the stamp (:attr:`update_index` when a result was cached). A
        point replaced by a sharper one of its cell is neither (it moves by less than the
        cell's diagonal).
        """
        for kind, wanted in (('inserted', inserted), ('removed', removed)):
            keys, vals = self._stamps[kind]
            if not wanted or keys.size == 0 or coarse.size == 0:
                continue
            pos = np.minimum(np.searchsorted(keys, coarse), keys.size - 1)
            hit = keys[pos] == coarse
            if (vals[pos[hit]] > update_index).any():
                return True
        return False

    def uncertainty_from(self, center_xy: np.ndarray, indices: np.ndarray | None = None,
                         params: PlannerParams | None = None,
                         radius_m: float | None = None) -> np.ndarray:
        """Return eq. 2's u_i = min(angular term, |C O_i| - r), clamped at 0, seen from C."""
        r = params.effective_radius_m if radius_m is None else radius_m
        p = self._xy if indices is None else self._xy[indices]
        a = self._angular if indices is None else self._angular[indices]
        d = np.hypot(p[:, 0] - center_xy[0], p[:, 1] - center_xy[1])
        # eq. 2 with the stored angular term in place of r_i * delta + k sigma
        floor = 0.0 if params is None else params.contact_radius_m - params.effective_radius_m
        return uncertainty_from_term(a, d, r, floor)

    def field(self, center_xy: np.ndarray, params: PlannerParams,
              within_m: float | None = None) -> ObstaclePointField:
        """Return the remembered points as an obstacle point field seen from C.

        u_i follows eq. 2 from the current C (see :meth:`uncertainty_from`), so safety.py's
        lanes (unsafe_mask, segment_is_safe, hit_obstacle) work on it unchanged. With
        ``within_m`` only the points of the coarse cells within that distance of C are in it.
        The points are in storage order (not a scan's order): build no boundaries from it.
        """
        c = np.asarray(center_xy, dtype=float)
        if within_m is None:
            idx = np.arange(self.size)
        else:
            idx = self.indices_in_coarse(self.coarse_cells_in_box(c - within_m, c + within_m))
        p = self._xy[idx]
        d = np.hypot(p[:, 0] - c[0], p[:, 1] - c[1])
        u = uncertainty_from_term(self._angular[idx], d, params.effective_radius_m,
                                  params.contact_radius_m - params.effective_radius_m)
        return ObstaclePointField(
            points_xy=p, beam_index=np.full(idx.size, -1), range_m=d, distance_m=d,
            uncertainty_m=u, center_xy=c, sensor_pose=Pose2D(float(c[0]), float(c[1]), 0.0),
            angle_min_rad=-math.pi, angle_max_rad=math.pi, angular_resolution_rad=0.0,
            full_circle=False, beam_count=0, invalid_count=0, range_max_m=math.inf,
            remembered_count=int(idx.size))

    # ----------------------------------------------------------------- update
    def update(self, scan: LaserScan, opf: ObstaclePointField,
               params: PlannerParams) -> MemoryUpdate:
        """Clear what ``scan`` saw through, then remember its obstacle points (``opf``).

        ``opf`` must be the field built from ``scan`` (build_obstacle_point_field): its sensor
        pose places the beams in odom, its points (without any appended remembered points)
        are the ones to keep.
        """
        ranges = np.asarray(scan.ranges_m, dtype=float)
        if ranges.size != opf.beam_count:
            raise ValueError(f'the scan has {ranges.size} beams but the field was built from '
                             f'{opf.beam_count}')
        self._updates += 1
        self._angular_max = None
        removed = [np.zeros(0, dtype=np.int64)]
        ret = scan_returns(ranges, scan)
        free = _free_ranges(ret, scan)
        cleared = self._clear_seen_through(ret, free, scan, opf, params, removed)
        inserted, sharpened, new_keys, sharper_keys = self._insert(opf, params)
        forgotten = self._bound(opf.center_xy, params, removed)
        self._see(ret, free, opf, params)
        removed_keys = np.unique(np.concatenate(removed))
        # a sharper term shrinks a circle: like a removal it can only free lanes
        self._stamp('removed', np.unique(coarse_of(np.concatenate((removed_keys,
                                                                   sharper_keys)))))
        self._stamp('inserted', np.unique(coarse_of(new_keys)))
        changed = np.unique(coarse_of(np.concatenate((removed_keys, new_keys))))
        return MemoryUpdate(inserted, sharpened, cleared, forgotten, removed_keys,
                            np.setdiff1d(new_keys, removed_keys), changed, self._updates)

    def _see(self, ret, free: np.ndarray, opf: ObstaclePointField,
             params: PlannerParams) -> None:
        """Mark the cells this scan's beams crossed (rule 17), from a new view only."""
        sensor = opf.sensor_pose
        s_xy = np.array([sensor.x_m, sensor.y_m])
        if self._updates % RADIUS_TRIM_EVERY == 0:
            self._seen.trim(opf.center_xy, params.memory_radius_m)
        if not self._seen.is_new_view(s_xy, sensor.yaw_rad):
            return
        self._seen.update(s_xy, sensor.yaw_rad, sensor.yaw_rad + ret.angle_min_rad,
                          ret.delta_rad, free)

    def _clear_seen_through(self, ret, free: np.ndarray, scan, opf, params, removed) -> int:
        """Ray clearing: remove the points both neighbouring beams passed beyond (see above)."""
        if self._keys.size == 0 or opf.beam_count < 2:
            return 0
        reach = min(float(free.max()), params.memory_radius_m + self._coarse_m)
        if reach <= scan.range_min_m:
            return 0
        sensor = opf.sensor_pose
        s_xy = np.array([sensor.x_m, sensor.y_m])
        idx = self.indices_in_coarse(self.coarse_cells_in_box(s_xy - reach, s_xy + reach))
        if idx.size == 0:
            return 0
        gone = seen_through(self._xy[idx], self._angular[idx], self._spacing, sensor,
                            ret.angle_min_rad, ret.delta_rad, ret.full_circle, free,
                            scan.range_min_m, params)
        if not gone.any():
            return 0
        drop = idx[gone]
        removed.append(self._keys[drop])
        self._remove(drop)
        return int(drop.size)

    def _insert(self, opf: ObstaclePointField, params: PlannerParams):
        """Thin the scan's own points into cells and merge them, keeping the smallest term."""
        own = opf.size - opf.remembered_count
        if own <= 0:
            return 0, 0, np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        p = opf.points_xy[:own]
        noise = np.full(own, params.range_noise_margin_m) if opf.noise_margin_m is None \
            else np.asarray(opf.noise_margin_m[:own], dtype=float)
        angular = angular_term(opf.range_m[:own], opf.angular_resolution_rad, params, noise)
        keys = cell_keys(*cell_indices(p, self._spacing))
        order = np.lexsort((angular, keys))          # per cell, the smallest term first
        keys, first = np.unique(keys[order], return_index=True)
        pick = order[first]
        p, angular, noise = p[pick], angular[pick], noise[pick]
        pos = np.searchsorted(self._keys, keys)
        old = pos < self._keys.size
        old[old] = self._keys[pos[old]] == keys[old]
        # A cell seen again keeps the smaller angular term. Its point stays where it is: the
        # sharper return lies in the same cell, within s sqrt(2) of it, as every return the
        # point stands for; a point that stays put keeps the nodes and lanes built on it.
        sharper = old.copy()
        sharper[old] = angular[old] < self._angular[pos[old]]
        at = pos[sharper]
        self._angular[at] = angular[sharper]
        new = ~old
        if new.any():
            self._keys = np.insert(self._keys, pos[new], keys[new])
            self._xy = np.insert(self._xy, pos[new], p[new], axis=0)
            self._angular = np.insert(self._angular, pos[new], angular[new])
            self._noise = np.insert(self._noise, pos[new], noise[new])
        return int(new.sum()), int(at.size), keys[new], keys[sharper]

    def _bound(self, center_xy: np.ndarray, params: PlannerParams, removed) -> int:
        """Forget the points beyond memory_radius_m (every few updates) and over the budget."""
        forgotten = 0
        if self._updates % RADIUS_TRIM_EVERY == 0 and self._keys.size:
            d2 = ((self._xy - center_xy) ** 2).sum(axis=1)
            far = np.flatnonzero(d2 > params.memory_radius_m ** 2)
            if far.size:
                removed.append(self._keys[far])
                self._remove(far)
                forgotten += int(far.size)
        budget = params.memory_max_points
        if self._keys.size > budget:
            keep = max(1, int(budget * (1.0 - BUDGET_SLACK)))
            d2 = ((self._xy - center_xy) ** 2).sum(axis=1)
            far = np.argpartition(d2, keep - 1)[keep:]
            removed.append(self._keys[far])
            self._remove(far)
            forgotten += int(far.size)
        return forgotten

    def _remove(self, indices: np.ndarray) -> None:
        keep = np.ones(self._keys.size, dtype=bool)
        keep[indices] = False
        self._keys, self._xy, self._angular, self._noise = self._keys[keep], self._xy[keep], \
            self._angular[keep], self._noise[keep]

    def _stamp(self, kind: str, coarse: np.ndarray) -> None:
        """Record that points were inserted or removed in the coarse cells in this update."""
        if coarse.size == 0:
            return
        old_keys, old_vals = self._stamps[kind]
        keys = np.union1d(old_keys, coarse)
        vals = np.zeros(keys.size, dtype=np.int64)
        if old_keys.size:
            vals[np.searchsorted(keys, old_keys)] = old_vals
        vals[np.searchsorted(keys, coarse)] = self._updates
        self._stamps[kind] = (keys, vals)


def seen_through(points_xy: np.ndarray, angular_m: np.ndarray, cell_m: float,
                 sensor_pose: Pose2D, angle_min_rad: float, delta_rad: float,
                 full_circle: bool, free_m: np.ndarray, range_min_m: float,
                 params: PlannerParams, across: bool = False) -> np.ndarray:
    """Return which points a scan saw through (ray clearing, see the module docstring).

    ``free_m``: how far each counter-clockwise beam (sensor frame, from ``angle_min_rad`` by
    ``delta_rad``) saw free space, 0 where it says nothing. A point is seen through when the
    beams beside its bearing that say something (at least two) all passed beyond it by more
    than a margin: its own angular term (``angular_m``), the beam's at that range and
    sqrt(2) ``cell_m`` (the cell its place stands for); and it lies farther than
    ``range_min_m`` from the sensor. Without ``across`` those are the two beams beside its
    bearing; with it, every beam whose bearing passes within that margin of the point (up to
    ACROSS_MAX_BEAMS of them; a point wider than that is not seen through), so that a point
    read off by its noise beside a gap is not cleared by the beams through the gap.
    """
    n = free_m.size
    v = np.asarray(points_xy, dtype=float) - [sensor_pose.x_m, sensor_pose.y_m]
    rho = np.hypot(v[:, 0], v[:, 1])
    rel = (np.arctan2(v[:, 1], v[:, 0]) - sensor_pose.yaw_rad - angle_min_rad) % (2 * math.pi)
    # The beam's own angular term at the point's range (eq. 2, with any range terms).
    margin = angular_term(rho, delta_rad, params) + angular_m + SQRT2 * cell_m
    half = np.arcsin(np.minimum(margin / np.maximum(rho, _TINY), 1.0)) if across else 0.0
    first = np.floor((rel - half) / delta_rad).astype(np.int64)
    last = np.floor((rel + half) / delta_rad).astype(np.int64) + 1
    width = last - first + 1                       # 2 beams without ``across``
    beams = first[:, None] + np.arange(min(int(width.max(initial=2)), ACROSS_MAX_BEAMS))
    if full_circle:
        beams %= n
        blind = np.zeros(beams.shape, dtype=bool)
    else:
        blind = (beams < 0) | (beams > n - 1)      # outside the scan: it says nothing there
    seen = np.where(blind, 0.0, free_m[np.clip(beams, 0, n - 1)])
    says = (seen > 0.0) & (first[:, None] + np.arange(beams.shape[1]) <= last[:, None])
    wedge = np.where(says, seen, np.inf).min(axis=1)
    return (width <= ACROSS_MAX_BEAMS) & (says.sum(axis=1) >= 2) & (rho > range_min_m) & \
        (rho + margin < wedge)


def _free_ranges(ret, scan: LaserScan) -> np.ndarray:
    """Return how far each counter-clockwise beam saw free space (REP 117; 0 if invalid)."""
    free = np.zeros(ret.beam.size)
    free[ret.valid] = ret.ranges[ret.valid]
    no_return = np.isposinf(ret.ranges) | (ret.ranges >= scan.range_max_m)
    free[no_return] = scan.range_max_m
    return free


def _read_only(array: np.ndarray) -> np.ndarray:
    """Return a read-only view of an array."""
    view = array.view()
    view.setflags(write=False)
    return view


def _ranges(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Return the concatenation of arange(lo[k], hi[k]) for every k, vectorised."""
    lengths = hi - lo
    keep = lengths > 0
    lo, lengths = lo[keep], lengths[keep]
    total = int(lengths.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    starts = np.cumsum(lengths) - lengths
    return np.repeat(lo - starts, lengths) + np.arange(total)
