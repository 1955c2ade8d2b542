"""``nav-subgoal sim WORLD``: run the navigator closed loop in a simulated world.

It sits on top (beside cli.py), above both the simulator and the bag tools: ``--bag`` records
the run with :func:`nav_subgoal.bag.recorder.record_sim_run`.

Progress goes to stderr, a one-line summary at the end; ``--json -`` writes only the JSON
summary to stdout. The exit code is 0 whatever the outcome, 2 for bad input.
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import sys

from nav_subgoal.bag.replay_cli import add_parameter_arguments, overrides
from nav_subgoal.planner.params import STRATEGIES
from nav_subgoal.planner.types import Pose2D


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the options of ``nav-subgoal sim``."""
    parser.add_argument('world', nargs='?', default=None,
                        help='world YAML (ours or a map_server map); default: the built-in '
                             'default world')
    add_parameter_arguments(parser, "e.g. config/nav_subgoal.yaml, over the world's robot "
                                    'keys; the options below apply over both')
    parser.add_argument('--memory', action=argparse.BooleanOptionalAction, default=None,
                        help='plan over everything seen (memory mode, issue 12), or not '
                             "(the paper's memoryless Alg. 3); default: the parameter's")
    parser.add_argument('--strategy', choices=STRATEGIES, default=None,
                        help='subgoal choice: left, right or closer (Fig. 12 a-c)')
    parser.add_argument('--radius', type=float, default=None, metavar='M',
                        help='robot body radius body_radius_m (r = body + safety clearance)')
    parser.add_argument('--max-speed', type=float, default=None, metavar='M/S',
                        help='maximum forward speed max_linear_speed_mps (default 0.4 m/s)')
    parser.add_argument('--max-range', type=float, default=None, metavar='M',
                        help='laser max range, MAX_ECHO (m)')
    parser.add_argument('--beams', type=int, default=None, metavar='N',
                        help='beams per scan (N_m)')
    parser.add_argument('--fov', type=float, default=None, metavar='DEG',
                        help='field of view in degrees (180, 270, 360)')
    parser.add_argument('--noise', type=float, default=None, metavar='M',
                        help='Gaussian range noise sigma (m)')
    parser.add_argument('--dropout', type=float, default=None, metavar='P',
                        help='probability that a beam is dropped (NaN)')
    parser.add_argument('--spurious', type=float, default=None, metavar='P',
                        help='probability that a beam returns short (a spurious return)')
    parser.add_argument('--seed', type=int, default=0, metavar='N',
                        help='random seed of the laser noise (default 0)')
    parser.add_argument('--start', type=float, nargs=3, default=None, metavar=('X', 'Y', 'YAW'),
                        help="start pose instead of the world's")
    parser.add_argument('--goal', type=float, nargs=2, default=None, metavar=('X', 'Y'),
                        help="goal instead of the world's")
    parser.add_argument('--goal-tolerance', type=float, default=None, metavar='M',
                        help='distance at which the goal counts as reached')
    parser.add_argument('--max-time', type=float, default=300.0, metavar='S',
                        help='simulated time limit (default 300 s)')
    parser.add_argument('--period', type=float, default=0.1, metavar='S',
                        help='scan and control period (default 0.1 s)')
    parser.add_argument('--plot', default=None, metavar='FILE.png',
                        help='write a PNG of the run (path, subgoals, OPF/OBF of one cycle)')
    parser.add_argument('--plot-cycle', type=int, default=None, metavar='N',
                        help='the cycle drawn on the right of the plot (default: the first '
                             'blocked cycle)')
    parser.add_argument('--json', default=None, metavar='FILE|-',
                        help='write the JSON summary to FILE, or only it to stdout with -')
    parser.add_argument('--bag', default=None, metavar='DIR',
                        help='also record the run as a rosbag2 MCAP bag in DIR (/scan, /odom, '
                             '/cmd_vel, /goal_pose, status, markers; sim time); '
                             '`nav-subgoal replay DIR` reproduces its cmd_vel exactly')
    parser.add_argument('--quiet', action='store_true', help='no progress lines')


def _check(name: str, value, *, low: float | None = None, positive: bool = False) -> None:
    if value is None:
        return
    if not math.isfinite(value):
        raise ValueError(f'{name}: must be finite, got {value!r}')
    if positive and value <= 0:
        raise ValueError(f'{name}: must be > 0, got {value!r}')
    if low is not None and value < low:
        raise ValueError(f'{name}: must be >= {low}, got {value!r}')


def run(args: argparse.Namespace) -> int:
    """Run one closed-loop simulation; return 0 whatever the outcome."""
    from nav_subgoal.sim.runner import laser_for_world, params_for_world, run_closed_loop
    from nav_subgoal.sim.world import default_world_path, load_world

    for name, value, kw in (('--radius', args.radius, {'positive': True}),
                            ('--max-speed', args.max_speed, {'positive': True}),
                            ('--max-range', args.max_range, {'positive': True}),
                            ('--fov', args.fov, {'positive': True}),
                            ('--noise', args.noise, {'low': 0.0}),
                            ('--dropout', args.dropout, {'low': 0.0}),
                            ('--spurious', args.spurious, {'low': 0.0}),
                            ('--goal-tolerance', args.goal_tolerance, {'positive': True}),
                            ('--max-time', args.max_time, {'positive': True}),
                            ('--period', args.period, {'positive': True})):
        _check(name, value, **kw)
    if args.beams is not None and args.beams < 2:
        raise ValueError(f'--beams: must be >= 2, got {args.beams}')
    for name, values in (('--start', args.start), ('--goal', args.goal)):
        if values is not None and not all(math.isfinite(v) for v in values):
            raise ValueError(f'{name}: values must be finite, got {values}')
    world = load_world(args.world if args.world else default_world_path())
    from_args = overrides(args)
    flags = dict(body_radius_m=args.radius, strategy=args.strategy,
                 goal_tolerance_m=args.goal_tolerance, max_linear_speed_mps=args.max_speed,
                 memory=args.memory)
    params = params_for_world(world, **{**from_args, **{k: v for k, v in flags.items()
                                                        if v is not None}})
    laser = laser_for_world(world, max_range_m=args.max_range, beams=args.beams,
                            fov_deg=args.fov, noise_sigma_m=args.noise,
                            dropout_prob=args.dropout, spurious_prob=args.spurious)
    start = Pose2D(*args.start) if args.start is not None else None
    goal = tuple(args.goal) if args.goal is not None else None
    json_only = args.json == '-'

    def progress(line: str) -> None:
        if not args.quiet:
            print(line, file=sys.stderr, flush=True)

    keep = (args.plot_cycle,) if args.plot_cycle is not None else ()
    result = run_closed_loop(world, params, laser, max_time_s=args.max_time, seed=args.seed,
                             start=start, goal=goal, control_period_s=args.period,
                             keep_cycles=keep, progress=progress)
    if args.plot:
        from nav_subgoal.sim.plot import plot_run
        snapshot = f'cycle_{args.plot_cycle}' if args.plot_cycle is not None else 'first_blocked'
        plot_run(world, result, args.plot, radius_m=params.effective_radius_m,
                 snapshot=snapshot)
        print(f'wrote {args.plot}', file=sys.stderr)
    summary = result.to_dict()
    if args.bag:
        # The bag holds the run as a recorder receives it (float32 ranges, ns stamps); the
        # planner is fed those very messages, so an offline replay gives the same cmd_vel.
        from nav_subgoal.bag.recorder import record_sim_run
        recording = record_sim_run(world, params, laser, args.bag, max_time_s=args.max_time,
                                   seed=args.seed, start=start, goal=goal,
                                   control_period_s=args.period)
        summary['bag'] = recording.to_dict()
        print(f'wrote {recording.path} ({recording.outcome}, {recording.cycles} scans)',
              file=sys.stderr)
    if args.json and not json_only:
        Path(args.json).write_text(json.dumps(summary, indent=2) + '\n')
    if json_only:
        sys.stdout.write(json.dumps(summary, indent=2) + '\n')
        print(result.summary_line(), file=sys.stderr)
    else:
        print(result.summary_line())
    return 0
