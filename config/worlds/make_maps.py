"""Regenerate the shipped map_server maps and the random worlds (deterministic).

Run from the repository root: ``.venv/bin/python config/worlds/make_maps.py``. It writes
maze.pgm/.yaml, rooms.pgm/.yaml, clutter.yaml, clutter_map.png/.yaml and pillar_forest.yaml
next to itself. The maps are drawn as rectangles in a World and rasterised at the pixel
centres, in the conventions of map_saver: 0 = occupied, 254 = free, 205 = unknown.
"""
from __future__ import annotations

from pathlib import Path
import random

import numpy as np
from PIL import Image
import yaml

from nav_subgoal.sim.world import World

HERE = Path(__file__).resolve().parent
FREE, UNKNOWN, OCCUPIED = 254, 205, 0


def rasterise(world: World, resolution_m: float, origin_xy, size_m, unknown_outside=None):
    """Return a map_saver image (rows top to bottom) of the world's obstacles."""
    w = int(round(size_m[0] / resolution_m))
    h = int(round(size_m[1] / resolution_m))
    xs = origin_xy[0] + (np.arange(w) + 0.5) * resolution_m
    ys = origin_xy[1] + (np.arange(h) + 0.5) * resolution_m
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
    occ = (world.clearance(pts) < 0.0).reshape(h, w)
    img = np.full((h, w), FREE, dtype=np.uint8)
    if unknown_outside is not None:
        x0, y0, x1, y1 = unknown_outside
        outside = (gx < x0) | (gx > x1) | (gy < y0) | (gy > y1)
        img[outside] = UNKNOWN
    img[occ] = OCCUPIED
    return np.flipud(img)


def write_map(name: str, img: np.ndarray, resolution_m: float, origin_xyz, start, goal,
              comment: str, suffix: str = '.pgm') -> None:
    """Write NAME.pgm/png and NAME.yaml (map_server keys plus start and goal)."""
    Image.fromarray(img).save(HERE / f'{name}{suffix}')
    meta = {'image': f'{name}{suffix}', 'mode': 'trinary', 'resolution': resolution_m,
            'origin': list(origin_xyz), 'negate': 0, 'occupied_thresh': 0.65,
            'free_thresh': 0.196, 'start': list(start), 'goal': list(goal)}
    text = ''.join(f'# {line}\n' for line in comment.splitlines())
    (HERE / f'{name}.yaml').write_text(text + yaml.safe_dump(meta, sort_keys=False))


def write_room(name: str, start, goal, obstacles: list, comment: str) -> None:
    """Write NAME.yaml: our world format, a walled 10 m x 8 m room with the obstacles."""
    data = {'name': name, 'bounds': [0.0, 0.0, 10.0, 8.0], 'walls': True,
            'start': list(start), 'goal': list(goal), 'obstacles': obstacles}
    head = ''.join(f'# {line}\n' for line in comment.splitlines())
    head += '# Regenerate with config/worlds/make_maps.py.\n'
    (HERE / f'{name}.yaml').write_text(head + yaml.safe_dump(data, sort_keys=False,
                                                             default_flow_style=None))


def walls_of_maze(n: int, cell_m: float, thick_m: float, seed: int):
    """Return wall rectangles of an n x n maze carved by a seeded depth-first search."""
    rng = random.Random(seed)
    open_e = set()  # (cell, neighbour) pairs with no wall between
    seen = {(0, 0)}
    stack = [(0, 0)]
    while stack:
        cx, cy = stack[-1]
        nbrs = [(cx + dx, cy + dy) for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= cx + dx < n and 0 <= cy + dy < n and (cx + dx, cy + dy) not in seen]
        if not nbrs:
            stack.pop()
            continue
        nxt = rng.choice(nbrs)
        open_e.add(frozenset(((cx, cy), nxt)))
        seen.add(nxt)
        stack.append(nxt)
    t = thick_m / 2
    rects = []
    for i in range(n):
        for j in range(n):
            if i + 1 < n and frozenset(((i, j), (i + 1, j))) not in open_e:
                x = (i + 1) * cell_m
                rects.append([x - t, j * cell_m - t, x + t, (j + 1) * cell_m + t])
            if j + 1 < n and frozenset(((i, j), (i, j + 1))) not in open_e:
                y = (j + 1) * cell_m
                rects.append([i * cell_m - t, y - t, (i + 1) * cell_m + t, y + t])
    size = n * cell_m
    rects += [[-t, -t, size + t, t], [-t, size - t, size + t, size + t],
              [-t, -t, t, size + t], [size - t, -t, size + t, size + t]]
    return rects


def main() -> None:
    """Write every generated file."""
    def rect_world(rects, bounds):
        return World(bounds=bounds, polygons=[[[a, b], [c, b], [c, d], [a, d]]
                                              for a, b, c, d in rects])

    # A 5 x 5 maze of 1.2 m cells, walls 0.1 m; map origin at (-1, -2) so that the map frame
    # is not the grid's corner.
    rects = walls_of_maze(5, 1.2, 0.1, seed=7)
    shift = np.array([-1.0, -2.0])
    rects = [[a + shift[0], b + shift[1], c + shift[0], d + shift[1]] for a, b, c, d in rects]
    world = rect_world(rects, (-1.5, -2.5, 5.5, 4.5))
    img = rasterise(world, 0.05, (-1.3, -2.3), (6.6, 6.6))
    write_map('maze', img, 0.05, (-1.3, -2.3, 0.0), start=(-0.4, -1.4, 0.0),
              goal=(4.4, 3.4), comment='A 5 x 5 maze of 1.2 m cells (a map_server map, PGM).\n'
                                       'Regenerate with config/worlds/make_maps.py.')

    # Four rooms with doors 0.9 m wide, a table and a shelf; unknown (205) outside the walls.
    t = 0.05
    rects = [[0 - t, 0 - t, 8 + t, 0 + t], [0 - t, 6 - t, 8 + t, 6 + t],
             [0 - t, 0 - t, 0 + t, 6 + t], [8 - t, 0 - t, 8 + t, 6 + t],
             [4 - t, 0, 4 + t, 1.0], [4 - t, 1.9, 4 + t, 4.2], [4 - t, 5.1, 4 + t, 6],
             [0, 3 - t, 1.5, 3 + t], [2.4, 3 - t, 4, 3 + t],
             [4, 3 - t, 6.0, 3 + t], [6.9, 3 - t, 8, 3 + t],
             [1.6, 4.2, 2.6, 4.8], [5.0, 0.3, 5.3, 1.8], [6.2, 4.4, 7.6, 4.7]]
    world = rect_world(rects, (-1, -1, 9, 7))
    img = rasterise(world, 0.05, (-0.5, -0.5), (9.0, 7.0), unknown_outside=(-0.06, -0.06,
                                                                           8.06, 6.06))
    write_map('rooms', img, 0.05, (-0.5, -0.5, 0.0), start=(1.0, 1.0, 0.0), goal=(7.0, 5.2),
              comment='Four rooms with 0.9 m doors (a map_server map, PGM); unknown outside.\n'
                      'Regenerate with config/worlds/make_maps.py.')

    # Random clutter: circles and boxes in a walled 10 m x 8 m room, seeded.
    rng = np.random.default_rng(11)
    start, goal = np.array([0.8, 0.8]), np.array([9.2, 7.2])
    obstacles = []
    shapes = []
    while len(obstacles) < 22:
        c = rng.uniform([1.0, 0.8], [9.0, 7.2])
        size = rng.uniform(0.15, 0.45)
        if min(np.hypot(*(c - start)), np.hypot(*(c - goal))) < size + 0.8:
            continue
        if any(np.hypot(*(c - s)) < size + r + 0.5 for s, r in shapes):
            continue
        shapes.append((c, size))
        if rng.random() < 0.5:
            obstacles.append({'circle': {'center': [round(float(c[0]), 2),
                                                    round(float(c[1]), 2)],
                                         'radius': round(float(size), 2)}})
        else:
            yaw = round(float(rng.uniform(0, np.pi)), 2)
            obstacles.append({'rectangle': {'center': [round(float(c[0]), 2),
                                                       round(float(c[1]), 2)],
                                            'size': [round(float(1.4 * size), 2),
                                                     round(float(0.9 * size), 2)],
                                            'yaw': yaw}})
    write_room('clutter', [0.8, 0.8, 0.0], [9.2, 7.2], obstacles,
               'Random clutter (seeded): 22 circles and boxes in a walled 10 m x 8 m room.')
    from nav_subgoal.sim.world import load_world
    world = load_world(HERE / 'clutter.yaml')
    img = rasterise(world, 0.04, (-0.2, -0.2), (10.4, 8.4))
    write_map('clutter_map', img, 0.04, (-0.2, -0.2, 0.0), start=(0.8, 0.8, 0.0),
              goal=(9.2, 7.2), suffix='.png',
              comment='The random clutter world rasterised at 4 cm (a map_server map, PNG).\n'
                      'Regenerate with config/worlds/make_maps.py.')

    # A pillar forest: 123 thin pillars on a jittered triangular lattice (0.8 m), seeded; the
    # gaps are 0.2 to 0.7 m for a robot of r = 0.13 m.
    rng = np.random.default_rng(5)
    start, goal = np.array([0.6, 0.6]), np.array([9.4, 7.4])
    obstacles = []
    spacing, row, y = 0.8, 0, 0.5
    while y < 7.6:
        x = 0.5 + (spacing / 2 if row % 2 else 0.0)
        while x < 9.6:
            c = np.array([x, y]) + rng.uniform(-0.12, 0.12, 2)
            r = rng.uniform(0.06, 0.14)
            if min(np.hypot(*(c - start)), np.hypot(*(c - goal))) > r + 0.45 and \
                    0.3 + r < c[0] < 9.7 - r and 0.3 + r < c[1] < 7.7 - r:
                obstacles.append({'circle': {'center': [round(float(c[0]), 2),
                                                        round(float(c[1]), 2)],
                                             'radius': round(float(r), 2)}})
            x += spacing
        y += spacing * 0.866
        row += 1
    write_room('pillar_forest', [0.6, 0.6, 0.0], [9.4, 7.4], obstacles,
               'A pillar forest (seeded): thin pillars on a jittered 0.8 m triangular lattice\n'
               'in a walled 10 m x 8 m room.')


if __name__ == '__main__':
    main()
