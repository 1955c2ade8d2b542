"""Memory mode's chain search bounded per scan: time to goal and CPU per cycle per budget.

Run: ``.venv/bin/python benchmarks/bench_search_budget.py [--family maze] [--cases 0 1 2]
[--steps 0 400]``. For each bench case (``nav-subgoal bench``'s seeded worlds, seed 0) and each
``memory_search_steps``, prints the outcome, the time to goal, the path ratio and the planner's
CPU per cycle (median, p99, max). Prints figures only.
"""
from __future__ import annotations

import argparse
from pathlib import Path
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from nav_subgoal.bench.suite import case_laser, case_params, variant_params  # noqa: E402
from nav_subgoal.bench.worlds import FAMILIES, generate_case  # noqa: E402
from nav_subgoal.sim.runner import run_closed_loop  # noqa: E402


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--family', default='maze', choices=sorted(FAMILIES))
    parser.add_argument('--cases', type=int, nargs='+', default=[0, 1, 2, 3, 4])
    parser.add_argument('--steps', type=int, nargs='+', default=[0, 400])
    args = parser.parse_args(argv)
    fam = FAMILIES[args.family]
    print('family case steps outcome time_s path_ratio cpu_ms_median cpu_ms_p99 cpu_ms_max')
    for index in args.cases:
        case = generate_case(args.family, index)
        laser = case_laser(case, fam)
        base = variant_params(case_params(case, fam), 'nav_subgoal-memory', laser)
        for steps in args.steps:
            result = run_closed_loop(case.world, base.with_changes(memory_search_steps=steps),
                                     laser, max_time_s=fam.max_time_s, seed=case.noise_seed,
                                     control_period_s=fam.control_period_s,
                                     planner_timer=time.thread_time)
            ms = np.asarray(result.planner_ms)
            ratio = result.path_length_m / case.optimum_m if case.optimum_m else float('nan')
            print(f'{args.family} {index} {steps} {result.outcome} {result.time_s:.1f} '
                  f'{ratio:.3f} {np.median(ms):.1f} {np.percentile(ms, 99):.1f} '
                  f'{ms.max():.0f}', flush=True)


if __name__ == '__main__':
    main()
