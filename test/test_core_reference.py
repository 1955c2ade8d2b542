"""The vectorised planner core against the literal reference (test/reference_impl.py).

2000 seeded random scans (50-400 beams; 180, 270, 360 degrees and other fields of view;
negative increments; an off-centre, rotated sensor; clutter of circles and segments; NaN,
+-inf and out-of-range readings; exact range_min / range_max readings). For each scan the
core and the reference must give the same obstacle points and beam indices, u_i to 1e-12, the
same boundary partition, the same HitObst point, the same match, the same exits to 1e-9 and
the same subgoal-obstacle pairs; every subgoal the core returns must be safe for every point
of its scan under the reference lane test. Comparisons that a floating-point tie decides
(a margin below 1e-9, coincident points) are let through; the one structural tie, a point
whose expanded circle passes through C (eq. 2's second term), is decided exactly by the
reference (see reference_impl.ref_unsafe) and must be decided the same way by the core.

Case k is rebuilt by ``make_case(k)``; a failure message names k and what differed.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
import pytest
from reference_impl import (
    cast_ranges,
    LEFT,
    ref_boundaries,
    ref_boundary_exit,
    ref_hit_obstacle,
    ref_lane_distance,
    ref_match,
    ref_obstacle_points,
    ref_partition_margin,
    ref_point_exit,
    ref_projection,
    ref_segment_safe,
    ref_subgoal_pair,
    RIGHT,
)

from nav_subgoal.planner.boundaries import build_boundary_field
from nav_subgoal.planner.exits import boundary_exits, point_exits
from nav_subgoal.planner.obstacle_points import build_obstacle_point_field
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.safety import hit_obstacle, match_boundary, segment_is_safe
from nav_subgoal.planner.subgoals import subgoal_pair
from nav_subgoal.planner.types import LaserScan, Pose2D

CASES = 2000
SEED = 573
TIE = 1e-9          # below this margin a comparison is a floating-point coin toss
EXIT_TOL = 1e-9
U_TOL = 1e-12


def exit_tolerance(ref, i, eps: float = 0.0) -> float:
    """EXIT_TOL, widened where the tangent from C is ill-conditioned (|C O_i| ~ r + u_i).

    The core and the reference compute |C O_i| with different, exact formulas (law of
    cosines; subtracted odom coordinates), which agree to an absolute e of a few ulps of the
    coordinates. The tangent half-angle asin(R / d) then moves by about e / |C T|, and by at
    most sqrt(2 e / d) as |C T| -> 0 (a circle through C, eq. 2's second term); the exit lies
    d + eps from C.
    """
    d = math.hypot(ref.xs[i] - ref.cx, ref.ys[i] - ref.cy)
    e = 1e-15 * (abs(ref.cx) + abs(ref.cy) + d + 1.0)
    tangent = math.sqrt(max(d * d - ref.expanded(i) ** 2, 0.0))
    angle = min(math.sqrt(2.0 * e / d) if d > 0.0 else math.inf,
                e / tangent if tangent > 0.0 else math.inf)
    return EXIT_TOL + 4.0 * angle * max(d + eps, 1.0)


@dataclass
class Case:
    """One random scan with everything both sides computed from it."""

    k: int
    scan: LaserScan
    pose: Pose2D
    params: PlannerParams
    goal: tuple
    probes: list            # (x, y, u_hat) points for eq. 9
    opf: object = None      # core
    obf: object = None
    ref: object = None      # reference
    ref_b: list = None
    rho: float = 0.0


def _random_params(rng) -> PlannerParams:
    body = rng.uniform(0.05, 0.3)
    clearance = rng.choice([0.0, rng.uniform(0.0, 0.1)])
    r = body + clearance
    mount = rng.random() < 0.7
    return PlannerParams(
        body_radius_m=body, safety_clearance_m=clearance,
        exit_clearance_m=rng.uniform(0.001, min(0.1, 0.9 * r)),
        rho_factor=rng.uniform(1.0, 3.0),
        extra_range_uncertainty_m=0.0 if rng.random() < 0.7 else rng.uniform(0.0, 0.05),
        laser_x_m=rng.uniform(-0.7, 0.7) * body if mount else 0.0,  # on the body
        laser_y_m=rng.uniform(-0.7, 0.7) * body if mount else 0.0,
        laser_yaw_rad=rng.uniform(-math.pi, math.pi) if rng.random() < 0.6 else 0.0)


def _random_angles(rng, n):
    """Return (angle_min, increment) of a random scan geometry, ccw or reversed."""
    fov = rng.choice(['180', '270', '360', '360-closed', 'other'], p=[.2, .2, .35, .1, .15])
    if fov == '360':
        inc = 2.0 * math.pi / n            # the beam after the last one is the first
    elif fov == '360-closed':
        inc = 2.0 * math.pi / (n - 1)      # first and last beams point the same way
    else:
        degrees = {'180': 180.0, '270': 270.0}.get(fov, rng.uniform(20.0, 350.0))
        inc = math.radians(degrees) / (n - 1)
    angle_min = rng.uniform(-math.pi, math.pi) if rng.random() < 0.5 else -0.5 * inc * (n - 1)
    if rng.random() < 0.3:  # a reversed scanner: the same beams listed clockwise
        angle_min, inc = angle_min + inc * (n - 1), -inc
    return angle_min, inc


def _random_clutter(rng, c, r):
    """Return circles and segments around C; clear of the robot unless it is crowded."""
    circles, segments = [], []
    clear = 0.0 if rng.random() < 0.1 else 1.05 * r  # sometimes crowd the robot (contact)
    while len(circles) < 2 or rng.random() < 0.85:
        d, a, rad = rng.uniform(0.3, 6.0), rng.uniform(-math.pi, math.pi), rng.uniform(0.03, 1.0)
        if d - rad >= clear:
            circles.append((c[0] + d * math.cos(a), c[1] + d * math.sin(a), rad))
    while len(segments) < 1 or rng.random() < 0.8:
        d, a = rng.uniform(0.3, 6.0), rng.uniform(-math.pi, math.pi)
        length, b = rng.uniform(0.1, 5.0), rng.uniform(-math.pi, math.pi)
        mx, my = c[0] + d * math.cos(a), c[1] + d * math.sin(a)
        hx, hy = 0.5 * length * math.cos(b), 0.5 * length * math.sin(b)
        if ref_lane_distance(c[0], c[1], mx - hx, my - hy, mx + hx, my + hy) >= clear:
            segments.append((mx - hx, my - hy, mx + hx, my + hy))
    if rng.random() < 0.1:  # a room around the robot: full-circle rings and closed outcomes
        s = rng.uniform(1.0, 4.0)
        corners = [(c[0] + s * x, c[1] + s * y) for x, y in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        segments += [(*corners[i], *corners[(i + 1) % 4]) for i in range(4)]
    return circles, segments


def _corrupt(rng, ranges, range_min, range_max):
    """Replace a random fraction of readings by REP 117 and out-of-range values."""
    bad = np.flatnonzero(rng.random(ranges.size) < rng.choice([0.0, 0.05, 0.3]))
    at_min = 0.2 if rng.random() < 0.1 else 0.0  # valid returns at the sensor: contact
    kinds = rng.choice(8, bad.size, p=np.array([1, 1, 1, 1, 1, 1, at_min, 1]) / (7 + at_min))
    values = np.choose(kinds, [
        np.full(bad.size, np.nan), np.full(bad.size, np.inf), np.full(bad.size, -np.inf),
        range_min - rng.uniform(1e-12, max(range_min, 1e-9), bad.size),  # just below min
        np.full(bad.size, range_max),
        range_max + rng.uniform(0.0, 5.0, bad.size), np.full(bad.size, range_min),
        -rng.uniform(0.0, 1.0, bad.size)])
    ranges[bad] = values
    return ranges


def make_case(k: int) -> Case:
    """Build random case k (deterministic)."""
    rng = np.random.default_rng([SEED, k])
    params = _random_params(rng)
    pose = Pose2D(rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-math.pi, math.pi))
    n = int(rng.integers(50, 401))
    angle_min, inc = _random_angles(rng, n)
    range_min = rng.choice([0.0, rng.uniform(0.0, 0.2)])
    range_max = rng.uniform(2.0, 12.0)
    c = (pose.x_m, pose.y_m)
    circles, segments = _random_clutter(rng, c, params.effective_radius_m)
    sensor = pose.compose(Pose2D(params.laser_x_m, params.laser_y_m, params.laser_yaw_rad))
    angles = sensor.yaw_rad + angle_min + inc * np.arange(n)
    ranges = cast_ranges((sensor.x_m, sensor.y_m), angles, circles, segments)
    ranges = ranges + rng.normal(0.0, rng.choice([0.0, 0.005, 0.02]), n)
    ranges = _corrupt(rng, ranges, range_min, range_max)
    scan = LaserScan(angle_min, inc, range_min, range_max, ranges)
    finite = np.flatnonzero(np.isfinite(ranges) & (ranges >= range_min) & (ranges < range_max))
    if finite.size and rng.random() < 0.8:  # aim past a return: [CG] is usually blocked
        j = rng.choice(finite)
        o = np.array([sensor.x_m, sensor.y_m]) + ranges[j] * np.array(
            [math.cos(angles[j]), math.sin(angles[j])])
        goal = tuple(np.array(c) + (o - c) * rng.uniform(1.05, 3.0))
    else:
        goal = (c[0] + rng.uniform(-8, 8), c[1] + rng.uniform(-8, 8))
    probes = [(c[0] + rng.uniform(-6, 6), c[1] + rng.uniform(-6, 6), rng.uniform(0.0, 0.05))]
    for j in rng.choice(finite, min(3, finite.size), replace=False) if finite.size else ():
        o = np.array([sensor.x_m, sensor.y_m]) + ranges[j] * np.array(
            [math.cos(angles[j]), math.sin(angles[j])])
        probes.append((*(o + rng.normal(0.0, 0.3, 2)), rng.uniform(0.0, 0.05)))
    return Case(k, scan, pose, params, goal, probes)


@pytest.fixture(scope='module')
def cases():
    """Build all cases, with the core's and the reference's OPF and OBF."""
    built = []
    for k in range(CASES):
        case = make_case(k)
        case.opf = build_obstacle_point_field(case.scan, case.pose, case.params)
        case.obf = build_boundary_field(case.opf, case.params)
        case.ref = ref_obstacle_points(case.scan, case.pose, case.params)
        case.rho = case.params.rho_factor * (case.params.body_radius_m
                                              + case.params.safety_clearance_m)
        case.ref_b = ref_boundaries(case.ref, case.rho)
        built.append(case)
    return built


def _core_partition(case):
    return [tuple(int(b) for b in case.opf.beam_index[m]) for m in case.obf.boundaries]


def _ref_partition(case):
    return [tuple(case.ref.beams[i] for i in b) for b in case.ref_b]


def _comparable(case) -> bool:
    """Return True when the partition is not decided by a floating-point tie."""
    return ref_partition_margin(case.ref, case.rho) > TIE


def _report(failures, what, total):
    assert not failures, f'{len(failures)} of {total} {what} differ:\n' + '\n'.join(failures[:20])


def test_obstacle_points_match_reference(cases):
    failures = []
    for case in cases:
        opf, ref = case.opf, case.ref
        if list(opf.beam_index) != ref.beams:
            failures.append(f'case {case.k}: beams core {list(opf.beam_index)} ref {ref.beams}')
            continue
        if ref.full_circle != opf.full_circle:
            failures.append(f'case {case.k}: full circle core {opf.full_circle}')
        if len(ref):
            dp = np.abs(opf.points_xy - np.column_stack((ref.xs, ref.ys))).max()
            du = np.abs(opf.uncertainty_m - np.array(ref.us)).max()
            if dp > 1e-12 or du > U_TOL:
                failures.append(f'case {case.k}: |dO| {dp:.3g} |du| {du:.3g}')
        if not np.all(opf.uncertainty_m >= 0.0):
            failures.append(f'case {case.k}: negative u_i')
    _report(failures, 'obstacle point fields', len(cases))


def test_boundary_partitions_match_reference(cases):
    failures, skipped, compared = [], 0, 0
    for case in cases:
        if not _comparable(case):
            skipped += 1
            continue
        compared += 1
        core, ref = _core_partition(case), _ref_partition(case)
        if {frozenset(b) for b in core} != {frozenset(b) for b in ref}:
            failures.append(f'case {case.k}: core {core}\n   ref {ref}')
        elif core != ref:  # same sets: the ccw order inside each boundary must agree too
            failures.append(f'case {case.k}: boundary order core {core}\n   ref {ref}')
    assert skipped <= CASES // 100
    _report(failures, 'partitions', compared)


def _hit_agrees(case, core_hit, ref_hit, gx, gy, members=None, open_lane=False) -> bool:
    """Return True if the hits agree, or differ only through a floating-point tie."""
    if core_hit == ref_hit:
        return True
    ref = case.ref
    pool = range(len(ref)) if members is None else members
    for i in pool:  # a point on the edge of its lane may fall either way...
        if ref.through_c[i] and ref_projection(ref, i, gx, gy) <= 0.0:
            continue  # ...except on a circle through C, which ref_unsafe decides exactly
        d = ref_lane_distance(ref.xs[i], ref.ys[i], ref.cx, ref.cy, gx, gy, open_lane)
        if abs(d - ref.expanded(i)) <= TIE:
            return True
    if core_hit is None or ref_hit is None:
        return False
    return abs(ref_projection(ref, core_hit, gx, gy) - ref_projection(ref, ref_hit, gx, gy)) \
        <= TIE


def test_hit_obstacle_matches_reference(cases):
    failures, hits = [], 0
    for case in cases:
        c = case.opf.center_xy
        for g, open_lane in ((case.goal, False), (case.goal, True), (case.probes[0][:2], False)):
            core_hit = hit_obstacle(case.opf, case.params, c, np.array(g), open_lane=open_lane)
            ref_hit = ref_hit_obstacle(case.ref, g[0], g[1], open_lane=open_lane)
            hits += ref_hit is not None
            if not _hit_agrees(case, core_hit, ref_hit, g[0], g[1], open_lane=open_lane):
                failures.append(f'case {case.k}: HitObst to {g} (open {open_lane}): '
                                f'core {core_hit} ref {ref_hit}')
    assert hits > CASES  # most goals are blocked
    _report(failures, 'HitObst results', 3 * len(cases))


def test_match_matches_reference(cases):
    failures, matched = [], 0
    for case in cases:
        if not _comparable(case):
            continue
        ref_parts = _ref_partition(case)
        core_parts = _core_partition(case)
        for x, y, u_hat in case.probes:
            core = match_boundary(case.opf, case.obf, case.params, np.array([x, y]), u_hat)
            matching, nearest = ref_match(case.ref, case.ref_b, case.rho, x, y, u_hat)
            core_b = None if core is None else frozenset(core_parts[core])
            ref_b = None if nearest is None else frozenset(ref_parts[nearest])
            matched += nearest is not None
            if core_b != ref_b:
                ref = case.ref
                edge = any(abs(math.hypot(ref.xs[i] - x, ref.ys[i] - y)
                               - (case.rho + ref.us[i] + u_hat)) <= TIE for i in range(len(ref)))
                if not edge:
                    failures.append(f'case {case.k}: match of ({x}, {y}, {u_hat}): core '
                                    f'{core} ref {nearest} (matching {matching})')
    assert matched > CASES
    _report(failures, 'matches', len(cases))


def test_point_exits_match_reference(cases):
    failures, count = [], 0
    for case in cases:
        opf, ref, eps = case.opf, case.ref, case.params.exit_clearance_m
        if not len(ref):
            continue
        radii = opf.expanded_radius_m(case.params)
        for side in (LEFT, RIGHT):
            exits, phi = point_exits(opf.center_xy, opf.points_xy, radii, eps, side)
            for i in range(len(ref)):
                count += 1
                ex, ey, rphi = ref_point_exit(ref.cx, ref.cy, ref.xs[i], ref.ys[i],
                                              ref.expanded(i), eps, side)
                dphi = abs(math.remainder(float(phi[i]) - rphi, 2.0 * math.pi))
                if max(abs(exits[i, 0] - ex), abs(exits[i, 1] - ey),
                       dphi) > exit_tolerance(ref, i):
                    failures.append(f'case {case.k}: point {i} side {side}: core '
                                    f'{exits[i]} ref {(ex, ey)}')
    _report(failures, 'point exits', count)


def _core_boundary_number(case, ref_number):
    beams = frozenset(case.ref.beams[i] for i in case.ref_b[ref_number])
    parts = _core_partition(case)
    return next(k for k, b in enumerate(parts) if frozenset(b) == beams)


def test_boundary_exits_match_reference(cases):
    failures, count = [], 0
    for case in cases:
        if not _comparable(case):
            continue
        eps = case.params.exit_clearance_m
        for number, boundary in enumerate(case.ref_b):
            k = _core_boundary_number(case, number)
            for side in (LEFT, RIGHT):
                count += 1
                exits = boundary_exits(case.opf, case.obf, case.params, case.opf.center_xy, k)
                core = exits[0 if side == LEFT else 1]
                ex, ey, i, phi = ref_boundary_exit(case.ref, boundary, eps, side)
                dphi = abs(math.remainder(core.bearing_rad - phi, 2.0 * math.pi))
                if core.obstacle_index != i:  # allowed only for a tie of tangent bearings
                    other = ref_boundary_exit(case.ref, [core.obstacle_index], eps, side)
                    if abs(math.remainder(other[3] - phi, 2.0 * math.pi)) > TIE:
                        failures.append(f'case {case.k}: boundary {number} side {side}: '
                                        f'core point {core.obstacle_index}, ref point {i}')
                    continue
                dxy = max(abs(core.exit_xy[0] - ex), abs(core.exit_xy[1] - ey))
                if max(dphi, dxy) > exit_tolerance(case.ref, i):
                    failures.append(f'case {case.k}: boundary {number} side {side}: core '
                                    f'{core.exit_xy} bearing {core.bearing_rad} / ref '
                                    f'{(ex, ey)} bearing {phi}')
    _report(failures, 'boundary exits', count)


def _pairs(case):
    """Yield (side, core pair, ref pair) for every case whose [CG] is blocked."""
    c = case.opf.center_xy
    hit = hit_obstacle(case.opf, case.params, c, np.array(case.goal))
    if hit is None:
        return
    blocking = int(case.obf.labels[hit])
    ref_blocking = next(n for n, b in enumerate(case.ref_b) if hit in b)
    for side in (LEFT, RIGHT):
        core = subgoal_pair(case.opf, case.obf, case.params, c, blocking, side)
        ref = ref_subgoal_pair(case.ref, case.ref_b, case.params.exit_clearance_m,
                               ref_blocking, side)
        yield side, core, ref


STATS = {}


def test_every_subgoal_is_safe_for_every_point(cases):
    failures, checked, closed = [], 0, 0
    for case in cases:
        if not _comparable(case):
            continue
        for side, core, _ in _pairs(case):
            if core.closed:
                closed += 1
                continue
            checked += 1
            s = core.subgoal_xy
            if not ref_segment_safe(case.ref, s[0], s[1]):
                ref = case.ref
                worst = min(ref_lane_distance(ref.xs[i], ref.ys[i], ref.cx, ref.cy, s[0], s[1])
                            - ref.expanded(i) for i in range(len(ref)))
                failures.append(f'case {case.k} side {side}: subgoal {s} enters a lane by '
                                f'{-worst:.3g} m')
    STATS.update(safe_checked=checked, closed=closed)
    assert checked > CASES // 2
    _report(failures, 'subgoals', checked)


def _same_point(case, i, j) -> bool:
    """Return True for one point, or two coincident ones (beams at range 0 tie exactly)."""
    ref = case.ref
    return i == j or math.hypot(ref.xs[i] - ref.xs[j], ref.ys[i] - ref.ys[j]) <= TIE


def _subgoal_tolerance(case, s) -> float:
    """Return exit_tolerance for the point whose exit (either side) subgoal S is."""
    opf, eps = case.opf, case.params.exit_clearance_m
    radii = opf.expanded_radius_m(case.params)
    best, best_d = 0, math.inf
    for side in (LEFT, RIGHT):
        exits, _ = point_exits(opf.center_xy, opf.points_xy, radii, eps, side)
        gaps = np.hypot(exits[:, 0] - s[0], exits[:, 1] - s[1])
        i = int(np.argmin(gaps))
        if gaps[i] < best_d:
            best, best_d = i, float(gaps[i])
    return exit_tolerance(case.ref, best, eps)


def test_subgoal_pairs_match_literal_algorithm(cases):
    failures, compared, view_ahead, joined = [], 0, 0, 0
    for case in cases:
        if not _comparable(case):
            continue
        parts = _ref_partition(case)
        core_parts = _core_partition(case)
        for side, core, ref in _pairs(case):
            compared += 1
            core_set = [frozenset(core_parts[b]) for b in core.blocking_set]
            ref_set = [frozenset(parts[b]) for b in ref['blocking_set']]
            view_ahead += bool(ref['view_ahead'])
            joined += len(ref_set) > 1
            same = core.closed == ref['closed'] and core_set == ref_set
            if same and not core.closed:
                s = ref['subgoal']
                same = (max(abs(core.subgoal_xy[0] - s[0]), abs(core.subgoal_xy[1] - s[1]))
                        <= _subgoal_tolerance(case, s) and core.view_ahead == ref['view_ahead']
                        and _same_point(case, core.obstacle_index, ref['obstacle']))
            if not same:
                failures.append(f'case {case.k} side {side}: core closed {core.closed} S '
                                f'{core.subgoal_xy} O {core.obstacle_index} B {core_set} / '
                                f'ref {ref}')
    STATS.update(pairs=compared, view_ahead=view_ahead, joined=joined)
    assert compared > CASES
    _report(failures, 'subgoal pairs', compared)


def test_a_circle_through_c_leaves_paths_away_from_it_safe():
    """Eq. 2's second term puts C on the circle (O, r + u): leaving C away from O is safe.

    r = 0.13 m, 36 beams: a return at 0.135 m has r_i delta = 0.0236 > |C O| - r = 0.005, so
    r + u = |C O| = 0.135 exactly (paper and core). Moving straight away from O keeps the
    distance |C O| = r + u from [CS]: O is on the lane's edge, not in it (Sec. 3, strict <),
    so [CS] is safe and [CG] has no first hit. Rounding must not decide this (the reference
    decides it exactly; the random cases above show closed outcomes it causes).
    """
    params = PlannerParams()
    ranges = np.full(36, np.inf)
    ranges[1] = 0.135
    scan = LaserScan(0.0, 2.0 * math.pi / 36, 0.0, 10.0, ranges)
    opf = build_obstacle_point_field(scan, Pose2D(), params)
    ref = ref_obstacle_points(scan, Pose2D(), params)
    assert ref.through_c == [True]
    assert opf.expanded_radius_m(params)[0] == opf.distance_m[0] == 0.135
    c = opf.center_xy
    away = c - 0.5 * (opf.points_xy[0] - c)
    assert ref_segment_safe(ref, away[0], away[1])
    assert ref_hit_obstacle(ref, away[0], away[1]) is None
    assert segment_is_safe(opf, params, c, away), 'core: [CS] away from O is unsafe'
    assert hit_obstacle(opf, params, c, away) is None, 'core: a first hit behind the robot'


def test_cases_cover_the_interesting_inputs(cases):
    """The random scans reach every branch the comparisons are meant to exercise."""
    reversed_scans = sum(c.scan.angle_increment_rad < 0 for c in cases)
    wraps = sum(c.ref.full_circle and len(c.ref_b) > 1 and c.ref_b[0][0] != 0 for c in cases)
    rings = sum(len(c.ref_b) == 1 and c.ref.full_circle and len(c.ref) > 2 for c in cases)
    contact = sum(any(d < c.ref.radius for d in c.ref.dists) for c in cases)
    invalid = sum(c.opf.invalid_count > 0 for c in cases)
    at_max = sum(bool(np.any(c.scan.ranges_m == c.scan.range_max_m)) for c in cases)
    assert reversed_scans > 300 and wraps > 100 and contact > 20 and invalid > 1000
    assert at_max > 100 and rings >= 1
    if STATS:
        assert STATS['closed'] > 5 and STATS['view_ahead'] > 100 and STATS['joined'] > 50
