"""Whether the obstacle points seen so far wall a goal off: the proof behind a memory verdict.

The robot's centre must stay r from every obstacle point (Sec. 3 with u_i = 0). The discs
(O_i, r) that overlap form clusters; a cluster separates C from G exactly when some closed
chain of its overlapping discs winds round one of them a different number of times than round
the other. The segment between two overlapping discs' centres lies inside the two discs, so
the chains of centres are curves inside the obstacles' union, and their winding numbers follow
from the bearings seen from C and from G: along a spanning forest of the overlap graph each
centre gets the angle swept round C (and round G) from its tree's root; an edge outside the
forest closes a cycle whose winding is what is left of its sweep over 2 pi.

The points are first gathered into cells of ``cell_m`` (one centroid per cell) and the discs
shrunk by half a cell's diagonal, so that every shrunk disc lies inside the union of the
original ones: the test can miss a wall (no verdict), never invent one. Unknown space is free.
"""
from __future__ import annotations

import math

import numpy as np

FULL_TURN_RAD = 2.0 * math.pi
_NEIGHBOURS = np.array([(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1)], dtype=np.int64)


def _centroids(points_xy: np.ndarray, cell_m: float,
               radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return one centroid per occupied cell of side cell_m, and its points' least radius."""
    ij = np.floor(points_xy / cell_m).astype(np.int64)
    _, inverse, counts = np.unique(ij, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    sums = np.zeros((counts.size, 2))
    np.add.at(sums, inverse, points_xy)
    smallest = np.full(counts.size, np.inf)
    np.minimum.at(smallest, inverse, radii)
    return sums / counts[:, None], smallest


def _overlaps(xy: np.ndarray, reach_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the pairs (i < j) of points closer than reach_m (a grid of cells of reach_m)."""
    ij = np.floor(xy / reach_m).astype(np.int64)
    lo = ij.min(axis=0) - 1
    width = int(ij[:, 1].max() - lo[1] + 2)
    keys = (ij[:, 0] - lo[0]) * width + (ij[:, 1] - lo[1])
    order = np.argsort(keys, kind='stable')
    sorted_keys = keys[order]
    firsts, seconds = [], []
    for dx, dy in _NEIGHBOURS:                       # nine neighbour cells, each vectorised
        target = keys + dx * width + dy
        start = np.searchsorted(sorted_keys, target, side='left')
        stop = np.searchsorted(sorted_keys, target, side='right')
        count = stop - start
        if not count.any():
            continue
        i = np.repeat(np.arange(xy.shape[0]), count)
        j = order[np.repeat(start - np.cumsum(count) + count, count) + np.arange(count.sum())]
        keep = i < j
        firsts.append(i[keep])
        seconds.append(j[keep])
    i = np.concatenate(firsts) if firsts else np.zeros(0, dtype=np.int64)
    j = np.concatenate(seconds) if seconds else np.zeros(0, dtype=np.int64)
    d = np.hypot(*(xy[i] - xy[j]).T)
    near = d < reach_m
    return i[near], j[near]


def _forest(n: int, i: np.ndarray, j: np.ndarray, sweeps: np.ndarray) -> tuple[np.ndarray,
                                                                                np.ndarray]:
    """Return each node's swept angles from its tree's root, and which edges the trees use.

    ``sweeps`` (E, K) are the angles swept along each edge i -> j round K centres. Breadth
    first from one root per connected component, all components at once.
    """
    label = np.arange(n)
    while True:                                      # the smallest index of each component
        low = np.minimum(label[i], label[j])
        new = label.copy()
        np.minimum.at(new, i, low)
        np.minimum.at(new, j, low)
        if np.array_equal(new, label):
            break
        label = new
    potential = np.full((n, sweeps.shape[1]), np.nan)
    reached = label == np.arange(n)                  # the roots
    potential[reached] = 0.0
    in_tree = np.zeros(i.size, dtype=bool)
    src = np.concatenate((i, j))
    dst = np.concatenate((j, i))
    step = np.concatenate((sweeps, -sweeps))
    edge = np.concatenate((np.arange(i.size), np.arange(i.size)))
    while True:
        grow = np.flatnonzero(reached[src] & ~reached[dst])
        if grow.size == 0:
            return potential, in_tree
        nodes, first = np.unique(dst[grow], return_index=True)
        take = grow[first]
        potential[nodes] = potential[src[take]] + step[take]
        reached[nodes] = True
        in_tree[edge[take]] = True


def separated(points_xy: np.ndarray, radius_m: float | np.ndarray, a_xy: np.ndarray,
              b_xy: np.ndarray, cell_m: float) -> bool:
    """Return True if the discs (O_i, radius_m) wall A off from B (module docstring).

    ``radius_m``: one radius for every disc, or one per point. A and B must lie outside every
    disc. ``cell_m`` is the gathering cell; the discs shrink by cell_m / sqrt 2 (a cell of
    r / 4 keeps 82 % of r), and a cell's disc has its points' smallest radius, so that it lies
    inside their discs' union; a disc that the shrinking leaves empty is left out.
    """
    points = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    radii = np.broadcast_to(np.asarray(radius_m, dtype=float), points.shape[:1])
    if points.shape[0] < 3:
        return False
    xy, smallest = _centroids(points, cell_m, radii)
    shrunk = smallest - cell_m / math.sqrt(2.0)
    keep = shrunk > 0.0
    xy, shrunk = xy[keep], shrunk[keep]
    if xy.shape[0] < 3:
        return False
    i, j = _overlaps(xy, 2.0 * float(shrunk.max()))
    near = np.hypot(*(xy[i] - xy[j]).T) < shrunk[i] + shrunk[j]
    i, j = i[near], j[near]
    if i.size < 3:
        return False
    centres = np.array([a_xy, b_xy], dtype=float)                   # (2, 2)
    bearing = np.arctan2(xy[:, None, 1] - centres[None, :, 1],
                         xy[:, None, 0] - centres[None, :, 0])        # (N, 2)
    sweeps = np.remainder(bearing[j] - bearing[i] + math.pi, FULL_TURN_RAD) - math.pi
    potential, in_tree = _forest(xy.shape[0], i, j, sweeps)
    closing = ~in_tree
    winding = (potential[i[closing]] + sweeps[closing] - potential[j[closing]]) / FULL_TURN_RAD
    turns = np.rint(winding).astype(np.int64)
    return bool((turns[:, 0] != turns[:, 1]).any())
