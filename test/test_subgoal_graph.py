"""The safe subgoal graph over the remembered field: shortest chains, verdicts and gaps."""
import math

import numpy as np
import pytest
from scenes import box, cast, clearance, polyline

from nav_subgoal.planner.boundaries import build_boundary_field
from nav_subgoal.planner.obstacle_memory import ObstacleMemory
from nav_subgoal.planner.obstacle_points import build_obstacle_point_field
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.safety import segment_is_safe
from nav_subgoal.planner.subgoal_graph import SubgoalGraph
from nav_subgoal.planner.types import Pose2D

P = PlannerParams()                 # r = 0.13, epsilon = 0.02
R = P.effective_radius_m
EPS = P.exit_clearance_m


def explore(segments, poses, params=P, beams=720, **kw):
    """Feed the scans seen from each pose to a memory and its graph; return both."""
    memory = ObstacleMemory(params)
    graph = SubgoalGraph(memory, params)
    opf = None
    for pose in poses:
        scan = cast(pose, segments, beams=beams, **kw)
        opf = build_obstacle_point_field(scan, pose, params)
        update = memory.update(scan, opf, params)
        graph.add_scan(opf, build_boundary_field(opf, params), params, update)
    return memory, graph, opf


def circle(center, radius, sides=96):
    a = np.linspace(0.0, 2 * math.pi, sides, endpoint=False)
    pts = np.column_stack((center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)))
    return polyline(*map(tuple, pts), closed=True)


def tangent_path(d_m, radius_m, angle_rad):
    """Return the shortest path round a circle between two points d from its centre.

    Seen from the centre the points are ``angle_rad`` apart: two tangents and the arc.
    """
    return 2 * math.sqrt(d_m ** 2 - radius_m ** 2) + radius_m * (
        angle_rad - 2 * math.acos(radius_m / d_m))


def assert_chain_safe(memory, c, plan, opf):
    """Every edge of the chain is lane-safe for every remembered point (r + u_i, Sec. 3)."""
    field = memory.field(c, P)
    pts = np.vstack((c, plan.waypoints_xy))
    for k, (a, b) in enumerate(zip(pts[:-1], pts[1:])):
        assert segment_is_safe(field, P, a, b), (k, a, b)
        if k == 0:
            assert segment_is_safe(opf, P, a, b)


def test_the_shortest_chain_round_one_obstacle_is_the_tangent_path():
    disc = circle((0.0, 0.0), 0.5)
    start, goal = np.array([-3.0, 0.0]), np.array([3.0, 0.0])
    around = [Pose2D(3.0 * math.cos(a), 3.0 * math.sin(a)) for a in
              np.linspace(0.0, 2 * math.pi, 8, endpoint=False)]
    memory, graph, opf = explore(disc, around + [Pose2D(*start)])
    plan = graph.plan(start, goal, P, opf)
    assert plan.found and np.allclose(plan.waypoints_xy[-1], goal)
    assert_chain_safe(memory, start, plan, opf)
    u = memory.angular_m.max()
    inner = 0.5 * math.cos(math.pi / 96)           # the polygon's edges lie inside r = 0.5
    lower = tangent_path(3.0, inner + R, math.pi)
    upper = tangent_path(3.0, 0.5 + R + u + EPS, math.pi)
    assert lower <= plan.length_m <= upper + 0.01, (lower, plan.length_m, upper)
    # a chain through the middle of the disc would be 6.0: the remembered back half counts
    assert plan.length_m > 6.1


def test_a_chain_goes_through_a_door_in_a_wall():
    wall = np.concatenate((polyline((0.0, -3.0), (0.0, 0.5)), polyline((0.0, 1.1), (0.0, 3.0))))
    start, goal = np.array([-2.0, -1.0]), np.array([2.0, -1.0])
    memory, graph, opf = explore(wall, [Pose2D(*start)])
    plan = graph.plan(start, goal, P, opf)
    assert plan.found
    assert_chain_safe(memory, start, plan, opf)
    pts = np.vstack((start, plan.waypoints_xy))
    crossing = [a + (b - a) * (-a[0] / (b[0] - a[0])) for a, b in zip(pts[:-1], pts[1:])
                if a[0] < 0.0 <= b[0]]
    assert len(crossing) == 1 and 0.5 + R <= crossing[0][1] <= 1.1 - R
    # round the lower jamb (0, 0.5): d = 2.5, the angle through the door 2 pi - 2 atan(4/3)
    angle = 2 * math.pi - 2 * math.atan2(2.0, 1.5)
    lower = tangent_path(2.5, R, angle)
    upper = tangent_path(2.5, R + memory.angular_m.max() + EPS, angle)
    assert lower <= plan.length_m <= upper + 0.01, (lower, plan.length_m, upper)


def test_an_enclosed_goal_has_no_chain_even_without_uncertainty():
    ring = box(2.0, -1.0, 4.0, 1.0)
    start, goal = np.array([0.0, 0.0]), np.array([3.0, 0.0])
    poses = [Pose2D(0.0, 0.0), Pose2D(3.0, -2.5), Pose2D(6.0, 0.0), Pose2D(3.0, 2.5)]
    memory, graph, opf = explore(ring, poses[1:] + poses[:1])
    plan = graph.plan(start, goal, P, opf)
    assert not plan.found and plan.chain_without_uncertainty is False
    assert plan.gap is None and not plan.goal_inside
    assert plan.waypoints_xy.shape == (0, 2) and plan.length_m == math.inf
    # outside the ring the same memory gives a chain
    assert graph.plan(start, np.array([6.0, 1.5]), P, opf).found


def test_a_gap_that_only_uncertainty_closes_is_named_and_opens_when_seen_from_closer():
    # inside a 6 m box whose right wall has a 0.30 m gap; from the centre eq. 2 gives
    # u = 3 m * 1 degree = 0.052 m on its jambs: 2r + 2u > gap > 2r
    walls = np.concatenate((polyline((3.0, 0.15), (3.0, 3.0), (-3.0, 3.0), (-3.0, -3.0),
                                     (3.0, -3.0), (3.0, -0.15)),))
    start, goal = np.array([0.0, 0.0]), np.array([5.0, 0.0])
    memory, graph, opf = explore(walls, [Pose2D(*start)], beams=360)
    plan = graph.plan(start, goal, P, opf)
    assert not plan.found and plan.chain_without_uncertainty is True
    gap = plan.gap
    assert gap is not None
    assert gap.points_xy[0, 1] > 0.0 > gap.points_xy[1, 1]          # one jaw on each side
    np.testing.assert_allclose(gap.points_xy[:, 0], 3.0, atol=1e-6)
    assert 2 * R < gap.width_m < 2 * R + gap.uncertainty_m.sum()
    assert gap.distance_m == pytest.approx(3.0, abs=0.01)
    # the relaxed chain is safe with u = 0 and passes through the gap
    assert np.allclose(plan.relaxed_waypoints_xy[-1], goal)
    # seen again from 0.5 m the jambs are sharp: the chain exists
    closer = np.array([2.5, 0.0])
    scan = cast(Pose2D(*closer), walls, beams=360)
    opf = build_obstacle_point_field(scan, Pose2D(*closer), P)
    graph.add_scan(opf, build_boundary_field(opf, P), P, memory.update(scan, opf, P))
    plan = graph.plan(closer, goal, P, opf)
    assert plan.found
    assert_chain_safe(memory, closer, plan, opf)


def test_nodes_on_a_cleared_obstacle_go_and_the_chain_straightens():
    crate = box(1.0, -0.5, 1.6, 0.5)
    start, goal = np.array([0.0, 0.0]), np.array([3.0, 0.0])
    memory, graph, opf = explore(crate, [Pose2D(*start)])
    plan = graph.plan(start, goal, P, opf)
    assert plan.found and plan.length_m > 3.05
    near_crate = np.hypot(*(graph.nodes_xy - [1.3, 0.0]).T) < 0.5 + R + 0.2
    assert near_crate.sum() >= 4
    memory2, graph2 = memory, graph
    scan = cast(Pose2D(*start), np.zeros((0, 2, 2)))
    opf = build_obstacle_point_field(scan, Pose2D(*start), P)
    graph2.add_scan(opf, build_boundary_field(opf, P), P, memory2.update(scan, opf, P))
    assert memory2.size == 0
    assert not (np.hypot(*(graph2.nodes_xy - [1.3, 0.0]).T) < 0.5 + R + 0.2).any()
    plan = graph2.plan(start, goal, P, opf)
    assert plan.found and plan.length_m == pytest.approx(3.0)


def test_a_goal_inside_an_obstacle_is_reported():
    crate = box(1.0, -0.5, 1.6, 0.5)
    start = np.array([0.0, 0.0])
    memory, graph, opf = explore(crate, [Pose2D(*start), Pose2D(2.6, 0.0)])
    plan = graph.plan(start, np.array([1.0, 0.0]), P, opf)     # on the crate's face
    assert not plan.found and plan.goal_inside


def test_a_node_the_robot_stands_on_is_not_its_next_subgoal():
    crate = box(1.0, -0.5, 1.6, 0.5)
    start, goal = np.array([0.0, 0.0]), np.array([3.0, 0.0])
    memory, graph, opf = explore(crate, [Pose2D(*start)])
    first = graph.plan(start, goal, P, opf).waypoints_xy[0]
    plan = graph.plan(first, goal, P, opf)
    assert plan.found and np.hypot(*(plan.waypoints_xy[0] - first)) > P.subgoal_tolerance_m


def test_cached_lanes_follow_new_points():
    start, goal = np.array([0.0, 0.0]), np.array([4.0, 0.0])
    memory, graph, opf = explore(box(1.0, 1.0, 1.5, 1.5), [Pose2D(*start)])
    assert graph.plan(start, goal, P, opf).length_m == pytest.approx(4.0)
    wall = polyline((2.0, -1.0), (2.0, 1.2))       # a wall appears across the straight line
    for pose in (Pose2D(*start), Pose2D(1.0, 0.0)):
        scan = cast(pose, np.concatenate((box(1.0, 1.0, 1.5, 1.5), wall)), beams=720)
        opf = build_obstacle_point_field(scan, pose, P)
        graph.add_scan(opf, build_boundary_field(opf, P), P, memory.update(scan, opf, P))
    plan = graph.plan(start, goal, P, None)
    assert plan.found and plan.length_m > 4.2
    field = memory.field(start, P)
    pts = np.vstack((start, plan.waypoints_xy))
    assert all(segment_is_safe(field, P, a, b) for a, b in zip(pts[:-1], pts[1:]))


@pytest.mark.parametrize('seed', range(12))
def test_every_edge_of_a_chain_is_safe_for_every_remembered_point(seed):
    """Property over random worlds: the chain is lane-safe against the whole memory."""
    rng = np.random.default_rng(seed)
    segs = []
    for _ in range(6):
        a = rng.uniform(-4.0, 4.0, 2)
        b = a + rng.uniform(-2.0, 2.0, 2)
        segs.append([a, b])
    for _ in range(3):
        c = rng.uniform(-3.0, 3.0, 2)
        segs.extend(circle(c, rng.uniform(0.2, 0.6), sides=24))
    segments = np.array(segs, dtype=float).reshape(-1, 2, 2)
    free = []
    while len(free) < 4:
        p = rng.uniform(-5.0, 5.0, 2)
        if clearance(p, segments) > R + 0.1:
            free.append(p)
    start, goal = free[0], free[1]
    poses = [Pose2D(*free[2]), Pose2D(*free[3]), Pose2D(*start)]
    memory, graph, opf = explore(segments, poses)
    plan = graph.plan(start, goal, P, opf)
    if plan.found:
        assert_chain_safe(memory, start, plan, opf)
        assert np.allclose(plan.waypoints_xy[-1], goal)
        assert plan.length_m >= math.hypot(*(goal - start)) - 1e-9
    else:
        assert plan.chain_without_uncertainty is not None
    # every live node lies outside every remembered circle (O_i, r + angular term)
    nodes = graph.nodes_xy
    if len(nodes) and memory.size:
        d = np.hypot(nodes[:, None, 0] - memory.points_xy[None, :, 0],
                     nodes[:, None, 1] - memory.points_xy[None, :, 1])
        assert np.all(d >= R + memory.angular_m[None, :] - 1e-9)
