"""Obstacle boundary field (OBF), eq. 4-6: the OPF partitioned into boundaries."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from nav_subgoal.obstacle_points import ObstaclePointField
from nav_subgoal.params import PlannerParams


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


def partition_thresholds(opf: ObstaclePointField, params: PlannerParams) -> np.ndarray:
    """Return rho + u_i + u_(i+1) for each adjacent pair (i, i+1), cyclic (eq. 4-5)."""
    u = opf.uncertainty_m
    threshold = u + params.rho_m
    if u.size:
        threshold[:-1] += u[1:]
        threshold[-1] += u[0]
    return threshold


def build_boundary_field(opf: ObstaclePointField, params: PlannerParams) -> BoundaryField:
    """Partition Omega into boundaries (eq. 4); a full-circle scan merges across the wrap."""
    n = opf.size
    if n == 0:
        return _EMPTY
    p = opf.points_xy
    step = np.empty_like(p)
    step[:-1] = p[1:] - p[:-1]
    step[-1] = p[0] - p[-1]                    # |O_n O_1|: the pair across the wrap
    gaps = np.sqrt(np.einsum('ij,ij->i', step, step))
    joined = gaps < partition_thresholds(opf, params)  # eq. 4: adjacent points on one boundary
    return _from_joined(joined, opf.full_circle)


def build_boundary_fields(opfs: Sequence[ObstaclePointField],
                          params: PlannerParams) -> list[BoundaryField]:
    """Partition many OPFs at once (eq. 4), bit for bit as :func:`build_boundary_field`."""
    if not opfs:
        return []
    sizes = np.array([opf.size for opf in opfs], dtype=int)
    return boundary_fields_flat(np.concatenate([opf.points_xy for opf in opfs]),
                                np.concatenate([opf.uncertainty_m for opf in opfs]),
                                np.concatenate(([0], np.cumsum(sizes))),
                                [opf.full_circle for opf in opfs], params)


def boundary_fields_flat(points_xy: np.ndarray, uncertainty_m: np.ndarray,
                         offsets: np.ndarray, full_circle: Sequence[bool],
                         params: PlannerParams) -> list[BoundaryField]:
    """Partition the points of many scans, laid end to end, into boundaries (eq. 4-6).

    Scan k holds the points ``offsets[k] .. offsets[k + 1] - 1``. The gaps, the thresholds
    and the cuts of every scan are computed in one pass over all points; each scan's field is
    bit for bit the one :func:`build_boundary_field` gives for it alone.
    """
    m = len(offsets) - 1
    out = [_EMPTY] * m
    sizes = np.diff(offsets)
    scans = np.flatnonzero(sizes)
    if scans.size == 0:
        return out
    p, u = points_xy, uncertainty_m
    firsts, stops = offsets[scans], offsets[scans + 1]
    lasts = stops - 1
    step = np.empty_like(p)
    step[:-1] = p[1:] - p[:-1]
    step[lasts] = p[firsts] - p[lasts]         # each scan's own pair across its wrap
    gaps = np.sqrt(np.einsum('ij,ij->i', step, step))
    threshold = u + params.rho_m               # eq. 5: rho + u_i + u_(i+1), cyclic per scan
    following = np.empty_like(u)
    following[:-1] = u[1:]
    following[lasts] = u[firsts]
    threshold += following
    joined = gaps < threshold                  # eq. 4: adjacent points on one boundary
    new = np.empty(joined.size, dtype=bool)    # a boundary starts here (eq. 6)
    new[1:] = ~joined[:-1]
    new[firsts] = True
    starts_all = np.flatnonzero(new)
    labels_all = np.cumsum(new) - 1
    begin = np.searchsorted(starts_all, firsts)
    end = np.searchsorted(starts_all, stops)
    for j, k in enumerate(scans.tolist()):
        a, b = int(firsts[j]), int(stops[j])
        n = b - a
        starts = starts_all[begin[j]:end[j]] - a
        wrap_joined = bool(full_circle[k] and joined[b - 1])  # partial scans never wrap
        if starts.size == 1 and wrap_joined:   # an unbroken ring around the robot
            out[k] = BoundaryField(np.zeros(n, dtype=int), np.array([0]), np.array([n]),
                                   closed=True)
            continue
        labels = labels_all[a:b] - labels_all[a]
        stops_k = np.append(starts[1:], n)
        if wrap_joined:  # the last run continues into the first: merge it into boundary 0
            labels[starts[-1]:] = 0
            starts, stops_k = np.concatenate((starts[-1:], starts[1:-1])), stops_k[:-1]
        out[k] = BoundaryField(labels, starts, stops_k, wraps=wrap_joined)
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
