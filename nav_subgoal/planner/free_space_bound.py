"""A lower bound of the way to the goal round the remembered walls: memory mode's A* heuristic.

Sec. 3's lane [AB] is unsafe when a remembered point O_i lies nearer the segment than its
limit r + u_i (less the lane tolerance), and u_i is never below eq. 2's floor (c - r, <= 0):
every limit is at least ``radius_m`` = r + floor - tolerance. A raster cell whose centre lies
within radius_m - s / sqrt(2) of a remembered point (s: the cell's side) lies wholly within
radius_m of it, *certainly blocked*: no safe lane has a point in it, from any C, with u_i or
without.

Any safe chain C -> S_1 -> ... -> G is then a curve through the other cells. Sampled every s
along its length L, consecutive samples lie in the same or in neighbouring cells (8-connected),
so the chessboard breadth-first distance k from G's cell to the cell of a node, over the free
cells, is at most L / s + 1: ``s max(0, k - 2)`` (one step more for rounding at the cell
borders) is a lower bound of the length of every safe chain from that node to G, and a node
whose cell the search from G never reaches has no chain to G at all (inf). The same samples
give the levels of an edge's two ends: they differ by at most ceil(|AB| / s), and an edge whose
ends differ by more runs through a wall (may_be_safe). In a maze the straight line to G runs
through walls; this bound goes round them, which is what keeps A* from trying every corridor
(Euclid alone counts a wall as open).

The bound is admissible but not consistent (two ends of a short safe edge can differ by up to
one cell in it), so the search that uses it re-opens a node when a cheaper way to it turns up
(SubgoalGraph._astar): its result stays the cheapest chain.
"""
from __future__ import annotations

import math

import numpy as np

CELL_FACTOR = 0.5          # raster cells of half the radius: a wall's blocked band is 2-3 cells
MAX_CELLS = 1_000_000      # a wider field gets coarser cells (and a weaker bound)
MARGIN_CELLS = 2           # free cells round everything, so a way round the outside is open
# the blocked band round a wall must be solid for the 8-connected search: at least this
# share of the radius must be left once a cell's half diagonal is taken off it
MIN_REACH_FACTOR = 0.25
# steps allowed for rounding at the cell borders: over ceil(|AB| / cell) between an edge's
# ends, and under the steps of a chain (so the bound is s max(0, k - 2))
LEVEL_SLACK = 1


class FreeSpaceBound:
    """Certainly blocked cells of a memory's points, and the distance bound to one goal."""

    def __init__(self, points_xy: np.ndarray, radius_m: float, goal_xy: np.ndarray,
                 extent_xy: np.ndarray):
        """Raster the points (N x 2) blocking within ``radius_m``; search from ``goal_xy``.

        ``extent_xy`` (K x 2) are the places whose bound will be asked for (nodes, C, G): the
        raster covers them and the points' blocked discs, with MARGIN_CELLS free cells round.
        """
        self.cell_m = math.inf
        self._dist = None
        goal = np.asarray(goal_xy, dtype=float)
        if points_xy.shape[0] == 0 or radius_m <= 0.0:
            return
        every = np.vstack((points_xy, extent_xy, goal[None, :]))
        lo, hi = every.min(axis=0) - radius_m, every.max(axis=0) + radius_m
        cell = max(CELL_FACTOR * radius_m, math.sqrt(float(np.prod(hi - lo)) / MAX_CELLS))
        reach = radius_m - cell * math.sqrt(0.5)
        if reach < MIN_REACH_FACTOR * radius_m:
            return                           # too coarse to keep walls closed: no bound
        lo = lo - MARGIN_CELLS * cell
        cols, rows = (np.ceil((hi - lo) / cell).astype(np.int64) + MARGIN_CELLS + 1)
        self.cell_m, self._lo, self._cols, self._rows = cell, lo, int(cols), int(rows)
        free = np.ones(rows * cols, dtype=bool)
        k = int(math.ceil(reach / cell))
        off = np.arange(-k, k + 1)
        ox, oy = (a.ravel() for a in np.meshgrid(off, off))
        base = np.floor((points_xy - lo) / cell).astype(np.int64)
        cx, cy = base[:, 0, None] + ox, base[:, 1, None] + oy           # (N, stencil)
        near = (lo[0] + (cx + 0.5) * cell - points_xy[:, 0, None]) ** 2 + \
            (lo[1] + (cy + 0.5) * cell - points_xy[:, 1, None]) ** 2 < reach * reach
        free[(cy * cols + cx)[near]] = False     # the margin keeps every index on the raster
        # the outermost ring is a wall of the raster, so neighbours never leave it; the free
        # margin inside it is the way round the outside of everything
        grid = free.reshape(rows, cols)
        grid[0, :] = grid[-1, :] = False
        grid[:, 0] = grid[:, -1] = False
        self._dist = _chessboard_distances(free, cols, int(self._flat(goal[None, :])[0]))

    def _flat(self, xy: np.ndarray) -> np.ndarray:
        ix = np.floor((xy[:, 0] - self._lo[0]) / self.cell_m).astype(np.int64)
        iy = np.floor((xy[:, 1] - self._lo[1]) / self.cell_m).astype(np.int64)
        # inside the raster's outer ring (its wall): a clamped way is no longer than the way
        return np.clip(iy, 1, self._rows - 2) * self._cols + np.clip(ix, 1, self._cols - 2)

    @property
    def active(self) -> bool:
        """Return True if there is a raster (False: no points, or cells too coarse)."""
        return self._dist is not None

    def levels(self, xy: np.ndarray) -> np.ndarray:
        """Return, per place (K x 2), the breadth-first steps from G's cell (-1: never).

        A straight safe lane [AB] lies in free cells, sampled every cell_m or closer: the
        levels of A and B then differ by at most ceil(|AB| / cell_m). An edge whose ends'
        levels differ by more is unsafe (:func:`may_be_safe`): it runs through a wall.
        """
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        if self._dist is None:
            return np.full(xy.shape[0], -1, dtype=np.int64)
        return self._dist[self._flat(xy)]

    def lower_bound_m(self, xy: np.ndarray) -> np.ndarray:
        """Return, per place (K x 2), a lower bound of any safe chain's length from it to G.

        0 where there is no raster (no points, or cells too coarse); inf where no chain can
        reach G. A place outside the raster is taken at its nearest free border cell: the
        clamp onto the raster shortens no way, so the bound there is one of the place too.
        """
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        if self._dist is None:
            return np.zeros(xy.shape[0])
        k = self._dist[self._flat(xy)]
        return np.where(k >= 0, self.cell_m * np.maximum(k - 1 - LEVEL_SLACK, 0), math.inf)


def _chessboard_distances(free: np.ndarray, cols: int, seed: int) -> np.ndarray:
    """Return the 8-connected breadth-first steps from ``seed`` over ``free`` (-1: never).

    The seed counts as free (G may stand in a blocked cell; then no chain reaches it, and
    the search finds that by its lane tests). ``free``'s border must be False.
    """
    dist = np.full(free.size, -1, dtype=np.int64)
    dist[seed] = 0
    open_ = free.copy()                 # free and not reached yet
    open_[seed] = False
    step = np.array([-cols - 1, -cols, -cols + 1, -1, 1, cols - 1, cols, cols + 1])
    slot = np.zeros(free.size, dtype=np.int64)       # scratch: drops repeated neighbours
    frontier = np.array([seed])
    k = 0
    while frontier.size:
        k += 1
        nb = (frontier[:, None] + step).ravel()
        nb = nb[open_[nb]]
        order = np.arange(nb.size)
        slot[nb] = order                # the last write of a cell wins: keep that one
        nb = nb[slot[nb] == order]
        open_[nb] = False
        dist[nb] = k
        frontier = nb
    return dist


def may_be_safe(level_a: np.ndarray, level_b: np.ndarray, length_m: np.ndarray,
                cell_m: float) -> np.ndarray:
    """Return False for the edges that certainly run through a blocked cell (see levels()).

    Ends of level -1 (C in a blocked cell, or no raster) are not judged here (True).
    """
    unknown = (level_a < 0) | (level_b < 0)
    return unknown | (np.abs(level_a - level_b) <= np.ceil(length_m / cell_m) + LEVEL_SLACK)
