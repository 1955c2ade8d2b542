"""``nav-subgoal bench``: every planner on a seeded suite of worlds; a table per planner, family.

The markdown table goes to stdout (with ``--json -`` only the JSON does, and the table goes to
stderr); the progress bar and the wall time go to stderr. The exit code is 0 whatever the
results, 2 for bad input.
"""
from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import TYPE_CHECKING

from nav_subgoal.bag.replay_cli import add_parameter_arguments, overrides

if TYPE_CHECKING:                      # the suite is imported when a bench runs, not at startup
    from nav_subgoal.bench.suite import SuiteConfig


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the options of ``nav-subgoal bench``."""
    from nav_subgoal.bench.suite import planner_names
    from nav_subgoal.bench.userworlds import PAIRS_PER_MAP, USER_FAMILY
    from nav_subgoal.bench.worlds import FAMILIES

    parser.add_argument('--quick', action='store_true',
                        help='a few worlds of every family (CI-sized)')
    parser.add_argument('--seed', type=int, default=0, metavar='N',
                        help='suite seed: the same worlds for the same seed (default 0)')
    parser.add_argument('--jobs', type=int, default=0, metavar='N',
                        help='worker processes (default: every core)')
    parser.add_argument('--planners', nargs='+', default=None, metavar='P',
                        choices=planner_names(),
                        help=f'planners to run (default all: {", ".join(planner_names())})')
    parser.add_argument('--families', nargs='+', default=None, metavar='F',
                        choices=[*FAMILIES, USER_FAMILY.name],
                        help=f'families to run (default all: {", ".join(FAMILIES)}); '
                             f'"{USER_FAMILY.name}" alone: only the worlds of --worlds DIR')
    parser.add_argument('--worlds', default=None, metavar='DIR',
                        help='also run every world YAML in DIR (ours or map_server maps) as '
                             f'family "{USER_FAMILY.name}"; one without a goal key gets '
                             '--pairs start/goal pairs drawn in its free space')
    parser.add_argument('--max-time', type=float, default=USER_FAMILY.max_time_s, metavar='S',
                        help='time limit of each --worlds case, s (default '
                             f'{USER_FAMILY.max_time_s:g}; at least 4 x its optimum at full '
                             'speed)')
    parser.add_argument('--pairs', type=int, default=PAIRS_PER_MAP, metavar='N',
                        help='start/goal pairs drawn (with --seed) on each --worlds map that '
                             f'has no goal key (default {PAIRS_PER_MAP}; 0: skip such maps)')
    parser.add_argument('--json', default=None, metavar='FILE|-',
                        help='write {"results": [...]} to FILE, or only it to stdout with -')
    parser.add_argument('--png', default=None, metavar='FILE',
                        help='write one PNG of success rates and path ratios')
    parser.add_argument('--failures', default=None, metavar='DIR',
                        help='write a plot of every failed run into DIR')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    add_parameter_arguments(parser, "for the nav_subgoal variants; each family's robot and "
                                    "each variant's strategy and memory apply over them")
    parser.add_argument('--tell-noise', action='store_true',
                        help="set the nav_subgoal variants' range_noise_sigma_m to the laser's "
                             "noise sigma (default: 0, the paper's eq. 2)")


def suite_config(args: argparse.Namespace, extra_cases: list | None = None,
                 extra_families: dict | None = None) -> SuiteConfig:
    """Return the SuiteConfig that the parsed options ask for."""
    from nav_subgoal.bench.suite import SuiteConfig

    from nav_subgoal.bench.userworlds import USER_FAMILY

    # the drawn families asked for ("worlds" names the --worlds DIR cases, added in any case)
    families = None if args.families is None else \
        [name for name in args.families if name != USER_FAMILY.name]
    return SuiteConfig(quick=args.quick, seed=args.seed, jobs=args.jobs, planners=args.planners,
                       families=families,
                       failures_dir=Path(args.failures) if args.failures else None,
                       extra_cases=list(extra_cases or []),
                       extra_families=dict(extra_families or {}),
                       progress=not args.no_progress, tell_noise=args.tell_noise,
                       nav_changes=overrides(args))


def run(args: argparse.Namespace) -> int:
    """Run the bench and print its report."""
    from nav_subgoal.bench.report import families_table, markdown_table, plot_summary, rows, \
        write_json
    from nav_subgoal.bench.suite import run_suite
    from nav_subgoal.bench.userworlds import load_user_cases, USER_FAMILY

    if args.jobs < 0:
        raise ValueError(f'--jobs: must be >= 0, got {args.jobs}')
    if args.families and USER_FAMILY.name in args.families and not args.worlds:
        raise ValueError(f'--families {USER_FAMILY.name}: needs --worlds DIR')
    extra_cases, extra_families, skipped = [], {}, []
    if args.worlds:
        if args.pairs < 0:
            raise ValueError(f'--pairs: must be >= 0, got {args.pairs}')
        extra_cases, extra_families, skipped = load_user_cases(
            Path(args.worlds), pairs=args.pairs, seed=args.seed, max_time_s=args.max_time)
        for line in skipped:
            print(f'nav-subgoal bench: skipped {line}', file=sys.stderr)
    cfg = suite_config(args, extra_cases, extra_families)
    result = run_suite(cfg)
    for line in result.skipped:
        print(f'nav-subgoal bench: skipped {line}', file=sys.stderr)
    table = rows(result)
    text = (markdown_table(table) + '\n\n' + families_table(result) + '\n\n' +
            f'{len(result.records)} runs of {len(result.cases)} worlds in '
            f'{result.wall_s:.0f} s (worlds drawn and labelled in {result.generate_s:.0f} s), '
            f'seed {args.seed}{", quick" if args.quick else ""}'
            + ''.join(f', {k} {v}' for k, v in cfg.nav_changes.items()) + '\n')
    json_only = args.json == '-'
    if args.json:
        out = write_json(table, args.json)
        if json_only:
            sys.stdout.write(out)
    print(text, file=sys.stderr if json_only else sys.stdout, end='')
    if args.png:
        print(f'wrote {plot_summary(table, args.png)}', file=sys.stderr)
    if args.failures:
        failed = sum(not r.success for r in result.records)
        print(f'wrote {failed} failure plots into {args.failures}', file=sys.stderr)
    return 0
