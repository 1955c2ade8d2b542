"""Ground truth for a bench world: reachable or not, and the optimum path of the disc robot.

The world is fully known here. Its exact clearance (World.clearance_upto) is sampled at the
centres of a fine grid (at most a quarter of the body radius), and three questions are asked:

- **Reachable with a margin.** Cells whose clearance is at least r + margin (r = effective
  radius = body + safety clearance) are free; Dijkstra (gridsearch.dial_dijkstra) joins the
  start to the goal without cutting corners; the smoothed path is then checked exactly with
  World.disc_overlaps for a disc of radius r. A world that passes is *reachable*.
- **Unreachable for the body.** Cells with clearance at least body - half a cell diagonal are
  free, corners may be cut (so every continuous path of the body disc has a grid path here);
  if no such path comes within the goal tolerance of the goal, the world is *unreachable*.
- Anything else is *ambiguous* (the answer would depend on the safety clearance): the
  generators draw again.

The optimum of a reachable world is the shortest path of the body disc to within the goal
tolerance of the goal: Dijkstra on the cells clear of the body radius, any-angle smoothing
(gridsearch.smooth), checked with World.disc_overlaps (if a shortcut grazes an obstacle between
cell centres, the search is repeated with the body radius plus half a cell diagonal, which is
safe by construction). It is an upper bound of the true optimum, within the grid's error.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np

from nav_subgoal.bench.gridsearch import dial_dijkstra, path_length, shortest_cells
from nav_subgoal.sim.world import World

REACHABLE, UNREACHABLE, AMBIGUOUS = 'reachable', 'unreachable', 'ambiguous'
HALF_DIAGONAL = 0.5 * math.sqrt(2.0)   # of a cell, in cells
CHUNK_POINTS = 8192                    # clearance samples per vectorised batch
CHECK_SPACING_CELLS = 0.5              # exact check: samples per path, in cells


@dataclass
class GroundTruth:
    """The verdict on a world and, when reachable, the optimum path of the body disc."""

    verdict: str
    optimum_m: float = math.inf
    path_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    resolution_m: float = 0.0


class FineGrid:
    """The world's exact clearance at the centres of a regular grid over its bounds."""

    def __init__(self, world: World, resolution_m: float, cap_m: float):
        x0, y0, x1, y1 = world.bounds
        self.world = world
        self.resolution_m = float(resolution_m)
        self.origin = np.array([x0, y0])
        self.cols = max(1, int(math.ceil((x1 - x0) / resolution_m)))
        self.rows = max(1, int(math.ceil((y1 - y0) / resolution_m)))
        self.clearance = world.clearance_raster(self.origin, self.resolution_m,
                                                (self.rows, self.cols), cap_m)

    def cell(self, xy) -> tuple[int, int]:
        """Return the (row, column) of the cell holding xy, clipped into the grid."""
        c = (np.asarray(xy, dtype=float) - self.origin) / self.resolution_m
        return (min(max(int(math.floor(c[1])), 0), self.rows - 1),
                min(max(int(math.floor(c[0])), 0), self.cols - 1))

    def centres(self, cells: np.ndarray) -> np.ndarray:
        """Return the centres (K, 2) of cells (K, 2) of (row, column)."""
        cells = np.asarray(cells, dtype=float).reshape(-1, 2)
        return self.origin + (cells[:, ::-1] + 0.5) * self.resolution_m

    def near_cells(self, xy, radius_m: float, free: np.ndarray) -> np.ndarray:
        """Return the free cells (K, 2) whose centres lie within radius_m of xy."""
        r, c = self.cell(xy)
        k = int(math.ceil(radius_m / self.resolution_m)) + 1
        rr, cc = np.mgrid[max(r - k, 0):min(r + k + 1, self.rows),
                          max(c - k, 0):min(c + k + 1, self.cols)]
        cells = np.stack([rr.ravel(), cc.ravel()], axis=1)
        d = np.hypot(*(self.centres(cells) - np.asarray(xy, dtype=float)).T)
        keep = (d <= radius_m) & free[cells[:, 0], cells[:, 1]]
        return cells[keep]


def _polyline_is_clear(world: World, path_xy: np.ndarray, radius_m: float,
                       spacing_m: float) -> bool:
    """Return True if a disc of radius_m swept along the polyline touches nothing (exact)."""
    samples = [path_xy[:1]]
    for a, b in zip(path_xy[:-1], path_xy[1:]):
        n = max(1, int(math.ceil(float(np.hypot(*(b - a))) / spacing_m)))
        t = np.arange(1, n + 1)[:, None] / n
        samples.append(a + t * (b - a))
    pts = np.concatenate(samples)
    return not any(world.disc_overlaps(pts[i:i + CHUNK_POINTS], radius_m).any()
                   for i in range(0, len(pts), CHUNK_POINTS))


def _grid_path(grid: FineGrid, free: np.ndarray, start_xy, targets: np.ndarray, *,
               corner_cutting: bool = False) -> np.ndarray | None:
    """Return the shortest smoothed path (K, 2) from start_xy to the nearest target cell."""
    sources = grid.near_cells(start_xy, grid.resolution_m, free)
    cells = shortest_cells(free, sources, targets, corner_cutting=corner_cutting)
    return None if cells is None else grid.centres(cells)


def shortest_path(world: World, start_xy, goal_xy, *, radius_m: float, tolerance_m: float,
                  resolution_m: float, grid: FineGrid | None = None) -> np.ndarray | None:
    """Return the shortest collision-free path of a disc to within tolerance_m of goal_xy.

    The path starts at start_xy and ends at the goal, or on the tolerance circle when the goal
    itself is farther; None when there is none on the grid.
    """
    if grid is None:
        grid = FineGrid(world, resolution_m, radius_m + 2.0 * resolution_m)
    start_xy = np.asarray(start_xy, dtype=float)
    goal_xy = np.asarray(goal_xy, dtype=float)
    spacing = CHECK_SPACING_CELLS * grid.resolution_m
    for inflate in (0.0, HALF_DIAGONAL * grid.resolution_m):
        free = grid.clearance >= radius_m + inflate
        targets = grid.near_cells(goal_xy, max(tolerance_m, grid.resolution_m), free)
        path = _grid_path(grid, free, start_xy, targets)
        if path is None:
            return None
        path = np.concatenate([start_xy[None, :], path])
        end = path[-1]
        if float(np.hypot(*(goal_xy - end))) <= max(tolerance_m, 1.5 * grid.resolution_m) and \
                _polyline_is_clear(world, np.stack([end, goal_xy]), radius_m, spacing):
            path = np.concatenate([path, goal_xy[None, :]])
        path = _trim_to_tolerance(path, goal_xy, tolerance_m)
        if _polyline_is_clear(world, path, radius_m, spacing):
            return path
    return None


def _trim_to_tolerance(path: np.ndarray, goal_xy: np.ndarray, tolerance_m: float) -> np.ndarray:
    """Cut the path where it first enters the goal's tolerance circle."""
    d = np.hypot(*(path - goal_xy).T)
    inside = np.flatnonzero(d <= tolerance_m)
    if not len(inside) or inside[0] == 0:
        return path
    k = int(inside[0])
    a, b = path[k - 1], path[k]
    # Solve |a + t (b - a) - g| = tol for the first t in [0, 1].
    e, f = b - a, a - goal_xy
    qa, qb, qc = float(e @ e), 2.0 * float(e @ f), float(f @ f) - tolerance_m ** 2
    disc = max(qb * qb - 4.0 * qa * qc, 0.0)
    t = min(max((-qb - math.sqrt(disc)) / (2.0 * qa), 0.0), 1.0) if qa > 0 else 1.0
    return np.concatenate([path[:k], (a + t * e)[None, :]])


def ground_truth(world: World, start_xy, goal_xy, *, body_radius_m: float,
                 effective_radius_m: float, goal_tolerance_m: float, margin_m: float,
                 resolution_m: float, grid: FineGrid | None = None) -> GroundTruth:
    """Return the verdict on (world, start, goal) and the body disc's optimum when reachable.

    ``grid``: the world's FineGrid at ``resolution_m`` with clearance capped at r + margin +
    2 cells or more, to label several pairs on one world without building it again.
    """
    start_xy = np.asarray(start_xy, dtype=float)
    goal_xy = np.asarray(goal_xy, dtype=float)
    big = effective_radius_m + margin_m
    if grid is None or grid.resolution_m != float(resolution_m):
        grid = FineGrid(world, resolution_m, big + 2.0 * resolution_m)
    res = grid.resolution_m
    reach = None
    if float(world.clearance_upto(np.stack([start_xy, goal_xy]), big + res).min()) >= big:
        reach = shortest_path(world, start_xy, goal_xy, radius_m=big, tolerance_m=0.0,
                              resolution_m=res, grid=grid)
        if reach is not None and not _polyline_is_clear(world, reach, effective_radius_m,
                                                        CHECK_SPACING_CELLS * res):
            reach = None
    if reach is not None:
        path = shortest_path(world, start_xy, goal_xy, radius_m=body_radius_m,
                             tolerance_m=goal_tolerance_m, resolution_m=res, grid=grid)
        if path is None:      # cannot happen: the r + margin path is a body-disc path
            path = reach
        return GroundTruth(REACHABLE, path_length(path), path, res)
    liberal = grid.clearance >= body_radius_m - HALF_DIAGONAL * res
    targets = grid.near_cells(goal_xy, goal_tolerance_m + HALF_DIAGONAL * res, liberal)
    sources = grid.near_cells(start_xy, 2.0 * res, liberal)
    if len(targets) and len(sources):
        dist = dial_dijkstra(liberal, sources, corner_cutting=True)
        if np.isfinite(dist[targets[:, 0], targets[:, 1]]).any():
            return GroundTruth(AMBIGUOUS, resolution_m=res)
    return GroundTruth(UNREACHABLE, resolution_m=res)
