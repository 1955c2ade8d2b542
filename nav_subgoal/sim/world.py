"""Simulated 2D worlds: our own YAML (polygons, rectangles, circles) and ROS map_server maps.

Two file formats load through :func:`load_world`:

* **Our world YAML** (``config/worlds/*.yaml``)::

      name: example            # optional
      bounds: [xmin, ymin, xmax, ymax]
      walls: true              # optional (default true): the bounds are walls
      start: [x, y, yaw]
      goal: [x, y]             # optional (null: no goal)
      obstacles:
        - polygon: [[x, y], [x, y], [x, y], ...]
        - rectangle: [xmin, ymin, xmax, ymax]
        - rectangle: {center: [x, y], size: [w, h], yaw: 0.0}
        - circle: {center: [x, y], radius: r}
      map: some_map.yaml       # optional: a map_server map overlaid in the same frame
      robot: {body_radius_m: 0.10, ...}   # optional PlannerParams fields
      laser: {beams: 400, fov_deg: 360, max_range_m: 10.0, ...}  # optional LaserSettings

* **A map_server map**: the YAML that nav2_map_server reads (``image``, ``resolution``,
  ``origin``, ``negate``, ``occupied_thresh``, ``free_thresh``, ``mode``) with a PGM or PNG
  image (8 or 16 bit, grey, RGB, with or without alpha), plus our optional extra keys ``start``,
  ``goal``, ``unknown_is_obstacle`` (default false: unknown cells are free), ``robot`` and
  ``laser``. Other keys are ignored, as map_server does, so any project's map loads.

A bad file raises :class:`WorldError`, a ValueError whose message names the file and the key.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
import math
from pathlib import Path

import numpy as np
import yaml

from nav_subgoal.planner.geometry import ray_crossings
from nav_subgoal.planner.params import BOOLEAN_FIELDS, PlannerParams
from nav_subgoal.planner.types import Pose2D
from nav_subgoal.sim.laser_settings import LaserSettings

# Beyond this distance the grid distance transform is not computed exactly (it is a lower bound).
GRID_CLEARANCE_CAP_M = 5.0
_WORLD_KEYS = {'name', 'bounds', 'walls', 'start', 'goal', 'obstacles', 'map', 'robot', 'laser',
               'description'}
_MAP_MODES = ('trinary', 'scale', 'raw')


class WorldError(ValueError):
    """A world or map file that cannot be used; the message names the file and the key."""

    def __init__(self, path: str | Path | None, key: str | None, message: str):
        where = str(path) if path is not None else '<world>'
        super().__init__(f'{where}: {key}: {message}' if key else f'{where}: {message}')
        self.path = path
        self.key = key


@dataclass
class OccupancyGrid:
    """An occupancy grid placed in the world frame.

    ``occupied`` and ``unknown`` have shape (H, W); row 0 is the bottom row (lowest y in the
    grid frame), as map_server publishes it. ``origin`` is the pose of the lower-left corner of
    cell (0, 0) in the world frame (map_server's ``origin``, yaw included).
    """

    occupied: np.ndarray
    resolution_m: float
    origin: Pose2D = field(default_factory=Pose2D)
    unknown: np.ndarray | None = None
    source: Path | None = None
    _edt_cells: np.ndarray | None = field(default=None, init=False, repr=False)
    _padded_flat: np.ndarray | None = field(default=None, init=False, repr=False)
    _empty: bool | None = field(default=None, init=False, repr=False)

    @property
    def shape(self) -> tuple[int, int]:
        """Return (H, W)."""
        return self.occupied.shape

    def to_cells(self, xy: np.ndarray) -> np.ndarray:
        """Return world points (N, 2) in continuous cell coordinates (column, row)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        c, s = math.cos(self.origin.yaw_rad), math.sin(self.origin.yaw_rad)
        dx = xy[:, 0] - self.origin.x_m
        dy = xy[:, 1] - self.origin.y_m
        return np.stack([c * dx + s * dy, -s * dx + c * dy], axis=1) / self.resolution_m

    def corners_xy(self) -> np.ndarray:
        """Return the four corners of the grid in the world frame, counter-clockwise."""
        h, w = self.shape
        local = np.array([[0, 0], [w, 0], [w, h], [0, h]], dtype=float) * self.resolution_m
        c, s = math.cos(self.origin.yaw_rad), math.sin(self.origin.yaw_rad)
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + self.origin.xy

    @property
    def padded_flat(self) -> np.ndarray:
        """Return ``occupied`` with a free border of one cell, flattened (for ray casting)."""
        if self._padded_flat is None or self._padded_flat.size != \
                (self.shape[0] + 2) * (self.shape[1] + 2):
            self._padded_flat = np.pad(self.occupied, 1).ravel()
        return self._padded_flat

    @property
    def edt_cells(self) -> np.ndarray:
        """Return, per cell, the distance in cells to the nearest occupied cell centre."""
        if self._edt_cells is None:
            cap = int(math.ceil(GRID_CLEARANCE_CAP_M / self.resolution_m))
            self._edt_cells = distance_transform_cells(self.occupied, cap_cells=cap)
        return self._edt_cells

    def clearance(self, xy: np.ndarray) -> np.ndarray:
        """Return the approximate distance (within about one cell) to the nearest occupied cell.

        Points in occupied cells get a negative value. Cells outside the grid are free.
        """
        cells = self.to_cells(xy)
        h, w = self.shape
        if self._empty is None:
            self._empty = not bool(self.occupied.any())
        if self._empty:
            return np.full(len(cells), np.inf)
        ix = np.floor(cells[:, 0]).astype(np.int64)
        iy = np.floor(cells[:, 1]).astype(np.int64)
        cx = np.clip(ix, 0, w - 1)
        cy = np.clip(iy, 0, h - 1)
        outside = np.hypot(np.maximum.reduce([np.zeros(len(cells)), -cells[:, 0],
                                              cells[:, 0] - w]),
                           np.maximum.reduce([np.zeros(len(cells)), -cells[:, 1],
                                              cells[:, 1] - h]))
        d = self.edt_cells[cy, cx]
        return (np.where(d > 0.0, d - 0.5, -0.5) + outside) * self.resolution_m

    def disc_overlaps(self, xy: np.ndarray, radius_m: float) -> np.ndarray:
        """Return, per centre (N, 2), whether a disc of radius_m overlaps an occupied cell."""
        cells = self.to_cells(xy)
        h, w = self.shape
        rad = radius_m / self.resolution_m
        k = int(math.ceil(rad)) + 1
        off = np.arange(-k, k + 1)
        ox, oy = np.meshgrid(off, off)
        ox, oy = ox.ravel(), oy.ravel()
        ix = np.floor(cells[:, 0]).astype(np.int64)[:, None] + ox[None, :]
        iy = np.floor(cells[:, 1]).astype(np.int64)[:, None] + oy[None, :]
        inside = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
        occ = np.zeros(ix.shape, dtype=bool)
        occ[inside] = self.occupied[iy[inside], ix[inside]]
        px = cells[:, 0:1]
        py = cells[:, 1:2]
        ddx = np.maximum(np.maximum(ix - px, px - (ix + 1)), 0.0)
        ddy = np.maximum(np.maximum(iy - py, py - (iy + 1)), 0.0)
        return np.any(occ & (ddx * ddx + ddy * ddy < rad * rad), axis=1)

    def square_distance(self, xy: np.ndarray, cap_m: float) -> np.ndarray:
        """Return the exact distance from each point (N, 2) to the nearest occupied cell square.

        Only cells within cap_m are looked at: farther ones give cap_m. A point inside an
        occupied cell gets 0.
        """
        cells = self.to_cells(xy)
        h, w = self.shape
        k = int(math.ceil(cap_m / self.resolution_m)) + 1
        off = np.arange(-k, k + 1)
        ox, oy = np.meshgrid(off, off)
        ix = np.floor(cells[:, 0]).astype(np.int64)[:, None] + ox.ravel()[None, :]
        iy = np.floor(cells[:, 1]).astype(np.int64)[:, None] + oy.ravel()[None, :]
        inside = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
        occ = np.zeros(ix.shape, dtype=bool)
        occ[inside] = self.occupied[iy[inside], ix[inside]]
        ddx = np.maximum(np.maximum(ix - cells[:, 0:1], cells[:, 0:1] - (ix + 1)), 0.0)
        ddy = np.maximum(np.maximum(iy - cells[:, 1:2], cells[:, 1:2] - (iy + 1)), 0.0)
        d = np.where(occ, np.hypot(ddx, ddy) * self.resolution_m, np.inf).min(axis=1)
        return np.minimum(d, cap_m)


def distance_transform_cells(occupied: np.ndarray, cap_cells: int) -> np.ndarray:
    """Return the exact Euclidean distance transform of ``occupied`` in cells, up to cap_cells.

    Separable: a column pass (running index of the nearest occupied cell up and down), then a
    row pass over horizontal offsets k = 1..cap_cells, stopping as soon as k^2 exceeds every
    distance found. Values beyond cap_cells are lower bounds (clipped to cap_cells).
    """
    occupied = np.asarray(occupied, dtype=bool)
    h, w = occupied.shape
    if not occupied.any():
        return np.full((h, w), float(cap_cells))
    rows = np.arange(h, dtype=float)[:, None]
    last = np.maximum.accumulate(np.where(occupied, rows, -np.inf), axis=0)
    nxt = np.flip(np.minimum.accumulate(np.flip(np.where(occupied, rows, np.inf), 0), axis=0), 0)
    g = np.minimum(rows - last, nxt - rows)
    g2 = np.minimum(g * g, float(cap_cells) ** 2 + 1.0)
    d2 = g2.copy()
    for k in range(1, min(w - 1, cap_cells) + 1):
        k2 = float(k * k)
        if k2 >= d2.max():
            break
        np.minimum(d2[:, :-k], g2[:, k:] + k2, out=d2[:, :-k])
        np.minimum(d2[:, k:], g2[:, :-k] + k2, out=d2[:, k:])
    return np.minimum(np.sqrt(d2), float(cap_cells))


@dataclass
class World:
    """A simulated world: obstacles, start and goal, and optional robot and laser settings."""

    bounds: tuple[float, float, float, float]
    polygons: list[np.ndarray] = field(default_factory=list)
    circles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    grid: OccupancyGrid | None = None
    start: Pose2D = field(default_factory=Pose2D)
    goal: tuple[float, float] | None = None
    robot: dict = field(default_factory=dict)
    laser: dict = field(default_factory=dict)
    source: Path | None = None
    walls: bool = False
    name: str = ''

    def __post_init__(self):
        self.polygons = [np.asarray(p, dtype=float).reshape(-1, 2) for p in self.polygons]
        self.circles = np.asarray(self.circles, dtype=float).reshape(-1, 3)
        self.bounds = tuple(float(b) for b in self.bounds)
        self._refresh()

    def _refresh(self) -> None:
        """Precompute the edge arrays used by ray casting and clearance."""
        starts, ends, first = [], [], []
        n = 0
        for poly in self.polygons:
            first.append(n)
            starts.append(poly)
            ends.append(np.roll(poly, -1, axis=0))
            n += len(poly)
        self._poly_p = np.concatenate(starts) if starts else np.zeros((0, 2))
        self._poly_q = np.concatenate(ends) if ends else np.zeros((0, 2))
        self._poly_first = np.asarray(first, dtype=np.int64)
        if self.walls:
            x0, y0, x1, y1 = self.bounds
            box = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
            self._seg_p = np.concatenate([self._poly_p, box])
            self._seg_q = np.concatenate([self._poly_q, np.roll(box, -1, axis=0)])
        else:
            self._seg_p, self._seg_q = self._poly_p, self._poly_q

    @property
    def segments(self) -> tuple[np.ndarray, np.ndarray]:
        """Return every obstacle edge (polygons and walls) as start and end points, (M, 2) each."""
        return self._seg_p, self._seg_q

    @property
    def edge_count(self) -> int:
        """Return the number of straight edges (polygons and walls)."""
        return len(self._seg_p)

    def clearance(self, xy: np.ndarray) -> np.ndarray:
        """Return the distance from each point (N, 2) to the nearest obstacle (<= 0 inside).

        Exact for polygons, circles and walls; within about one cell for an occupancy grid.
        """
        return self._clearance(np.asarray(xy, dtype=float).reshape(-1, 2), with_grid=True)

    def _clearance(self, xy: np.ndarray, with_grid: bool) -> np.ndarray:
        best = np.full(len(xy), np.inf)
        if len(self._poly_p):
            d = _point_segment_distance(xy, self._poly_p, self._poly_q)
            inside = _inside_polygons(xy, self._poly_p, self._poly_q, self._poly_first)
            best = np.minimum(best, np.where(inside, -d, d))
        if len(self.circles):
            d = np.hypot(xy[:, 0:1] - self.circles[None, :, 0],
                         xy[:, 1:2] - self.circles[None, :, 1]) - self.circles[None, :, 2]
            best = np.minimum(best, d.min(axis=1))
        if self.walls:
            x0, y0, x1, y1 = self.bounds
            inner = np.minimum.reduce([xy[:, 0] - x0, x1 - xy[:, 0], xy[:, 1] - y0,
                                       y1 - xy[:, 1]])
            best = np.minimum(best, inner)
        if with_grid and self.grid is not None:
            best = np.minimum(best, self.grid.clearance(xy))
        return best

    def clearance_upto(self, xy: np.ndarray, cap_m: float) -> np.ndarray:
        """Return the exact distance from each point (N, 2) to the nearest obstacle, capped.

        Unlike :meth:`clearance`, an occupancy grid counts exactly (distance to the nearest
        occupied cell square), up to ``cap_m``; values above cap_m come back as cap_m. Points
        inside a polygon or circle are negative, inside an occupied cell 0.
        """
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        best = np.minimum(self._clearance(xy, with_grid=False), cap_m)
        if self.grid is not None:
            best = np.minimum(best, self.grid.square_distance(xy, cap_m))
        return best

    def clearance_raster(self, origin_xy, resolution_m: float, shape: tuple[int, int],
                         cap_m: float) -> np.ndarray:
        """Return :meth:`clearance_upto` at the centres of a regular grid, obstacle by obstacle.

        Cell (i, j) has its centre at origin + ((j + 0.5) res, (i + 0.5) res). Each polygon,
        circle and occupied cell is measured only on the block of cells within cap_m of it,
        so the cost grows with the obstacles' size, not with the whole grid per obstacle.
        """
        rows, cols = shape
        ox, oy = float(origin_xy[0]), float(origin_xy[1])
        xs = ox + (np.arange(cols) + 0.5) * resolution_m
        ys = oy + (np.arange(rows) + 0.5) * resolution_m
        out = np.full((rows, cols), float(cap_m))

        def block(x0, y0, x1, y1):
            j0 = max(int(math.floor((x0 - cap_m - ox) / resolution_m)), 0)
            j1 = min(int(math.ceil((x1 + cap_m - ox) / resolution_m)) + 1, cols)
            i0 = max(int(math.floor((y0 - cap_m - oy) / resolution_m)), 0)
            i1 = min(int(math.ceil((y1 + cap_m - oy) / resolution_m)) + 1, rows)
            if i1 <= i0 or j1 <= j0:
                return None, None
            gx, gy = np.meshgrid(xs[j0:j1], ys[i0:i1])
            return (slice(i0, i1), slice(j0, j1)), np.stack([gx.ravel(), gy.ravel()], axis=1)

        for poly in self.polygons:
            (lo, hi) = poly.min(axis=0), poly.max(axis=0)
            where, pts = block(lo[0], lo[1], hi[0], hi[1])
            if where is None:
                continue
            q = np.roll(poly, -1, axis=0)
            d = _point_segment_distance(pts, poly, q)
            inside = _inside_polygons(pts, poly, q, np.zeros(1, dtype=np.int64))
            sub = out[where]
            out[where] = np.minimum(sub, np.where(inside, -d, d).reshape(sub.shape))
        for x, y, r in self.circles:
            where, pts = block(x - r, y - r, x + r, y + r)
            if where is None:
                continue
            sub = out[where]
            out[where] = np.minimum(sub, (np.hypot(pts[:, 0] - x, pts[:, 1] - y) - r)
                                    .reshape(sub.shape))
        if self.walls:
            x0, y0, x1, y1 = self.bounds
            gx, gy = np.meshgrid(xs, ys)
            out = np.minimum(out, np.minimum.reduce([gx - x0, x1 - gx, gy - y0, y1 - gy]))
        if self.grid is not None:
            g = self.grid
            if g.origin.yaw_rad != 0.0:
                gx, gy = np.meshgrid(xs, ys)
                pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
                return np.minimum(out, g.square_distance(pts, cap_m).reshape(out.shape))
            res = g.resolution_m
            for iy, ix in np.argwhere(g.occupied):
                cx0, cy0 = g.origin.x_m + ix * res, g.origin.y_m + iy * res
                where, pts = block(cx0, cy0, cx0 + res, cy0 + res)
                if where is None:
                    continue
                ddx = np.maximum(np.maximum(cx0 - pts[:, 0], pts[:, 0] - cx0 - res), 0.0)
                ddy = np.maximum(np.maximum(cy0 - pts[:, 1], pts[:, 1] - cy0 - res), 0.0)
                sub = out[where]
                out[where] = np.minimum(sub, np.hypot(ddx, ddy).reshape(sub.shape))
        return np.minimum(out, cap_m)

    def disc_overlaps(self, xy: np.ndarray, radius_m: float) -> np.ndarray:
        """Return, per centre (N, 2), whether a disc of radius_m overlaps an obstacle (exact)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        hit = self._clearance(xy, with_grid=False) < radius_m
        if self.grid is not None:
            hit |= self.grid.disc_overlaps(xy, radius_m)
        return hit

    def contains(self, xy: np.ndarray) -> np.ndarray:
        """Return, per point, whether it lies inside the world bounds."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        x0, y0, x1, y1 = self.bounds
        return (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)

    def check_start(self, start: Pose2D, radius_m: float, key: str = 'start') -> None:
        """Raise WorldError if a robot disc at ``start`` overlaps an obstacle or leaves bounds."""
        if not bool(self.contains(start.xy)[0]):
            raise WorldError(self.source, key, f'({start.x_m:g}, {start.y_m:g}) is outside the '
                                               f'world bounds {list(self.bounds)}')
        if bool(self.disc_overlaps(start.xy, radius_m)[0]):
            raise WorldError(self.source, key,
                             f'a robot of radius {radius_m:g} m at ({start.x_m:g}, '
                             f'{start.y_m:g}) overlaps an obstacle (start inside an obstacle)')

    def with_start_goal(self, start: Pose2D | None = None,
                        goal: tuple[float, float] | None = None) -> 'World':
        """Return a copy with a different start and/or goal (None keeps the current one)."""
        world = World(bounds=self.bounds, polygons=self.polygons, circles=self.circles,
                      grid=self.grid, start=start if start is not None else self.start,
                      goal=goal if goal is not None else self.goal, robot=dict(self.robot),
                      laser=dict(self.laser), source=self.source, walls=self.walls,
                      name=self.name)
        return world


def _point_segment_distance(xy: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Return the distance from each point (N, 2) to the nearest of M segments pq."""
    e = q - p
    len2 = np.maximum(np.einsum('ij,ij->i', e, e), 1e-300)
    wx = xy[:, 0:1] - p[None, :, 0]
    wy = xy[:, 1:2] - p[None, :, 1]
    t = np.clip((wx * e[None, :, 0] + wy * e[None, :, 1]) / len2[None, :], 0.0, 1.0)
    return np.hypot(wx - t * e[None, :, 0], wy - t * e[None, :, 1]).min(axis=1)


def _inside_polygons(xy: np.ndarray, p: np.ndarray, q: np.ndarray,
                     first: np.ndarray) -> np.ndarray:
    """Return, per point, whether it lies inside any polygon (even-odd rule, all edges at once)."""
    crossings = ray_crossings(xy, p, q).astype(np.int64)
    per_polygon = np.add.reduceat(crossings, first, axis=1)
    return np.any(per_polygon % 2 == 1, axis=1)


# ----------------------------------------------------------------------------- loading

def default_world_path() -> Path:
    """Return config/worlds/default.yaml from the source tree, or from share/ when installed."""
    here = Path(__file__).resolve().parents[2] / 'config' / 'worlds' / 'default.yaml'
    if here.is_file():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory
        share = Path(get_package_share_directory('nav_subgoal'))
        installed = share / 'config' / 'worlds' / 'default.yaml'
        if installed.is_file():
            return installed
    except Exception:  # noqa: BLE001 - ament_index missing or package not installed
        pass
    return here


def load_world(path: str | Path) -> World:
    """Load our world YAML or a map_server map YAML; raise WorldError naming file and key."""
    path = Path(path)
    data = _read_yaml(path)
    if 'image' in data:
        world = _load_map_world(path, data)
    else:
        world = _load_our_world(path, data)
    radius = float(world.robot.get('body_radius_m', PlannerParams.body_radius_m))
    world.check_start(world.start, radius)
    if world.goal is not None and not bool(world.contains(np.array(world.goal))[0]):
        raise WorldError(path, 'goal', f'{list(world.goal)} is outside the world bounds '
                                       f'{list(world.bounds)}')
    return world


def _read_yaml(path: Path) -> dict:
    if not path.is_file():
        raise WorldError(path, None, 'no such world file')
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise WorldError(path, None, f'not valid YAML: {error}') from None
    except (OSError, UnicodeDecodeError) as error:
        raise WorldError(path, None, f'cannot read: {error}') from None
    if not isinstance(data, dict):
        raise WorldError(path, None, 'expected a mapping of keys (a world or map_server YAML)')
    return data


def _number(path: Path, key: str, value, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(float(value)):
        raise WorldError(path, key, f'must be a finite number, got {value!r}')
    if positive and value <= 0:
        raise WorldError(path, key, f'must be > 0, got {value!r}')
    return float(value)


def _vector(path: Path, key: str, value, n: int) -> list[float]:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise WorldError(path, key, f'must be a list of {n} numbers, got {value!r}')
    return [_number(path, f'{key}[{i}]', v) for i, v in enumerate(value)]


def _start(path: Path, value) -> Pose2D:
    if isinstance(value, (list, tuple)) and len(value) == 2:
        value = [*value, 0.0]
    x, y, yaw = _vector(path, 'start', value, 3)
    return Pose2D(x, y, yaw)


def _goal(path: Path, value) -> tuple[float, float] | None:
    if value is None:
        return None
    x, y = _vector(path, 'goal', value, 2)
    return (x, y)


def _settings(path: Path, key: str, value, allowed: set[str]) -> dict:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise WorldError(path, key, f'must be a mapping, got {value!r}')
    for name, item in value.items():
        if name not in allowed:
            raise WorldError(path, f'{key}.{name}', f'unknown setting (known: '
                                                    f'{", ".join(sorted(allowed))})')
        if name in BOOLEAN_FIELDS:
            if not isinstance(item, bool):
                raise WorldError(path, f'{key}.{name}', f'must be true or false, got {item!r}')
        elif name != 'strategy':
            _number(path, f'{key}.{name}', item)
    return dict(value)


def _robot_laser(path: Path, data: dict) -> tuple[dict, dict]:
    robot = _settings(path, 'robot', data.get('robot'), {f.name for f in fields(PlannerParams)})
    laser = _settings(path, 'laser', data.get('laser'), {f.name for f in fields(LaserSettings)})
    if robot:
        try:
            PlannerParams().with_changes(**robot)
        except ValueError as error:
            raise WorldError(path, 'robot', str(error)) from None
    if laser:
        try:
            LaserSettings(**laser)
        except (TypeError, ValueError) as error:
            raise WorldError(path, 'laser', str(error)) from None
    return robot, laser


def _load_our_world(path: Path, data: dict) -> World:
    for key in data:
        if key not in _WORLD_KEYS:
            raise WorldError(path, key, f'unknown key (known: {", ".join(sorted(_WORLD_KEYS))}; '
                                        'a map_server map needs "image")')
    for key in ('bounds', 'start'):
        if key not in data:
            raise WorldError(path, key, 'missing required key')
    x0, y0, x1, y1 = _vector(path, 'bounds', data['bounds'], 4)
    if not (x1 > x0 and y1 > y0):
        raise WorldError(path, 'bounds', 'must be [xmin, ymin, xmax, ymax] with xmax > xmin '
                                         'and ymax > ymin')
    walls = data.get('walls', True)
    if not isinstance(walls, bool):
        raise WorldError(path, 'walls', f'must be true or false, got {walls!r}')
    obstacles = data.get('obstacles') or []
    if not isinstance(obstacles, list):
        raise WorldError(path, 'obstacles', 'must be a list')
    polygons, circles = [], []
    for i, item in enumerate(obstacles):
        key = f'obstacles[{i}]'
        if not isinstance(item, dict) or len(item) != 1:
            raise WorldError(path, key, 'must be one of {polygon: ...}, {rectangle: ...}, '
                                        '{circle: ...}')
        (kind, value), = item.items()
        if kind == 'polygon':
            polygons.append(_polygon(path, f'{key}.polygon', value))
        elif kind == 'rectangle':
            polygons.append(_rectangle(path, f'{key}.rectangle', value))
        elif kind == 'circle':
            circles.append(_circle(path, f'{key}.circle', value))
        else:
            raise WorldError(path, key, f'unknown obstacle type {kind!r} (polygon, rectangle, '
                                        'circle)')
    grid = None
    if data.get('map') is not None:
        if not isinstance(data['map'], str):
            raise WorldError(path, 'map', 'must be the path of a map_server YAML')
        map_path = (path.parent / data['map']).resolve()
        grid = _load_map_world(map_path, _read_yaml(map_path)).grid
    robot, laser = _robot_laser(path, data)
    name = str(data.get('name') or path.stem)
    return World(bounds=(x0, y0, x1, y1), polygons=polygons,
                 circles=np.array(circles).reshape(-1, 3), grid=grid,
                 start=_start(path, data['start']), goal=_goal(path, data.get('goal')),
                 robot=robot, laser=laser, source=path, walls=walls, name=name)


def _polygon(path: Path, key: str, value) -> np.ndarray:
    if not isinstance(value, list) or len(value) < 3:
        raise WorldError(path, key, 'must be a list of at least 3 [x, y] points')
    pts = np.array([_vector(path, f'{key}[{i}]', v, 2) for i, v in enumerate(value)])
    area = 0.5 * np.sum(pts[:, 0] * np.roll(pts[:, 1], -1) - np.roll(pts[:, 0], -1) * pts[:, 1])
    if abs(area) < 1e-12:
        raise WorldError(path, key, 'polygon has zero area')
    return pts


def _rectangle(path: Path, key: str, value) -> np.ndarray:
    if isinstance(value, list):
        x0, y0, x1, y1 = _vector(path, key, value, 4)
        if not (x1 > x0 and y1 > y0):
            raise WorldError(path, key, 'must be [xmin, ymin, xmax, ymax] with max > min')
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    if not isinstance(value, dict) or not {'center', 'size'} <= set(value) or \
            not set(value) <= {'center', 'size', 'yaw'}:
        raise WorldError(path, key, 'must be [xmin, ymin, xmax, ymax] or '
                                    '{center: [x, y], size: [w, h], yaw: rad}')
    cx, cy = _vector(path, f'{key}.center', value['center'], 2)
    w, h = _vector(path, f'{key}.size', value['size'], 2)
    if w <= 0 or h <= 0:
        raise WorldError(path, f'{key}.size', 'width and height must be > 0')
    yaw = _number(path, f'{key}.yaw', value.get('yaw', 0.0))
    local = np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) / 2.0
    c, s = math.cos(yaw), math.sin(yaw)
    return local @ np.array([[c, s], [-s, c]]) + np.array([cx, cy])


def _circle(path: Path, key: str, value) -> list[float]:
    if isinstance(value, list):
        x, y, r = _vector(path, key, value, 3)
    elif isinstance(value, dict) and set(value) == {'center', 'radius'}:
        x, y = _vector(path, f'{key}.center', value['center'], 2)
        r = _number(path, f'{key}.radius', value['radius'])
    else:
        raise WorldError(path, key, 'must be [x, y, r] or {center: [x, y], radius: r}')
    if r <= 0:
        raise WorldError(path, key, 'radius must be > 0')
    return [x, y, r]


def _load_map_world(path: Path, data: dict) -> World:
    """Load a nav2_map_server map (image + metadata) as a world with an occupancy grid."""
    for key in ('image', 'resolution', 'origin'):
        if key not in data:
            raise WorldError(path, key, 'missing required map_server key')
    if not isinstance(data['image'], str) or not data['image']:
        raise WorldError(path, 'image', f'must be an image file name, got {data["image"]!r}')
    resolution = _number(path, 'resolution', data['resolution'], positive=True)
    origin = data['origin']
    if isinstance(origin, (list, tuple)) and len(origin) == 2:
        origin = [*origin, 0.0]
    ox, oy, oyaw = _vector(path, 'origin', origin, 3)
    negate = data.get('negate', 0)
    if negate not in (0, 1, True, False):
        raise WorldError(path, 'negate', f'must be 0 or 1, got {negate!r}')
    occ_t = _number(path, 'occupied_thresh', data.get('occupied_thresh', 0.65))
    free_t = _number(path, 'free_thresh', data.get('free_thresh', 0.25))
    if not (0.0 <= free_t <= occ_t <= 1.0):
        raise WorldError(path, 'free_thresh', f'need 0 <= free_thresh ({free_t}) <= '
                                              f'occupied_thresh ({occ_t}) <= 1')
    mode = data.get('mode', 'trinary')
    if mode not in _MAP_MODES:
        raise WorldError(path, 'mode', f'must be one of {", ".join(_MAP_MODES)}, got {mode!r}')
    unknown_is_obstacle = data.get('unknown_is_obstacle', False)
    if not isinstance(unknown_is_obstacle, bool):
        raise WorldError(path, 'unknown_is_obstacle', 'must be true or false')
    image_path = Path(data['image'])
    if not image_path.is_absolute():
        image_path = path.parent / image_path
    cells = read_map_image(image_path, negate=bool(negate), occupied_thresh=occ_t,
                           free_thresh=free_t, mode=mode, yaml_path=path)
    occupied = cells == 100
    unknown = cells < 0
    if unknown_is_obstacle:
        occupied = occupied | unknown
    grid = OccupancyGrid(occupied=occupied, resolution_m=resolution, origin=Pose2D(ox, oy, oyaw),
                         unknown=unknown, source=image_path)
    corners = grid.corners_xy()
    bounds = (*corners.min(axis=0), *corners.max(axis=0))
    robot, laser = _robot_laser(path, data)
    world = World(bounds=bounds, grid=grid, goal=_goal(path, data.get('goal')), robot=robot,
                  laser=laser, source=path, walls=False, name=str(data.get('name') or path.stem))
    if data.get('start') is not None:
        world.start = _start(path, data['start'])
    else:
        world.start = _widest_free_pose(grid)
    return world


def read_map_image(image_path: Path, *, negate: bool, occupied_thresh: float,
                   free_thresh: float, mode: str = 'trinary',
                   yaml_path: Path | None = None) -> np.ndarray:
    """Read a map image as nav2_map_server does; return int8 cells (0 free, 100 occ, -1 unknown).

    Row 0 of the result is the bottom row of the image. The shade is the mean of the colour
    channels (and, in trinary mode, the alpha channel, as map_server does); 16-bit images are
    scaled by 65535.
    """
    from PIL import Image, UnidentifiedImageError
    key_path = yaml_path if yaml_path is not None else image_path
    if not image_path.is_file():
        raise WorldError(key_path, 'image', f'image file {str(image_path)!r} not found')
    try:
        with Image.open(image_path) as img:
            img.load()
            img_mode = img.mode
            if img_mode in ('P', 'PA'):
                img = img.convert('RGBA')
            elif img_mode == '1':
                img = img.convert('L')
            elif img_mode not in ('L', 'LA', 'RGB', 'RGBA', 'I', 'F') and \
                    not img_mode.startswith('I;16'):
                img = img.convert('RGB')
            arr = np.array(img)
            img_mode = img.mode
    except (UnidentifiedImageError, OSError, ValueError) as error:
        raise WorldError(key_path, 'image', f'cannot read {str(image_path)!r}: {error}') from None
    if img_mode.startswith('I;16') or img_mode == 'I' or arr.dtype == np.uint16:
        full = 65535.0
    elif img_mode == 'F':
        full = 1.0 if float(np.nanmax(arr)) <= 1.0 else 255.0
    else:
        full = 255.0
    arr = arr.astype(float) / full
    if arr.ndim == 2:
        colour, alpha = arr, None
    elif arr.shape[2] == 2:  # LA
        colour, alpha = arr[:, :, 0], arr[:, :, 1]
    elif arr.shape[2] == 4:
        colour, alpha = arr[:, :, :3].mean(axis=2), arr[:, :, 3]
    else:
        colour, alpha = arr[:, :, :3].mean(axis=2), None
    if alpha is not None and mode == 'trinary':
        n = 1 if arr.shape[2] == 2 else 3
        shade = (colour * n + alpha) / (n + 1)
    else:
        shade = colour
    occ = shade if negate else 1.0 - shade
    cells = np.full(shade.shape, -1, dtype=np.int8)
    if mode == 'raw':
        pct = np.round(shade * 255.0)
        valid = (pct >= 0) & (pct <= 100)
        cells[valid] = np.where(pct[valid] > 100.0 * occupied_thresh, 100, 0)
    else:
        cells[occ > occupied_thresh] = 100
        cells[occ < free_thresh] = 0
        if mode == 'scale' and alpha is not None:
            cells[alpha < 1.0] = -1
    return np.flipud(cells)


def _widest_free_pose(grid: OccupancyGrid) -> Pose2D:
    """Return the centre of the free cell farthest from any obstacle (start of a bare map)."""
    edt = np.where(grid.occupied, -1.0, grid.edt_cells)
    iy, ix = np.unravel_index(int(np.argmax(edt)), edt.shape)
    local = (np.array([ix, iy], dtype=float) + 0.5) * grid.resolution_m
    c, s = math.cos(grid.origin.yaw_rad), math.sin(grid.origin.yaw_rad)
    return Pose2D(grid.origin.x_m + c * local[0] - s * local[1],
                  grid.origin.y_m + s * local[0] + c * local[1], 0.0)
