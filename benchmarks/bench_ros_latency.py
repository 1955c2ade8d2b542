"""
Benchmark: scan -> cmd_vel latency of planner_node across processes, and its CPU and memory.

fake_laser_node (1080 beams, 270 degrees, 40 Hz by default) and planner_node run as separate
processes on a private ROS domain, driving the default world toward its goal. planner_node
publishes TwistStamped commands that carry the stamp of the scan they answer; this process
subscribes to both ``scan`` and ``cmd_vel`` and takes, for each command, the time between
receiving the scan and receiving the command (one DDS hop into the planner, its processing,
one hop out). CPU % (of one core) and resident memory of the planner come from
/proc/<pid>. Prints the figures (and JSON with --json).

    .venv/bin/python benchmarks/bench_ros_latency.py [--seconds 20] [--beams 1080] [--markers]
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import time

import numpy as np

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / 'config' / 'nav_subgoal.yaml'


def _cpu_s(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _rss_mb(pid: int) -> float:
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024.0
    return float('nan')


def _start(module: str, args: list[str], env: dict) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, '-m', module, '--ros-args', *args], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seconds', type=float, default=20.0, help='measuring time')
    parser.add_argument('--beams', type=int, default=1080)
    parser.add_argument('--fov-deg', type=float, default=270.0)
    parser.add_argument('--rate-hz', type=float, default=40.0)
    parser.add_argument('--world', type=Path, default=REPO / 'config' / 'worlds' / 'default.yaml')
    parser.add_argument('--markers', action='store_true',
                        help='also subscribe to ~/markers and ~/path (as RViz would)')
    parser.add_argument('--json', action='store_true', help='print the figures as JSON too')
    args = parser.parse_args(argv)

    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import qos_profile_sensor_data
    from rclpy.signals import SignalHandlerOptions

    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Path as PathMsg
    from sensor_msgs.msg import LaserScan
    from visualization_msgs.msg import MarkerArray

    from nav_subgoal.demo import planner_overrides
    from nav_subgoal.sim.world import load_world

    domain = int(os.environ.get('BENCH_DOMAIN_ID', 1 + os.getpid() % 100))
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    world = load_world(args.world)
    common = ['--params-file', str(CONFIG), '-p', 'use_stamped_cmd_vel:=true']
    laser = _start('nav_subgoal.ros.fake_laser_node', [
        *common, '-p', f'world_file:={args.world}', '-p', 'publish_goal:=true',
        '-p', f'beams:={args.beams}', '-p', f'fov_deg:={float(args.fov_deg)}',
        '-p', f'scan_rate_hz:={float(args.rate_hz)}'], env)
    overrides = [a for p in planner_overrides(world) for a in ('-p', p)]
    planner = _start('nav_subgoal.ros.planner_node', [*common, *overrides], env)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('bench_ros_latency', context=context)
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    scan_rx: dict[tuple[int, int], float] = {}
    latencies: list[float] = []
    measuring = [False]

    def on_scan(msg: LaserScan) -> None:
        scan_rx[(msg.header.stamp.sec, msg.header.stamp.nanosec)] = time.perf_counter()

    def on_cmd(msg: TwistStamped) -> None:
        t = time.perf_counter()
        t_scan = scan_rx.pop((msg.header.stamp.sec, msg.header.stamp.nanosec), None)
        if measuring[0] and t_scan is not None:
            latencies.append(t - t_scan)

    node.create_subscription(LaserScan, 'scan', on_scan, qos_profile_sensor_data)
    node.create_subscription(TwistStamped, 'cmd_vel', on_cmd, 50)
    if args.markers:
        node.create_subscription(MarkerArray, 'planner_node/markers', lambda m: None, 10)
        node.create_subscription(PathMsg, 'planner_node/path', lambda m: None, 10)
    try:
        warm_end = time.monotonic() + 30.0
        while not scan_rx or len(latencies) < 1:
            measuring[0] = True
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > warm_end:
                print('bench: the planner never answered a scan', file=sys.stderr)
                return 1
        executor.spin_once(timeout_sec=0.5)
        latencies.clear()
        cpu0, wall0 = _cpu_s(planner.pid), time.monotonic()
        end = wall0 + args.seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
            if len(scan_rx) > 1000:
                scan_rx.clear()
        cpu = (_cpu_s(planner.pid) - cpu0) / (time.monotonic() - wall0)
        rss = _rss_mb(planner.pid)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        for proc in (planner, laser):
            proc.terminate()
        for proc in (planner, laser):
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                proc.kill()
    lat_ms = np.asarray(latencies) * 1e3
    figures = {
        'beams': args.beams, 'fov_deg': args.fov_deg, 'rate_hz': args.rate_hz,
        'markers_subscribed': args.markers, 'commands': int(lat_ms.size),
        'commands_per_s': lat_ms.size / args.seconds,
        'latency_ms_p50': float(np.percentile(lat_ms, 50)) if lat_ms.size else None,
        'latency_ms_p99': float(np.percentile(lat_ms, 99)) if lat_ms.size else None,
        'latency_ms_max': float(lat_ms.max()) if lat_ms.size else None,
        'planner_cpu_percent_of_core': 100.0 * cpu, 'planner_rss_mb': rss,
    }
    if not lat_ms.size:
        print('bench: no commands measured', file=sys.stderr)
        return 1
    print(f'scan -> cmd_vel across processes, {args.beams} beams at {args.rate_hz:g} Hz '
          f'({lat_ms.size} commands in {args.seconds:g} s'
          f'{", markers and path subscribed" if args.markers else ""}):')
    print(f'  latency p50 {figures["latency_ms_p50"]:.2f} ms, p99 '
          f'{figures["latency_ms_p99"]:.2f} ms, max {figures["latency_ms_max"]:.2f} ms')
    print(f'  planner_node CPU {figures["planner_cpu_percent_of_core"]:.1f} % of one core, '
          f'RSS {rss:.0f} MB')
    if args.json:
        print(json.dumps(figures))
    return 0


if __name__ == '__main__':
    sys.exit(main())
