"""
``nav-subgoal replay BAG``: run the planner offline over a recorded bag, and write its outputs.

BAG is a rosbag2 directory (metadata.yaml + .mcap) or a single .mcap file, from any writer,
with a sensor_msgs/msg/LaserScan topic. The planner (the core, no DDS) runs on every scan as
fast as it can; a new bag (default ``out/NAME_replay`` under the working directory, never
into or beside the input, whose folder may be read-only or shared) holds the scan, odom and
goal topics copied from the input and the planner's /cmd_vel, /planner_node/status and
/planner_node/markers. A summary goes to stdout (``--json -``: only the JSON). A bad bag is
one line on stderr naming the file and the problem, exit code 2, and no output is left.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys

import yaml

from nav_subgoal.bag.offline import default_output_path, replay
from nav_subgoal.planner.params import parse_assignments, planner_changes_from_ros_parameters
from nav_subgoal.storage.reader import BagError, open_bag
from nav_subgoal.storage.writer import COMPRESSIONS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the replay options."""
    parser.add_argument('bag', type=Path, help='rosbag2 directory or .mcap file')
    parser.add_argument('--scan-topic', default='/scan',
                        help='LaserScan topic (default /scan; the only LaserScan topic of the '
                             'bag when it has no /scan)')
    parser.add_argument('--odom-topic', default='/odom',
                        help='nav_msgs/Odometry (or tf2_msgs/TFMessage) topic (default /odom); '
                             'a bag without it moves the robot by /tf (odom -> base_link or '
                             'base_footprint), else the robot stands at the origin')
    parser.add_argument('--goal-topic', default='/goal_pose',
                        help='PoseStamped goal topic used when --goal is not given')
    parser.add_argument('--goal', nargs=2, type=float, metavar=('X', 'Y'), default=None,
                        help='goal in odom (default: the goals recorded in the bag)')
    parser.add_argument('--out', type=Path, default=None,
                        help='output bag directory (default: out/NAME_replay under the '
                             'current directory, for bag NAME)')
    parser.add_argument('--no-out', action='store_true', help='write no output bag')
    parser.add_argument('--overwrite', action='store_true',
                        help='replace the output bag when it exists')
    parser.add_argument('--json', metavar='FILE|-', default=None,
                        help="write the summary as JSON to FILE, or to stdout with '-' "
                             '(then stdout holds only the JSON)')
    add_parameter_arguments(parser, "over the bag's recorded parameters (else the defaults)")
    parser.add_argument('--markers-rate', type=float, default=5.0, metavar='HZ',
                        help='markers per second of bag time in the output (0 = none; '
                             'default 5, as planner_node)')
    parser.add_argument('--gap', type=float, default=1.0, metavar='S',
                        help='a pause between scans longer than this counts as a gap (robot '
                             'stopped; default 1 s)')
    parser.add_argument('--compression', choices=COMPRESSIONS, default='lz4',
                        help='chunk compression of the output .mcap (default lz4: the fastest '
                             'to write; zstd: smaller)')
    parser.add_argument('--info', action='store_true',
                        help='only print what the bag holds (like ros2 bag info) and exit')


def load_ros_parameter_file(path: str, node_name: str = 'planner_node') -> tuple[dict, list[str]]:
    """Return (PlannerParams values, other names) of a ROS 2 parameter file on disk.

    See planner.params.planner_changes_from_ros_parameters; ValueError, in one line, for a
    file that cannot be read or is not a parameter file.
    """
    try:
        with open(path, encoding='utf-8') as stream:
            document = yaml.safe_load(stream)
    except (OSError, yaml.YAMLError) as err:
        detail = ' '.join(str(err).split())     # the error's one line
        raise ValueError(f'cannot read {path}: {detail}') from None
    try:
        return planner_changes_from_ros_parameters(document, node_name)
    except ValueError as err:
        raise ValueError(f'{path}: {err}') from None


def add_parameter_arguments(parser: argparse.ArgumentParser, applies: str) -> None:
    """Declare ``--params-file`` and ``-p`` (read by :func:`overrides`); ``applies``: over what."""
    parser.add_argument('--params-file', default=None, metavar='FILE.yaml',
                        help='planner parameters from a ROS 2 parameter file, as --ros-args '
                             f"--params-file reads it (planner_node's section, or /**), {applies}")
    parser.add_argument('-p', '--param', action='append', default=[], metavar='NAME:=VALUE',
                        help='a planner parameter, e.g. -p strategy:=right, over the file')


def overrides(args: argparse.Namespace) -> dict:
    """Return the planner values of ``--params-file`` and ``-p`` (the latter on top).

    ValueError (exit code 2) for a file or an item that is not one.
    """
    changes = {}
    if args.params_file:
        try:
            changes, others = load_ros_parameter_file(args.params_file)
        except ValueError as err:
            raise ValueError(f'--params-file: {err}') from None
        if others:
            print(f'--params-file {args.params_file}: not planner parameters, not used here: '
                  f'{", ".join(others)}', file=sys.stderr)
    return {**changes, **parse_assignments(args.param)}


def run(args: argparse.Namespace) -> int:
    """Run the replay; return the exit code (2 for bad input)."""
    quiet = args.json == '-'
    try:
        if args.info:
            with open_bag(args.bag) as bag:
                print(bag.describe())
            return 0
        out = None if args.no_out else (args.out or default_output_path(args.bag))
        summary = replay(args.bag, scan_topic=args.scan_topic, odom_topic=args.odom_topic,
                         goal_topic=args.goal_topic, goal=args.goal,
                         param_overrides=overrides(args), out=out,
                         overwrite=args.overwrite, markers_rate_hz=args.markers_rate,
                         compression=args.compression, gap_s=args.gap,
                         progress=None if quiet else (lambda s: print(s, file=sys.stderr)))
    except BagError as error:
        print(f'nav-subgoal replay: error: {error}', file=sys.stderr)
        return 2
    text = json.dumps(summary.to_dict(), indent=2)
    if args.json == '-':
        print(text)
    else:
        if args.json:
            Path(args.json).write_text(text + '\n')
        print(summary.summary_line())
    return 0
