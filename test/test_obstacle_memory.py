"""The remembered obstacle field: thinning, the smallest u kept, ray clearing, the bound."""
from dataclasses import replace
import math

import numpy as np
import pytest
from scenes import box, cast, polyline

from nav_subgoal.planner import obstacle_memory
from nav_subgoal.planner.obstacle_memory import ObstacleMemory
from nav_subgoal.planner.obstacle_points import build_obstacle_point_field, ScanError
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.safety import lane_distances, segment_is_safe
from nav_subgoal.planner.types import Pose2D

P = PlannerParams()                 # r = 0.13, s = r / 8
R = P.effective_radius_m
S = P.memory_spacing_m
WALL = polyline((2.0, -3.0), (2.0, 3.0))


def see(memory, pose, segments, params=P, **kw):
    scan = cast(pose, segments, **kw)
    opf = build_obstacle_point_field(scan, pose, params)
    return memory.update(scan, opf, params), opf, scan


def test_one_point_per_thinning_cell_and_every_return_near_its_cell_point():
    memory = ObstacleMemory(P)
    _, opf, _ = see(memory, Pose2D(1.8, 0.0), WALL, beams=3600)   # returns 0.35 mm apart
    assert 0 < memory.size <= math.ceil(6.0 / S) + 1 < opf.size   # cells the wall crosses
    cells = np.floor(memory.points_xy / S).astype(int)
    assert len({tuple(c) for c in cells}) == memory.size             # one per cell
    assert np.all(np.diff(memory.keys) > 0)                          # sorted, unique keys
    d = np.hypot(opf.points_xy[:, None, 0] - memory.points_xy[None, :, 0],
                 opf.points_xy[:, None, 1] - memory.points_xy[None, :, 1]).min(axis=1)
    assert d.max() <= S * math.sqrt(2) + 1e-12
    # thinning opens no gap: along the wall the remembered points are as close as the
    # returns were, or within the cells' spacing (well below rho, so eq. 4 joins them)
    gaps = np.diff(np.sort(memory.points_xy[:, 1]))
    returns = np.diff(np.sort(opf.points_xy[:, 1]))
    near = np.sort(memory.points_xy[:, 1])[1:]
    own = np.interp(near, np.sort(opf.points_xy[:, 1])[1:], returns)
    assert np.all(gaps <= np.maximum(own, 2 * S) + 2 * S * math.sqrt(2) + 1e-12)
    assert S < 0.1 * P.rho_m


def test_the_smallest_angular_term_is_kept_and_u_follows_eq2_from_the_current_centre():
    memory = ObstacleMemory(P)
    far = Pose2D(-4.0, 0.0)
    see(memory, far, WALL)
    far_terms = memory.angular_m.copy()
    np.testing.assert_allclose(far_terms.min(), 6.0 * 2 * math.pi / 360, rtol=0.02)
    near = Pose2D(1.5, 0.0)
    see(memory, near, WALL)                  # closer: the cells it sees again get sharper
    middle = np.abs(memory.points_xy[:, 1]) < 0.3
    assert memory.angular_m[middle].max() < 0.6 * 2 * math.pi / 360 + 1e-9
    sharp = memory.angular_m.copy()
    see(memory, far, WALL)                   # far again: nothing gets blurred back
    assert np.all(memory.angular_m[middle] <= sharp[middle] + 1e-12)
    # exposed as an OPF from C: u_i = min(angular, |C O_i| - r), clamped at 0 (eq. 2)
    c = np.array([1.9, 0.0])
    field = memory.field(c, P)
    d = np.hypot(*(field.points_xy - c).T)
    np.testing.assert_allclose(field.uncertainty_m,
                               np.maximum(np.minimum(memory.angular_m, d - R), 0.0))
    assert field.uncertainty_m.min() == 0.0                # a point within r of C: contact
    # safety.py's lanes work on it unchanged
    assert segment_is_safe(field, P, np.array([1.5, -1.0]), np.array([1.5, 1.0]))
    assert not segment_is_safe(field, P, np.array([1.0, 0.0]), np.array([3.0, 0.0]))


def test_the_range_terms_of_the_parameters_are_in_the_kept_term():
    extra = P.with_changes(range_noise_sigma_m=0.007)       # 3 sigma = 0.021 m
    memory = ObstacleMemory(extra)
    see(memory, Pose2D(1.0, 0.0), WALL, params=extra)
    assert memory.angular_m.min() >= 0.02


def test_each_return_keeps_its_own_noise_term_and_its_place_keeps_the_first_readings():
    told = P.with_changes(range_noise_sigma_m=0.02)          # one reading's 3 sigma = 0.06 m
    memory = ObstacleMemory(told)
    pose = Pose2D(1.0, 0.0)
    scan = cast(pose, WALL)
    opf = build_obstacle_point_field(scan, pose, told)
    assert opf.noise_margin_m is None                        # not averaged: one reading's
    memory.update(scan, opf, told)
    np.testing.assert_allclose(memory.noise_margin_m, 0.06)
    first_xy, first_terms = memory.points_xy.copy(), memory.angular_m.copy()
    # rule 9's averages (k sigma / sqrt(n)): a sharper term, the place and its margin as kept
    averaged = replace(opf, noise_margin_m=np.full(opf.size, 0.015))
    memory.update(scan, averaged, told)
    np.testing.assert_allclose(memory.points_xy, first_xy)
    np.testing.assert_allclose(memory.angular_m, first_terms - 0.045, atol=1e-12)
    np.testing.assert_allclose(memory.noise_margin_m, 0.06)
    # a cell first seen averaged keeps that reading's term and margin
    fresh = ObstacleMemory(told)
    fresh.update(scan, averaged, told)
    np.testing.assert_allclose(fresh.noise_margin_m, 0.015)
    np.testing.assert_allclose(fresh.angular_m, first_terms - 0.045, atol=1e-12)
    # untold, every margin is 0 and the term is the paper's r_i delta
    plain = ObstacleMemory(P)
    see(plain, pose, WALL)
    assert np.all(plain.noise_margin_m == 0.0) and plain.noise_margin_m.size == plain.size


def test_a_moved_obstacle_is_cleared_and_nodes_behind_it_stay():
    memory = ObstacleMemory(P)
    crate = box(0.8, -0.2, 1.2, 0.2)
    pose = Pose2D(0.0, 0.0)
    see(memory, pose, np.concatenate((WALL, crate)))
    on_crate = np.abs(memory.points_xy[:, 0] - 0.8) < 0.05
    assert on_crate.sum() > 5
    wall_behind = memory.points_xy[:, 0] > 1.99
    update, _, _ = see(memory, pose, WALL)   # the crate is gone: the beams pass through
    assert not (np.abs(memory.points_xy[:, 0] - 0.8) < 0.05).any()
    assert update.cleared >= on_crate.sum() and update.removed_keys.size >= on_crate.sum()
    assert (memory.points_xy[:, 0] > 1.99).sum() >= wall_behind.sum()   # the wall stays


def test_invalid_beams_clear_nothing_and_no_return_clears_up_to_range_max():
    pose = Pose2D(0.0, 0.0)
    memory = ObstacleMemory(P)
    see(memory, pose, WALL)
    before = memory.size
    update, _, scan = see(memory, pose, np.zeros((0, 2, 2)))     # nothing there now: +inf
    assert update.cleared == before and memory.size == 0
    n = len(scan.ranges_m)
    for ranges, range_max in ((np.full(n, np.nan), scan.range_max_m),          # invalid
                              (np.full(n, 0.5 * scan.range_min_m), scan.range_max_m),
                              (np.full(n, np.inf), 1.5)):   # no return, but only to 1.5 m
        memory = ObstacleMemory(P)
        see(memory, pose, WALL)
        if not np.isinf(ranges).any():             # every reading invalid: refused (issue 11)
            with pytest.raises(ScanError, match='invalid'):
                build_obstacle_point_field(replace(scan, ranges_m=ranges), pose, P)
            ranges = ranges.copy()
            ranges[0] = np.inf                     # one usable beam: the scan is used
        blank = replace(scan, ranges_m=ranges, range_max_m=range_max)
        result = memory.update(blank, build_obstacle_point_field(blank, pose, P), P)
        assert result.cleared == 0 and memory.size == before


def test_a_single_dropout_next_to_a_return_does_not_open_the_wall():
    pose = Pose2D(0.0, 0.0)
    memory = ObstacleMemory(P)
    _, _, scan = see(memory, pose, WALL)
    before = memory.size
    ranges = np.asarray(scan.ranges_m).copy()
    ranges[::2] = np.nan                                   # every other beam drops out
    holes = replace(scan, ranges_m=ranges)
    result = memory.update(holes, build_obstacle_point_field(holes, pose, P), P)
    assert result.cleared == 0 and memory.size == before


def test_a_wall_seen_at_a_grazing_angle_is_not_cleared():
    memory = ObstacleMemory(P)
    wall = polyline((-3.0, 0.5), (6.0, 0.5))
    see(memory, Pose2D(0.0, -1.0), wall)          # seen from the side
    kept = memory.size
    update, _, _ = see(memory, Pose2D(-2.9, 0.45 - R), wall)   # now almost along it
    assert update.cleared <= 0.02 * kept


def test_the_radius_and_the_budget_bound_the_memory():
    params = P.with_changes(memory_radius_m=3.0)
    memory = ObstacleMemory(params)
    see(memory, Pose2D(0.0, 0.0), WALL, params=params)
    seen = memory.size
    far = Pose2D(-20.0, 0.0)
    for _ in range(obstacle_memory.RADIUS_TRIM_EVERY):
        see(memory, far, np.zeros((0, 2, 2)), params=params)
    assert memory.size == 0 and seen > 0
    budget = P.with_changes(memory_max_points=50)
    memory = ObstacleMemory(budget)
    pose = Pose2D(0.0, 0.0)
    see(memory, pose, np.concatenate((WALL, polyline((-5.0, -3.0), (-5.0, 3.0)))),
        params=budget)
    assert 0 < memory.size <= 50
    d = np.hypot(*memory.points_xy.T)
    assert d.max() < 2.5                     # the nearest were kept: all on the near wall


def test_an_update_reads_only_the_points_within_range_of_the_sensor(monkeypatch):
    """O(beams + points within range): far points are never gathered (binary search)."""
    memory = ObstacleMemory(P)
    for x in np.arange(0.0, 60.0, 6.0):      # ten rooms far apart, each seen once
        see(memory, Pose2D(x, 0.0), box(x - 1.0, -1.0, x + 1.0, 1.0), max_range_m=2.0)
    total = memory.size
    gathered = []
    original = memory.indices_in_coarse
    monkeypatch.setattr(memory, 'indices_in_coarse',
                        lambda cells: gathered.append(original(cells)) or gathered[-1])
    see(memory, Pose2D(0.0, 0.0), box(-1.0, -1.0, 1.0, 1.0), max_range_m=2.0)
    assert sum(g.size for g in gathered) < 0.2 * total
    assert memory.size == total


def test_a_scan_that_does_not_match_its_field_is_refused():
    memory = ObstacleMemory(P)
    _, opf, scan = see(memory, Pose2D(), WALL)
    other = replace(scan, ranges_m=np.asarray(scan.ranges_m)[:-1])
    try:
        memory.update(other, opf, P)
    except ValueError as error:
        assert 'beams' in str(error)
    else:
        raise AssertionError('a mismatched scan was accepted')


def test_clear_forgets_everything():
    memory = ObstacleMemory(P)
    see(memory, Pose2D(), WALL)
    stamp = memory.update_index
    cells = memory.coarse_cells_of(memory.points_xy)
    memory.clear()
    assert memory.size == 0 and memory.changed_since(cells, stamp, inserted=False)


def cluttered_memory():
    """Return a memory of two crates and two walls seen from three poses."""
    memory = ObstacleMemory(P)
    scene = np.concatenate((box(1.0, 1.0, 1.6, 1.4), box(-2.0, -1.5, -1.2, -0.4), WALL,
                            polyline((-3.0, 2.5), (1.0, 2.8))))
    for pose in (Pose2D(0.0, 0.0), Pose2D(-0.5, 1.5), Pose2D(0.5, -1.5)):
        see(memory, pose, scene, beams=1080)
    return memory


def test_points_near_positions_and_lanes_are_all_found():
    """pairs_near and lane_indices: supersets of the points within reach, each point once."""
    memory = cluttered_memory()
    pts = memory.points_xy
    rng = np.random.default_rng(3)
    xy = rng.uniform(-3.5, 3.5, (400, 2))
    for reach in (0.0, 0.05, 0.2, 0.7, 1.3):
        query, idx = memory.pairs_near(xy, reach)
        assert (np.diff(query) >= 0).all()
        found = set(zip(query.tolist(), idx.tolist()))
        assert len(found) == query.size                       # no pair twice
        d = np.hypot(xy[:, None, 0] - pts[None, :, 0], xy[:, None, 1] - pts[None, :, 1])
        assert set(zip(*np.nonzero(d <= reach))) <= found
    for _ in range(200):
        a, b = rng.uniform(-3.5, 3.5, (2, 2))
        if rng.random() < 0.1:
            b = a.copy()                                      # a lane of length 0
        reach = rng.uniform(0.0, 1.5)
        idx = memory.lane_indices(a, b, reach)
        near = np.flatnonzero(lane_distances(pts, a, b) <= reach)
        assert np.isin(near, idx).all() and np.unique(idx).size == idx.size
        np.testing.assert_allclose(
            obstacle_memory.lane_sq_distances(pts[:, 0], pts[:, 1], a[0], a[1], b[0], b[1]),
            lane_distances(pts, a, b) ** 2, atol=1e-12)


def test_the_safe_prefix_of_a_lane_is_where_the_first_point_meets_it():
    # lane_prefix_share against the lane test itself: every prefix shorter than the share is
    # safe, a prefix a little longer is not (or the share is the whole segment)
    from nav_subgoal.planner.obstacle_memory import lane_prefix_share, lane_sq_distances
    rng = np.random.default_rng(7)

    def safe(px, py, l2, ax, ay, bx, by):
        return bool((lane_sq_distances(px, py, ax, ay, bx, by) >= l2).all())

    cases = 0
    for _ in range(300):
        n = int(rng.integers(1, 30))
        px, py = rng.uniform(-2, 4, n), rng.uniform(-2, 2, n)
        l2 = rng.uniform(0.05, 0.6, n) ** 2
        ax, ay, bx, by = 0.0, 0.0, *rng.uniform(0.5, 3.0, 2)
        t = lane_prefix_share(px, py, l2, ax, ay, bx, by)
        assert 0.0 <= t <= 1.0
        for k in np.linspace(0.0, 1.0, 11)[:-1] * t:               # shorter: safe
            if k > 0:
                assert safe(px, py, l2, ax, ay, ax + k * bx, ay + k * by), (t, k)
        if t < 1.0:
            u = min(t + 1e-6, 1.0)
            assert not safe(px, py, l2, ax, ay, ax + u * bx, ay + u * by), t
            cases += 1
    assert cases > 50                       # most draws block the segment somewhere
    # a point behind A, beyond its limit, blocks nothing; one within it blocks at once
    assert lane_prefix_share(np.array([-1.0]), np.array([0.0]), np.array([0.25]),
                             0.0, 0.0, 2.0, 0.0) == 1.0
    assert lane_prefix_share(np.array([-0.1]), np.array([0.0]), np.array([0.25]),
                             0.0, 0.0, 2.0, 0.0) == 0.0
