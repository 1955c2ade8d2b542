"""The bench's world families: seeded generators, the robot and laser each runs with, labels.

Every family states the robot (body radius, safety clearance), the laser, the time limit, the
maximum speed and the goal tolerance it is run with. A world is drawn from
``numpy.random.default_rng((suite seed, family number, world index, attempt))``, so the suite
is the same for the same seed on any machine. Each drawn world is labelled by the optimum
planner (optimum.ground_truth); a world whose label is not the one its family asks for
(a reachable family's world that is not reachable with the margin, an unreachable family's
world that the body disc could reach, or any ambiguous one) is drawn again.

Families:

- ``barn``: BARN-style cellular-automaton fields, 4.5 x 4.5 m of 0.15 m cells between side
  walls, several fill rates and smoothing steps; robot radius 0.25 m, 270 deg laser with 720
  beams and 30 m range, 1 m goal tolerance, 100 s.
- ``rooms``, ``maze``, ``random_blocks``: MovingAI-style grid maps at 1 m cells (rooms with
  doors; mazes with 1- and 2-cell corridors; random blocks at 10-30 % fill); radius 0.2 m,
  360 deg laser with 1080 beams and 10 m range, 600 s.
- ``clutter``: random convex polygons at several densities.
- ``traps``: concave traps facing the goal (U, cup) and spirals with 0.5 m corridors around
  the goal.
- ``corridor``: a wall whose only way through is a corridor or a slot 2.2 r wide.
- ``forest``: pillar forests.
- ``unreachable``: goals in closed boxes and rings, inside obstacles, behind a wall whose only
  gap is too narrow for the body.
- ``stress`` and ``stress_noisy``: the small worlds that stress Bug-style planners (radius
  0.1 m + 0.03 m clearance, 400 beams), ideal and with sigma = 2 cm range noise and 2 %
  dropouts.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Callable

import numpy as np

from nav_subgoal.bench.optimum import ground_truth, GroundTruth, REACHABLE, UNREACHABLE
from nav_subgoal.planner.types import Pose2D
from nav_subgoal.sim.laser_settings import LaserSettings
from nav_subgoal.sim.world import OccupancyGrid, World

MAX_ATTEMPTS = 40          # draws per world before the generator gives up
NOISY = {'noise_sigma_m': 0.02, 'dropout_prob': 0.02}
WALL_M = 0.1               # thickness of generated walls


@dataclass(frozen=True)
class Family:
    """A world family and the robot, laser and limits its runs use."""

    name: str
    description: str
    generate: Callable[[np.random.Generator, 'Family'], tuple[World, str]]
    body_radius_m: float
    safety_clearance_m: float
    laser: dict
    max_time_s: float
    max_speed_mps: float
    goal_tolerance_m: float
    full: int
    quick: int
    margin_m: float = 0.03
    resolution_m: float | None = None
    control_period_s: float = 0.1

    @property
    def effective_radius_m(self) -> float:
        """Return r = body radius + safety clearance."""
        return self.body_radius_m + self.safety_clearance_m

    @property
    def label_resolution_m(self) -> float:
        """Return the fine grid's cell for the ground truth (<= 1/4 of the body radius)."""
        if self.resolution_m is not None:
            return self.resolution_m
        return min(self.body_radius_m / 4.0, self.margin_m)

    def laser_settings(self) -> LaserSettings:
        """Return the family's LaserSettings."""
        return LaserSettings(**self.laser)

    def robot(self) -> dict:
        """Return the PlannerParams overrides of the family's robot."""
        return {'body_radius_m': self.body_radius_m,
                'safety_clearance_m': self.safety_clearance_m,
                'goal_tolerance_m': self.goal_tolerance_m,
                'max_linear_speed_mps': self.max_speed_mps}

    def describe(self) -> str:
        """Return one line: robot, laser and limits."""
        las = self.laser_settings()
        noise = (f', noise {las.noise_sigma_m * 100:g} cm, dropouts '
                 f'{las.dropout_prob * 100:g} %') if las.noise_sigma_m or las.dropout_prob else ''
        return (f'radius {self.body_radius_m:g} m + {self.safety_clearance_m:g} m clearance, '
                f'{las.fov_deg:g} deg laser, {las.beams} beams, {las.max_range_m:g} m{noise}, '
                f'{self.max_speed_mps:g} m/s, goal tolerance {self.goal_tolerance_m:g} m, '
                f'{self.max_time_s:g} s')


@dataclass
class BenchCase:
    """One world of the suite, labelled, with everything its runs need."""

    case_id: str
    family: str
    index: int
    world: World
    expected: str                # 'reached' or 'unreachable'
    truth: GroundTruth
    noise_seed: int
    kind: str = ''
    meta: dict = field(default_factory=dict)

    @property
    def optimum_m(self) -> float:
        """Return the optimum path length (inf when unreachable)."""
        return self.truth.optimum_m


# ----------------------------------------------------------------------------- geometry

def rectangle(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    """Return an axis-aligned rectangle as a counter-clockwise polygon."""
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


def thick_segment(a, b, thickness_m: float = WALL_M) -> np.ndarray:
    """Return the rectangle of a wall from a to b, extended by half its thickness at the ends."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    d = (b - a) / max(float(np.hypot(*(b - a))), 1e-12)
    n = np.array([-d[1], d[0]]) * thickness_m / 2.0
    a, b = a - d * thickness_m / 2.0, b + d * thickness_m / 2.0
    return np.array([a - n, b - n, b + n, a + n])


def rotate(points: np.ndarray, angle_rad: float, centre) -> np.ndarray:
    """Rotate points (K, 2) by angle_rad about centre."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    centre = np.asarray(centre, dtype=float)
    return (np.asarray(points, dtype=float) - centre) @ np.array([[c, s], [-s, c]]) + centre


def arc_polygon(centre, radius_m: float, thickness_m: float, start_rad: float,
                span_rad: float, segments: int = 24) -> np.ndarray:
    """Return a thick circular arc (a cup wall) as one polygon."""
    t = start_rad + np.linspace(0.0, span_rad, segments + 1)
    c = np.asarray(centre, dtype=float)
    outer = c + (radius_m + thickness_m / 2.0) * np.stack([np.cos(t), np.sin(t)], axis=1)
    inner = c + (radius_m - thickness_m / 2.0) * np.stack([np.cos(t), np.sin(t)], axis=1)
    return np.concatenate([outer, inner[::-1]])


def ring_walls(centre, radius_m: float, thickness_m: float = WALL_M,
               pieces: int = 24) -> list[np.ndarray]:
    """Return a closed ring of overlapping wall pieces around centre."""
    t = np.linspace(0.0, 2.0 * math.pi, pieces + 1)
    pts = np.asarray(centre, dtype=float) + radius_m * np.stack([np.cos(t), np.sin(t)], axis=1)
    return [thick_segment(a, b, thickness_m) for a, b in zip(pts[:-1], pts[1:])]


def square_spiral(centre, corridor_m: float, turns: int,
                  thickness_m: float = WALL_M) -> list[np.ndarray]:
    """Return the walls of a square spiral about centre with corridors corridor_m wide."""
    step = corridor_m + thickness_m
    p = np.asarray(centre, dtype=float) + np.array([step / 2.0, -step / 2.0])
    directions = ((0, 1), (-1, 0), (0, -1), (1, 0))
    walls, length = [], step
    for k in range(4 * turns):
        q = p + np.asarray(directions[k % 4], dtype=float) * length
        walls.append(thick_segment(p, q, thickness_m))
        p = q
        if k % 2 == 1:
            length += step
    return walls


def facing(start_xy, goal_xy) -> float:
    """Return the yaw from start to goal."""
    return math.atan2(goal_xy[1] - start_xy[1], goal_xy[0] - start_xy[0])


def _box_world(width: float, height: float, polygons=(), circles=(), *, start, goal,
               name: str) -> World:
    start = np.asarray(start, dtype=float)
    return World(bounds=(0.0, 0.0, width, height), polygons=list(polygons),
                 circles=np.asarray(circles, dtype=float).reshape(-1, 3),
                 start=Pose2D(float(start[0]), float(start[1]), facing(start, goal)),
                 goal=(float(goal[0]), float(goal[1])), walls=True, name=name)


# ----------------------------------------------------------------------------- BARN

BARN_CELL_M = 0.15
BARN_CELLS = 30
BARN_FILLS = (0.15, 0.20, 0.25, 0.30)
BARN_SMOOTHING = (1, 2, 3, 4)


def cellular_automaton(rng: np.random.Generator, shape: tuple[int, int], fill: float,
                       steps: int) -> np.ndarray:
    """Return a cave-like field: random fill, then the 4-5 rule ``steps`` times."""
    cells = rng.random(shape) < fill
    for _ in range(steps):
        p = np.pad(cells, 1).astype(np.int8)
        n = sum(p[1 + dr:p.shape[0] - 1 + dr, 1 + dc:p.shape[1] - 1 + dc]
                for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc)
        cells = (n >= 5) | (cells & (n >= 4))
    return cells


def gen_barn(rng: np.random.Generator, fam: Family) -> tuple[World, str]:
    """Draw a BARN-style field: 4.5 m wide, between y = 1.5 and 6 m, the goal beyond."""
    fill, steps = float(rng.choice(BARN_FILLS)), int(rng.choice(BARN_SMOOTHING))
    field_cells = cellular_automaton(rng, (BARN_CELLS, BARN_CELLS), fill, steps)
    size = BARN_CELLS * BARN_CELL_M
    grid = OccupancyGrid(occupied=field_cells, resolution_m=BARN_CELL_M,
                         origin=Pose2D(0.0, 1.5, 0.0))
    start = np.array([rng.uniform(0.6, size - 0.6), 0.7])
    goal = (float(rng.uniform(0.6, size - 0.6)), 7.5)
    world = World(bounds=(0.0, 0.0, size, 9.0), grid=grid,
                  start=Pose2D(float(start[0]), float(start[1]), math.pi / 2),
                  goal=goal, walls=True, name=f'barn_f{int(fill * 100)}_s{steps}')
    return world, REACHABLE


# ----------------------------------------------------------------------------- grid maps

def _grid_world(occupied: np.ndarray, rng: np.random.Generator, name: str,
                min_distance_cells: float) -> World:
    """Return a 1 m grid world with start and goal on far-apart free cells."""
    h, w = occupied.shape
    free = np.argwhere(~occupied)
    start = goal = None
    for _ in range(200):
        a, b = free[rng.integers(len(free))], free[rng.integers(len(free))]
        if float(np.hypot(*(a - b))) >= min_distance_cells:
            start, goal = a, b
            break
    if start is None:
        start, goal = free[0], free[-1]
    grid = OccupancyGrid(occupied=occupied, resolution_m=1.0)
    return World(bounds=(0.0, 0.0, float(w), float(h)), grid=grid,
                 start=Pose2D(start[1] + 0.5, start[0] + 0.5, float(rng.uniform(-math.pi,
                                                                                math.pi))),
                 goal=(goal[1] + 0.5, goal[0] + 0.5), walls=True, name=name)


def gen_rooms(rng: np.random.Generator, fam: Family) -> tuple[World, str]:
    """Draw rooms with one-cell doors: a random spanning tree of doors plus a few extra ones."""
    inner, n = int(rng.choice((3, 4))), 4
    size = n * (inner + 1) + 1
    occ = np.zeros((size, size), dtype=bool)
    occ[::inner + 1, :] = True
    occ[:, ::inner + 1] = True
    seen, stack, doors = {(0, 0)}, [(0, 0)], []
    while stack:
        i, j = stack[-1]
        nbrs = [(i + di, j + dj) for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= i + di < n and 0 <= j + dj < n and (i + di, j + dj) not in seen]
        if not nbrs:
            stack.pop()
            continue
        nxt = nbrs[rng.integers(len(nbrs))]
        doors.append(((i, j), nxt))
        seen.add(nxt)
        stack.append(nxt)
    for i in range(n):
        for j in range(n):
            for nxt in ((i + 1, j), (i, j + 1)):
                if nxt[0] < n and nxt[1] < n and rng.random() < 0.25:
                    doors.append(((i, j), nxt))
    for (i, j), (k, m) in doors:
        along = int(rng.integers(inner))
        if k != i:   # a door in the horizontal wall between rows of rooms
            occ[max(i, k) * (inner + 1), j * (inner + 1) + 1 + along] = False
        else:
            occ[i * (inner + 1) + 1 + along, max(j, m) * (inner + 1)] = False
    return _grid_world(occ[1:-1, 1:-1], rng, f'rooms_{inner}', size / 2.0), REACHABLE


def gen_maze(rng: np.random.Generator, fam: Family) -> tuple[World, str]:
    """Draw a perfect maze (recursive backtracker) with 1- or 2-cell corridors."""
    width = int(rng.choice((1, 2)))
    occ = perfect_maze(rng, 10 if width == 1 else 7, width)
    return _grid_world(occ[1:-1, 1:-1], rng, f'maze_w{width}', occ.shape[0] / 2.0), REACHABLE


def perfect_maze(rng: np.random.Generator, n: int, width: int) -> np.ndarray:
    """Return the occupancy (True: wall) of an n x n perfect maze, outer wall included.

    Recursive backtracker: corridors ``width`` cells wide, walls one cell thick, every
    corridor cell reachable from every other by exactly one way.
    """
    pitch = width + 1
    size = n * pitch + 1
    occ = np.ones((size, size), dtype=bool)

    def open_cell(i, j):
        occ[1 + i * pitch:1 + i * pitch + width, 1 + j * pitch:1 + j * pitch + width] = False

    seen, stack = {(0, 0)}, [(0, 0)]
    open_cell(0, 0)
    while stack:
        i, j = stack[-1]
        nbrs = [(i + di, j + dj) for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= i + di < n and 0 <= j + dj < n and (i + di, j + dj) not in seen]
        if not nbrs:
            stack.pop()
            continue
        k, m = nbrs[rng.integers(len(nbrs))]
        open_cell(k, m)
        r0, c0 = 1 + min(i, k) * pitch, 1 + min(j, m) * pitch
        if k != i:
            occ[r0 + width, c0:c0 + width] = False
        else:
            occ[r0:r0 + width, c0 + width] = False
        seen.add((k, m))
        stack.append((k, m))
    return occ


def gen_random_blocks(rng: np.random.Generator, fam: Family) -> tuple[World, str]:
    """Draw random blocked cells at 10-30 % fill."""
    fill = float(rng.choice((0.10, 0.15, 0.20, 0.25, 0.30)))
    occ = rng.random((20, 20)) < fill
    return _grid_world(occ, rng, f'random_{int(fill * 100)}', 10.0), REACHABLE


# ----------------------------------------------------------------------------- polygons

def random_convex(rng: np.random.Generator, centre, radius_m: float) -> np.ndarray:
    """Return a random convex polygon of 4-7 vertices around centre."""
    k = int(rng.integers(4, 8))
    t = np.sort(rng.uniform(0.0, 2.0 * math.pi, k))
    rr = radius_m * rng.uniform(0.6, 1.0, k)
    pts = np.asarray(centre) + np.stack([rr * np.cos(t), rr * np.sin(t)], axis=1)
    return _convex_hull(pts)


def _convex_hull(pts: np.ndarray) -> np.ndarray:
    pts = pts[np.lexsort((pts[:, 1], pts[:, 0]))]

    def half(points):
        out = []
        for p in points:
            while len(out) >= 2 and _cross(out[-1] - out[-2], p - out[-2]) <= 0:
                out.pop()
            out.append(p)
        return out
    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def gen_clutter(rng: np.random.Generator, fam: Family) -> tuple[World, str]:
    """Draw random convex polygons covering 5-20 % of a 10 x 7 m room."""
    width, height = 10.0, 7.0
    density = float(rng.choice((0.05, 0.10, 0.15, 0.20)))
    start = np.array([0.7, rng.uniform(1.0, height - 1.0)])
    goal = np.array([width - 0.7, rng.uniform(1.0, height - 1.0)])
    polys, area = [], 0.0
    for _ in range(400):
        if area >= density * width * height:
            break
        centre = rng.uniform([1.0, 0.3], [width - 1.0, height - 0.3])
        radius = float(rng.uniform(0.2, 0.7))
        if min(np.hypot(*(centre - start)), np.hypot(*(centre - goal))) < radius + 0.8:
            continue
        poly = random_convex(rng, centre, radius)
        polys.append(poly)
        x, y = poly[:, 0], poly[:, 1]
        area += 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
    return _box_world(width, height, polys, start=start, goal=goal,
                      name=f'clutter_d{int(density * 100)}'), REACHABLE


def gen_forest(rng: np.random.Generator, fam: Family) -> tuple[World, str]:
    """Draw pillars (discs of 0.1-0.25 m) at random, at several densities, in a 10 x 7 m room."""
    width, height = 10.0, 7.0
    count = int(rng.choice((20, 35, 50)))
    start = np.array([0.7, rng.uniform(1.0, height - 1.0)])
    goal = np.array([width - 0.7, rng.uniform(1.0, height - 1.0)])
    circles = []
    for _ in range(2000):
        if len(circles) >= count:
            break
        c = rng.uniform([1.3, 0.3], [width - 1.3, height - 0.3])
        r = float(rng.uniform(0.1, 0.25))
        if any(np.hypot(c[0] - x, c[1] - y) < r + q + 0.15 for x, y, q in circles):
            continue
        circles.append((c[0], c[1], r))
    return _box_world(width, height, circles=circles, start=start, goal=goal,
                      name=f'forest_{count}'), REACHABLE


def _u_walls(centre, width_m: float, depth_m: float, angle_rad: float) -> list[np.ndarray]:
    """Return a U whose opening faces -x (turned by angle_rad): back wall at +x."""
    cx, cy = centre
    x0, x1 = cx - depth_m / 2.0, cx + depth_m / 2.0
    y0, y1 = cy - width_m / 2.0, cy + width_m / 2.0
    walls = [thick_segment((x1, y0), (x1, y1)), thick_segment((x0, y0), (x1, y0)),
             thick_segment((x0, y1), (x1, y1))]
    return [rotate(w, angle_rad, centre) for w in walls]


def gen_traps(rng: np.random.Generator, fam: Family) -> tuple[World, str]:
    """Draw a U or a cup opening toward the robot, goal behind, or a spiral round the goal."""
    kind = str(rng.choice(('u', 'cup', 'spiral')))
    width, height = 10.0, 8.0
    cy = height / 2.0
    if kind == 'spiral':
        centre = np.array([6.0, cy]) + rng.uniform(-0.5, 0.5, 2)
        turns = int(rng.integers(2, 4))
        walls = [rotate(w, float(rng.choice((0.0, 0.5, 1.0, 1.5))) * math.pi, centre)
                 for w in square_spiral(centre, 0.5, turns)]
        start = np.array([0.8, rng.uniform(1.0, height - 1.0)])
        return _box_world(width, height, walls, start=start, goal=centre,
                          name=f'spiral_{turns}'), REACHABLE
    centre = np.array([5.0, cy + rng.uniform(-0.5, 0.5)])
    angle = float(rng.uniform(-0.3, 0.3))
    start = np.array([1.0, cy + rng.uniform(-0.8, 0.8)])
    goal = np.array([8.8, cy + rng.uniform(-1.0, 1.0)])
    if kind == 'u':
        walls = _u_walls(centre, float(rng.uniform(1.0, 2.5)), float(rng.uniform(1.0, 2.5)),
                         angle)
    else:
        radius = float(rng.uniform(0.8, 1.6))
        span = float(rng.uniform(math.radians(180), math.radians(260)))
        walls = [arc_polygon(centre, radius, WALL_M, angle - span / 2.0, span)]
    return _box_world(width, height, walls, start=start, goal=goal, name=kind), REACHABLE


def _wall_with_gap(x: float, height: float, gap_y: float, gap_m: float,
                   thickness_m: float) -> list[np.ndarray]:
    """Return a wall across the world at x (from y = 0 to height) with one gap."""
    lo, hi = gap_y - gap_m / 2.0, gap_y + gap_m / 2.0
    return [rectangle(x - thickness_m / 2.0, 0.0, x + thickness_m / 2.0, lo),
            rectangle(x - thickness_m / 2.0, hi, x + thickness_m / 2.0, height)]


def gen_corridor(rng: np.random.Generator, fam: Family) -> tuple[World, str]:
    """Draw a wall across the room whose only way is a corridor or a slot 2.2 r wide."""
    width, height = 8.0, 5.0
    kind = str(rng.choice(('corridor', 'slot')))
    thickness = float(rng.uniform(0.6, 2.0)) if kind == 'corridor' else WALL_M
    gap = 2.2 * fam.effective_radius_m
    gap_y = float(rng.uniform(1.0, height - 1.0))
    walls = _wall_with_gap(4.0, height, gap_y, gap, thickness)
    start = np.array([rng.uniform(0.6, 2.0), rng.uniform(0.6, height - 0.6)])
    goal = np.array([rng.uniform(6.0, width - 0.6), rng.uniform(0.6, height - 0.6)])
    return _box_world(width, height, walls, start=start, goal=goal, name=kind), REACHABLE


def gen_unreachable(rng: np.random.Generator, fam: Family) -> tuple[World, str]:
    """Put the goal in a closed box or ring, in an obstacle, or behind a too narrow gap."""
    width, height = 8.0, 6.0
    kind = str(rng.choice(('box', 'ring', 'inside', 'narrow')))
    start = np.array([0.8, rng.uniform(1.0, height - 1.0)])
    centre = np.array([rng.uniform(4.5, 6.0), rng.uniform(2.0, height - 2.0)])
    circles, walls = [], []
    goal = centre + rng.uniform(-0.2, 0.2, 2)
    if kind == 'box':
        half = rng.uniform(0.5, 1.0, 2)
        corners = [centre + half * s for s in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        walls = [thick_segment(a, b) for a, b in zip(corners, corners[1:] + corners[:1])]
    elif kind == 'ring':
        walls = ring_walls(centre, float(rng.uniform(0.6, 1.2)))
    elif kind == 'inside':
        radius = float(rng.uniform(0.4, 1.0))
        if rng.random() < 0.5:
            circles = [(centre[0], centre[1], radius)]
        else:
            walls = [random_convex(rng, centre, radius + 0.2)]
            goal = centre.copy()
    else:
        gap = float(rng.uniform(0.6, 0.9)) * 2.0 * fam.body_radius_m
        walls = _wall_with_gap(4.0, height, float(rng.uniform(1.0, height - 1.0)), gap,
                               float(rng.choice((WALL_M, 0.5))))
        goal = np.array([rng.uniform(5.5, width - 0.6), rng.uniform(0.6, height - 0.6)])
    return _box_world(width, height, walls, circles, start=start, goal=goal,
                      name=kind), UNREACHABLE


# ----------------------------------------------------------------------------- stress

STRESS_KINDS = ('disc_1m', 'cup', 'deep_u', 'corridor_2.2r', 'slot_2.2r', 'spiral', 'forest',
                'closed_ring', 'closed_box', 'goal_in_disc', 'narrow_gap')


def stress_world(kind: str, fam: Family, rng: np.random.Generator | None = None,
                 jitter: bool = False) -> tuple[World, str]:
    """Return one of the issue's stress worlds; with jitter, the start moves a little."""
    width, height = 8.0, 6.0
    cy = height / 2.0
    start = np.array([1.2, cy])
    if jitter and rng is not None:
        start = start + rng.uniform([-0.3, -0.6], [0.3, 0.6])
    r = fam.effective_radius_m
    walls, circles = [], []
    verdict = REACHABLE
    goal = np.array([6.8, cy])
    if kind == 'disc_1m':
        circles, goal, verdict = [(5.0, cy, 0.5)], np.array([5.0, cy]), UNREACHABLE
    elif kind == 'cup':          # an open cup, its opening away from the robot, goal inside
        goal = np.array([5.0, cy])
        walls = [rotate(w, math.pi, goal) for w in _u_walls(goal, 1.0, 1.0, 0.0)]
    elif kind == 'deep_u':       # a deep U opening toward the robot, goal behind it
        walls = _u_walls((4.5, cy), 1.2, 2.5, 0.0)
    elif kind == 'corridor_2.2r':
        walls = _wall_with_gap(4.0, height, cy + 0.8, 2.2 * r, 1.5)
        goal = np.array([6.8, cy - 1.2])
    elif kind == 'slot_2.2r':
        walls = _wall_with_gap(4.0, height, cy + 0.8, 2.2 * r, WALL_M)
        goal = np.array([6.8, cy - 1.2])
    elif kind == 'spiral':
        goal = np.array([5.0, cy])
        walls = square_spiral(goal, 0.5, 3)
    elif kind == 'forest':
        for i in range(6):
            for j in range(5):
                x, y = 2.6 + 0.7 * i + 0.2 * (j % 2), 0.8 + 1.1 * j
                circles.append((x, y, 0.15))
        goal = np.array([7.2, cy + 0.3])
    elif kind == 'closed_ring':
        goal, verdict = np.array([5.0, cy]), UNREACHABLE
        walls = ring_walls(goal, 0.9)
    elif kind == 'closed_box':
        goal, verdict = np.array([5.0, cy]), UNREACHABLE
        corners = [goal + np.array(s) * 0.7 for s in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        walls = [thick_segment(a, b) for a, b in zip(corners, corners[1:] + corners[:1])]
    elif kind == 'goal_in_disc':
        circles, goal, verdict = [(5.0, cy, 1.0)], np.array([5.0, cy]), UNREACHABLE
    elif kind == 'narrow_gap':
        walls = _wall_with_gap(4.0, height, cy, 1.5 * fam.body_radius_m, WALL_M)
        verdict = UNREACHABLE
    else:
        raise ValueError(f'unknown stress world {kind!r}')
    return _box_world(width, height, walls, circles, start=start, goal=goal,
                      name=kind), verdict


def _gen_stress_indexed(index: int, rng: np.random.Generator, fam: Family) -> tuple[World, str]:
    kind = STRESS_KINDS[index % len(STRESS_KINDS)]
    return stress_world(kind, fam, rng, jitter=index >= len(STRESS_KINDS))


# ----------------------------------------------------------------------------- the table

_BARN_LASER = {'beams': 720, 'fov_deg': 270.0, 'max_range_m': 30.0}
_GRID_LASER = {'beams': 1080, 'fov_deg': 360.0, 'max_range_m': 10.0}
_PAPER_LASER = {'beams': 400, 'fov_deg': 360.0, 'max_range_m': 10.0}
_SICK_LASER = {'beams': 541, 'fov_deg': 270.0, 'max_range_m': 10.0}


def _family_table() -> dict[str, Family]:
    paper = dict(body_radius_m=0.1, safety_clearance_m=0.03, laser=_PAPER_LASER,
                 max_time_s=300.0, max_speed_mps=0.4, goal_tolerance_m=0.05)
    grid = dict(body_radius_m=0.2, safety_clearance_m=0.03, laser=_GRID_LASER,
                max_time_s=600.0, max_speed_mps=0.5, goal_tolerance_m=0.1)
    mid = dict(body_radius_m=0.2, safety_clearance_m=0.05, laser=_SICK_LASER,
               max_time_s=150.0, max_speed_mps=0.5, goal_tolerance_m=0.1)
    fams = [
        Family('barn', 'BARN-style cellular-automaton fields', gen_barn, 0.25, 0.03,
               _BARN_LASER, 100.0, 0.5, 1.0, full=121, quick=2),
        Family('rooms', 'grid maps: rooms with doors (1 m cells)', gen_rooms, full=10, quick=1,
               **grid),
        Family('maze', 'grid maps: mazes with 1- and 2-cell corridors', gen_maze, full=12,
               quick=1, **grid),
        Family('random_blocks', 'grid maps: random blocks, 10-30 % fill', gen_random_blocks,
               full=10, quick=1, **grid),
        Family('clutter', 'random convex polygons, 5-20 % cover', gen_clutter, full=30, quick=1,
               **mid),
        Family('forest', 'pillar forests', gen_forest, full=24, quick=1, **mid),
        Family('traps', 'U, cup facing the goal; spirals (0.5 m corridors) round it', gen_traps,
               full=24, quick=3, **paper),
        Family('corridor', 'the only way is a corridor or slot 2.2 r wide', gen_corridor,
               full=12, quick=1, margin_m=0.007, resolution_m=0.008, **paper),
        Family('unreachable', 'goals in closed boxes and rings, in obstacles, behind narrow gaps',
               gen_unreachable, full=24, quick=2, **paper),
        Family('stress', "issue 10's stress worlds, ideal laser", None, full=11,
               quick=6, margin_m=0.007, resolution_m=0.008, **paper),
        Family('stress_noisy', "issue 10's stress worlds, sigma 2 cm, 2 % dropouts", None,
               full=22, quick=2, margin_m=0.007, resolution_m=0.008,
               **{**paper, 'laser': {**_PAPER_LASER, **NOISY}}),
    ]
    return {f.name: f for f in fams}


FAMILIES: dict[str, Family] = _family_table()


def family_seed(suite_seed: int, family: str, index: int, attempt: int) -> list[int]:
    """Return the seed sequence of one draw (stable across runs and machines)."""
    number = list(FAMILIES).index(family) if family in FAMILIES else 999
    return [int(suite_seed), number, int(index), int(attempt)]


def generate_case(family: str, index: int, suite_seed: int = 0) -> BenchCase:
    """Draw, label and return world ``index`` of ``family`` (deterministic for the seed)."""
    fam = FAMILIES[family]
    for attempt in range(MAX_ATTEMPTS):
        rng = np.random.default_rng(family_seed(suite_seed, family, index, attempt))
        if fam.generate is None:
            world, wanted = _gen_stress_indexed(index, rng, fam)
        else:
            world, wanted = fam.generate(rng, fam)
        try:
            world.check_start(world.start, fam.effective_radius_m)
        except ValueError:
            continue
        truth = label_case(world, fam)
        if truth.verdict == wanted:
            kind = world.name
            world.name = f'{family}_{index:03d}_{kind}'
            return BenchCase(case_id=world.name, family=family, index=index, world=world,
                             expected='reached' if wanted == REACHABLE else 'unreachable',
                             truth=truth, noise_seed=int(rng.integers(2 ** 31)),
                             kind=kind,
                             meta={'attempts': attempt + 1})
        if fam.generate is None:
            raise RuntimeError(f'stress world {world.name}: labelled {truth.verdict}, '
                               f'designed {wanted}')
    raise RuntimeError(f'{family} world {index}: no {fam.name} world in {MAX_ATTEMPTS} draws')


def label_case(world: World, fam: Family) -> GroundTruth:
    """Return the ground truth of a world for a family's robot."""
    return ground_truth(world, world.start.xy, world.goal, body_radius_m=fam.body_radius_m,
                        effective_radius_m=fam.effective_radius_m,
                        goal_tolerance_m=fam.goal_tolerance_m, margin_m=fam.margin_m,
                        resolution_m=fam.label_resolution_m)


def suite_plan(quick: bool, families: list[str] | None = None) -> list[tuple[str, int]]:
    """Return the (family, index) pairs of the full or the quick suite."""
    names = list(FAMILIES) if families is None else families
    return [(name, i) for name in names
            for i in range(FAMILIES[name].quick if quick else FAMILIES[name].full)]
