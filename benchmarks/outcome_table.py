"""Print the outcome table of the shipped worlds: world x strategy x laser -> outcome.

Run: ``.venv/bin/python benchmarks/outcome_table.py [--period 0.1] [--seeds 1]``. Each cell is
a closed-loop run of ``nav_subgoal.sim.runner.run_closed_loop``; the last lines count the runs
whose outcome is the one the world expects (config/worlds/README.md).
"""
from __future__ import annotations

import argparse
from pathlib import Path
import sys
import time

from nav_subgoal.sim.runner import laser_for_world, params_for_world, run_closed_loop
from nav_subgoal.sim.world import load_world

WORLDS = Path(__file__).resolve().parents[1] / 'config' / 'worlds'
EXPECTED = {
    'default': 'reached', 'paper_fig8': 'reached', 'u_trap': 'reached', 'spiral': 'reached',
    'passage_wide': 'reached', 'passage_narrow': 'reached',
    'passage_narrow_closed': 'unreachable', 'enclosed_goal': 'unreachable',
    'goal_in_obstacle': 'unreachable', 'maze': 'reached', 'rooms': 'reached',
    'clutter': 'reached', 'clutter_map': 'reached', 'pillar_forest': 'reached',
}
LASERS = {
    'ideal': {},
    'noisy': {'noise_sigma_m': 0.01, 'dropout_prob': 0.01},
    'sick180': {'fov_deg': 180.0, 'beams': 361},
    'sick270': {'fov_deg': 270.0, 'beams': 541},
}


def main(argv: list[str] | None = None) -> int:
    """Run every world with every strategy and laser; print one row per run and a tally."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--period', type=float, default=0.1, help='control period (s)')
    parser.add_argument('--seeds', type=int, default=1, help='noise seeds per cell')
    parser.add_argument('--max-time', type=float, default=900.0, help='time limit (s)')
    parser.add_argument('--lasers', nargs='*', default=list(LASERS), choices=list(LASERS))
    args = parser.parse_args(argv)
    good = total = 0
    tally: dict[str, list[int]] = {}
    t0 = time.process_time()
    print(f'{"world":22} {"strategy":8} {"laser":8} {"outcome":12} {"path m":>7} '
          f'{"time s":>7} {"contacts":>8}  reason')
    for name, expected in EXPECTED.items():
        world = load_world(WORLDS / f'{name}.yaml')
        for laser_name in args.lasers:
            for strategy in ('left', 'right', 'closer'):
                for seed in range(1, args.seeds + 1):
                    result = run_closed_loop(
                        world, params_for_world(world, strategy=strategy),
                        laser_for_world(world, **LASERS[laser_name]), max_time_s=args.max_time,
                        control_period_s=args.period, seed=seed)
                    ok = result.outcome == expected and result.contacts == 0
                    good += ok
                    total += 1
                    cell = tally.setdefault(laser_name, [0, 0])
                    cell[0] += ok
                    cell[1] += 1
                    print(f'{name:22} {strategy:8} {laser_name:8} {result.outcome:12} '
                          f'{result.path_length_m:7.2f} {result.time_s:7.1f} '
                          f'{result.contacts:8d}  {"" if ok else "UNEXPECTED: "}'
                          f'{result.reason[:60]}', flush=True)
    for laser_name, (ok, n) in tally.items():
        print(f'{laser_name}: {ok}/{n} runs with the expected outcome and no contact')
    cpu_s = time.process_time() - t0
    print(f'all: {good}/{total} ({good / max(total, 1):.0%}), CPU {cpu_s:.0f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
