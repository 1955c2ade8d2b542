"""Rule 17's seen space: the cells beams crossed, and the unseen length of a segment."""
from dataclasses import replace
import math

import numpy as np
import pytest
from scenes import cast, polyline

from nav_subgoal.planner.obstacle_memory import ObstacleMemory
from nav_subgoal.planner.obstacle_points import build_obstacle_point_field
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.seen_space import (SEEN_CELL_FACTOR, SEEN_REACH_CELLS, SEEN_TURN_RAD,
                                            SeenSpace)
from nav_subgoal.planner.types import Pose2D

P = PlannerParams()
CELL = SEEN_CELL_FACTOR * P.effective_radius_m


def cell_of(xy, cell=CELL):
    return tuple(np.floor(np.asarray(xy) / cell).astype(int))


def ring(seen, center, radius_m, beams=360):
    """Update with a full-circle scan whose every beam saw free space to radius_m."""
    return seen.update(np.asarray(center, dtype=float), 0.0, -math.pi, 2 * math.pi / beams,
                       np.full(beams, radius_m))


def test_a_cell_is_crossed_when_its_centre_lies_half_a_cell_short_of_the_beams_round_it():
    seen = SeenSpace(0.2)
    assert ring(seen, (0.1, 0.1), 1.0) == seen.size > 0
    x, y = np.meshgrid(np.arange(-30, 30) * 0.2 + 0.1, np.arange(-30, 30) * 0.2 + 0.1)
    centres = np.column_stack((x.ravel(), y.ravel()))
    d = np.hypot(*(centres - 0.1).T)
    marked = seen.seen(centres)
    assert marked[d + 0.1 < 1.0 - 1e-9].all() and not marked[d + 0.1 > 1.0 + 1e-9].any()
    # a fan of three beams: only the cells between them, and a beam that saw nothing
    fan = SeenSpace(0.2)
    fan.update(np.array([0.1, 0.1]), 0.0, -0.2, 0.2, np.array([3.0, 3.0, 0.0]))
    assert fan.seen(np.array([[1.3, -0.1], [2.5, -0.2]])).all()
    assert not fan.seen(np.array([[1.3, 0.5], [1.3, -0.6], [3.1, 0.0]])).any()


def test_a_beam_without_a_return_crosses_to_range_max_and_an_invalid_one_nothing():
    memory = ObstacleMemory(P)
    pose = Pose2D(0.05, 0.05)
    scan = replace(cast(pose, polyline((20.0, -1.0), (20.0, 1.0)), beams=8, max_range_m=3.0),
                   ranges_m=np.array([np.inf, np.inf, 0.0, 0.0, np.nan, np.nan, 3.0, 3.0]))
    memory.update(scan, build_obstacle_point_field(scan, pose, P), P)
    seen = memory.seen_space

    def at(angle, dist):
        return np.array([[0.05 + dist * math.cos(angle), 0.05 + dist * math.sin(angle)]])
    # beams every pi / 4 from -pi: +inf (no return) and a reading at range_max cross to 3 m,
    # 0.0 (invalid) and NaN cross nothing, and a wedge is crossed only if both its beams are
    for angle in (-7 * math.pi / 8, 5 * math.pi / 8, 7 * math.pi / 8):
        assert seen.seen(at(angle, 2.5))[0] and not seen.seen(at(angle, 3.4))[0]
    for angle in (-5 * math.pi / 8, -3 * math.pi / 8, math.pi / 8, 3 * math.pi / 8):
        assert not seen.seen(at(angle, 1.5))[0]


def test_the_unseen_length_of_a_segment_is_its_length_through_cells_no_beam_crossed():
    seen = SeenSpace(0.2)
    # free to 2 m all round (0, 0): cells whose centre is under 1.9 m away, along y = 0.1
    # those of x in [-1.8, 1.8]
    ring(seen, (0.0, 0.0), 2.0)
    a, b = np.array([-4.0, 0.1]), np.array([4.0, 0.1])
    assert seen.unseen_length_m(a, b) == pytest.approx(4.4)
    assert seen.unseen_length_m(np.array([-1.8, 0.1]), np.array([1.8, 0.1])) == 0.0
    assert seen.unseen_length_m(np.array([0.0, 2.5]), np.array([4.0, 2.5])) == pytest.approx(4.0)
    assert seen.unseen_length_m(a, a) == 0.0


@pytest.mark.parametrize('seed', range(3))
def test_the_unseen_radius_keeps_the_heuristic_consistent(seed):
    """h(x) = |xG| + k min(|xG|, R_G) never drops by more than an edge's cost (A* stays exact).

    The cost of [AB] is |AB| + k * unseen_length_m(A, B), R_G = unseen_radius_m(G).
    """
    rng = np.random.default_rng(seed)
    seen = SeenSpace(0.23)
    for _ in range(4):
        seen.update(rng.uniform(-3.0, 3.0, 2), 0.0, -math.pi, 2 * math.pi / 200,
                    rng.uniform(0.0, 2.5, 200))
    k = 0.25
    for g in rng.uniform(-5.0, 5.0, (20, 2)):
        radius = seen.unseen_radius_m(g)
        assert radius == 0.0 if seen.seen(g)[0] else radius >= 0.0

        def h(x):
            d = math.hypot(*(x - g))
            return d + k * min(d, radius)
        # B round G, in and just outside its unseen disc, where h changes slope
        far = rng.uniform(-6.0, 6.0, (30, 2))
        ang = rng.uniform(-math.pi, math.pi, 30)
        near = g + rng.uniform(0.0, radius + 0.5, 30)[:, None] * np.column_stack(
            (np.cos(ang), np.sin(ang)))
        for a, b in zip(np.vstack((far, near[::-1])), np.vstack((near, near))):
            cost = math.hypot(*(b - a)) + k * seen.unseen_length_m(a, b)
            assert h(a) - h(b) <= cost + 1e-9, (g, a, b)


def test_cells_beyond_the_radius_are_forgotten_and_clear_forgets_all():
    memory = ObstacleMemory(P)
    pose = Pose2D(0.0, 0.0)
    scan = cast(pose, polyline((3.0, -3.0), (3.0, 3.0)), beams=360)
    memory.update(scan, build_obstacle_point_field(scan, pose, P), P)
    seen = memory.seen_space
    before = seen.size
    assert before > 0 and seen.seen(np.array([[2.0, 0.0]]))[0]
    assert seen.trim(np.array([0.0, 0.0]), 1.0) > 0
    assert 0 < seen.size < before and not seen.seen(np.array([[2.0, 0.0]]))[0]
    assert seen.seen(np.array([[0.5, 0.0]]))[0]
    memory.clear()
    assert memory.seen_space.size == 0


def test_a_scan_from_the_same_place_is_no_new_view_but_a_move_or_a_turn_is():
    seen = SeenSpace(CELL)
    assert seen.is_new_view(np.zeros(2), 0.0)
    ring(seen, (0.0, 0.0), 1.0)
    assert not seen.is_new_view(np.array([0.4 * CELL, 0.0]), 0.5 * SEEN_TURN_RAD)
    assert seen.is_new_view(np.array([0.5 * CELL, 0.0]), 0.0)
    assert seen.is_new_view(np.zeros(2), -SEEN_TURN_RAD)
    assert seen.is_new_view(np.zeros(2), 2 * math.pi - 1.01 * SEEN_TURN_RAD)
    assert not seen.is_new_view(np.zeros(2), 2 * math.pi)


def test_a_snapshot_keeps_the_cells_of_its_time():
    seen = SeenSpace(0.2)
    ring(seen, (0.0, 0.0), 1.0)
    frozen = seen.snapshot()
    ring(seen, (5.0, 0.0), 1.0)
    assert seen.seen(np.array([[5.1, 0.1]]))[0] and not frozen.seen(np.array([[5.1, 0.1]]))[0]
    assert frozen.seen(np.array([[0.1, 0.1]]))[0]


def test_cells_are_marked_up_to_the_reach_whatever_the_range():
    seen = SeenSpace(0.2)
    ring(seen, (0.1, 0.1), 80.0)                     # a long-range scanner: 80 m free all round
    reach = SEEN_REACH_CELLS * 0.2
    assert seen.size <= (2 * SEEN_REACH_CELLS + 1) ** 2
    assert seen.seen(np.array([[0.1 + reach - 0.3, 0.1]]))[0]
    assert not seen.seen(np.array([[0.1 + reach + 0.3, 0.1], [20.0, 0.1]])).any()
