"""Plane geometry shared by the core and the simulator: the crossing-number point-in-polygon."""
from __future__ import annotations

import numpy as np


def ray_crossings(xy: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Return (M, E): whether the ray from each point toward +x crosses each edge [p q].

    ``xy`` is (M, 2), ``p`` and ``q`` are (E, 2) edge ends; all pairs at once. An edge whose
    ends straddle the point's y (one above, one at or below) counts where it lies right of it,
    so a vertex on the ray is counted once and horizontal edges never.
    """
    px, py = xy[:, 0:1], xy[:, 1:2]
    y1, y2 = p[None, :, 1], q[None, :, 1]
    straddle = (y1 > py) != (y2 > py)
    with np.errstate(divide='ignore', invalid='ignore'):
        x_cross = p[None, :, 0] + (py - y1) * (q[None, :, 0] - p[None, :, 0]) / (y2 - y1)
    return straddle & (px < x_cross)


def inside_polygon(point_xy: np.ndarray, polygon_xy: np.ndarray) -> bool:
    """Return True if the point lies inside the closed polygon (even-odd rule)."""
    polygon_xy = np.asarray(polygon_xy, dtype=float)
    point = np.asarray(point_xy, dtype=float).reshape(1, 2)
    crossed = ray_crossings(point, polygon_xy, np.roll(polygon_xy, -1, axis=0))
    return bool(np.count_nonzero(crossed) % 2)
