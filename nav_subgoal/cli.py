"""The ``nav-subgoal`` command line: a thin dispatcher to subcommands in their own modules.

Each subcommand module exposes ``add_arguments(parser)`` and ``run(args) -> int``. Bad input
exits non-zero with a one-line message, never a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import sys

SUBCOMMANDS = {
    'sim': ('nav_subgoal.sim_cli', 'run the navigator in a simulated world, closed loop'),
    'demo': ('nav_subgoal.demo', 'start planner_node and fake_laser_node over DDS and drive '
                                 'the default world to its goal'),
    'replay': ('nav_subgoal.bag.replay_cli', 'run the planner offline over a recorded bag'),
    'bench': ('nav_subgoal.bench.cli', 'run every planner on a seeded suite of worlds and '
                                       'report success, path and time ratios, CPU'),
}


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every available subcommand."""
    parser = argparse.ArgumentParser(
        prog='nav-subgoal', description='The sensor-based subgoal planner of Zuo & Chen: '
        'simulate, demo over ROS 2, replay bags, benchmark.')
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    for name, (module_name, help_text) in SUBCOMMANDS.items():
        module = importlib.import_module(module_name)
        p = sub.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``nav-subgoal``."""
    args = build_parser().parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except KeyboardInterrupt:
        return 130
    except (OSError, ValueError) as error:
        print(f'nav-subgoal {args.command}: error: {error}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
