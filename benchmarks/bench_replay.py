"""
Offline replay speed, as a multiple of real time, for a 1080-beam, 40 Hz bag.

A closed-loop run of the default world is recorded first (1080 beams over 360 degrees, 40 Hz,
odometry at 40 Hz, the goal on /goal_pose), into a temporary directory. Then
``nav_subgoal.bag.offline.replay`` runs the planner over every scan, with the output bag
written (cmd_vel and status every scan, markers at 5 Hz as planner_node, zstd) and without,
best of ``--repeat`` runs. Targets: >= 100x real time with output, >= 200x without (issue 8
accepts down to 50x with the output bag written). "x real time" is by wall time; "x by CPU"
divides by the process's CPU time instead (all its threads; the best run by that measure),
which other programs on a shared machine disturb less.

    .venv/bin/python benchmarks/bench_replay.py [--repeat 3] [--json FILE]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
import tempfile
import time

from nav_subgoal.storage.reader import open_bag
from nav_subgoal.bag.offline import replay
from nav_subgoal.bag.recorder import record_sim_run
from nav_subgoal.sim.runner import laser_for_world, params_for_world
from nav_subgoal.sim.world import default_world_path, load_world

TARGET_WITH_OUTPUT = 100.0
TARGET_WITHOUT_OUTPUT = 200.0


def make_bag(path: Path, beams: int = 1080, rate_hz: float = 40.0,
             max_time_s: float = 60.0) -> float:
    """Record the benchmark bag; return its duration in seconds."""
    world = load_world(default_world_path())
    rec = record_sim_run(world, params_for_world(world), laser_for_world(world, beams=beams),
                         path, control_period_s=1.0 / rate_hz, max_time_s=max_time_s,
                         markers_rate_hz=0.0)
    return rec.time_s


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--repeat', type=int, default=3, help='runs of each case (best kept)')
    parser.add_argument('--json', default=None, help='also write the figures to this file')
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix='bench_replay-') as tmp:
        bag = Path(tmp) / 'bench_1080_40hz'
        tic = time.perf_counter()
        duration = make_bag(bag)
        print(f'recorded {bag.name}: {duration:.1f} s of 1080-beam scans at 40 Hz '
              f'({time.perf_counter() - tic:.1f} s)', file=sys.stderr)
        opens = []
        for _ in range(5):   # the fixed cost of opening the bag (rosbags reads its index)
            tic = time.perf_counter()
            with open_bag(bag):
                pass
            opens.append(time.perf_counter() - tic)
        open_s = min(opens)
        figures = {}
        for label, with_out in (('with_output', True), ('without_output', False)):
            best, least_cpu = None, None
            for i in range(max(1, args.repeat)):
                out = Path(tmp) / f'out_{label}_{i}' if with_out else None
                cpu0 = time.process_time()
                s = replay(bag, out=out)
                cpu = time.process_time() - cpu0
                if best is None or s.wall_s < best.wall_s:
                    best, best_cpu = s, cpu
                least_cpu = cpu if least_cpu is None else min(least_cpu, cpu)
            figures[label] = {'speed_x_real_time': round(best.speed_x_real_time, 1),
                              'wall_s': round(best.wall_s, 3), 'scans': best.scans_processed,
                              'bag_duration_s': round(best.duration_s, 3),
                              'planner_ms_median': round(best.planner_ms_median, 3),
                              'planner_ms_p99': round(best.planner_ms_p99, 3),
                              'scan_period_ms': 25.0, 'cpu_s': round(best_cpu, 3),
                              'x_real_time_cpu': round(best.duration_s / max(least_cpu, 1e-9),
                                                       1),
                              'planner_s': round(best.planner_s_total, 3),
                              'x_real_time_planner_only': round(
                                  best.duration_s / best.planner_s_total, 1),
                              'ms_per_scan': round(1e3 * best.wall_s / best.scans_processed,
                                                   3),
                              'open_s': round(open_s, 4),
                              'x_real_time_after_open': round(
                                  best.duration_s / max(best.wall_s - open_s, 1e-9), 1)}
    targets = {'with_output': TARGET_WITH_OUTPUT, 'without_output': TARGET_WITHOUT_OUTPUT}
    print(f'{"case":<16} {"x real time":>12} {"x by CPU":>9} {"target":>8} {"ms/scan":>9} '
          f'{"planner ms p50/p99":>20} {"planner share":>14} {"planner-only x":>15}')
    for label, f in figures.items():
        share = f['planner_s'] / f['wall_s'] if f['wall_s'] else 0.0
        print(f'{label:<16} {f["speed_x_real_time"]:>11.1f}x {f["x_real_time_cpu"]:>8.1f}x '
              f'{targets[label]:>7.0f}x '
              f'{f["ms_per_scan"]:>9.3f} {f["planner_ms_median"]:>9.3f}/'
              f'{f["planner_ms_p99"]:<9.3f} {100 * share:>13.0f}% '
              f'{f["x_real_time_planner_only"]:>14.1f}x')
    print('planner-only x: the bound set by Navigator.step alone (the core), whatever the '
          'bag I/O costs')
    for label, f in figures.items():
        print(f'{label}: opening the bag takes {1e3 * f["open_s"]:.0f} ms (rosbags reads the '
              f'index and each topic\'s QoS); without it {f["x_real_time_after_open"]:.1f}x')
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
