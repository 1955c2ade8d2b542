"""Simulator benchmark: CPU per simulated minute of the paper world, ray-casting cost per scan.

Run: ``.venv/bin/python benchmarks/bench_sim.py [--quick]``. Prints figures only (the
issue's target: a simulated minute of the paper world in <= 1 s of CPU).
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from nav_subgoal.sim.laser import cast_grid, cast_rays  # noqa: E402
from nav_subgoal.sim.runner import (  # noqa: E402
    laser_for_world,
    params_for_world,
    run_closed_loop,
)
from nav_subgoal.sim.world import load_world, OccupancyGrid, World  # noqa: E402
from nav_subgoal.planner.types import Pose2D  # noqa: E402


def _per_call_ms(fn, repeats: int) -> float:
    """Return the median CPU milliseconds of one call of fn over a few batches."""
    fn()
    batches = []
    for _ in range(5):
        t0 = time.process_time()
        for _ in range(repeats):
            fn()
        batches.append((time.process_time() - t0) / repeats)
    return 1e3 * float(np.median(batches))


def bench_closed_loop(quick: bool) -> None:
    """Print CPU seconds per simulated minute of paper_fig8, per strategy and max range."""
    world = load_world(ROOT / 'config' / 'worlds' / 'paper_fig8.yaml')
    print('closed loop, paper_fig8 (400 beams, 360 deg, 10 Hz scans):')
    ranges = (10.0,) if quick else (10.0, 1.0)
    worst = 0.0
    for max_range in ranges:
        for strategy in ('left', 'right', 'closer'):
            params = params_for_world(world, strategy=strategy)
            laser = laser_for_world(world, max_range_m=max_range)
            result = run_closed_loop(world, params, laser, max_time_s=300.0)
            per_min = result.cpu_s / max(result.time_s, 1e-9) * 60.0
            worst = max(worst, per_min)
            print(f'  max range {max_range:4.1f} m, {strategy:6s}: {result.outcome:11s} '
                  f'{result.time_s:6.1f} s simulated in {result.cpu_s:5.2f} s CPU -> '
                  f'{per_min:5.2f} s CPU per simulated minute (planner median '
                  f'{result.planner_ms_median:.2f} ms, p99 {result.planner_ms_p99:.2f} ms)')
    print(f'  worst: {worst:.2f} s CPU per simulated minute (target <= 1 s)')


def _polygon_world(edges: int, seed: int = 0) -> World:
    """Return a world of edges/4 random quadrilaterals (exactly ``edges`` edges)."""
    rng = np.random.default_rng(seed)
    polys = []
    for _ in range(edges // 4):
        c = rng.uniform(-9, 9, 2)
        a = np.sort(rng.uniform(0, 2 * math.pi, 4))
        r = rng.uniform(0.2, 0.8, 4)
        polys.append(c + np.stack([r * np.cos(a), r * np.sin(a)], axis=1))
    return World(bounds=(-10, -10, 10, 10), polygons=polys, walls=False)


def _grid_1000(seed: int = 0) -> OccupancyGrid:
    """Return a 1000 x 1000 grid (2 cm cells, 20 m x 20 m) of random boxes and walls."""
    rng = np.random.default_rng(seed)
    occ = np.zeros((1000, 1000), dtype=bool)
    occ[:5, :] = occ[-5:, :] = occ[:, :5] = occ[:, -5:] = True
    for _ in range(120):
        x, y = rng.integers(0, 960, 2)
        w, h = rng.integers(5, 40, 2)
        occ[y:y + h, x:x + w] = True
    occ[480:520, 480:520] = False
    return OccupancyGrid(occ, 0.02, Pose2D(-10.0, -10.0, 0.0))


def bench_ray_casting(quick: bool) -> None:
    """Print the cost of one scan against 100 polygon edges and against a 1000 x 1000 grid."""
    poly = _polygon_world(100)
    grid = _grid_1000()
    t0 = time.process_time()
    grid.edt_cells  # computed once per map, at the first scan
    edt_s = time.process_time() - t0
    grid_world = World(bounds=(-10, -10, 10, 10), grid=grid)
    origin = np.array([0.0, 0.0])
    repeats = 5 if quick else 20
    print('ray casting per scan (max range 10 m):')
    for beams in (400, 1080):
        angles = -math.pi + 2 * math.pi * np.arange(beams) / beams
        dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        ms_poly = _per_call_ms(lambda: cast_rays(poly, origin, angles, 10.0), repeats)
        ms_grid = _per_call_ms(lambda: cast_grid(grid, origin, dirs, 10.0), repeats)
        hits = np.isfinite(cast_rays(grid_world, origin, angles, 10.0)).mean()
        print(f'  {beams:5d} beams: {ms_poly:6.2f} ms vs {poly.edge_count} polygon edges, '
              f'{ms_grid:6.2f} ms vs a {grid.shape[1]}x{grid.shape[0]} grid '
              f'({100 * hits:.0f}% of beams hit)')
    print(f'  (once per grid: its distance transform, {edt_s:.2f} s for 1000x1000)')


def main(argv: list[str] | None = None) -> int:
    """Run the benchmarks and print their figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='fewer runs and repeats')
    args = parser.parse_args(argv)
    bench_ray_casting(args.quick)
    bench_closed_loop(args.quick)
    return 0


if __name__ == '__main__':
    sys.exit(main())
