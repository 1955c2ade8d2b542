"""The bench's figures case by case: outcome, path and time ratios of each planner per world.

Run: ``.venv/bin/python benchmarks/bench_cases.py --family rooms [--cases 0 1 2]
[--planners nav_subgoal-memory grid_replanner] [--jobs 2]``. The worlds are
``nav-subgoal bench``'s seeded ones (seed 0), run as the bench runs them (``run_case``), so
each line is one run of the bench's table: where a family's median moves, this tells which
worlds move it. Prints figures only.
"""
from __future__ import annotations

import argparse
from contextlib import nullcontext
from multiprocessing import Pool
from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from nav_subgoal.bench.suite import planner_names, run_case  # noqa: E402
from nav_subgoal.bench.worlds import FAMILIES, generate_case  # noqa: E402


def run_one(item: tuple[str, int, str]) -> str:
    """Run one planner on one world of a family; return its line."""
    family, index, planner = item
    record, _ = run_case(generate_case(family, index), FAMILIES[family], planner)
    return (f'{family} {index} {planner} {record.outcome} {record.time_s:.1f} '
            f'{record.path_ratio:.3f} {record.time_ratio:.3f} {record.contacts}')


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--family', default='rooms', choices=sorted(FAMILIES))
    parser.add_argument('--cases', type=int, nargs='+', default=list(range(10)))
    parser.add_argument('--planners', nargs='+', default=['nav_subgoal-memory', 'grid_replanner'],
                        choices=planner_names())
    parser.add_argument('--jobs', type=int, default=1)
    args = parser.parse_args(argv)
    items = [(args.family, index, planner) for index in args.cases for planner in args.planners]
    print('family case planner outcome time_s path_ratio time_ratio contacts')
    with Pool(args.jobs) if args.jobs > 1 else nullcontext() as pool:
        for line in (pool.imap if pool else map)(run_one, items):
            print(line, flush=True)


if __name__ == '__main__':
    main()
