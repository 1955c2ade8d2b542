"""The bench's ground truth and world families: hand-known optima, labels, determinism."""
import math

import numpy as np
import pytest

from nav_subgoal.bench import gridsearch
from nav_subgoal.bench.optimum import (
    AMBIGUOUS,
    ground_truth,
    REACHABLE,
    shortest_path,
    UNREACHABLE,
)
from nav_subgoal.bench.worlds import (
    FAMILIES,
    generate_case,
    rectangle,
    STRESS_KINDS,
    suite_plan,
    thick_segment,
)
from nav_subgoal.planner.types import Pose2D
from nav_subgoal.sim.world import World


def box_world(polygons, start, goal, bounds=(0.0, 0.0, 10.0, 6.0), circles=()):
    return World(bounds=bounds, polygons=polygons, circles=np.asarray(circles).reshape(-1, 3),
                 start=Pose2D(*start, 0.0), goal=goal, walls=True)


def around_corners(s, corner, radius, straight):
    """Length of the symmetric shortest path that passes over two corner circles.

    From s, tangent to the circle of ``radius`` about ``corner``, along its arc to its top,
    ``straight`` metres level, then the mirror image to the goal.
    """
    d = math.hypot(s[0] - corner[0], s[1] - corner[1])
    psi = math.atan2(s[1] - corner[1], s[0] - corner[0]) % (2 * math.pi)
    arc = psi - math.acos(radius / d) - math.pi / 2
    return 2 * (math.sqrt(d * d - radius * radius) + radius * arc) + straight


def truth(world, body=0.2, clearance=0.03, tol=0.05, margin=0.02, res=0.02):
    return ground_truth(world, world.start.xy, world.goal, body_radius_m=body,
                        effective_radius_m=body + clearance, goal_tolerance_m=tol,
                        margin_m=margin, resolution_m=res)


def check_path(world, path, radius, start, goal, tol):
    assert np.allclose(path[0], start)
    assert math.hypot(*(path[-1] - np.asarray(goal))) <= tol + 1e-9
    seg = np.concatenate([a + np.linspace(0, 1, 50)[:, None] * (b - a)
                          for a, b in zip(path[:-1], path[1:])])
    assert not world.disc_overlaps(seg, radius).any()


def test_straight_corridor_optimum_is_the_straight_line():
    world = World(bounds=(0.0, 0.0, 10.0, 1.0), start=Pose2D(0.5, 0.5, 0.0), goal=(9.5, 0.5),
                  walls=True)
    t = truth(world, tol=0.0)
    assert t.verdict == REACHABLE
    assert t.optimum_m == pytest.approx(9.0, abs=0.03)
    check_path(world, t.path_xy, 0.2, (0.5, 0.5), (9.5, 0.5), 0.0)


def test_one_square_obstacle_optimum_goes_round_its_inflated_corners():
    square = rectangle(4.5, 2.5, 5.5, 3.5)
    world = box_world([square], (2.0, 3.0), (8.0, 3.0))
    t = truth(world, body=0.25, tol=0.0)
    exact = around_corners((2.0, 3.0), (4.5, 3.5), 0.25, 1.0)
    assert t.verdict == REACHABLE
    assert exact - 1e-3 <= t.optimum_m <= exact * 1.015
    check_path(world, t.path_xy, 0.25, (2.0, 3.0), (8.0, 3.0), 0.0)
    # The goal tolerance shortens the optimum by about the tolerance.
    tol = truth(world, body=0.25, tol=0.5)
    assert tol.optimum_m == pytest.approx(t.optimum_m - 0.5, abs=0.03)


def test_wall_with_a_door_optimum_passes_the_door_corners():
    walls = [rectangle(4.95, 0.0, 5.05, 3.0), rectangle(4.95, 4.0, 5.05, 6.0)]
    world = box_world(walls, (2.0, 1.0), (8.0, 1.0))
    t = truth(world, tol=0.0)
    exact = around_corners((2.0, 1.0), (4.95, 3.0), 0.2, 0.1)
    assert t.verdict == REACHABLE
    assert exact - 1e-3 <= t.optimum_m <= exact * 1.015
    # A door narrower than the body: unreachable, and no optimum for the body.
    narrow = [rectangle(4.95, 0.0, 5.05, 3.0), rectangle(4.95, 3.35, 5.05, 6.0)]
    world = box_world(narrow, (2.0, 1.0), (8.0, 1.0))
    assert truth(world).verdict == UNREACHABLE
    assert shortest_path(world, (2.0, 1.0), (8.0, 1.0), radius_m=0.2, tolerance_m=0.05,
                         resolution_m=0.02) is None


def test_enclosed_goal_is_unreachable_and_has_no_path():
    corners = [(6.0, 2.0), (8.0, 2.0), (8.0, 4.0), (6.0, 4.0)]
    walls = [thick_segment(a, b) for a, b in zip(corners, corners[1:] + corners[:1])]
    world = box_world(walls, (2.0, 3.0), (7.0, 3.0))
    assert truth(world).verdict == UNREACHABLE
    assert shortest_path(world, (2.0, 3.0), (7.0, 3.0), radius_m=0.2, tolerance_m=0.05,
                         resolution_m=0.02) is None
    inside = box_world([], (2.0, 3.0), (7.0, 3.0), circles=[(7.0, 3.0, 0.5)])
    assert truth(inside).verdict == UNREACHABLE


def test_a_gap_between_the_body_and_r_is_ambiguous():
    # body 0.2, r = 0.23: a gap of 0.44 m lets the body through but not the disc of r.
    walls = [rectangle(4.95, 0.0, 5.05, 2.78), rectangle(4.95, 3.22, 5.05, 6.0)]
    world = box_world(walls, (2.0, 3.0), (8.0, 3.0))
    assert truth(world).verdict == AMBIGUOUS
    wide = [rectangle(4.95, 0.0, 5.05, 2.7), rectangle(4.95, 3.3, 5.05, 6.0)]
    assert truth(box_world(wide, (2.0, 3.0), (8.0, 3.0))).verdict == REACHABLE


def test_dial_dijkstra_gives_octile_distances_in_free_space():
    free = np.ones((20, 30), dtype=bool)
    dist = gridsearch.dial_dijkstra(free, np.array([[0, 0]]))
    rows, cols = np.mgrid[0:20, 0:30]
    octile = np.maximum(rows, cols) + (math.sqrt(2) - 1) * np.minimum(rows, cols)
    assert np.allclose(dist, octile)
    free[5, :25] = False
    dist = gridsearch.dial_dijkstra(free, np.array([[0, 0]]))
    assert math.isinf(dist[5, 0]) and math.isfinite(dist[10, 0])
    path = gridsearch.descend(dist, free, (10, 0))
    assert tuple(path[-1]) == (0, 0) and tuple(path[0]) == (10, 0)
    assert gridsearch.path_length(path) == pytest.approx(dist[10, 0])
    short = gridsearch.smooth(path[::-1], free)
    assert gridsearch.path_length(short) < dist[10, 0]
    assert gridsearch.segments_visible(free, short[:-1], short[1:]).all()


def test_generators_are_deterministic_for_a_seed():
    for family in ('barn', 'maze', 'clutter', 'traps'):
        a, b = generate_case(family, 1, 7), generate_case(family, 1, 7)
        assert a.case_id == b.case_id and a.optimum_m == b.optimum_m
        assert a.world.start == b.world.start and a.world.goal == b.world.goal
        if a.world.grid is not None:
            assert np.array_equal(a.world.grid.occupied, b.world.grid.occupied)
        for p, q in zip(a.world.polygons, b.world.polygons):
            assert np.array_equal(p, q)
        other = generate_case(family, 1, 8)
        assert (other.world.start != a.world.start or other.world.goal != a.world.goal)


def test_every_family_states_its_robot_and_the_suite_is_big_enough():
    assert sum(f.full for f in FAMILIES.values()) >= 300
    for fam in FAMILIES.values():
        assert fam.max_time_s > 0 and fam.max_speed_mps > 0 and fam.goal_tolerance_m > 0
        assert fam.label_resolution_m <= fam.body_radius_m / 4
        assert fam.quick >= 1 and fam.full >= fam.quick
        assert 'deg laser' in fam.describe()
    barn = FAMILIES['barn']
    assert (barn.body_radius_m, barn.goal_tolerance_m, barn.max_time_s) == (0.25, 1.0, 100.0)
    assert barn.laser == {'beams': 720, 'fov_deg': 270.0, 'max_range_m': 30.0}
    assert FAMILIES['maze'].laser['beams'] == 1080 and FAMILIES['maze'].max_time_s == 600.0
    noisy = FAMILIES['stress_noisy'].laser_settings()
    assert (noisy.noise_sigma_m, noisy.dropout_prob, noisy.beams) == (0.02, 0.02, 400)
    assert FAMILIES['stress'].full == len(STRESS_KINDS)


def test_every_quick_world_has_a_path_exactly_when_it_is_reachable():
    # stress_noisy draws the very worlds of stress (only the laser differs): not twice.
    stress = {}
    plan = [p for p in suite_plan(quick=True) if p[0] not in ('stress', 'stress_noisy')]
    for family, index in plan + [('stress', i) for i in range(len(STRESS_KINDS))]:
        case = generate_case(family, index, 0)
        fam = FAMILIES[family]
        w = case.world
        if family == 'stress':
            stress[case.kind] = case.expected
        if case.expected == 'reached':
            check_path(w, case.truth.path_xy, fam.body_radius_m, w.start.xy, w.goal,
                       fam.goal_tolerance_m)
            assert math.isfinite(case.optimum_m)
            assert case.optimum_m >= math.hypot(*(w.start.xy - w.goal)) - \
                fam.goal_tolerance_m - 1e-6
        else:
            assert case.truth.verdict == UNREACHABLE and math.isinf(case.optimum_m)
            assert shortest_path(w, w.start.xy, w.goal, radius_m=fam.body_radius_m,
                                 tolerance_m=fam.goal_tolerance_m,
                                 resolution_m=4 * fam.label_resolution_m) is None
    assert stress == {'disc_1m': 'unreachable', 'cup': 'reached', 'deep_u': 'reached',
                      'corridor_2.2r': 'reached', 'slot_2.2r': 'reached', 'spiral': 'reached',
                      'forest': 'reached', 'closed_ring': 'unreachable',
                      'closed_box': 'unreachable', 'goal_in_disc': 'unreachable',
                      'narrow_gap': 'unreachable'}
