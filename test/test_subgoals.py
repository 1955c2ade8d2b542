"""Algorithms 1 and 2: subgoal-obstacle pairs, step by step."""
import math

import numpy as np
import pytest
from scenes import bend, cast, opf_from_points, polyline

from nav_subgoal.planner.boundaries import build_boundary_field
from nav_subgoal.planner.exits import (boundary_exits, GAP_MARGIN_STEPS, goal_in_pocket, LEFT,
                                      point_exit_toward, point_exits, RIGHT)
from nav_subgoal.planner.obstacle_points import build_obstacle_point_field
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.safety import blocking_boundary, hit_obstacle, segment_is_safe
from nav_subgoal.planner.subgoals import corner_detour, subgoal_pair
from nav_subgoal.planner.types import Pose2D

P = PlannerParams()
C = Pose2D(0.0, 0.0, 0.0)
GOAL = np.array([3.0, 0.0])
WALL = polyline((1.0, -0.5), (1.0, 0.5))


def field(segments, pose=C, beams=720):
    opf = build_obstacle_point_field(cast(pose, segments, beams=beams), pose, P)
    return opf, build_boundary_field(opf, P)


def test_steps_1_to_4_a_lone_wall_gives_its_left_and_right_exits():
    opf, obf = field(WALL)
    b_star, o_star = blocking_boundary(opf, obf, P, C.xy, GOAL)
    left = subgoal_pair(opf, obf, P, C.xy, b_star, LEFT)
    right = subgoal_pair(opf, obf, P, C.xy, b_star, RIGHT)
    el = boundary_exits(opf, obf, P, C.xy, b_star)[0]
    er = boundary_exits(opf, obf, P, C.xy, b_star)[1]
    np.testing.assert_allclose(left.subgoal_xy, el.exit_xy)
    np.testing.assert_allclose(right.subgoal_xy, er.exit_xy)
    assert left.obstacle_index == el.obstacle_index      # Step 12, ViewAhead false: O_L
    assert not left.view_ahead and not right.view_ahead
    assert left.blocking_set == (b_star,) and left.iterations == 1
    assert left.subgoal_xy[1] > 0.5 and right.subgoal_xy[1] < -0.5
    np.testing.assert_allclose(left.candidate_xy, er.exit_xy)   # Step 2: S_R candidate
    for pair in (left, right):
        assert segment_is_safe(opf, P, C.xy, pair.subgoal_xy)


def test_steps_7_8_12_a_boundary_in_the_way_sends_the_subgoal_through_its_near_gap():
    # A second wall crosses the way to the wall's left exit: S_L becomes its RIGHT exit,
    # ViewAhead is set, and the OPAS is relocated to the first hit of [C S_L on B.
    other = polyline((0.5, 0.5), (0.9, 0.8))
    opf, obf = field(np.concatenate([WALL, other]))
    b_star, _ = blocking_boundary(opf, obf, P, C.xy, GOAL)
    first_left = boundary_exits(opf, obf, P, C.xy, b_star)[0]
    b_bar = obf.labels[hit_obstacle(opf, P, C.xy, first_left.exit_xy,
                                    subset=obf.labels != b_star)]
    pair = subgoal_pair(opf, obf, P, C.xy, b_star, LEFT)
    assert pair.view_ahead and not pair.closed
    np.testing.assert_allclose(pair.subgoal_xy,
                               boundary_exits(opf, obf, P, C.xy, b_bar)[1].exit_xy)
    assert pair.blocking_set == (b_star,)
    relocated = hit_obstacle(opf, P, C.xy, pair.subgoal_xy, open_lane=True,
                             subset=obf.labels == b_star)
    assert pair.obstacle_index == relocated
    assert obf.labels[pair.obstacle_index] == b_star
    assert segment_is_safe(opf, P, C.xy, pair.subgoal_xy)


def test_steps_9_to_11_a_gap_too_narrow_merges_the_boundary_into_the_blocking_set():
    other = polyline((0.75, 0.65), (1.15, 0.95))
    opf, obf = field(np.concatenate([WALL, other]))
    assert obf.count == 2
    b_star, _ = blocking_boundary(opf, obf, P, C.xy, GOAL)
    pair = subgoal_pair(opf, obf, P, C.xy, b_star, LEFT)
    b_bar = 1 - b_star
    assert pair.blocking_set == (b_star, b_bar)
    assert pair.iterations == 2 and pair.view_ahead
    # Step 11 + 3: the new b* is b-bar, and S_L is its LEFT exit
    np.testing.assert_allclose(pair.subgoal_xy,
                               boundary_exits(opf, obf, P, C.xy, b_bar)[0].exit_xy)
    assert segment_is_safe(opf, P, C.xy, pair.subgoal_xy)


def test_steps_4_to_6_left_exit_blocked_by_b_falls_back_to_the_right_candidate():
    # A boundary that spirals once around C (built point by point: one scan never sees
    # this, but a blocking set of several boundaries can): its left exit lies behind its own
    # inner turn, so Step 4 fails, Step 5 finds the right candidate safe and Step 6 takes it.
    theta = np.arange(0.0, 2 * math.pi + 0.5, 0.04)
    radius = 1.0 + 0.5 * theta / theta[-1]
    pts = np.column_stack((radius * np.cos(theta), radius * np.sin(theta)))
    opf = opf_from_points(pts, 0.0)
    obf = build_boundary_field(opf, P)
    assert obf.count == 1
    first_left = boundary_exits(opf, obf, P, C.xy, 0)[0]
    assert not segment_is_safe(opf, P, C.xy, first_left.exit_xy)
    pair = subgoal_pair(opf, obf, P, C.xy, 0, LEFT)
    right = boundary_exits(opf, obf, P, C.xy, 0)[1]
    assert pair.view_ahead and not pair.closed
    np.testing.assert_allclose(pair.subgoal_xy, right.exit_xy)
    # Step 12: the OPAS is the first hit of the open lane [C S_L on B: the outer turn
    assert opf.distance_m[pair.obstacle_index] > 1.4


def test_step_5_a_closed_blocking_set_stops_the_navigation():
    ring = np.array([[(math.cos(a), math.sin(a)), (math.cos(b), math.sin(b))]
                     for a, b in zip(np.linspace(0, 2 * math.pi, 40)[:-1],
                                     np.linspace(0, 2 * math.pi, 40)[1:])]) * 0.6
    opf, obf = field(ring)
    b_star, _ = blocking_boundary(opf, obf, P, C.xy, GOAL)
    for side in (LEFT, RIGHT):
        pair = subgoal_pair(opf, obf, P, C.xy, b_star, side)
        assert pair.closed and pair.subgoal_xy is None


def test_alg2_is_alg1_mirrored():
    other = polyline((0.5, -0.5), (0.9, -0.8))  # the Step 7-8 case reflected in the x axis
    opf, obf = field(np.concatenate([WALL, other]))
    mirror_opf, mirror_obf = field(np.concatenate([WALL, polyline((0.5, 0.5), (0.9, 0.8))]))
    b_star, _ = blocking_boundary(opf, obf, P, C.xy, GOAL)
    mb_star, _ = blocking_boundary(mirror_opf, mirror_obf, P, C.xy, GOAL)
    right = subgoal_pair(opf, obf, P, C.xy, b_star, RIGHT)
    left = subgoal_pair(mirror_opf, mirror_obf, P, C.xy, mb_star, LEFT)
    assert right.view_ahead == left.view_ahead
    np.testing.assert_allclose(right.subgoal_xy * [1, -1], left.subgoal_xy, atol=0.02)


def test_each_pass_joins_a_new_boundary_so_the_loops_end_within_n_b_passes():
    rng = np.random.default_rng(7)
    for _ in range(30):
        centers = rng.uniform([0.3, -1.5], [2.5, 1.5], size=(40, 2))
        angles = rng.uniform(0, math.pi, 40)
        half = 0.15 * np.column_stack((np.cos(angles), np.sin(angles)))
        segments = np.stack((centers - half, centers + half), axis=1)
        opf, obf = field(segments, beams=360)
        blocked = blocking_boundary(opf, obf, P, C.xy, GOAL)
        if blocked is None:
            continue
        for side in (LEFT, RIGHT):
            pair = subgoal_pair(opf, obf, P, C.xy, blocked[0], side)
            # every pass of Steps 3-11 joins one boundary that was not in B yet (Step 10)
            assert len(set(pair.blocking_set)) == len(pair.blocking_set) == pair.iterations
            assert pair.blocking_set[0] == blocked[0]
            if not pair.closed:
                assert segment_is_safe(opf, P, C.xy, pair.subgoal_xy)



# -- rule 5: following goes into a pocket of the followed wall that holds the goal ------------
# The mouth of a pocket, as at the centre of a square spiral: C stands below the tip of a short
# wall (W1); behind it the pocket's walls (W2, W3, the floor W4) and the outer wall W5 are one
# boundary wrapped round C, so its extreme exits lie out of the pocket, away from the goal.
POCKET = polyline((0.1, 0.15), (0.1, 0.8), (-0.4, 0.8), (-0.4, -0.35), (0.7, -0.35), (0.7, 1.5))
POCKET_GOAL = np.array([-0.15, 0.5])
BEHIND_W2 = np.array([-0.15, 1.2])
TIP = np.array([0.1, 0.15])


def pocket_field():
    opf, obf = field(POCKET)
    return opf, obf, int(obf.labels[np.argmin(np.hypot(*(opf.points_xy - TIP).T))])


def test_a_goal_is_in_the_pocket_the_extreme_exits_cut_off_on_either_side():
    opf, obf, k = pocket_field()
    for side in (LEFT, RIGHT):
        assert goal_in_pocket(opf, obf, P, C.xy, k, side, POCKET_GOAL)
        assert not goal_in_pocket(opf, obf, P, C.xy, k, side, BEHIND_W2)
    # a goal behind a lone wall or a disc is in no pocket
    a = np.linspace(0.0, 2 * math.pi, 60)
    disc = polyline(*zip(1.5 + 0.4 * np.cos(a), 0.4 * np.sin(a)))
    for scene, goal in ((WALL, GOAL), (disc, GOAL), (polyline((0.3, -2.0), (0.3, 2.0)), GOAL)):
        opf, obf = field(scene)
        for j in range(obf.count):
            for side in (LEFT, RIGHT):
                assert not goal_in_pocket(opf, obf, P, C.xy, j, side, goal)


def test_a_point_exit_toward_a_bearing_is_the_tangent_on_that_side():
    opf, obf, k = pocket_field()
    tip = int(np.argmin(np.hypot(*(opf.points_xy - TIP).T)))
    radius = np.array([opf.expanded_radius_m(P)[tip]])
    for side, bearing in ((LEFT, math.pi / 2), (RIGHT, 0.0)):
        got = point_exit_toward(opf, P, C.xy, tip, bearing)
        want, phi = point_exits(C.xy, opf.points_xy[[tip]], radius, P.exit_margin_m, side)
        np.testing.assert_allclose(got.exit_xy, want[0], atol=1e-12)
        assert got.obstacle_index == tip and math.isclose(got.bearing_rad, float(phi[0]))


def test_step_3_goes_into_the_pocket_only_when_following_toward_a_goal_in_it():
    # C a little east, so that the tip is in the way of [CG]
    c = Pose2D(0.05, 0.02, 0.0)
    opf, obf = field(POCKET, pose=c)
    k = int(obf.labels[np.argmin(np.hypot(*(opf.points_xy - TIP).T))])
    assert not segment_is_safe(opf, P, c.xy, POCKET_GOAL)
    for side in (LEFT, RIGHT):
        paper = subgoal_pair(opf, obf, P, c.xy, k, side)
        outside = subgoal_pair(opf, obf, P, c.xy, k, side, track_toward_xy=BEHIND_W2)
        tracked = subgoal_pair(opf, obf, P, c.xy, k, side, track_toward_xy=POCKET_GOAL)
        # Alg. 1 / 2 as written go east of the tip, out of the pocket (for a goal outside the
        # pocket the same); following toward the goal in it goes round the tip's west side
        assert paper.subgoal_xy[0] > c.x_m
        np.testing.assert_allclose(outside.subgoal_xy, paper.subgoal_xy)
        assert not tracked.closed and tracked.subgoal_xy[0] < c.x_m
        assert np.hypot(*(opf.points_xy[tracked.obstacle_index] - TIP)) < 0.01
        assert np.hypot(*(tracked.subgoal_xy - POCKET_GOAL)) < \
            np.hypot(*(paper.subgoal_xy - POCKET_GOAL))
        assert segment_is_safe(opf, P, c.xy, tracked.subgoal_xy)


def test_inside_polygon_is_the_even_odd_rule_of_a_concave_polygon():
    from nav_subgoal.planner.geometry import inside_polygon
    u_shape = np.array([(0, 0), (3, 0), (3, 3), (2, 3), (2, 1), (1, 1), (1, 3), (0, 3)], float)
    assert inside_polygon((0.5, 2.0), u_shape) and inside_polygon((2.5, 0.5), u_shape)
    assert not inside_polygon((1.5, 2.0), u_shape)          # in the notch
    assert not inside_polygon((4.0, 1.0), u_shape) and not inside_polygon((-1.0, 0.5), u_shape)
    assert inside_polygon((1.5, 0.5), u_shape[::-1])        # either orientation


# -- our rule: an exit in a narrow gap shares the margin ----------------------------------------

def slot_field(band_m):
    """Return a wall at x = 1 with a slot whose width less 2 r is band_m, C at (0, 0.3)."""
    r = P.effective_radius_m
    half = r + 0.5 * band_m
    lower = [(1.0, y) for y in np.arange(-1.0, -half + 1e-9, 0.005)]
    upper = [(1.0, y) for y in np.arange(half, 1.0 + 1e-9, 0.005)]
    lower[-1], upper[0] = (1.0, -half), (1.0, half)       # the slot's edges exactly
    opf = opf_from_points(lower + upper, 0.0, center_xy=(0.0, 0.3))
    obf = build_boundary_field(opf, P)
    return opf, obf, int(obf.labels[len(lower)])           # the upper wall


def clearances(opf, obf, k, exit_xy):
    """(from the exit's own wall, from the other) less r + u_i."""
    gap = np.hypot(*(opf.points_xy - exit_xy).T) - opf.expanded_radius_m(P)
    return gap[obf.labels == k].min(), gap[obf.labels != k].min()


def test_an_exit_in_a_gap_narrower_than_the_margin_lies_midway_across_its_free_band():
    eps, c = P.exit_margin_m, np.array([0.0, 0.3])
    opf, obf, upper = slot_field(0.2 * eps)
    assert obf.count == 2
    edge = opf.points_xy[obf.labels == upper][0]         # the slot's upper edge
    right = boundary_exits(opf, obf, P, c, upper)[1]
    assert np.allclose(opf.points_xy[right.obstacle_index], edge)
    # the paper's exit, epsilon outside the edge's circle, lies in the lower wall's lane
    radius = opf.expanded_radius_m(P)[right.obstacle_index]
    tangent = edge + (right.exit_xy - edge) * radius / np.hypot(*(right.exit_xy - edge))
    paper = tangent + (tangent - edge) * eps / radius
    assert clearances(opf, obf, upper, paper)[1] < 0.0
    assert not segment_is_safe(opf, P, c, paper)
    # ours: as far from both walls, within a step of the margin, and the way through the slot
    own, other = clearances(opf, obf, upper, right.exit_xy)
    assert 0.0 < own < eps and abs(own - other) <= eps / GAP_MARGIN_STEPS
    assert segment_is_safe(opf, P, c, right.exit_xy)
    pair = subgoal_pair(opf, obf, P, c, upper, RIGHT)
    assert pair.blocking_set == (upper,) and not pair.view_ahead
    np.testing.assert_allclose(pair.subgoal_xy, right.exit_xy)


def test_an_exit_keeps_the_paper_margin_where_it_is_free_and_in_a_closed_gap():
    eps, c = P.exit_margin_m, np.array([0.0, 0.3])
    # wider than 2 epsilon; narrower, but the paper's exit clear of the far side (the lane
    # slants); narrower than 2 r: no free band
    for band in (2.5 * eps, 0.5 * eps, -0.01):
        opf, obf, k = slot_field(band)
        right = boundary_exits(opf, obf, P, c, k)[1]
        own = np.hypot(*(right.exit_xy - opf.points_xy[right.obstacle_index])) - \
            opf.expanded_radius_m(P)[right.obstacle_index]
        assert own == pytest.approx(eps), band
        if band > 0.0:
            assert clearances(opf, obf, k, right.exit_xy)[1] >= 0.0


# Rule 16: a corridor's bend seen from the bend (scenes.bend).
BEND = bend()
BEND_C = Pose2D(0.07, -0.14, 0.0)
BEND_GOAL = np.array([0.3, 0.9])


def test_rule_16_the_corner_round_the_first_hit_is_a_safe_way_the_extreme_exits_are_not():
    opf, obf = field(BEND, pose=BEND_C)
    c = BEND_C.xy
    d = float(np.hypot(*(BEND_GOAL - c)))
    k = blocking_boundary(opf, obf, P, c, BEND_GOAL)[0]
    for side in (LEFT, RIGHT):     # Alg. 1 / 2: nothing nearer the goal than d - margin
        q = subgoal_pair(opf, obf, P, c, k, side)
        assert q.closed or np.hypot(*(q.subgoal_xy - BEND_GOAL)) >= d - P.progress_margin_m
    x = corner_detour(opf, P, c, BEND_GOAL)
    assert x is not None
    assert segment_is_safe(opf, P, c, x) and segment_is_safe(opf, P, x, BEND_GOAL)
    assert np.hypot(*(x - BEND_GOAL)) < d - P.progress_margin_m
    assert x[0] > 0.0 and x[1] < 0.0      # east of the corner, short of the block's north face
    # the corner of the two tangents: no way C -> X' -> G with both lanes safe on a grid of
    # candidates round it is shorter by more than the epsilon X keeps off the circles (twice)
    length = np.hypot(*(x - c)) + np.hypot(*(BEND_GOAL - x))
    for gx in np.linspace(-0.2, 0.6, 41):
        for gy in np.linspace(-0.5, 0.9, 71):
            y = np.array([gx, gy])
            if segment_is_safe(opf, P, c, y) and segment_is_safe(opf, P, y, BEND_GOAL):
                assert np.hypot(*(y - c)) + np.hypot(*(BEND_GOAL - y)) >= \
                    length - 2.0 * P.exit_margin_m


def test_rule_16_no_corner_when_cg_is_safe_or_no_two_lane_way_exists():
    opf, _obf = field(BEND, pose=BEND_C)
    assert corner_detour(opf, P, BEND_C.xy, np.array([-1.0, -0.3])) is None   # [CG] safe
    assert corner_detour(opf, P, BEND_C.xy, np.array([-1.0, 0.6])) is None    # inside the block
