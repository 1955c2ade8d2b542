"""Obstacle boundary field (OBF), eq. 4-6: the OPF partitioned into boundaries."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from nav_subgoal.planner.obstacle_points import ObstaclePointField
from nav_subgoal.planner.params import PlannerParams


@dataclass(frozen=True)
class BoundaryField:
    """Lambda = {b_k}: each boundary is a run of counter-clockwise obstacle points (eq. 6).

    Boundary k holds the OPF points ``starts[k] .. stops[k] - 1``; a boundary that wraps
    around the end of a full-circle scan (``wraps``, always boundary 0) holds the points from
    ``starts[0]`` to the end followed by those from 0 to ``stops[0] - 1``.
    """

    labels: np.ndarray     # (N,) boundary index of each obstacle point
    starts: np.ndarray     # (n_B,) first OPF index of each boundary
    stops: np.ndarray      # (n_B,) one past the last OPF index
    wraps: bool = False    # boundary 0 runs across the end of a full-circle scan
    closed: bool = False   # a single unbroken ring of points around the robot
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def count(self) -> int:
        """Return n_B."""
        return int(self.starts.size)

    def members(self, k: int) -> np.ndarray:
        """Return the OPF indices of boundary k, counter-clockwise."""
        cached = self._cache.get(k)
        if cached is None:
            n = self.labels.size
            if k == 0 and self.wraps:
                cached = np.r_[self.starts[0]:n, 0:self.stops[0]]
            else:
                cached = np.arange(self.starts[k], self.stops[k])
            self._cache[k] = cached
        return cached

    @property
    def boundaries(self) -> tuple[np.ndarray, ...]:
        """Return every boundary's OPF indices, counter-clockwise."""
        return tuple(self.members(k) for k in range(self.count))


def _joined(points_xy: np.ndarray, uncertainty_m: np.ndarray, firsts, lasts,
            rho_m: float) -> np.ndarray:
    """Eq. 4-5: for each point and the next, whether |O_i O_i+1| < rho + u_i + u_i+1.

    The points of one or more scans lie end to end; ``firsts`` and ``lasts`` are each scan's
    first and last indices, and a scan's last point is paired with its own first (the pair
    across the wrap, which only a full circle uses).
    """
    p, u = points_xy, uncertainty_m
    step = np.empty_like(p)
    step[:-1] = p[1:] - p[:-1]
    step[lasts] = p[firsts] - p[lasts]
    gaps = np.sqrt(np.einsum('ij,ij->i', step, step))
    threshold = u + rho_m
    following = np.empty_like(u)
    following[:-1] = u[1:]
    following[lasts] = u[firsts]
    threshold += following
    return gaps < threshold


def build_boundary_field(opf: ObstaclePointField, params: PlannerParams) -> BoundaryField:
    """Partition Omega into boundaries (eq. 4); a full-circle scan merges across the wrap."""
    n = opf.size
    if n == 0:
        return _EMPTY
    return _from_joined(_joined(opf.points_xy, opf.uncertainty_m, 0, n - 1, params.rho_m),
                        opf.full_circle)


def boundary_fields_flat(points_xy: np.ndarray, uncertainty_m: np.ndarray,
                         offsets: np.ndarray, full_circle: Sequence[bool],
                         params: PlannerParams) -> list[BoundaryField]:
    """Partition the points of many scans, laid end to end, into boundaries (eq. 4-6).

    Scan k holds the points ``offsets[k] .. offsets[k + 1] - 1``. The gaps and thresholds of
    every scan are computed in one pass over all points, then each scan is cut as
    :func:`build_boundary_field` cuts it.
    """
    out = [_EMPTY] * (len(offsets) - 1)
    scans = np.flatnonzero(np.diff(offsets))
    if scans.size == 0:
        return out
    firsts, stops = offsets[scans], offsets[scans + 1]
    joined = _joined(points_xy, uncertainty_m, firsts, stops - 1, params.rho_m)
    for k, a, b in zip(scans.tolist(), firsts.tolist(), stops.tolist()):
        out[k] = _from_joined(joined[a:b], full_circle[k])
    return out


def _from_joined(joined: np.ndarray, full_circle: bool) -> BoundaryField:
    """Cut the points into boundaries where adjacent points are not joined (eq. 4 and 6)."""
    n = joined.size
    wrap_joined = bool(full_circle and joined[-1])  # partial scans never wrap
    cuts = np.flatnonzero(~joined[:-1]) + 1     # a new boundary starts at each cut
    if cuts.size == 0 and wrap_joined:          # an unbroken ring around the robot
        return BoundaryField(np.zeros(n, dtype=int), np.array([0]), np.array([n]),
                             closed=True)
    starts = np.concatenate(([0], cuts))
    stops = np.concatenate((cuts, [n]))
    labels = np.zeros(n, dtype=int)
    labels[cuts] = 1
    labels = np.cumsum(labels)
    if wrap_joined:  # the last run continues into the first: merge it into boundary 0
        labels[starts[-1]:] = 0
        starts, stops = np.concatenate(([starts[-1]], starts[1:-1])), stops[:-1]
    return BoundaryField(labels, starts, stops, wraps=wrap_joined)


_EMPTY_INDEX = np.zeros(0, dtype=int)
_EMPTY = BoundaryField(_EMPTY_INDEX, _EMPTY_INDEX, _EMPTY_INDEX)
