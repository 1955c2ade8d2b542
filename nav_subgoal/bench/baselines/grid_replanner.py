"""A map-building replanner, as a Nav2 user without a prior map runs one.

- **Map.** An occupancy grid of CELL_M over the world's bounds, filled from every scan: the
  cell half a cell behind each return (along its beam, so inside the obstacle: a cell that
  straddles the surface would be cleared by the next beam that grazes the surface) becomes
  occupied; an occupied cell that a later beam passes through is
  cleared (ray-traced clearing, computed for the occupied cells only: unknown and free are the
  same to the planner, so only occupied cells can change its answer). Unknown is free.
- **Inflation.** A cell is blocked when an occupied cell's centre lies within r (body + safety
  clearance) plus half a cell diagonal plus half a cell of its centre (the surface may lie
  that far from a marked cell's centre: this keeps the quantisation out of the safety
  clearance, as one picks a Nav2 inflation radius); kept as a count per cell, updated as
  cells are marked and cleared.
- **Plan.** Dijkstra's shortest 8-connected path (gridsearch.dial_dijkstra, exact; A* with
  the same costs finds paths of the same length) from the robot's cell to the goal's, on the
  inflated grid, then any-angle smoothing. It re-plans when a cell on the remaining path
  becomes blocked, when there is no path yet, and every REPLAN_PERIOD_S.
- **Track.** Pure pursuit on the path at the same speed and acceleration limits, turning in
  place when the path point lies more than 60 deg off the heading, and braking so as to stop
  before a return straight ahead (the collision check of a regulated pure pursuit).
- **Verdict.** No path for NO_PATH_PATIENCE_S in a row (turning in place meanwhile, to look
  round): the goal is unreachable on what was seen.
"""
from __future__ import annotations

import math

import numpy as np

from nav_subgoal.bench.baselines.common import (
    Baseline,
    DRIVE_CONE_RAD,
    free_distance,
    heading_command,
    ScanPoints,
    TURN_GAIN,
)
from nav_subgoal.bench.gridsearch import segments_visible, shortest_cells
from nav_subgoal.planner.controller import limit
from nav_subgoal.planner.types import Mode, NavigatorOutput, Pose2D, VelocityCommand, wrap_angle

CELL_M = 0.05
MAP_MARGIN_M = 1.0            # the grid extends this far beyond the world's bounds
LOOKAHEAD_FACTOR = 1.5        # pure pursuit look-ahead, in r
LOOKAHEAD_MIN_M = 0.15
REPLAN_PERIOD_S = 2.0
NO_PATH_PATIENCE_S = 3.0
SPIN_RADPS = 1.0              # turning in place while there is no path
CLEAR_SLACK_CELLS = 1.0       # a beam clears a cell it passes this many cells beyond
SMOOTH_WINDOW_CELLS = 64      # any-angle shortcuts span at most this many path cells
MARK_DEPTH_CELLS = 0.5        # a return marks the cell this far behind it along the beam


class GridReplanner(Baseline):
    """Occupancy grid from the scans, unknown as free, Dijkstra on the inflated grid."""

    name = 'grid_replanner'

    def __init__(self, params, bounds):
        super().__init__(params, bounds)
        x0, y0, x1, y1 = bounds
        self.origin = np.array([x0 - MAP_MARGIN_M, y0 - MAP_MARGIN_M])
        self.cols = int(math.ceil((x1 - x0 + 2 * MAP_MARGIN_M) / CELL_M))
        self.rows = int(math.ceil((y1 - y0 + 2 * MAP_MARGIN_M) / CELL_M))
        rad = params.effective_radius_m / CELL_M + 0.5 * math.sqrt(2.0) + MARK_DEPTH_CELLS
        k = int(math.floor(rad))
        dr, dc = np.mgrid[-k:k + 1, -k:k + 1]
        keep = dr ** 2 + dc ** 2 <= rad ** 2
        self._kernel = np.stack([dr[keep], dc[keep]], axis=1)
        self.reset()

    def reset(self) -> None:
        self.occupied = np.zeros((self.rows, self.cols), dtype=bool)
        self.inflation = np.zeros((self.rows, self.cols), dtype=np.int32)
        self.path_xy: np.ndarray | None = None
        self._since_plan_s = math.inf
        self._no_path_s = 0.0
        self._clock_s = 0.0

    # -- map -----------------------------------------------------------------------------
    def _cells(self, xy: np.ndarray) -> np.ndarray:
        c = np.floor((np.asarray(xy, dtype=float).reshape(-1, 2) - self.origin) / CELL_M)
        return np.stack([c[:, 1], c[:, 0]], axis=1).astype(np.int64)

    def _centres(self, cells: np.ndarray) -> np.ndarray:
        return self.origin + (np.asarray(cells, dtype=float)[:, ::-1] + 0.5) * CELL_M

    def _inflate(self, cells: np.ndarray, sign: int) -> None:
        if not len(cells):
            return
        ij = cells[:, None, :] + self._kernel[None, :, :]
        ij = ij.reshape(-1, 2)
        ok = (ij[:, 0] >= 0) & (ij[:, 0] < self.rows) & (ij[:, 1] >= 0) & (ij[:, 1] < self.cols)
        np.add.at(self.inflation, (ij[ok, 0], ij[ok, 1]), sign)

    def update_map(self, sp: ScanPoints) -> bool:
        """Mark the returns, clear what beams pass through; return True if the map changed."""
        changed = False
        # Clearing: an occupied cell nearer than the return of the beam through it.
        occ = np.argwhere(self.occupied)
        if len(occ) and len(sp.angles_rad) > 1:
            rel = self._centres(occ) - sp.sensor_xy
            rho = np.hypot(rel[:, 0], rel[:, 1])
            inc = float(sp.angles_rad[1] - sp.angles_rad[0])
            n = len(sp.angles_rad)
            turn = np.arctan2(rel[:, 1], rel[:, 0]) - sp.angles_rad[0]
            if abs(inc * n - 2.0 * math.pi) < 1e-6:          # a full circle wraps round
                beam = np.mod(np.rint(np.mod(turn, 2.0 * math.pi) / inc), n).astype(np.int64)
            else:
                beam = np.rint(wrap_angle(turn) / inc).astype(np.int64)
            seen = (beam >= 0) & (beam < n)
            rng = np.full(len(occ), np.nan)
            rng[seen] = sp.ranges_m[beam[seen]]
            passed = np.where(np.isposinf(rng) | (rng > sp.range_max_m), sp.range_max_m, rng)
            clear = np.isfinite(passed) & (rho + CLEAR_SLACK_CELLS * CELL_M < passed)
            if clear.any():
                cells = occ[clear]
                self.occupied[cells[:, 0], cells[:, 1]] = False
                self._inflate(cells, -1)
                changed = True
        beams = sp.angles_rad[sp.valid]
        depth = MARK_DEPTH_CELLS * CELL_M
        hits = self._cells(sp.points_xy + depth * np.stack([np.cos(beams), np.sin(beams)],
                                                           axis=1))
        ok = (hits[:, 0] >= 0) & (hits[:, 0] < self.rows) & (hits[:, 1] >= 0) & \
            (hits[:, 1] < self.cols)
        hits = np.unique(hits[ok], axis=0)
        new = hits[~self.occupied[hits[:, 0], hits[:, 1]]] if len(hits) else hits
        if len(new):
            self.occupied[new[:, 0], new[:, 1]] = True
            self._inflate(new, +1)
            changed = True
        return changed

    # -- planning ------------------------------------------------------------------------
    def _free(self) -> np.ndarray:
        return self.inflation <= 0

    def _path_blocked(self, c: np.ndarray) -> bool:
        if self.path_xy is None or len(self.path_xy) < 2:
            return True
        free = self._free()
        pts = np.concatenate([c[None, :], self._remaining(c)])
        cells = self._cells(pts)
        return not bool(segments_visible(free, cells[:-1], cells[1:]).all())

    def _remaining(self, c: np.ndarray) -> np.ndarray:
        """Return the path ahead of c: its projection on the nearest segment, then the rest."""
        path = self.path_xy
        a, b = path[:-1], path[1:]
        e = b - a
        t = np.clip(np.einsum('ij,ij->i', c - a, e) / np.maximum(np.einsum('ij,ij->i', e, e),
                                                                  1e-12), 0.0, 1.0)
        foot = a + t[:, None] * e
        k = int(np.argmin(np.hypot(*(foot - c).T)))
        return np.concatenate([foot[k:k + 1], path[k + 1:]])

    def plan(self, c: np.ndarray) -> np.ndarray | None:
        """Return the smoothed shortest path from c to the goal on the inflated grid."""
        free = self._free()
        start = self._cells(c)[0]
        goal = self._cells(self._goal)[0]
        sources = self._near_free(start, free, 3)
        targets = self._near_free(goal, free, max(1, int(self.params.goal_tolerance_m / CELL_M)))
        cells = shortest_cells(free, sources, targets, stop_early=True,
                               window=SMOOTH_WINDOW_CELLS)
        if cells is None:
            return None
        path = self._centres(cells)
        return np.concatenate([c[None, :], path])

    def _near_free(self, cell: np.ndarray, free: np.ndarray, k: int) -> np.ndarray:
        r, c = int(cell[0]), int(cell[1])
        rr, cc = np.mgrid[max(r - k, 0):min(r + k + 1, self.rows),
                          max(c - k, 0):min(c + k + 1, self.cols)]
        cells = np.stack([rr.ravel(), cc.ravel()], axis=1)
        if not len(cells):
            return cells
        cells = cells[free[cells[:, 0], cells[:, 1]]]
        if not len(cells):
            return cells
        d = np.hypot(cells[:, 0] - r, cells[:, 1] - c)
        return cells[d <= d.min() + 1e-9] if k <= 3 else cells[d <= k]

    # -- one cycle -----------------------------------------------------------------------
    def decide(self, sp: ScanPoints, pose: Pose2D, dt_s: float) -> NavigatorOutput:
        p = self.params
        c = pose.xy
        self._clock_s += dt_s
        self._since_plan_s += dt_s
        self.update_map(sp)
        if self.path_xy is None or self._since_plan_s >= REPLAN_PERIOD_S or \
                self._path_blocked(c):
            self.path_xy = self.plan(c)
            self._since_plan_s = 0.0
        if self.path_xy is None:
            self._no_path_s += dt_s
            if self._no_path_s >= NO_PATH_PATIENCE_S:
                return self.finish(Mode.UNREACHABLE, 'grid replanner: no path on the inflated '
                                   f'map for {NO_PATH_PATIENCE_S:g} s')
            self._reason = 'grid replanner: no path, turning to look'
            return self.output(limit(VelocityCommand(0.0, SPIN_RADPS), self._command, p, dt_s),
                               None, self._draw)
        self._no_path_s = 0.0
        self._reason = 'grid replanner: following the planned path'
        target, remaining = self._lookahead(c, max(LOOKAHEAD_MIN_M,
                                                   LOOKAHEAD_FACTOR * p.effective_radius_m))
        d_goal = float(np.hypot(*(self._goal - c)))
        heading = math.atan2(target[1] - c[1], target[0] - c[0])
        alpha = float(wrap_angle(heading - pose.yaw_rad))
        if abs(alpha) > DRIVE_CONE_RAD:
            command = heading_command(pose, heading, p, self._command, dt_s, sp.points_xy)
        else:
            # Pure pursuit: curvature 2 sin(alpha) / L at the look-ahead point.
            look = max(float(np.hypot(*(target - c))), 1e-3)
            # The collision check of a regulated pure pursuit: stop before the body (plus half
            # the clearance) would touch a return straight ahead.
            ahead = np.array([math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)])
            room = free_distance(sp.points_xy, c, ahead,
                                 p.body_radius_m + 0.5 * p.safety_clearance_m, 2.0)
            v = min(p.max_linear_speed_mps,
                    math.sqrt(2.0 * p.max_linear_accel_mps2 * max(min(remaining, room), 0.0)))
            if dt_s > 0:
                v = min(v, d_goal / dt_s)
            w = v * 2.0 * math.sin(alpha) / look
            if abs(w) > p.max_angular_speed_radps:
                v *= p.max_angular_speed_radps / abs(w)
                w = math.copysign(p.max_angular_speed_radps, w)
            if room <= 0.0:       # blocked straight ahead: turn toward the path in place
                v, w = 0.0, TURN_GAIN * alpha
            command = limit(VelocityCommand(v, w), self._command, p, dt_s)
        return self.output(command, target, self._draw)

    def _lookahead(self, c: np.ndarray, look_m: float) -> tuple[np.ndarray, float]:
        """Return the path point look_m ahead of c and the path length left."""
        rest = np.concatenate([c[None, :], self._remaining(c)])
        seg = np.hypot(*np.diff(rest, axis=0).T)
        total = float(seg.sum())
        run = np.concatenate([[0.0], np.cumsum(seg)])
        if total <= look_m or not len(seg):
            return rest[-1], total
        k = int(np.searchsorted(run, look_m)) - 1
        t = (look_m - run[k]) / max(seg[k], 1e-12)
        return rest[k] + t * (rest[k + 1] - rest[k]), total

    def _draw(self, ax) -> None:
        occ = np.argwhere(self.occupied)
        if len(occ):
            xy = self._centres(occ)
            ax.plot(xy[:, 0], xy[:, 1], 's', color='black', markersize=1.5, alpha=0.6,
                    label='occupied cells')
        if self.path_xy is not None:
            ax.plot(self.path_xy[:, 0], self.path_xy[:, 1], color='tab:orange', linewidth=1.5,
                    label='planned path')
        ax.legend(loc='lower right', fontsize=8)
