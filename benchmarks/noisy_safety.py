"""Print the safety of nav_subgoal under sensor noise over the bench's families (issue 11, item 7).

Run: ``.venv/bin/python benchmarks/noisy_safety.py [--worlds-per-family 6] [--seeds 3]
[--sigmas 0.01 0.02 0.03] [--dropout 0.02] [--spurious 0.05] [--untold] [--jobs N]
[--families ...]``.

Every world is one of the bench's seeded families (nav_subgoal.bench.worlds, labelled by the
optimum planner), run closed loop with the family's robot, laser, speed and time limit, but
with a noisy laser: Gaussian range noise sigma, dropouts (NaN) and spurious short returns (a
reading uniform between min_range and the true range, as dust or a mixed pixel gives). The
planner is told the noise (``range_noise_sigma_m`` = sigma) and, when there are spurious
returns, filters lone returns (``speckle_filter``), as a user of such a scanner would set it
(``--untold``: the defaults, range_noise_sigma_m 0 and no filter, the noise read off the scans
by rules 14 and 15); the strategy cycles through
left, right and closer with the seed. The defaults make 10 families x 6 worlds x 3 sigmas x 3
seeds = 540 runs. Printed: per family and per sigma, the runs, the contacts (the body touching
an obstacle: must be 0), the reached rate on reachable worlds, the correct-unreachable rate on
unreachable ones, and timeouts; then the totals.
"""
from __future__ import annotations

import argparse
from collections import defaultdict
from dataclasses import dataclass
import multiprocessing
import os
import sys
import time

from nav_subgoal.bench.suite import case_params, ProgressBar
from nav_subgoal.bench.worlds import BenchCase, FAMILIES, generate_case
from nav_subgoal.sim.laser_settings import LaserSettings
from nav_subgoal.sim.runner import run_closed_loop

STRATEGIES = ('left', 'right', 'closer')
# The families whose own laser is noiseless (stress_noisy is stress with a noisy laser: the
# noise here replaces it).
DEFAULT_FAMILIES = tuple(name for name in FAMILIES if name != 'stress_noisy')


@dataclass(frozen=True)
class NoisyRun:
    """One seeded run: a world, the noise and the strategy."""

    family: str
    index: int
    sigma_m: float
    seed: int
    dropout: float
    spurious: float
    told: bool = True
    max_time_s: float = 0.0      # the run's time limit; 0: the family's


@dataclass
class Outcome:
    """What one run gives the tally (small: it crosses processes)."""

    run: NoisyRun
    case_id: str
    expected: str
    outcome: str
    reason: str
    contacts: int
    time_s: float
    min_clearance_m: float


_CASES: dict[tuple[str, int], BenchCase] = {}


def _case(family: str, index: int, suite_seed: int) -> BenchCase:
    key = (family, index)
    if key not in _CASES:
        _CASES[key] = generate_case(family, index, suite_seed)
    return _CASES[key]


def run_noisy(run: NoisyRun, suite_seed: int = 0) -> Outcome:
    """Run nav_subgoal once on a bench world with a noisy laser; return the outcome."""
    case = _case(run.family, run.index, suite_seed)
    fam = FAMILIES[run.family]
    strategy = STRATEGIES[run.seed % len(STRATEGIES)]
    params = case_params(case, fam).with_changes(strategy=strategy)
    if run.told:
        params = params.with_changes(range_noise_sigma_m=run.sigma_m,
                                     speckle_filter=run.spurious > 0.0)
    laser = LaserSettings(**{**fam.laser, **case.world.laser, 'noise_sigma_m': run.sigma_m,
                             'dropout_prob': run.dropout, 'spurious_prob': run.spurious})
    seed = (case.noise_seed + 7919 * run.seed + int(run.sigma_m * 1e4)) % 2 ** 31
    result = run_closed_loop(case.world, params, laser, seed=seed,
                             max_time_s=run.max_time_s or fam.max_time_s,
                             control_period_s=fam.control_period_s)
    return Outcome(run, case.case_id, case.expected, result.outcome, result.reason,
                   result.contacts, result.time_s, result.min_clearance_m)


def _worker(item):
    run, suite_seed = item
    try:
        return run_noisy(run, suite_seed)
    except RuntimeError as error:          # a family could not draw this world
        return str(error)


def plan(families, worlds_per_family: int, sigmas, seeds: int, dropout: float,
         spurious: float, told: bool = True) -> list[NoisyRun]:
    """Return the runs: worlds x sigmas x seeds (worlds 0.. of each family, at most its full)."""
    runs = []
    for name in families:
        for index in range(min(worlds_per_family, FAMILIES[name].full)):
            for sigma in sigmas:
                for seed in range(seeds):
                    runs.append(NoisyRun(name, index, float(sigma), seed, dropout, spurious,
                                         told))
    return runs


def tally(outcomes: list[Outcome]) -> dict:
    """Return counts per family, per sigma and in total."""
    groups: dict = defaultdict(lambda: defaultdict(int))
    for o in outcomes:
        for key in (('family', o.run.family), ('sigma', o.run.sigma_m), ('total', '')):
            g = groups[key]
            g['runs'] += 1
            g['contacts'] += o.contacts
            g['runs_with_contact'] += o.contacts > 0 or o.outcome == 'collision'
            g['timeouts'] += o.outcome == 'timeout'
            if o.expected == 'reached':
                g['reachable'] += 1
                g['reached'] += o.outcome == 'reached'
                g['false_unreachable'] += o.outcome == 'unreachable'
            else:
                g['unreachable'] += 1
                g['correct_unreachable'] += o.outcome == 'unreachable'
    return groups


def _row(label: str, g) -> str:
    def rate(a, b):
        return f'{g[a]:4d}/{g[b]:<4d} {100.0 * g[a] / g[b]:5.1f} %' if g[b] else f'{"-":>17}'
    return (f'{label:16} {g["runs"]:5d} {g["contacts"]:8d}  {rate("reached", "reachable")}  '
            f'{rate("correct_unreachable", "unreachable")}  {g["false_unreachable"]:5d} '
            f'{g["timeouts"]:8d}')


def main(argv: list[str] | None = None) -> int:
    """Run the plan and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--families', nargs='*', default=list(DEFAULT_FAMILIES),
                        choices=list(FAMILIES))
    parser.add_argument('--worlds-per-family', type=int, default=6)
    parser.add_argument('--seeds', type=int, default=3)
    parser.add_argument('--sigmas', type=float, nargs='*', default=[0.01, 0.02, 0.03])
    parser.add_argument('--dropout', type=float, default=0.02)
    parser.add_argument('--spurious', type=float, default=0.05)
    parser.add_argument('--suite-seed', type=int, default=0)
    parser.add_argument('--jobs', type=int, default=0, help='worker processes (0: every core)')
    parser.add_argument('--untold', action='store_true',
                        help='leave range_noise_sigma_m 0 and speckle_filter off (the defaults)')
    parser.add_argument('--list', action='store_true', help='print every run, not only tallies')
    args = parser.parse_args(argv)
    runs = plan(args.families, args.worlds_per_family, args.sigmas, args.seeds, args.dropout,
                args.spurious, told=not args.untold)
    jobs = args.jobs if args.jobs > 0 else (os.cpu_count() or 1)
    t0 = time.monotonic()
    print(f'{len(runs)} runs: {len(args.families)} families x up to {args.worlds_per_family} '
          f'worlds x sigmas {args.sigmas} m x {args.seeds} seeds; dropouts {args.dropout}, '
          f'spurious short returns {args.spurious}; range_noise_sigma_m = '
          f'{"0 (untold)" if args.untold else "sigma"}; {jobs} jobs',
          flush=True)
    bar = ProgressBar(len(runs), 'runs')
    outcomes, skipped = [], []
    items = [(run, args.suite_seed) for run in runs]
    # The runs of one world together: each worker draws a world once.
    if jobs <= 1:
        results = map(_worker, items)
    else:
        method = 'fork' if 'fork' in multiprocessing.get_all_start_methods() else None
        pool = multiprocessing.get_context(method).Pool(jobs)
        chunk = max(1, len(args.sigmas) * args.seeds)
        results = pool.imap_unordered(_worker, items, chunksize=chunk)
    for value in results:
        bar.update()
        if isinstance(value, str):
            skipped.append(value)
            continue
        outcomes.append(value)
        if args.list or value.contacts or value.outcome == 'collision':
            r = value.run
            print(f'{value.case_id:34} sigma {r.sigma_m:.2f} seed {r.seed} '
                  f'{STRATEGIES[r.seed % 3]:6} {value.outcome:11} {value.time_s:6.1f} s '
                  f'contacts {value.contacts} clearance {value.min_clearance_m:.3f} m '
                  f'({value.reason})', flush=True)
    if jobs > 1:
        pool.close()
        pool.join()
    groups = tally(outcomes)
    print()
    print(f'{"":16} {"runs":>5} {"contacts":>8}  {"reached (reachable)":>17}  '
          f'{"unreachable found":>17}  {"false":>5} {"timeouts":>8}')
    for key in sorted(k for k in groups if k[0] == 'family'):
        print(_row(key[1], groups[key]))
    for key in sorted(k for k in groups if k[0] == 'sigma'):
        print(_row(f'sigma {key[1]:.2f} m', groups[key]))
    total = groups[('total', '')]
    print(_row('total', total))
    print(f'\ncontacts: {total["contacts"]} in {total["runs_with_contact"]} of {total["runs"]} '
          f'runs; reached {total["reached"]} of {total["reachable"]} reachable; '
          f'{len(skipped)} worlds not drawn; wall {time.monotonic() - t0:.0f} s')
    for text in skipped:
        print('  not drawn:', text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
