"""
``nav-subgoal demo``: planner_node and fake_laser_node over real DDS, driving a world to its goal.

Both nodes run as separate processes on a private, random ROS domain (localhost discovery
only), with config/nav_subgoal.yaml. The demo sends the world's goal on ``goal_pose``, prints
the planner's mode and distance to goal once a second from ``~/status``, and on the outcome
prints it (``outcome: reached ...``), writes a PNG of the path it recorded from ``odom`` and
exits 0 when the goal was reached (1 otherwise). With ``--bag DIR`` it also records the run
(nav_subgoal.bag.recorder.TopicRecorder) on the simulated clock of fake_laser_node. The child
processes are stopped on every path out, Ctrl-C included.
"""
from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import threading
import time

PACKAGE = 'nav_subgoal'


def share_file(relative: str) -> Path:
    """Return a file of the package's share/ (installed) or of the source tree."""
    here = Path(__file__).resolve().parents[1] / relative
    if here.exists():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory
        installed = Path(get_package_share_directory(PACKAGE)) / relative
        if installed.exists():
            return installed
    except Exception:  # noqa: BLE001 - ament index missing or package not installed
        pass
    return here


def planner_values(world) -> dict:
    """Return the planner parameters that match a world's robot and laser mount."""
    values = dict(world.robot)
    for src, dst in (('mount_x_m', 'laser_x_m'), ('mount_y_m', 'laser_y_m'),
                     ('mount_yaw_rad', 'laser_yaw_rad')):
        if src in world.laser:
            values[dst] = world.laser[src]
    return values


def planner_overrides(world) -> list[str]:
    """Return ``name:=value`` planner parameters that match a world's robot and laser mount."""
    from nav_subgoal.planner.params import INTEGER_FIELDS
    return [f'{name}:={value}' if isinstance(value, str) else f'{name}:={str(value).lower()}'
            if isinstance(value, bool) else f'{name}:={int(value)}' if name in INTEGER_FIELDS
            else f'{name}:={float(value)!r}' for name, value in planner_values(world).items()]


def _planner_params(world, extra: list[str]):
    """Return the PlannerParams the planner runs with (world values, then ``-p`` overrides)."""
    from dataclasses import fields

    import yaml

    from nav_subgoal.planner.params import PlannerParams
    known = {f.name for f in fields(PlannerParams)}
    values = {k: v if isinstance(v, (str, bool)) else float(v)
              for k, v in planner_values(world).items()}
    # (PlannerParams takes whole-number floats for its integer fields)
    for item in extra:
        name, _, text = item.partition(':=')
        if name in known:
            values[name] = yaml.safe_load(text)
    return PlannerParams().with_changes(**values)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the demo's options."""
    parser.add_argument('--world', type=Path, default=None,
                        help='world YAML or map_server map YAML (default: the default world)')
    parser.add_argument('--png', type=Path, default=Path('out/demo.png'),
                        help='picture of the run to write (default: out/demo.png)')
    parser.add_argument('--timeout', type=float, default=300.0,
                        help='give up after this many seconds (default: 300)')
    parser.add_argument('--domain-id', type=int, default=None,
                        help='ROS domain id (default: a random one in 1..100)')
    parser.add_argument('-p', '--param', action='append', default=[], metavar='NAME:=VALUE',
                        help='extra planner_node parameter, e.g. -p strategy:=right')
    parser.add_argument('--bag', type=Path, default=None, metavar='DIR',
                        help='record the run as a rosbag2 directory (MCAP; scan, odom, cmd_vel, '
                             'goal_pose, status and markers, stamped with sim time)')
    parser.add_argument('--verbose', action='store_true',
                        help="show the nodes' own log output")


class _Children:
    """The node processes, stopped (SIGINT, then SIGKILL) on close."""

    def __init__(self, env: dict, log_dir: Path, verbose: bool):
        self.env, self.log_dir, self.verbose = env, log_dir, verbose
        self.procs: list[tuple[str, subprocess.Popen, Path]] = []

    def start(self, name: str, ros_args: list[str]) -> None:
        log = self.log_dir / f'demo_{name}.log'
        out = None if self.verbose else open(log, 'w')
        script = Path(sys.executable).parent / name   # the console script beside Python
        start = [str(script)] if script.exists() else [sys.executable, '-m', f'{PACKAGE}.{name}']
        cmd = [*start, '--ros-args', *ros_args]
        try:
            proc = subprocess.Popen(cmd, env=self.env, stdout=out, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, start_new_session=True)
        finally:
            if out is not None:
                out.close()
        self.procs.append((name, proc, log))

    def check(self) -> None:
        for name, proc, log in self.procs:
            if proc.poll() is not None:
                tail = log.read_text(errors='replace').strip().splitlines()[-5:] \
                    if log.exists() else []
                raise RuntimeError(f'{name} exited with code {proc.returncode}: '
                                   + ' | '.join(tail))

    def close(self) -> None:
        for _name, proc, _log in self.procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + 5.0
        for _name, proc, _log in self.procs:
            try:
                proc.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _plot(world, path_xy: list, goal, png: Path, title: str, radius_m: float) -> Path:
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot as plt
    from matplotlib.patches import Circle
    import numpy as np

    from nav_subgoal.sim.plot import draw_world
    png.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    draw_world(ax, world)
    xy = np.asarray(path_xy, dtype=float).reshape(-1, 2)
    if len(xy):
        ax.plot(xy[:, 0], xy[:, 1], color='tab:red', linewidth=1.5, label='path (odom)')
        ax.add_patch(Circle(xy[-1], radius_m, fill=False, color='tab:red'))
    ax.add_patch(Circle(world.start.xy, radius_m, fill=False, color='tab:blue'))
    ax.plot(*goal, marker='*', markersize=14, color='gold', markeredgecolor='k',
            linestyle='none', label='goal')
    ax.legend(loc='lower right', fontsize=8)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png


def run(args: argparse.Namespace) -> int:
    """Run the demo; return 0 when the robot reached the goal."""
    from nav_subgoal.sim.world import default_world_path, load_world
    world_path = Path(args.world) if args.world else default_world_path()
    world = load_world(world_path)
    if world.goal is None:
        raise ValueError(f'{world_path}: the world has no goal')
    domain_id = args.domain_id if args.domain_id is not None else random.randint(1, 100)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    config = share_file('config/nav_subgoal.yaml')
    log_dir = Path(args.png).parent
    log_dir.mkdir(parents=True, exist_ok=True)
    print(f'demo: world {world_path} (goal {list(world.goal)}), ROS domain {domain_id}, '
          f'logs in {log_dir}/demo_*.log', flush=True)

    # Ctrl-C and SIGTERM only set a flag, checked between spin slices: raised inside an rclpy
    # call (a message being converted), KeyboardInterrupt comes out as pybind11's RuntimeError.
    stop = threading.Event()
    previous = {sig: signal.signal(sig, lambda signum, frame: stop.set())
                for sig in (signal.SIGINT, signal.SIGTERM)}
    children = _Children(env, log_dir, args.verbose)
    try:
        # With --bag the run is stamped with the fake laser's simulated clock.
        sim_time = ['-p', 'use_sim_time:=true'] if args.bag is not None else []
        children.start('fake_laser_node', ['--params-file', str(config),
                                           '-p', f'world_file:={world_path}', *sim_time,
                                           *(['-p', 'publish_clock:=true'] if sim_time else [])])
        overrides = planner_overrides(world) + list(args.param) + sim_time[1:]
        children.start('planner_node', ['--params-file', str(config),
                                        *[a for p in overrides for a in ('-p', p)]])
        return _drive(world, world_path, domain_id, children, args, stop)
    except RuntimeError as error:   # a node died: its last log lines are in the message
        print(f'nav-subgoal demo: error: {error}', file=sys.stderr)
        return 2
    finally:
        children.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _drive(world, world_path: Path, domain_id: int, children: _Children, args,
           stop: threading.Event) -> int:
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import String

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    overrides = [Parameter('use_sim_time', value=True)] if args.bag is not None else []
    node = rclpy.create_node('nav_subgoal_demo', context=context, parameter_overrides=overrides)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    recorder = None
    if args.bag is not None:
        from nav_subgoal.bag.recorder import TopicRecorder
        recorder = TopicRecorder(node, args.bag, params=_planner_params(world, args.param))
    status: dict = {}
    path_xy: list = []

    def on_status(msg: String) -> None:
        status.update(json.loads(msg.data))

    def on_odom(msg: Odometry) -> None:
        p = msg.pose.pose.position
        if not path_xy or math.hypot(p.x - path_xy[-1][0], p.y - path_xy[-1][1]) > 0.01:
            path_xy.append((p.x, p.y))

    node.create_subscription(String, 'planner_node/status', on_status, 10)
    node.create_subscription(Odometry, 'odom', on_odom, 10)
    goal_pub = node.create_publisher(PoseStamped, 'goal_pose', 10)
    goal = PoseStamped()
    goal.header.frame_id = 'odom'
    goal.pose.position.x, goal.pose.position.y = (float(v) for v in world.goal)
    goal.pose.orientation.w = 1.0
    try:
        t0 = time.monotonic()
        next_goal = next_print = 0.0
        goal_accepted = False
        while True:
            executor.spin_once(timeout_sec=0.05)
            if stop.is_set():
                raise KeyboardInterrupt
            children.check()
            t = time.monotonic() - t0
            if t > args.timeout:
                print(f'demo: no outcome after {args.timeout:g} s', file=sys.stderr)
                return 1
            goal_accepted = goal_accepted or status.get('goal') is not None
            if not goal_accepted:
                if goal_pub.get_subscription_count() and t >= next_goal:
                    goal.header.stamp = node.get_clock().now().to_msg()
                    goal_pub.publish(goal)
                    next_goal = t + 1.0
                continue
            if t >= next_print:
                dist = status.get('distance_to_goal_m')
                print(f'  t={t:6.1f} s  mode={status.get("mode", "?"):<24} '
                      f'distance to goal={"?" if dist is None else f"{dist:.2f}"} m', flush=True)
                next_print = t + 1.0
            if status.get('outcome') in ('reached', 'unreachable'):
                break
        outcome = status['outcome']
        length = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(path_xy, path_xy[1:]))
        radius = float(world.robot.get('body_radius_m', 0.10))
        title = f'{world.name or world_path.stem}: {outcome} in {t:.1f} s, path {length:.2f} m'
        png = _plot(world, path_xy, world.goal, Path(args.png), title, radius)
        print(f'outcome: {outcome} ({status.get("reason", "")}) after {t:.1f} s, path '
              f'{length:.2f} m; picture: {png}', flush=True)
        if recorder is not None:
            executor.spin_once(timeout_sec=0.2)        # the last markers and commands
            bag, recorder = recorder.close(), None
            print(f'bag: {bag}', flush=True)
        return 0 if outcome == 'reached' else 1
    finally:
        if recorder is not None:
            recorder.abort()            # no outcome: never leave a bag that looks complete
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def main(argv: list[str] | None = None) -> int:
    """Run the demo on its own (the same as ``nav-subgoal demo``)."""
    parser = argparse.ArgumentParser(prog='nav-subgoal demo', description=__doc__)
    add_arguments(parser)
    try:
        return run(parser.parse_args(argv))
    except KeyboardInterrupt:
        return 130
    except (OSError, ValueError, RuntimeError) as error:
        print(f'nav-subgoal demo: error: {error}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
