"""Write a perfect maze larger than the bench's as a map_server map, to bench how planners scale.

Run: ``.venv/bin/python benchmarks/big_maze.py [--cells 20] [--width 1] [--seed 5]
[--resolution 0.05] [--name NAME] [--out out/big_maze]``, then the command it prints:
``nav-subgoal bench --worlds DIR --families worlds --pairs 2 --planners ...``.

The bench's own mazes are 10 x 10 cells of 1 m corridors (21 m square). This writes the same
recursive-backtracker maze (``bench.worlds.perfect_maze``) with ``--cells`` cells a side, as a
map_server YAML and an 8-bit PGM (walls 0, free 254, ``mode: trinary``), without start and goal:
``nav-subgoal bench --worlds`` draws ``--pairs`` reachable start/goal pairs in its free space
and labels each with the ground truth's optimum (the pairs depend on the map's file name,
``--name``, default maze_<cells>). Figures only; nothing here is asserted.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from PIL import Image

from nav_subgoal.bench.worlds import perfect_maze

FREE_PIXEL, WALL_PIXEL = 254, 0      # map_saver's trinary values


def write_maze(out_dir: Path, cells: int, width: int, seed: int, resolution_m: float,
               name: str | None = None) -> Path:
    """Write NAME.yaml and NAME.pgm (1 m maze cells) into out_dir; return the YAML path."""
    occupied = perfect_maze(np.random.default_rng(seed), cells, width)
    pixels_per_cell = int(round(1.0 / resolution_m))
    if pixels_per_cell < 1 or abs(pixels_per_cell * resolution_m - 1.0) > 1e-9:
        raise ValueError(f'--resolution must divide 1 m, got {resolution_m}')
    pixels = np.kron(occupied, np.ones((pixels_per_cell, pixels_per_cell), dtype=bool))
    out_dir.mkdir(parents=True, exist_ok=True)
    name = name or f'maze_{cells}'
    Image.fromarray(np.where(pixels, WALL_PIXEL, FREE_PIXEL).astype(np.uint8)).save(
        out_dir / f'{name}.pgm')
    yaml_path = out_dir / f'{name}.yaml'
    yaml_path.write_text(f'image: {name}.pgm\nresolution: {resolution_m}\n'
                         'origin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\n'
                         'free_thresh: 0.196\nmode: trinary\n')
    return yaml_path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--cells', type=int, default=20, help='maze cells a side (default 20)')
    parser.add_argument('--width', type=int, default=1, help='corridor width, cells (default 1)')
    parser.add_argument('--seed', type=int, default=5)
    parser.add_argument('--resolution', type=float, default=0.05, help='m per pixel')
    parser.add_argument('--name', default=None, help='file name, without .yaml (default '
                        'maze_<cells>; the bench draws its start/goal pairs from it)')
    parser.add_argument('--out', default='out/big_maze', help='directory to write into')
    args = parser.parse_args(argv)
    path = write_maze(Path(args.out), args.cells, args.width, args.seed, args.resolution,
                      args.name)
    side = (args.cells * (args.width + 1) + 1) * 1.0
    print(f'{path}: a {side:g} m square maze; bench it with\n'
          f'  .venv/bin/nav-subgoal bench --worlds {path.parent} --families worlds --pairs 2 '
          f'--planners nav_subgoal-memory grid_replanner --jobs 2')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
