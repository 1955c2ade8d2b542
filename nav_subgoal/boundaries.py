"""Obstacle boundary field (OBF), eq. 4-6: the OPF partitioned into boundaries."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nav_subgoal.obstacle_points import ObstaclePointField
from nav_subgoal.params import PlannerParams


@dataclass(frozen=True)
class BoundaryField:
    """Lambda = {b_k}: each boundary is a run of counter-clockwise obstacle points (eq. 6)."""

    labels: np.ndarray               # (N,) boundary index of each obstacle point
    boundaries: tuple                # tuple of (m_k,) index arrays into the OPF, ccw order
    closed: np.ndarray               # (n_B,) bool: the boundary is an unbroken ring

    @property
    def count(self) -> int:
        """Return n_B."""
        return len(self.boundaries)

    def members(self, k: int) -> np.ndarray:
        """Return the OPF indices of boundary k, counter-clockwise."""
        return self.boundaries[k]


def partition_thresholds(opf: ObstaclePointField, params: PlannerParams) -> np.ndarray:
    """Return rho + u_i + u_(i+1) for each adjacent pair (i, i+1), cyclic (eq. 4-5)."""
    u = opf.uncertainty_m
    return params.rho_m + u + np.roll(u, -1)


def build_boundary_field(opf: ObstaclePointField, params: PlannerParams) -> BoundaryField:
    """Partition Omega into boundaries (eq. 4); a full-circle scan merges across the wrap."""
    n = opf.size
    if n == 0:
        return BoundaryField(np.zeros(0, dtype=int), (), np.zeros(0, dtype=bool))
    p = opf.points_xy
    gaps = np.hypot(*(np.roll(p, -1, axis=0) - p).T)  # |O_i O_(i+1)|, the last one wraps
    joined = gaps < partition_thresholds(opf, params)  # eq. 4: adjacent points on one boundary
    if not opf.full_circle:
        joined[-1] = False  # the first and last beams of a partial scan are not adjacent
    breaks = np.flatnonzero(~joined)  # boundary k ends at point breaks[k]
    if breaks.size == 0:  # an unbroken ring around the robot
        return BoundaryField(np.zeros(n, dtype=int), (np.arange(n),), np.ones(1, dtype=bool))
    # Start at the point after the last break: across the wrap this merges the last and first
    # runs of a full-circle scan into one boundary.
    start = (breaks[-1] + 1) % n
    order = np.roll(np.arange(n), -start)
    ends = (breaks - start) % n  # positions of the breaks in `order`
    ends.sort()
    runs = tuple(np.split(order, ends[:-1] + 1))
    labels = np.empty(n, dtype=int)
    labels[order] = np.repeat(np.arange(len(runs)), [len(r) for r in runs])
    # Number boundaries in beam order (the run holding the lowest index first).
    first = np.array([r.min() for r in runs])
    rank = np.argsort(np.argsort(first))
    runs = tuple(runs[i] for i in np.argsort(first))
    return BoundaryField(rank[labels], runs, np.zeros(len(runs), dtype=bool))
