"""Shortest paths on boolean grids, vectorised with numpy: Dial's Dijkstra, descent, smoothing.

Used by the optimum (a fine grid over the fully known world) and by the map-building
replanner (its 0.05 m occupancy grid). Cells are indexed (row, column); a grid ``free`` is a
bool array (H, W). Moves go to the 8 neighbours at cost 1 (orthogonal) or sqrt 2 (diagonal),
in cells.

Dial's algorithm with bucket width 1 (the smallest edge cost): every cell whose tentative
distance lies in [D, D + 1), D the smallest open distance, is final, because a shorter way to
it would come through a cell closer than D, all of which are done. So one Python iteration
settles a whole bucket of cells, with array operations over the bucket.
"""
from __future__ import annotations

import math

import numpy as np

SQRT2 = math.sqrt(2.0)
# (d_row, d_col, cost) of the 8 moves; the diagonal ones come last.
MOVES = ((0, 1, 1.0), (0, -1, 1.0), (1, 0, 1.0), (-1, 0, 1.0),
         (1, 1, SQRT2), (1, -1, SQRT2), (-1, 1, SQRT2), (-1, -1, SQRT2))
# Samples per cell along a segment in the line-of-sight test.
LOS_SAMPLES_PER_CELL = 4


def dial_dijkstra(free: np.ndarray, sources_rc: np.ndarray, *, stop_rc=None,
                  corner_cutting: bool = False) -> np.ndarray:
    """Return the 8-connected path distance (in cells) from the sources to every free cell.

    ``sources_rc`` is (K, 2) of (row, column); sources on blocked cells are ignored. Unreached
    cells are +inf. With ``stop_rc`` (one cell, or several as (K, 2)) the search stops as soon
    as one of them is settled (the distances of cells settled later stay tentative). Without
    ``corner_cutting`` a diagonal move needs both orthogonal neighbours free, so the straight
    move between two cell centres never crosses a blocked cell.
    """
    free = np.asarray(free, dtype=bool)
    h, w = free.shape
    wp = w + 2
    fp = np.pad(free, 1).ravel()
    dist = np.full(fp.size, np.inf)
    done = np.zeros(fp.size, dtype=bool)
    slot = np.zeros(fp.size, dtype=np.int64)
    src = np.asarray(sources_rc, dtype=np.int64).reshape(-1, 2)
    inside = (src[:, 0] >= 0) & (src[:, 0] < h) & (src[:, 1] >= 0) & (src[:, 1] < w)
    src = (src[inside, 0] + 1) * wp + src[inside, 1] + 1
    src = src[fp[src]]
    dist[src] = 0.0
    offsets = np.array([dr * wp + dc for dr, dc, _ in MOVES], dtype=np.int64)
    costs = np.array([c for _, _, c in MOVES])
    side_a = np.array([dr * wp for dr, _dc, _ in MOVES[4:]], dtype=np.int64)
    side_b = np.array([dc for _dr, dc, _ in MOVES[4:]], dtype=np.int64)
    stop = np.zeros(0, dtype=np.int64)
    if stop_rc is not None:
        st = np.asarray(stop_rc, dtype=np.int64).reshape(-1, 2)
        stop = (st[:, 0] + 1) * wp + st[:, 1] + 1
    open_i, open_d = src, np.zeros(len(src))
    while open_i.size:
        bucket = open_d < open_d.min() + 1.0
        cur = open_i[bucket]
        open_i, open_d = open_i[~bucket], open_d[~bucket]
        cur = cur[~done[cur]]
        if not cur.size:
            continue
        # Drop repeats without sorting: the last write of each cell's slot wins.
        slot[cur] = np.arange(len(cur))
        cur = cur[slot[cur] == np.arange(len(cur))]
        done[cur] = True
        if stop.size and done[stop].any():
            break
        nb = cur[:, None] + offsets[None, :]
        cand = dist[cur][:, None] + costs[None, :]
        ok = fp[nb] & ~done[nb]
        if not corner_cutting:
            ok[:, 4:] &= fp[cur[:, None] + side_a[None, :]] & fp[cur[:, None] + side_b[None, :]]
        ok &= cand < dist[nb]
        nb, cand = nb[ok], cand[ok]
        if nb.size:
            np.minimum.at(dist, nb, cand)
            open_i = np.concatenate([open_i, nb])
            open_d = np.concatenate([open_d, dist[nb]])
    return dist.reshape(h + 2, wp)[1:-1, 1:-1]


def descend(dist: np.ndarray, free: np.ndarray, target_rc, *,
            corner_cutting: bool = False) -> np.ndarray | None:
    """Return the cells (K, 2) from target_rc down the distance field to a source, or None."""
    h, w = dist.shape
    r, c = int(target_rc[0]), int(target_rc[1])
    if not (0 <= r < h and 0 <= c < w) or not math.isfinite(dist[r, c]):
        return None
    path = [(r, c)]
    limit = h * w
    while dist[r, c] > 0.0 and len(path) <= limit:
        best, nxt = math.inf, None
        for dr, dc, cost in MOVES:
            rr, cc = r + dr, c + dc
            if not (0 <= rr < h and 0 <= cc < w) or not free[rr, cc]:
                continue
            if dr and dc and not corner_cutting and not (free[r + dr, c] and free[r, c + dc]):
                continue
            if dist[rr, cc] + cost < best:
                best, nxt = dist[rr, cc] + cost, (rr, cc)
        if nxt is None or not dist[nxt] < dist[r, c]:
            return None
        r, c = nxt
        path.append(nxt)
    return np.asarray(path, dtype=np.int64)


def segments_visible(free: np.ndarray, a_rc: np.ndarray, b_rc: np.ndarray) -> np.ndarray:
    """Return, per segment between cell centres a (K, 2) and b (K, 2), whether it sees through.

    The segment is sampled LOS_SAMPLES_PER_CELL times per cell; every sample must fall in a
    free cell.
    """
    a = np.asarray(a_rc, dtype=float).reshape(-1, 2) + 0.5
    b = np.asarray(b_rc, dtype=float).reshape(-1, 2) + 0.5
    length = np.hypot(*(b - a).T)
    n = int(math.ceil(float(length.max(initial=0.0)) * LOS_SAMPLES_PER_CELL)) + 1
    t = np.linspace(0.0, 1.0, max(n, 2))
    pts = a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]
    ij = np.floor(pts).astype(np.int64)
    h, w = free.shape
    inside = (ij[..., 0] >= 0) & (ij[..., 0] < h) & (ij[..., 1] >= 0) & (ij[..., 1] < w)
    ok = np.zeros(ij.shape[:2], dtype=bool)
    ok[inside] = free[ij[..., 0][inside], ij[..., 1][inside]]
    return ok.all(axis=1)


def smooth(cells: np.ndarray, free: np.ndarray, *, window: int = 256) -> np.ndarray:
    """Return the any-angle shortcut of a cell path: from each kept cell, the farthest visible.

    Greedy string pulling (the post-smoothing of Theta*-style planners): from the current
    cell, jump to the farthest later cell of the path (within ``window`` cells) that it sees,
    testing all candidates at once.
    """
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    if len(cells) <= 2:
        return cells
    kept = [0]
    i = 0
    while i < len(cells) - 1:
        j_end = min(len(cells), i + 1 + window)
        cand = np.arange(i + 1, j_end)
        seen = segments_visible(free, np.repeat(cells[i:i + 1], len(cand), axis=0),
                                cells[cand])
        visible = cand[seen]
        i = int(visible.max()) if visible.size else i + 1
        kept.append(i)
    return cells[kept]


def shortest_cells(free: np.ndarray, sources_rc: np.ndarray, targets_rc: np.ndarray, *,
                   corner_cutting: bool = False, stop_early: bool = False,
                   window: int = 256) -> np.ndarray | None:
    """Return the smoothed shortest path (K, 2 cells) from the sources to the nearest target.

    None when a side is empty or no target is reached. ``stop_early`` ends the search at the
    first target settled (the path is the same; the other distances are not needed).
    """
    if not len(sources_rc) or not len(targets_rc):
        return None
    dist = dial_dijkstra(free, sources_rc, corner_cutting=corner_cutting,
                         stop_rc=targets_rc if stop_early else None)
    d = dist[targets_rc[:, 0], targets_rc[:, 1]]
    if not np.isfinite(d).any():
        return None
    cells = descend(dist, free, targets_rc[int(np.argmin(d))], corner_cutting=corner_cutting)
    if cells is None:
        return None
    return smooth(cells[::-1], free, window=window)


def path_length(points: np.ndarray) -> float:
    """Return the length of a polyline (K, 2)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    return float(np.hypot(*np.diff(points, axis=0).T).sum()) if len(points) > 1 else 0.0
