"""Time the remembered obstacle field and the safe subgoal graph, and drive them closed loop.

Run: ``.venv/bin/python benchmarks/bench_memory.py [--quick] [--worlds maze rooms maze:1 ...]
[--navigator stress_forest maze:1 ...] [--skip-update] [--skip-drive]``.

Three parts, figures only (issue 12's target: planner CPU p99 <= 5 ms per cycle at 1080
beams in the largest grid maps):

1. **Update cost against memory size.** The memory is filled with N points far from the robot
   (N up to the default budget), then one 1080-beam scan of a bench maze is added again and
   again: the median and p99 of ``ObstacleMemory.update`` show that points outside the
   sensor's range cost nothing but the sorted arrays' memcpy when cells are inserted.
2. **Closed loop.** A point robot (the disc of radius r, checked against the world for contact)
   scans (LaserModel, 360 degrees, 1080 beams), updates the memory and the graph, plans and
   moves ``STEP_M`` along its chain's first segment, in ``config/worlds/maze.yaml``,
   ``rooms.yaml`` and cases of ``nav-subgoal bench``'s grid-map families (1 m cells, r = 0.23 m,
   with their labelled optimum). Two re-planning policies:
   ``always`` (A* every cycle) and ``on_demand`` (A* only when the first segment [C S_1] is no
   longer safe for the current scan, when points inserted or cleared near the rest of the
   chain make it unsafe, or every ``REPLAN_PERIOD`` cycles for a shorter chain). It prints
   whether the goal was reached, the path length against the straight line, and the per-cycle
   CPU of the planner (update + add_scan + check + plan: median, p99, max) by memory size.
   The bench cases run only on_demand (A* every cycle there takes too long for a bench).
3. **The navigator.** The Navigator itself in memory mode (``memory: true``), in the simulator's
   closed loop (``run_closed_loop``, the world's robot and laser; bench cases with their
   family's): its CPU per cycle (``time.thread_time``, everything ``Navigator.step`` does:
   fields, memory update, nodes, checks and the chain searches when it re-plans), and the
   cycles that re-planned. This is the figure of issue 12 (p99 <= 5 ms at 1080 beams).
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from nav_subgoal.bench.suite import case_laser, case_params, mounted_params  # noqa: E402
from nav_subgoal.planner.boundaries import build_boundary_field  # noqa: E402
from nav_subgoal.planner.navigator import Navigator  # noqa: E402
from nav_subgoal.planner.obstacle_memory import ObstacleMemory  # noqa: E402
from nav_subgoal.planner.obstacle_points import (  # noqa: E402
    build_obstacle_point_field,
    ObstaclePointField,
)
from nav_subgoal.planner.params import PlannerParams  # noqa: E402
from nav_subgoal.planner.subgoal_graph import SubgoalGraph  # noqa: E402
from nav_subgoal.planner.types import LaserScan, Mode, NavigatorOutput, Pose2D  # noqa: E402
from nav_subgoal.sim.laser import LaserModel  # noqa: E402
from nav_subgoal.sim.runner import (  # noqa: E402
    laser_for_world,
    params_for_world,
    run_closed_loop,
)
from nav_subgoal.sim.world import load_world  # noqa: E402
from nav_subgoal.bench.worlds import FAMILIES, generate_case  # noqa: E402

STEP_M = 0.05            # robot motion per cycle (0.4 m/s at 8 Hz; finer than any lane test)
REPLAN_PERIOD = 20       # on_demand: a full A* at least this often (cycles)
MAX_CYCLES = 6000
BENCH_CASES = ['maze:0', 'maze:1', 'rooms:0', 'random_blocks:0']   # nav-subgoal bench cases
NAVIGATOR_WORLDS = ['maze', 'rooms', 'stress_forest'] + BENCH_CASES
LARGEST_GRID = 'maze:1'


def bench_world(spec: str):
    """Return (world, params, laser, optimum_m) for 'maze' / 'rooms' or 'FAMILY:INDEX'.

    FAMILY:INDEX is a case of ``nav-subgoal bench`` (nav_subgoal/bench/worlds.py) with its
    family's robot and laser and its labelled optimum; the others are config/worlds maps.
    """
    if ':' in spec:
        family, index = spec.split(':')
        case = generate_case(family, int(index))
        fam = FAMILIES[family]
        params = PlannerParams().with_changes(**fam.robot())
        return case.world, params, LaserModel(fam.laser_settings()), case.optimum_m
    world = load_world(ROOT / 'config' / 'worlds' / f'{spec}.yaml')
    return world, params_for_world(world), LaserModel(laser_for_world(world, beams=1080)), \
        math.nan


def _stats(ms: list[float]) -> str:
    if not ms:
        return '   -'
    a = np.asarray(ms)
    return f'median {np.median(a):6.2f}  p99 {np.percentile(a, 99):7.2f}  max {a.max():7.1f}'


def _far_batch(rng, n: int, params: PlannerParams):
    """Return a scan of n invalid (NaN) beams and a field of n random points 300 m away.

    NaN beams clear nothing, so the batch only adds points: a way to fill the memory to a
    given size without ray casting.
    """
    xy = rng.uniform(-400.0, -200.0, (n, 2))
    sensor = Pose2D(-300.0, -300.0, 0.0)
    rng_m = np.hypot(*(xy - sensor.xy).T)
    scan = LaserScan(-math.pi, 2 * math.pi / n, 0.05, 1000.0, np.full(n, np.nan))
    opf = ObstaclePointField(
        points_xy=xy, beam_index=np.arange(n), range_m=rng_m, distance_m=rng_m,
        uncertainty_m=np.zeros(n), center_xy=sensor.xy, sensor_pose=sensor,
        angle_min_rad=-math.pi, angle_max_rad=math.pi, angular_resolution_rad=1e-4,
        full_circle=True, beam_count=n, invalid_count=0)
    return scan, opf


def bench_update_vs_size(quick: bool) -> None:
    """Part 1: the cost of one update, with N remembered points out of the sensor's range."""
    world, params, laser, _ = bench_world(LARGEST_GRID)
    params = params.with_changes(memory_radius_m=1e6)   # keep the far points
    pose = world.start
    scan = laser.scan(world, pose)
    opf = build_obstacle_point_field(scan, pose, params)
    rng = np.random.default_rng(1)
    print(f'1. ObstacleMemory.update, one 1080-beam scan of {LARGEST_GRID}, N points far away:')
    print(f'   {"N remembered":>12s}  update ms')
    sizes = (0, 20_000, 60_000, 180_000) if not quick else (0, 60_000)
    for target in sizes:
        memory = ObstacleMemory(params)
        while memory.size < target:             # far points, 300 m away, in batches
            memory.update(*_far_batch(rng, min(20_000, target - memory.size), params), params)
        times = []
        reps = 50 if quick else 200
        for _ in range(reps):
            t0 = time.process_time()
            memory.update(scan, opf, params)
            times.append(1e3 * (time.process_time() - t0))
        print(f'   {memory.size:12d}  {_stats(times[5:])}')


def drive(world, params: PlannerParams, laser: LaserModel, policy: str) -> dict:
    """Part 2: the closed-loop driver (see the module docstring)."""
    memory = ObstacleMemory(params)
    graph = SubgoalGraph(memory, params)
    pose = world.start
    goal = np.asarray(world.goal, dtype=float)
    path = [pose.xy]
    cycle_ms, plan_ms, sizes = [], [], []
    chain, cells, last_plan = None, None, -REPLAN_PERIOD
    outcome = 'timeout'
    for cycle in range(MAX_CYCLES):
        scan = laser.scan(world, pose)
        t0 = time.process_time()
        opf = build_obstacle_point_field(scan, pose, params)
        obf = build_boundary_field(opf, params)
        update = memory.update(scan, opf, params)
        graph.add_scan(opf, obf, params, update)
        c = pose.xy
        while chain is not None and len(chain) > 1 and \
                math.hypot(*(chain[0] - c)) <= params.subgoal_tolerance_m:
            chain = chain[1:]                               # the subgoal is reached
        replan = (policy == 'always' or chain is None or cycle - last_plan >= REPLAN_PERIOD
                  or not graph.segment_is_safe(c, chain[0], params, c, opf)
                  or (bool(np.isin(update.changed_coarse, cells).any())
                      and not graph.chain_is_safe(c, chain, params, opf)))
        if replan:
            t1 = time.process_time()
            plan = graph.plan(c, goal, params, opf)
            plan_ms.append(1e3 * (time.process_time() - t1))
            last_plan = cycle
            if not plan.found:
                chain = None
                outcome = 'no chain (u=0: %s)' % plan.chain_without_uncertainty
                cycle_ms.append(1e3 * (time.process_time() - t0))
                break
            chain = plan.waypoints_xy
            cells = graph.chain_cells(c, chain, params)
        cycle_ms.append(1e3 * (time.process_time() - t0))
        sizes.append(memory.size)
        d = chain[0] - c
        length = math.hypot(*d)
        new = c + d / max(length, 1e-12) * min(STEP_M, length)
        if world.disc_overlaps(new, params.body_radius_m)[0]:
            outcome = 'contact'
            break
        pose = Pose2D(float(new[0]), float(new[1]), math.atan2(d[1], d[0]))
        path.append(pose.xy)
        if math.hypot(*(pose.xy - goal)) <= params.goal_tolerance_m:
            outcome = 'reached'
            break
    path = np.asarray(path)
    return {'outcome': outcome, 'cycles': len(cycle_ms),
            'path_m': float(np.hypot(*np.diff(path, axis=0).T).sum()),
            'straight_m': float(math.hypot(*(world.start.xy - goal))),
            'cycle_ms': cycle_ms, 'plan_ms': plan_ms, 'sizes': sizes,
            'memory': memory.size, 'nodes': graph.node_count}


def bench_closed_loop(names: list[str], quick: bool) -> None:
    """Part 2 for each world and policy."""
    print('2. closed loop: point robot, 360 deg 1080-beam laser, step %.2f m per cycle' % STEP_M)
    for name in names:
        world, params, laser, optimum = bench_world(name)
        if quick and ':' in name:
            continue
        policies = ('on_demand',) if quick or ':' in name else ('on_demand', 'always')
        for policy in policies:
            r = drive(world, params, laser, policy)
            opt = f', {r["path_m"] / optimum:.2f} x the optimum' if math.isfinite(optimum) \
                else ''
            print(f'   {name:16s} {policy:9s}: {r["outcome"]:8s} in {r["cycles"]:5d} cycles, path '
                  f'{r["path_m"]:6.2f} m = {r["path_m"] / r["straight_m"]:.2f} x straight line'
                  f'{opt}; memory {r["memory"]} points, {r["nodes"]} nodes')
            print(f'      planner CPU per cycle  {_stats(r["cycle_ms"])} ms '
                  f'({len(r["plan_ms"])} A* runs: {_stats(r["plan_ms"])} ms)')
            sizes, ms = np.asarray(r['sizes']), np.asarray(r['cycle_ms'][:len(r['sizes'])])
            if sizes.size > 20:
                edges = np.quantile(sizes, [0.0, 0.25, 0.5, 0.75, 1.0])
                for lo, hi in zip(edges[:-1], edges[1:]):
                    sel = (sizes >= lo) & (sizes <= hi)
                    print(f'      memory {int(lo):6d}..{int(hi):6d} points: '
                          f'{_stats(list(ms[sel]))} ms')


class _Recording:
    """The Navigator for run_closed_loop, noting which cycles re-planned."""

    def __init__(self, navigator: Navigator):
        self._navigator = navigator
        self.replanned: list[bool] = []

    @property
    def mode(self) -> Mode:
        return self._navigator.mode

    def set_goal(self, x_m: float, y_m: float) -> None:
        self._navigator.set_goal(x_m, y_m)

    def step(self, scan: LaserScan, pose: Pose2D, dt_s: float) -> NavigatorOutput:
        out = self._navigator.step(scan, pose, dt_s)
        self.replanned.append(out.replanned)
        return out


def bench_navigator(names: list[str]) -> None:
    """Part 3: the Navigator's CPU per cycle in memory mode (see the module docstring)."""
    print('3. the Navigator in memory mode, closed loop (CPU per cycle, time.thread_time):')
    for name in names:
        if ':' in name:                     # a bench case: its family's robot, laser, limits
            family, index = name.split(':')
            fam = FAMILIES[family]
            case = generate_case(family, int(index))
            world, params = case.world, case_params(case, fam).with_changes(memory=True)
            laser = case_laser(case, fam)
            loop = {'max_time_s': fam.max_time_s, 'seed': case.noise_seed,
                    'control_period_s': fam.control_period_s}
        else:
            world = load_world(ROOT / 'config' / 'worlds' / f'{name}.yaml')
            params, laser = params_for_world(world, memory=True), laser_for_world(world)
            loop = {'max_time_s': 300.0}
        recording = _Recording(Navigator(mounted_params(params, laser)))
        result = run_closed_loop(world, params, laser, planner=recording,
                                 planner_timer=time.thread_time, **loop)
        replanned = np.asarray(recording.replanned[:result.cycles])
        beams = laser.beams
        ms = np.asarray(result.planner_ms)
        print(f'   {name:16s} {result.outcome:8s} after {result.time_s:5.1f} s, '
              f'{ms.size:4d} cycles, {beams} beams: {_stats(list(ms))} ms')
        if replanned.any():
            print(f'      {int(replanned.sum())} cycles re-planned: '
                  f'{_stats(list(ms[replanned]))} ms; the others: '
                  f'{_stats(list(ms[~replanned]))} ms')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='fewer sizes, a 16 x 16 maze')
    parser.add_argument('--worlds', nargs='*', default=['maze', 'rooms'] + BENCH_CASES)
    parser.add_argument('--skip-update', action='store_true')
    parser.add_argument('--skip-drive', action='store_true', help='no part 2')
    parser.add_argument('--navigator', nargs='*', default=None, metavar='WORLD',
                        help=f'part 3 on these worlds (default {" ".join(NAVIGATOR_WORLDS)}; '
                        'with --quick: maze rooms)')
    args = parser.parse_args()
    if not args.skip_update:
        bench_update_vs_size(args.quick)
    if not args.skip_drive:
        bench_closed_loop(args.worlds, args.quick)
    navigator = args.navigator if args.navigator else \
        (['maze', 'rooms'] if args.quick else NAVIGATOR_WORLDS)
    bench_navigator(navigator)


if __name__ == '__main__':
    main()
