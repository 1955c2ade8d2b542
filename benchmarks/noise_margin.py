"""Print what range noise costs with and without ``range_noise_sigma_m`` (issue 11, item 1).

Run: ``.venv/bin/python benchmarks/noise_margin.py [--worlds pillar_forest clutter ...]
[--seeds 3] [--sigma 0.02] [--dropout 0.02] [--period 0.1]``.

For each shipped world and strategy it runs the closed loop four ways: a noiseless laser with
the paper's parameters (``range_noise_sigma_m`` 0, the reference time), a noiseless laser with
``range_noise_sigma_m`` = sigma, and a laser with Gaussian range noise sigma and dropouts, once
with the paper's parameters (as before issue 11) and once with ``range_noise_sigma_m`` = sigma.
Each noisy run is seeded. A row per noisy run gives the outcome, the time to goal and its ratio
to the two noiseless runs, and the cycles spent in contact recovery: all of them, and those
with the robot's true distance to every obstacle at least r (the disc of radius r was clear,
so only noise put a return inside r), and the scans the robot stood still for a return read
inside the contact radius by less than its noise (rule 22's second look).
"""
from __future__ import annotations

import argparse
from pathlib import Path
import statistics
import sys
import time

import numpy as np

from nav_subgoal.planner.navigator import CONTACT_LOOK_REASON, Navigator
from nav_subgoal.sim.runner import laser_for_world, params_for_world, run_closed_loop
from nav_subgoal.sim.world import load_world

WORLDS = Path(__file__).resolve().parents[1] / 'config' / 'worlds'
DEFAULT_WORLDS = ('pillar_forest', 'clutter', 'paper_fig8', 'default')
STRATEGIES = ('left', 'right', 'closer')
CONTACT = 'stopped_for_contact'


class _CountingLooks(Navigator):
    """The navigator, counting the scans held for a second look at a contact (rule 22)."""

    def __init__(self, params):
        super().__init__(params)
        self.looks = 0

    def step(self, scan, pose, dt_s):
        out = super().step(scan, pose, dt_s)
        self.looks += out.reason == CONTACT_LOOK_REASON
        return out


def contact_cycles(world, result, period_s: float) -> tuple[int, int]:
    """Return (cycles in contact recovery, those whose disc of radius r was clear)."""
    modes = result.modes                      # (time, mode) at each change
    starts = [round(t / period_s) for t, _m in modes] + [result.cycles]
    cycles = []
    for (_t, mode), a, b in zip(modes, starts, starts[1:]):
        if mode == CONTACT:
            cycles.extend(range(a, b))
    if not cycles:
        return 0, 0
    poses = result.trajectory[np.clip(cycles, 0, len(result.trajectory) - 1), :2]
    r = result.params.effective_radius_m
    clear = world.clearance(poses) >= r
    return len(cycles), int(np.count_nonzero(clear))


def main(argv: list[str] | None = None) -> int:
    """Run the worlds x strategies x seeds and print one row per noisy run and a summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--worlds', nargs='*', default=list(DEFAULT_WORLDS))
    parser.add_argument('--seeds', type=int, default=3, help='noise seeds per cell')
    parser.add_argument('--sigma', type=float, default=0.02, help='range noise sigma (m)')
    parser.add_argument('--dropout', type=float, default=0.02, help='dropout probability')
    parser.add_argument('--period', type=float, default=0.1, help='control period (s)')
    parser.add_argument('--max-time', type=float, default=900.0, help='time limit (s)')
    args = parser.parse_args(argv)
    t0 = time.process_time()
    print(f'noise sigma {args.sigma} m, dropouts {args.dropout}, period {args.period} s; '
          f'ratios are noisy time / noiseless time (paper params | same params)')
    print(f'{"world":14} {"strategy":8} {"seed":>4}  {"params":12} {"outcome":11} '
          f'{"time s":>7} {"x paper":>7} {"x same":>7} {"contact":>7} {"noise-only":>10} '
          f'{"looked":>6}')
    summary = {label: {'runs': 0, 'reached': 0, 'contact': 0, 'noise_only': 0, 'looks': 0,
                       'paper': [], 'same': []} for label in ('paper', 'sigma')}
    for name in args.worlds:
        world = load_world(WORLDS / f'{name}.yaml')
        for strategy in STRATEGIES:
            paper = params_for_world(world, strategy=strategy)
            sigma = paper.with_changes(range_noise_sigma_m=args.sigma)

            def run(params, noisy: bool, seed: int = 0):
                laser = laser_for_world(world, noise_sigma_m=args.sigma if noisy else 0.0,
                                        dropout_prob=args.dropout if noisy else 0.0)
                navigator = _CountingLooks(params.with_changes(    # as run_closed_loop mounts it
                    laser_x_m=laser.mount_x_m, laser_y_m=laser.mount_y_m,
                    laser_yaw_rad=laser.mount_yaw_rad))
                result = run_closed_loop(world, params, laser, max_time_s=args.max_time,
                                         control_period_s=args.period, seed=seed,
                                         planner=navigator)
                return result, navigator.looks
            clean = {'paper': run(paper, False)[0], 'sigma': run(sigma, False)[0]}
            for label, params in (('paper', paper), ('sigma', sigma)):
                for seed in range(1, args.seeds + 1):
                    result, looks = run(params, True, seed)
                    contact, noise_only = contact_cycles(world, result, args.period)
                    s = summary[label]
                    s['runs'] += 1
                    s['contact'] += contact
                    s['noise_only'] += noise_only
                    s['looks'] += looks
                    ratio_paper = result.time_s / clean['paper'].time_s
                    ratio_same = result.time_s / clean[label].time_s
                    ok = result.outcome == 'reached'
                    if ok:
                        s['reached'] += 1
                        if clean['paper'].outcome == 'reached':
                            s['paper'].append(ratio_paper)
                        if clean[label].outcome == 'reached':
                            s['same'].append(ratio_same)
                    shown = 'sigma=' + f'{args.sigma:g}' if label == 'sigma' else 'sigma=0'
                    print(f'{name:14} {strategy:8} {seed:4d}  {shown:12} {result.outcome:11} '
                          f'{result.time_s:7.1f} {ratio_paper:7.2f} {ratio_same:7.2f} '
                          f'{contact:7d} {noise_only:10d} {looks:6d}'
                          + ('' if ok else f'  ({result.reason})'), flush=True)
            print(f'{"":14} {strategy:8} {"":4}  noiseless: sigma=0 {clean["paper"].outcome} '
                  f'{clean["paper"].time_s:.1f} s, sigma={args.sigma:g} '
                  f'{clean["sigma"].outcome} {clean["sigma"].time_s:.1f} s')
    print()
    for label, s in summary.items():
        shown = 'range_noise_sigma_m=0' if label == 'paper' else \
            f'range_noise_sigma_m={args.sigma:g}'

        def spread(values):
            if not values:
                return 'n/a'
            within = sum(v <= 1.3 for v in values)
            return (f'median {statistics.median(values):.2f}, max {max(values):.2f}, '
                    f'<= 1.3x in {within}/{len(values)}')
        print(f'{shown}: reached {s["reached"]}/{s["runs"]}; contact-recovery cycles '
              f'{s["contact"]}, with the r disc clear (noise only) {s["noise_only"]}; '
              f'scans held for a second look {s["looks"]}; '
              f'time vs noiseless paper: {spread(s["paper"])}; '
              f'vs noiseless same params: {spread(s["same"])}')
    print(f'cpu {time.process_time() - t0:.1f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
