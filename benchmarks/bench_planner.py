"""Time one full planning cycle of the core against the literal reference.

Run: ``.venv/bin/python benchmarks/bench_planner.py`` (or ``make bench``); add ``--profile``
for a cProfile breakdown of the core cycle at 1080 beams.

One cycle = build_obstacle_point_field + build_boundary_field + blocking_boundary + one
subgoal_pair (the 'left' strategy), on 360 degree scans of 400, 1080 and 10,000 beams of a
cluttered scene with a wall across the goal line (so there is always a blocking boundary).
It prints the median and p99 of the core's cycle, the median of the literal reference's
(test/reference_impl.py) in the same run, the speed-up, and the growth from 1080 to 10,000
beams against the beam ratio. Targets: p99 <= 0.5 ms at 1080 beams, >= 100x the reference,
linear growth. Last, a whole Navigator.step (every rule on, the defaults) at 1080, 10,000 and
100,000 beams of that scene: what a 100,000-beam scan with returns costs (issue 11).
"""
from __future__ import annotations

import cProfile
import gc
import math
from pathlib import Path
import pstats
import sys
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test'))
from reference_impl import (  # noqa: E402
    cast_ranges,
    LEFT,
    ref_boundaries,
    ref_hit_obstacle,
    ref_obstacle_points,
    ref_planning_cycle,
    ref_subgoal_pair,
)

from nav_subgoal.planner.boundaries import build_boundary_field  # noqa: E402
from nav_subgoal.planner.navigator import Navigator  # noqa: E402
from nav_subgoal.planner.obstacle_points import build_obstacle_point_field  # noqa: E402
from nav_subgoal.planner.params import PlannerParams  # noqa: E402
from nav_subgoal.planner.safety import blocking_boundary  # noqa: E402
from nav_subgoal.planner.subgoals import subgoal_pair  # noqa: E402
from nav_subgoal.planner.types import LaserScan, Pose2D  # noqa: E402

BEAMS = (400, 1080, 10_000)
CORE_REPS = {400: 2000, 1080: 2000, 10_000: 300}
REF_REPS = {400: 20, 1080: 10, 10_000: 3}
WARMUP = 50
PARAMS = PlannerParams(laser_x_m=0.05)   # off-centre sensor, as in Sec. 8
POSE = Pose2D(0.0, 0.0, 0.3)
GOAL = np.array([8.0, 0.5])


def cluttered_scene(seed: int = 8):
    """Return circles and segments: a wall across the goal line and random clutter."""
    rng = np.random.default_rng(seed)
    segments = [(2.5, -1.8, 2.6, 1.6), (2.6, 1.6, 3.4, 2.4),   # the blocking wall, bent
                (4.5, -3.0, 4.0, -0.4), (-3.0, -4.0, 3.0, -5.0)]
    circles = [(3.3, 2.9, 0.3), (1.8, -2.2, 0.25)]            # close the wall's gaps a bit
    while len(circles) < 40:
        d, a = rng.uniform(1.0, 9.5), rng.uniform(-math.pi, math.pi)
        x, y, rad = d * math.cos(a), d * math.sin(a), rng.uniform(0.05, 0.5)
        if math.hypot(x, y) - rad > 0.6:
            circles.append((x, y, rad))
    return circles, segments


def make_scan(beams: int, seed: int = 1) -> LaserScan:
    """Return a 360 degree scan of the scene, with a little noise and a few NaN dropouts."""
    rng = np.random.default_rng(seed)
    circles, segments = cluttered_scene()
    sensor = POSE.compose(Pose2D(PARAMS.laser_x_m, PARAMS.laser_y_m, PARAMS.laser_yaw_rad))
    inc = 2.0 * math.pi / beams
    angles = sensor.yaw_rad - math.pi + inc * np.arange(beams)
    ranges = cast_ranges((sensor.x_m, sensor.y_m), angles, circles, segments, 10.0)
    ranges = ranges + rng.normal(0.0, 0.005, beams)
    ranges[rng.random(beams) < 0.01] = np.nan
    return LaserScan(-math.pi, inc, 0.05, 10.0, ranges)


def core_cycle(scan: LaserScan):
    """One planning cycle through the core's functions."""
    opf = build_obstacle_point_field(scan, POSE, PARAMS)
    obf = build_boundary_field(opf, PARAMS)
    blocked = blocking_boundary(opf, obf, PARAMS, opf.center_xy, GOAL)
    pair = subgoal_pair(opf, obf, PARAMS, opf.center_xy, blocked[0], LEFT)
    return opf, obf, blocked, pair


def ref_cycle(scan: LaserScan):
    """One planning cycle through the literal reference."""
    return ref_planning_cycle(scan, POSE, PARAMS, (float(GOAL[0]), float(GOAL[1])), LEFT)


def timings(fn, scan, reps: int, warmup: int) -> np.ndarray:
    """Return ``reps`` wall-clock times of fn(scan) in seconds, after ``warmup`` calls."""
    for _ in range(warmup):
        fn(scan)
    gc.collect()
    out = np.empty(reps)
    clock = time.perf_counter
    for i in range(reps):
        t0 = clock()
        fn(scan)
        out[i] = clock() - t0
    return out


def check_agreement(scan: LaserScan):
    """Make sure both sides plan the same thing before timing them; return the core's."""
    opf, obf, blocked, pair = core_cycle(scan)
    ref, boundaries, ref_blocking, ref_pair = ref_cycle(scan)
    assert blocked is not None and ref_blocking is not None, 'the scene must block [CG]'
    assert pair.closed == ref_pair['closed'], (pair, ref_pair)
    if not pair.closed:
        assert np.allclose(pair.subgoal_xy, ref_pair['subgoal'], rtol=0.0, atol=1e-9)
    return opf, obf, pair


def print_stages():
    """Print the median of each stage of the cycle, core and reference, and their ratio."""
    print('\nper stage (median ms, core / reference = speed-up):')
    for beams in (1080, 10_000):
        scan = make_scan(beams)
        c = GOAL.tolist()
        opf, obf, blocked, _ = core_cycle(scan)
        ref = ref_obstacle_points(scan, POSE, PARAMS)
        boundaries = ref_boundaries(ref, PARAMS.rho_m)
        ref_b = next(k for k, b in enumerate(boundaries) if blocked[1] in b)
        stages = (
            ('OPF', lambda s: build_obstacle_point_field(s, POSE, PARAMS),
             lambda s: ref_obstacle_points(s, POSE, PARAMS)),
            ('OBF', lambda s: build_boundary_field(opf, PARAMS),
             lambda s: ref_boundaries(ref, PARAMS.rho_m)),
            ('blocking', lambda s: blocking_boundary(opf, obf, PARAMS, opf.center_xy, GOAL),
             lambda s: ref_hit_obstacle(ref, c[0], c[1])),
            ('subgoal', lambda s: subgoal_pair(opf, obf, PARAMS, opf.center_xy, blocked[0], LEFT),
             lambda s: ref_subgoal_pair(ref, boundaries, PARAMS.exit_clearance_m, ref_b, LEFT)))
        cells = []
        for name, core_fn, ref_fn in stages:
            core_t = np.median(timings(core_fn, scan, 300, 20))
            ref_t = np.median(timings(ref_fn, scan, REF_REPS[beams] + 2, 1))
            cells.append(f'{name} {1e3 * core_t:.3f} / {1e3 * ref_t:.2f} = {ref_t / core_t:.0f}x')
        print(f'{beams:>6}: ' + ', '.join(cells))


NAVIGATOR_STEPS = {1080: 200, 10_000: 40, 100_000: 8}


def print_navigator_steps():
    """Print the median and p99 of a whole Navigator.step (every rule on) up to 100,000 beams.

    The robot stands at POSE with the goal behind the wall, so every step plans; the range
    averager (rule 9) fills with the scans of the steps before, as on a robot at rest.
    """
    print('\nNavigator.step, default parameters, the same scene (ms):')
    for beams, steps in NAVIGATOR_STEPS.items():
        scans = [make_scan(beams, seed) for seed in range(1, steps + 1)]
        navigator = Navigator(PARAMS)
        navigator.set_goal(float(GOAL[0]), float(GOAL[1]))
        out = np.empty(steps)
        for k, scan in enumerate(scans):
            t0 = time.perf_counter()
            navigator.step(scan, POSE, 0.1)
            out[k] = time.perf_counter() - t0
        print(f'{beams:>7} beams, {steps:>3} steps: median {1e3 * np.median(out):7.2f}, '
              f'p99 {1e3 * np.percentile(out, 99):7.2f}; '
              f'{1e6 * np.median(out) / beams:.1f} us per beam')


def main(argv) -> int:
    print(f'planning cycle = OPF + OBF + blocking boundary + subgoal_pair (LEFT); '
          f'r = {PARAMS.effective_radius_m:.2f} m, 360 deg scans, goal {tuple(GOAL)}')
    header = (f'{"beams":>6} {"points":>6} {"n_B":>4} {"|B|":>4} {"core med ms":>11} '
              f'{"core p99 ms":>11} {"ref med ms":>10} {"speed-up":>9} {"reps":>10}')
    print(header)
    print('-' * len(header))
    medians = {}
    start = time.perf_counter()
    for beams in BEAMS:
        scan = make_scan(beams)
        opf, obf, pair = check_agreement(scan)
        core = timings(core_cycle, scan, CORE_REPS[beams], WARMUP)
        ref = timings(ref_cycle, scan, REF_REPS[beams], 1)
        med, p99 = np.median(core), np.percentile(core, 99)
        medians[beams] = med
        speedup = np.median(ref) / med
        print(f'{beams:>6} {opf.size:>6} {obf.count:>4} {len(pair.blocking_set):>4} '
              f'{1e3 * med:>11.3f} {1e3 * p99:>11.3f} {1e3 * np.median(ref):>10.1f} '
              f'{speedup:>8.0f}x {CORE_REPS[beams]:>5}/{REF_REPS[beams]:<4}')
    print_stages()
    print_navigator_steps()
    growth = medians[10_000] / medians[1080]
    print(f'growth 1080 -> 10000 beams: time x{growth:.2f} for beams x{10_000 / 1080:.2f} '
          f'(linear or better: {growth <= 10_000 / 1080})')
    print(f'total run {time.perf_counter() - start:.1f} s')
    if '--profile' in argv:
        scan = make_scan(1080)
        profiler = cProfile.Profile()
        profiler.enable()
        for _ in range(2000):
            core_cycle(scan)
        profiler.disable()
        pstats.Stats(profiler).sort_stats('tottime').print_stats(25)
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
