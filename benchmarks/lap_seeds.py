"""Print how one bench world ends over many noise seeds, per memoryless strategy (rule 4 (c)).

Run: ``.venv/bin/python benchmarks/lap_seeds.py [--family stress_noisy] [--case 5]
[--seeds 100 110] [--jobs 2]``.

The bench runs each world with one noise seed; a rule that holds by luck on that seed shows
only over others. For each seed in [first, last) and each of left, right and closer this runs
the bench's closed loop (its parameters, laser and time limit) with that seed, and prints the
outcome, the time and the reason, then per strategy the runs reached, the timeouts and the
goals called unreachable although the bench's ground truth reaches them (wrong verdicts).
The default is the noisy spiral, where the lap test gave wrong verdicts before rule 4 (c).
"""
from __future__ import annotations

import argparse
from multiprocessing import Pool
import sys

from nav_subgoal.bench.suite import case_laser, case_params, mounted_params, variant_params
from nav_subgoal.bench.worlds import FAMILIES, generate_case
from nav_subgoal.sim.runner import run_closed_loop

STRATEGIES = ('left', 'right', 'closer')


def run_seed(job: tuple[str, int, str, int]) -> tuple[str, int, str, float, str]:
    """Run one (family, case, strategy, seed) and return the strategy, seed and outcome."""
    family, index, strategy, seed = job
    case, fam = generate_case(family, index), FAMILIES[family]
    laser = case_laser(case, fam)
    params = mounted_params(variant_params(case_params(case, fam), f'nav_subgoal-{strategy}',
                                           laser), laser)
    result = run_closed_loop(case.world, params, laser, max_time_s=fam.max_time_s, seed=seed,
                             control_period_s=fam.control_period_s)
    return strategy, seed, result.outcome, result.time_s, result.reason


def main(argv: list[str] | None = None) -> int:
    """Run the seeds and print a row per run and a summary per strategy."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--family', default='stress_noisy', choices=sorted(FAMILIES))
    parser.add_argument('--case', type=int, default=5, help='case index in the family')
    parser.add_argument('--seeds', type=int, nargs=2, default=(100, 110),
                        metavar=('FIRST', 'LAST'), help='noise seeds FIRST .. LAST - 1')
    parser.add_argument('--jobs', type=int, default=2, help='worker processes')
    args = parser.parse_args(argv)
    case = generate_case(args.family, args.case)
    reachable = case.expected == 'reached'
    jobs = [(args.family, args.case, strategy, seed)
            for seed in range(*args.seeds) for strategy in STRATEGIES]
    print(f'{case.case_id}: the goal is {"reachable" if reachable else "unreachable"} '
          f'(optimum {case.optimum_m:.2f} m)')
    tally = {s: {'reached': 0, 'timeout': 0, 'wrong': 0, 'runs': 0} for s in STRATEGIES}
    with Pool(max(args.jobs, 1)) as pool:
        for strategy, seed, outcome, time_s, reason in pool.imap(run_seed, jobs):
            t = tally[strategy]
            t['runs'] += 1
            t['reached'] += outcome == 'reached'
            t['timeout'] += outcome == 'timeout'
            t['wrong'] += outcome == 'unreachable' and reachable
            print(f'{strategy:7} seed {seed:4d}  {outcome:11} {time_s:6.1f} s  {reason[:90]}',
                  flush=True)
    for strategy, t in tally.items():
        print(f'{strategy}: {t["reached"]} of {t["runs"]} reached, {t["timeout"]} timeouts, '
              f'{t["wrong"]} wrong verdicts')
    return 0


if __name__ == '__main__':
    sys.exit(main())
