"""Print what memory mode keeps and costs in one bench world under range noise.

Run: ``.venv/bin/python benchmarks/memory_under_noise.py --family corridor --case 0
[--sigma-m 0.03] [--max-time-s 60] [--strategy closer] [--untold]``.

The world runs as ``nav-subgoal bench`` runs it, with ``memory: true`` and the laser's range
noise set to ``--sigma-m`` (told to the planner as ``range_noise_sigma_m`` unless
``--untold``), for ``--max-time-s`` simulated seconds. Printed: the outcome, the path driven,
the remembered points and the subgoal graph's nodes at the end, the CPU per simulated second
of the whole closed loop (process time, so the simulator's share is in it) and the worst
cycle of ``Navigator.step``.
"""
from __future__ import annotations

import argparse
import dataclasses
import time

from nav_subgoal.bench.suite import case_laser, case_params, mounted_params, variant_params
from nav_subgoal.bench.worlds import FAMILIES, generate_case
from nav_subgoal.planner.navigator import Navigator
from nav_subgoal.sim.runner import run_closed_loop


class _TimedNavigator(Navigator):
    """The Navigator, keeping its worst cycle's CPU."""

    worst_s = 0.0

    def step(self, scan, pose, dt_s):
        t0 = time.process_time()
        out = super().step(scan, pose, dt_s)
        self.worst_s = max(self.worst_s, time.process_time() - t0)
        return out


def main(argv: list[str] | None = None) -> int:
    """Run the world once and print its row."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--family', default='corridor', choices=list(FAMILIES))
    parser.add_argument('--case', type=int, default=0)
    parser.add_argument('--sigma-m', type=float, default=0.03)
    parser.add_argument('--max-time-s', type=float, default=60.0)
    parser.add_argument('--strategy', default='closer', choices=('left', 'right', 'closer'))
    parser.add_argument('--untold', action='store_true',
                        help="leave range_noise_sigma_m at 0 (the paper's eq. 2)")
    args = parser.parse_args(argv)
    fam = FAMILIES[args.family]
    case = generate_case(args.family, args.case)
    laser = dataclasses.replace(case_laser(case, fam), noise_sigma_m=args.sigma_m)
    params = variant_params(case_params(case, fam), f'nav_subgoal-{args.strategy}', laser,
                            tell_noise=not args.untold).with_changes(memory=True)
    nav = _TimedNavigator(mounted_params(params, laser))
    t0 = time.process_time()
    result = run_closed_loop(case.world, params, laser, max_time_s=args.max_time_s,
                             seed=case.noise_seed, control_period_s=fam.control_period_s,
                             planner=nav)
    cpu_s = time.process_time() - t0
    print(f'{case.case_id} sigma {args.sigma_m} m (told: {not args.untold}) {args.strategy}: '
          f'{result.outcome} at {result.time_s:.1f} s, path {result.path_length_m:.1f} m, '
          f'{nav.remembered_points} remembered points, {nav.subgoal_nodes} graph nodes, '
          f'CPU {cpu_s / result.time_s:.3f} s per simulated s, worst cycle '
          f'{nav.worst_s * 1000:.0f} ms')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
