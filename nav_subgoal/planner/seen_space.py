"""Seen space: the cells that the scans' beams have passed through (an extension, issue 12).

The subgoal graph plans with unknown space free (issue 12), which is what makes a chain
through a place not yet seen possible at all. But of two chains of nearly one length, the
one through space that no beam has crossed is the likelier to be blocked there: a wall seen
from one side is taken to be as thin as its face, and a chain through its unseen interior
turns into a detour when its far face comes into view (bench ``rooms`` 7: 7.37 m through the
inside of a 1 m wall against 7.40 m through a door in view). Rule 17: an edge of the search
costs its length plus ``memory_unseen_cost`` times its length through cells no beam has
passed. Unknown space stays free (no edge is refused for it), and A*'s heuristic stays a
lower bound of the cost (:meth:`SeenSpace.unseen_radius_m`), so A* finds the cheapest chain.

- **Cells.** Squares of ``SEEN_CELL_FACTOR`` r in odom, stored as sorted int64 keys.
- **Update.** A cell is crossed when its centre lies, seen from the sensor, half a cell
  short of both beams round its bearing: of their returns, or of range_max for a beam with no
  return (REP 117); an invalid beam crosses nothing. The cells within reach are tested at
  once (a raster of the scan's polygon, not a walk along each beam), up to
  ``SEEN_REACH_CELLS`` cells from the sensor (64 r: 15 m at r = 0.23 m), so that a long-range
  scanner's update costs as much as a short one's (at most 129 x 129 cells); the space beyond
  counts as unseen until the robot comes nearer. The memory updates it
  only when the sensor has moved half a cell or turned ``SEEN_TURN_RAD`` since the last
  update, because a scan from the same place sees the same cells.
- **Bound.** Cells farther from C than ``memory_radius_m`` are forgotten with the points.
"""
from __future__ import annotations

import copy
import math

import numpy as np

SEEN_CELL_FACTOR = 1.0            # a seen-space cell is r square
SEEN_TURN_RAD = math.radians(20.0)  # a turn this large is a new view (a scanner under 360 deg)
SEEN_REACH_CELLS = 64             # cells are marked up to this many cells from the sensor
_OFFSET = 1 << 30                 # shifts cell indices to non-negative (+-2^30 cells per axis)


class SeenSpace:
    """The cells beams have crossed, in odom (see the module docstring)."""

    def __init__(self, cell_m: float):
        if not cell_m > 0.0:
            raise ValueError(f'the seen-space cell must be > 0 m, got {cell_m!r}')
        self._cell = float(cell_m)
        self._keys = np.zeros(0, dtype=np.int64)
        self._last_view: tuple[float, float, float] | None = None

    @property
    def cell_m(self) -> float:
        """Return the side of a cell."""
        return self._cell

    @property
    def size(self) -> int:
        """Return the number of cells seen."""
        return int(self._keys.size)

    def snapshot(self) -> SeenSpace:
        """Return a copy that later updates leave as it is (updates replace the key array)."""
        return copy.copy(self)

    def clear(self) -> None:
        """Forget every cell seen."""
        self._keys = np.zeros(0, dtype=np.int64)
        self._last_view = None

    def keys_of(self, points_xy: np.ndarray) -> np.ndarray:
        """Return the key of the cell holding each point."""
        p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
        return _cell_keys(np.floor(p[:, 0] / self._cell).astype(np.int64),
                          np.floor(p[:, 1] / self._cell).astype(np.int64))

    def is_new_view(self, sensor_xy: np.ndarray, sensor_yaw_rad: float) -> bool:
        """Return True if the sensor moved half a cell or turned SEEN_TURN_RAD since the last."""
        if self._last_view is None:
            return True
        x, y, yaw = self._last_view
        turned = abs(math.remainder(sensor_yaw_rad - yaw, 2.0 * math.pi))
        return math.hypot(sensor_xy[0] - x, sensor_xy[1] - y) >= 0.5 * self._cell or \
            turned >= SEEN_TURN_RAD

    def update(self, sensor_xy: np.ndarray, sensor_yaw_rad: float, first_angle_rad: float,
               increment_rad: float, free_m: np.ndarray) -> int:
        """Mark the cells the scan's beams crossed; return how many cells are new.

        The beams run counter-clockwise from ``first_angle_rad`` (odom) by ``increment_rad``;
        ``free_m`` is how far each saw free space (its range, range_max where it had no
        return, 0 where it was invalid). A cell is crossed when its centre lies half a cell
        short of both beams round its bearing (vectorised over the cells in reach).
        """
        self._last_view = (float(sensor_xy[0]), float(sensor_xy[1]), float(sensor_yaw_rad))
        free = np.asarray(free_m, dtype=float)
        n = free.size
        if n == 0 or not free.max() > 0.5 * self._cell:
            return 0
        c = self._cell
        reach = min(float(free.max()), SEEN_REACH_CELLS * c)
        lo = np.floor((np.asarray(sensor_xy, dtype=float) - reach) / c).astype(np.int64)
        hi = np.floor((np.asarray(sensor_xy, dtype=float) + reach) / c).astype(np.int64)
        ix = np.arange(lo[0], hi[0] + 1)
        iy = np.arange(lo[1], hi[1] + 1)
        dx = ((ix + 0.5) * c - sensor_xy[0])[:, None]
        dy = ((iy + 0.5) * c - sensor_xy[1])[None, :]
        dist = np.hypot(dx, dy)
        rel = (np.arctan2(dy, dx) - first_angle_rad) % (2.0 * math.pi)
        j0 = np.floor(rel / increment_rad).astype(np.int64)
        inside = j0 < n - 1                         # between two beams of the scan
        full = increment_rad * n >= 2.0 * math.pi - 0.5 * increment_rad
        if full:                                    # the last beam's wedge closes the circle
            inside = j0 <= n - 1
        j0 = np.minimum(j0, n - 1)
        j1 = (j0 + 1) % n
        wedge = np.minimum(free[j0], free[j1])
        crossed = inside & (dist + 0.5 * c < wedge) & (dist <= reach)
        gx, gy = np.nonzero(crossed)
        keys = _cell_keys(ix[gx], iy[gy])                 # sorted: by ix, then by iy
        keys = keys[~self._holds(keys)]
        if keys.size:
            self._keys = np.insert(self._keys, np.searchsorted(self._keys, keys), keys)
        return int(keys.size)

    def seen(self, points_xy: np.ndarray) -> np.ndarray:
        """Return, per point, True if a beam has crossed its cell."""
        return self._holds(self.keys_of(points_xy))

    def _holds(self, keys: np.ndarray) -> np.ndarray:
        """Return, per cell key, True if the cell is among those seen."""
        if self._keys.size == 0:
            return np.zeros(keys.size, dtype=bool)
        pos = np.minimum(np.searchsorted(self._keys, keys), self._keys.size - 1)
        return self._keys[pos] == keys

    def unseen_length_m(self, a_xy: np.ndarray, b_xy: np.ndarray) -> float:
        """Return the length of [AB] in cells no beam crossed (sampled every half cell)."""
        length = math.hypot(b_xy[0] - a_xy[0], b_xy[1] - a_xy[1])
        if length == 0.0:
            return 0.0
        n = max(1, int(math.ceil(length / (0.5 * self._cell))))
        t = (np.arange(n) + 0.5) / n                               # the middle of each piece
        a = np.asarray(a_xy, dtype=float)
        xy = a + t[:, None] * (np.asarray(b_xy, dtype=float) - a)
        return length * float(np.count_nonzero(~self.seen(xy))) / n

    def unseen_radius_m(self, point_xy: np.ndarray) -> float:
        """Return a radius round the point within which :meth:`unseen_length_m` counts all.

        The distance to the nearest seen cell, less a quarter cell: a piece of a sampled
        segment that reaches into this disc has its middle nearer than the nearest seen cell,
        so it is counted unseen whole (the A* heuristic's bound, subgoal_graph._astar).
        """
        if self._keys.size == 0:
            return math.inf
        if self.seen(np.asarray(point_xy, dtype=float))[0]:
            return 0.0
        x, y = self._centres()
        d = np.hypot(x - point_xy[0], y - point_xy[1]) - (0.5 * math.sqrt(2.0)) * self._cell
        return max(0.0, float(d.min()) - 0.25 * self._cell)

    def _centres(self) -> tuple[np.ndarray, np.ndarray]:
        ix = (self._keys >> 32) - _OFFSET
        iy = (self._keys & ((1 << 32) - 1)) - _OFFSET
        return (ix + 0.5) * self._cell, (iy + 0.5) * self._cell

    def trim(self, center_xy: np.ndarray, radius_m: float) -> int:
        """Forget the cells whose centre lies farther than ``radius_m`` from C; return how many."""
        if self._keys.size == 0:
            return 0
        x, y = self._centres()
        x, y = x - center_xy[0], y - center_xy[1]
        far = x * x + y * y > radius_m * radius_m
        if far.any():
            self._keys = self._keys[~far]
        return int(far.sum())


def _cell_keys(ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
    """Return the key of each cell (ix, iy): ordered by ix, then by iy (see _centres)."""
    return ((ix + _OFFSET) << 32) | (iy + _OFFSET)
