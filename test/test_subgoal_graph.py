"""The safe subgoal graph over the remembered field: shortest chains, verdicts and gaps."""
import dataclasses
import math

import numpy as np
import pytest
from scenes import box, cast, clearance, polyline

from nav_subgoal.planner.boundaries import build_boundary_field
from nav_subgoal.planner.obstacle_memory import dilate_coarse, lane_sq_distances, ObstacleMemory
from nav_subgoal.planner.obstacle_points import build_obstacle_point_field
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.range_average import RangeAverager
from nav_subgoal.planner.safety import LANE_TOLERANCE_M, segment_is_safe
from nav_subgoal.planner import subgoal_graph as sg
from nav_subgoal.planner.subgoal_graph import (
    _KeyedPoints,
    _Lanes,
    _own_returns,
    _Runs,
    _Witnesses,
    boundary_noise_m,
    held_headings,
    outermost_points,
    SubgoalGraph,
    WITNESS_SLOTS,
)
from nav_subgoal.planner.types import Pose2D

P = PlannerParams()                 # r = 0.13, epsilon = 0.02
R = P.effective_radius_m
EPS = P.exit_clearance_m


def explore(segments, poses, params=P, beams=720, noise_sigma_m=0.0, seed=0, averager=None,
            reading_sigma=True, **kw):
    """Feed the scans seen from each pose to a memory and its graph; return both.

    ``noise_sigma_m``: Gaussian range noise added to every echo (seeded). ``averager``: a
    RangeAverager that averages and fits each field first, as the navigator does (rules 9, 14,
    15), its sigma of one reading passed to the graph unless ``reading_sigma`` is False.
    """
    memory = ObstacleMemory(params)
    graph = SubgoalGraph(memory, params)
    rng = np.random.default_rng(seed)
    opf = None
    for k, pose in enumerate(poses):
        scan = noisy(cast(pose, segments, beams=beams, **kw), noise_sigma_m, rng)
        opf = build_obstacle_point_field(scan, pose, params)
        sigma = 0.0
        if averager is not None:
            opf = averager.average(opf, 0.1 * k, params)
            sigma = averager.sigma_m if reading_sigma else 0.0
        update = memory.update(scan, opf, params)
        graph.add_scan(opf, build_boundary_field(opf, params), params, update, sigma)
    return memory, graph, opf


def noisy(scan, sigma_m, rng):
    """Return the scan with Gaussian range noise of sigma_m on its echoes."""
    if sigma_m == 0.0:
        return scan
    return dataclasses.replace(scan, ranges_m=scan.ranges_m + rng.normal(
        0.0, sigma_m, scan.ranges_m.size))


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
    memory, graph, opf, start, goal, _ = random_world(seed)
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


def random_scene(rng, walls, discs, span_m, disc_m, sides, free_span_m, free_count):
    """Random walls (up to 2 m) and discs; free points at least r + 0.1 m from them."""
    segs = []
    for _ in range(walls):
        a = rng.uniform(-span_m, span_m, 2)
        segs.append([a, a + rng.uniform(-2.0, 2.0, 2)])
    for _ in range(discs):
        segs.extend(circle(rng.uniform(-3.0, 3.0, 2), rng.uniform(*disc_m), sides=sides))
    segments = np.array(segs, dtype=float).reshape(-1, 2, 2)
    free = []
    while len(free) < free_count:
        p = rng.uniform(-free_span_m, free_span_m, 2)
        if clearance(p, segments) > R + 0.1:
            free.append(p)
    return segments, free


def random_world(seed):
    """Six random walls and three discs, a memory of three scans of them, C and G free."""
    rng = np.random.default_rng(seed)
    segments, free = random_scene(rng, 6, 3, 4.0, (0.2, 0.6), 24, 5.0, 4)
    memory, graph, opf = explore(segments, [Pose2D(*free[2]), Pose2D(*free[3]),
                                            Pose2D(*free[0])])
    return memory, graph, opf, free[0], free[1], rng


def chain_cost(memory, c, waypoints, params):
    """Return a chain's cost: each edge's length plus rule 17's cost of its unseen length."""
    pts = np.vstack((c, waypoints))
    k = params.memory_unseen_cost
    return sum(math.hypot(*(b - a)) + k * memory.seen_space.unseen_length_m(a, b)
               for a, b in zip(pts[:-1], pts[1:]))


def reference_length(memory, graph, c, g, params, opf):
    """Plain Dijkstra over every edge, each lane tested against every point (Sec. 3).

    Node-to-node edges up to memory_edge_max_m first, then of any length (as plan()); lanes
    from C also against C's scan; u_i of eq. 2 seen from C; nodes within the subgoal
    tolerance of C left out. An edge costs its length plus memory_unseen_cost times its
    length through unseen space (rule 17); the cheapest chain's cost is returned.
    """
    r = params.effective_radius_m
    field = memory.field(c, params)
    o = field.points_xy
    lim2 = np.maximum(r + field.uncertainty_m - 1e-9, 0.0) ** 2
    scan_lim2 = np.maximum(r + opf.uncertainty_m - 1e-9, 0.0) ** 2
    nodes = graph.nodes_xy
    nodes = nodes[np.hypot(*(nodes - c).T) > params.subgoal_tolerance_m]
    pts = np.vstack((nodes, c, g))
    m = len(nodes)
    start, goal = m, m + 1

    def safe_from(i):
        """Whether the lane from pts[i] to every pts[k] is safe (brute force)."""
        a = pts[i]
        ab = pts - a                                       # (K, 2)
        ok = np.ones(len(pts), dtype=bool)
        for q, l2 in ((o, lim2), (opf.points_xy, scan_lim2) if i == start else (o[:0], [])):
            if len(q) == 0:
                continue
            ap = q - a                                     # (P, 2)
            len2 = np.maximum((ab ** 2).sum(axis=1), 1e-300)
            t = np.clip(ap @ ab.T / len2, 0.0, 1.0)        # (P, K)
            d2 = (ap[:, None, 0] - t * ab[None, :, 0]) ** 2 + \
                (ap[:, None, 1] - t * ab[None, :, 1]) ** 2
            ok &= ~(d2 < np.asarray(l2)[:, None]).any(axis=0)
        return ok

    for limit in (params.memory_edge_max_m, math.inf):
        dist = np.full(m + 2, np.inf)
        dist[start] = 0.0
        done = np.zeros(m + 2, dtype=bool)
        while True:
            n = int(np.argmin(np.where(done, np.inf, dist)))
            if done[n] or not np.isfinite(dist[n]):
                break
            done[n] = True
            if n == goal:
                return dist[goal]
            d = np.hypot(*(pts - pts[n]).T)
            allowed = ~done & safe_from(n)
            if n != start:
                allowed[:m] &= d[:m] <= limit
            if params.memory_unseen_cost > 0.0:
                for k in np.flatnonzero(allowed):
                    d[k] += params.memory_unseen_cost * memory.seen_space.unseen_length_m(
                        pts[n], pts[k])
            dist = np.where(allowed, np.minimum(dist, dist[n] + d), dist)
    return math.inf


def cluttered_world(seed):
    """Ten walls and three discs in an 8 m square, seen from three poses, then from C."""
    segments, free = random_scene(np.random.default_rng(seed), 10, 3, 3.5, (0.2, 0.4), 16,
                                  4.0, 4)
    memory, graph, opf = explore(segments, [Pose2D(*f) for f in free[1:] + free[:1]],
                                 beams=360)
    return memory, graph, opf, free[0]


@pytest.mark.parametrize('unseen_cost', [0.0, 0.25])
@pytest.mark.parametrize('seed', [6, 7, 8])
def test_the_chain_is_the_cheapest_of_a_brute_force_search(seed, unseen_cost):
    """plan() against Dijkstra with every lane tested against every point, three goals.

    Edges of at most 2 m first, so that both passes of plan() are used. Without rule 17's
    cost the cheapest chain is the shortest; with it, A*'s heuristic (unseen_radius_m) must
    stay a lower bound, or the search ends on a dearer chain.
    """
    params = P.with_changes(memory_edge_max_m=2.0, memory_unseen_cost=unseen_cost)
    memory, graph, opf, start = cluttered_world(seed)
    checked = 0
    # the last goal lies beyond range_max of every pose: unseen space all round it
    for g in (-start, start * [1.0, -1.0], start * [-1.0, 1.0], np.array([14.0, 0.5])):
        if not np.all(np.hypot(*(memory.points_xy - g).T) > R + 0.1):
            continue
        plan = graph.plan(start, g, params, opf)
        expected = reference_length(memory, graph, start, g, params, opf)
        assert plan.found == math.isfinite(expected)
        if plan.found:
            assert chain_cost(memory, start, plan.waypoints_xy, params) == \
                pytest.approx(expected, abs=1e-9)
            checked += len(plan.waypoints_xy) > 1
        again = graph.plan(start, g, params, opf)   # with the witnesses kept from the first
        assert again.found == plan.found and again.length_m == plan.length_m
    assert checked >= 2


@pytest.mark.parametrize('seed', range(3))
def test_a_witness_never_contradicts_the_full_lane_test(seed):
    """Random lanes: the blocker is in the lane and the verdict is safety.py's.

    A witness found on one lane blocks another lane only if the full test says it is unsafe.
    """
    memory, graph, opf, c, _, rng = random_world(seed)
    lanes = _Lanes(memory, c, P, opf, True)
    field = memory.field(c, P)
    seg = rng.uniform(-5.0, 5.0, (300, 2, 2))
    seg[:20, 1] = seg[:20, 0]                               # points, as lanes of length 0
    seg[20:40, 0] = c                                       # lanes from C
    witnesses = []
    for a, b in seg:
        from_c = bool(np.array_equal(a, c))
        w = lanes.blocker(a, b, with_opf=from_c)
        safe = segment_is_safe(field, P, a, b) and (not from_c or segment_is_safe(opf, P, a, b))
        assert (w is None) == safe
        if w is not None:
            assert lane_sq_distances(w[0], w[1], a[0], a[1], b[0], b[1]) < w[2]
            if w[3] >= 0:
                witnesses.append(w)
    assert witnesses
    px = np.concatenate((seg[:, 0, 0], seg[:, 1, 0]))
    py = np.concatenate((seg[:, 0, 1], seg[:, 1, 1]))
    search = _Witnesses(lanes, px, py, np.full(px.size, -1, dtype=np.int64), start=-1)
    hub = 300                                               # one node gets every witness
    for w in witnesses[-(WITNESS_SLOTS - 1):]:
        search.add(hub, w)
    cand = np.arange(300)
    blocked = search.prefilter(cand, hub)
    b = np.array([px[hub], py[hub]])
    for k in cand:
        a = np.array([px[k], py[k]])
        if blocked[k]:
            assert not segment_is_safe(field, P, a, b)
    assert blocked.any() and not blocked.all()


@pytest.mark.parametrize('positions', [3, 400])
def test_the_intrusion_of_points_is_the_brute_force_one_whichever_side_is_queried(positions):
    """max(r + u_i + extra - |P O_i|) wherever it is positive, with few positions or many.

    Only positions in reach of the points' box are measured, and the fewer of those and the
    points are the queries of the cell index: both ways must find every pair within reach.
    """
    memory = ObstacleMemory(P)
    graph = SubgoalGraph(memory, P)
    rng = np.random.default_rng(7)
    o = rng.uniform(-1.0, 1.0, (60, 2))
    angular = rng.uniform(0.0, 0.05, 60)
    keys = memory.cell_keys_of(o)
    order = np.argsort(keys, kind='stable')
    points = _KeyedPoints(o[order], angular[order], keys[order])
    xy = rng.uniform(-3.0, 3.0, (positions, 2))      # many beyond the points' box
    xy[0] = o[0] + (0.12, 0.0)                       # one position inside r + epsilon
    got = graph._intrusion_of(xy, points, P, EPS)
    brute = (R + EPS + angular[None, :] - np.hypot(
        *(xy[:, None, :] - o[None, :, :]).transpose(2, 0, 1))).max(axis=1)
    inside = brute > 0.0
    assert inside[0] and (positions == 3 or not inside.all())
    assert np.allclose(got[inside], brute[inside], rtol=0.0, atol=1e-12)
    assert np.all(~(got[~inside] > 0.0))


def test_new_points_drop_the_nodes_they_crowd_and_only_those():
    """The rule of _drop_stale against its definition, scan by scan.

    Nodes in or next to a coarse cell with inserted or removed points go exactly when the
    remembered points (now) or the scan's own returns leave them without epsilon, the others
    exactly when the returns do; each node's crowding bound stays at or above its true value.
    A crate that moves makes points appear and be cleared.
    """
    memory = ObstacleMemory(P)
    graph = SubgoalGraph(memory, P)
    rng = np.random.default_rng(4)
    walls = polyline((-1.0, 1.5), (3.0, 1.5))
    checked = dropped = 0
    for k in range(14):
        shift = 0.03 * k
        scene = np.concatenate((box(1.0 + shift, -0.4, 1.5 + shift, 0.2 + shift), walls))
        pose = Pose2D(*rng.uniform(-0.6, 0.0, 2))
        scan = cast(pose, scene, beams=720)
        opf = build_obstacle_point_field(scan, pose, P)
        before = np.flatnonzero(graph._alive)
        update = memory.update(scan, opf, P)
        graph.add_scan(opf, build_boundary_field(opf, P), P, update)
        if before.size == 0:
            continue
        true = graph._intrusion(graph._xy[before], P, EPS)
        near = np.isin(memory.coarse_cells_of(graph._xy[before]),
                       dilate_coarse(update.changed_coarse))
        kept = graph._alive[before]
        cleared = np.isin(graph._anchor[before], update.removed_keys)
        returns = _own_returns(opf, P, memory)
        o, angular = returns.xy, returns.angular
        by_scan = graph._intrusion_of(graph._xy[before], returns, P, EPS) > 1e-9
        brute = P.effective_radius_m + EPS + angular[None, :] - np.hypot(
            *(graph._xy[before][:, None, :] - o[None, :, :]).transpose(2, 0, 1))
        assert np.array_equal(by_scan, brute.max(axis=1) > 1e-9)
        crowded = true > 1e-9
        assert np.array_equal(kept[near & ~cleared], ~(crowded | by_scan)[near & ~cleared])
        assert np.array_equal(kept[~near & ~cleared], ~by_scan[~near & ~cleared])
        assert np.all(graph._crowding[before[kept]] >= true[kept] - 1e-12)
        checked += int((near & ~cleared).sum())
        dropped += int((near & ~cleared & crowded).sum())
    assert checked > 100 and dropped > 0


@pytest.mark.parametrize('seed', [6, 9])
def test_cached_safe_lanes_never_outlive_the_points_that_spoil_them(seed):
    """Plan after every scan with one graph: no cached safe lane outlives a new point near it.

    The graph caches node-to-node lanes found safe from any C. Each plan matches brute-force
    Dijkstra over the memory as it is then, from a C that moves (so u_i changes too).
    """
    params = P.with_changes(memory_edge_max_m=2.0)
    segments, free = random_scene(np.random.default_rng(seed), 10, 3, 3.5, (0.2, 0.4), 16,
                                  4.0, 5)
    memory = ObstacleMemory(params)
    graph = SubgoalGraph(memory, params)
    goal = free[4]
    compared = 0
    for c in free[:4]:
        pose = Pose2D(*c)
        scan = cast(pose, segments, beams=360)
        opf = build_obstacle_point_field(scan, pose, params)
        graph.add_scan(opf, build_boundary_field(opf, params), params,
                       memory.update(scan, opf, params))
        for start in free[:4]:
            start = np.asarray(start)
            plan = graph.plan(start, goal, params, opf)
            expected = reference_length(memory, graph, start, goal, params, opf)
            assert plan.found == math.isfinite(expected)
            if plan.found:
                assert chain_cost(memory, start, plan.waypoints_xy, params) == \
                    pytest.approx(expected, abs=1e-9)
                compared += 1
    assert compared >= 4


def door_scene():
    """Return a wall with a door, seen from the start (a chain of a few nodes through it)."""
    wall = np.concatenate((polyline((0.0, -3.0), (0.0, 0.5)), polyline((0.0, 1.1), (0.0, 3.0))))
    start, goal = np.array([-2.0, -1.0]), np.array([2.0, -1.0])
    memory, graph, opf = explore(wall, [Pose2D(*start)])
    return wall, start, goal, memory, graph, opf


def test_a_search_spread_over_cycles_ends_with_the_chain_of_the_whole_search():
    _, start, goal, memory, graph, opf = door_scene()
    whole = graph.plan(start, goal, P, opf)
    assert whole.found and not graph.searching
    graph.start_search(start, goal, P, opf)
    calls = 1
    while (plan := graph.advance_search(1)) is None:   # one step per call
        assert graph.searching
        calls += 1
    assert calls >= 5 and not graph.searching
    np.testing.assert_array_equal(plan.waypoints_xy, whole.waypoints_xy)
    assert plan.length_m == whole.length_m
    np.testing.assert_array_equal(plan.center_xy, start)
    # 0 steps: the whole search in one call
    graph.start_search(start, goal, P, opf)
    assert graph.advance_search(0).found
    with pytest.raises(RuntimeError):
        graph.advance_search(1)
    graph.start_search(start, goal, P, opf)
    graph.cancel_search()
    assert not graph.searching


def test_a_search_over_cycles_plans_on_the_memory_it_began_with():
    wall, start, goal, memory, graph, opf = door_scene()
    graph.start_search(start, goal, P, opf)
    assert graph.advance_search(1) is None
    # the door is closed, and the scan from the start sees it before the search ends
    closed = np.concatenate((wall, polyline((0.0, 0.5), (0.0, 1.1))))
    scan = cast(Pose2D(*start), closed, beams=720)
    opf2 = build_obstacle_point_field(scan, Pose2D(*start), P)
    update = memory.update(scan, opf2, P)
    graph.add_scan(opf2, build_boundary_field(opf2, P), P, update)
    def crossing_y(plan):
        pts = np.vstack((start, plan.waypoints_xy))
        return [a[1] + (b[1] - a[1]) * (-a[0] / (b[0] - a[0]))
                for a, b in zip(pts[:-1], pts[1:]) if a[0] < 0.0 <= b[0]]

    plan = graph.advance_search(0)
    assert plan.found and 0.5 < crossing_y(plan)[0] < 1.1   # through the door, as it was
    # a new search knows the door closed: round the wall's lower end
    assert crossing_y(graph.plan(start, goal, P, opf2))[0] < -3.0


def _noise_read_off(segments, pose, sigma_m, seed=0, beams=720):
    scan = noisy(cast(pose, segments, beams=beams), sigma_m, np.random.default_rng(seed))
    opf = build_obstacle_point_field(scan, pose, P)
    runs = _Runs(opf.points_xy, build_boundary_field(opf, P), opf.size - opf.remembered_count)
    return boundary_noise_m(runs, pose.xy)


@pytest.mark.parametrize('tilt_deg', [0.0, 25.0, 50.0])
@pytest.mark.parametrize('sigma_m', [0.01, 0.03])
def test_the_boundary_noise_read_off_a_scan_is_its_range_sigma_at_any_incidence(
        sigma_m, tilt_deg):
    # a long wall 1.5 m away, turned by tilt: its beams meet it from head-on to grazing
    t = math.radians(tilt_deg)
    along = np.array([-math.sin(t), math.cos(t)])
    foot = np.array([1.5 * math.cos(t), 1.5 * math.sin(t)])
    wall = polyline(tuple(foot - 6 * along), tuple(foot + 6 * along))
    estimates = [_noise_read_off(wall, Pose2D(0.0, 0.0), sigma_m, seed) for seed in range(4)]
    assert np.median(estimates) == pytest.approx(sigma_m, rel=0.2), estimates
    # without noise a straight wall reads none, at any incidence
    assert _noise_read_off(wall, Pose2D(0.0, 0.0), 0.0) < 1e-6


def test_corners_and_a_round_obstacle_do_not_read_as_noise():
    world = np.concatenate((box(1.0, -0.6, 1.6, 0.6), circle((-1.5, 0.5), 0.4),
                            box(-0.6, -2.0, 0.6, -1.4)))
    assert _noise_read_off(world, Pose2D(0.0, 0.0), 0.0) < 1e-3    # a millimetre at most
    assert _noise_read_off(world, Pose2D(0.0, 0.0), 0.02) == pytest.approx(0.02, rel=0.25)


def test_a_held_heading_crosses_a_level_once_under_jitter_and_again_after_a_real_rise():
    jitter = np.array([[3.1, 2.9, 3.05, 2.95, 3.08, 2.92]])      # about level 3, +- 0.1
    held = held_headings(jitter, band=0.3)
    crossings = np.abs(np.diff(np.floor(held), axis=1)).sum()
    assert crossings == 1 and np.abs(np.diff(np.floor(jitter), axis=1)).sum() == 5
    # every fall is followed at once; a rise of more than band is followed less band
    rise = np.array([[3.0, 2.0, 2.2, 2.8, 1.5]])
    assert np.allclose(held_headings(rise, band=0.3), [[3.0, 2.0, 2.0, 2.5, 1.5]])
    # rows are boundaries of their own; band 0 leaves the headings as they are
    both = np.vstack((jitter, jitter[:, ::-1]))
    assert np.allclose(held_headings(both, 0.3)[1], held_headings(jitter[:, ::-1], 0.3)[0])
    assert held_headings(jitter, 0.0) is jitter


CORRIDOR = np.concatenate((polyline((-1.0, 0.4), (4.0, 0.4)), polyline((-1.0, -0.4), (4.0, -0.4)),
                           box(2.0, -0.1, 2.3, 0.1)))
DOWN_THE_CORRIDOR = [Pose2D(float(x), 0.0) for x in np.linspace(0.0, 1.5, 30)]


@pytest.mark.parametrize('sigma_m', [0.01, 0.03])
def test_range_noise_on_straight_walls_adds_few_corner_nodes(sigma_m):
    """Corner nodes under range noise (README): noise on a wall does not read as corners."""
    _, clean, _ = explore(CORRIDOR, DOWN_THE_CORRIDOR, beams=400)
    _, graph, _ = explore(CORRIDOR, DOWN_THE_CORRIDOR, beams=400, noise_sigma_m=sigma_m)
    # without the rule (0.5 r chords, no hysteresis): 2.7-3.0 times the clean count
    assert graph.node_count <= 1.6 * clean.node_count, (graph.node_count, clean.node_count)


@pytest.mark.parametrize('sigma_m', [0.01, 0.03])
def test_fitted_points_set_their_chords_by_the_noise_of_one_reading(sigma_m):
    """Rules 14-15 with the memory: the fit leaves corners and rims as noisy as one reading.

    Read off the fitted boundaries alone, the noise is a fraction of sigma, the chords shrink
    and those noisy parts read as corners: 1.8-2.3 times the clean count. With the sigma of one
    reading (the averager's) the count is the raw one's or less.
    """
    _, clean, _ = explore(CORRIDOR, DOWN_THE_CORRIDOR, beams=400)
    _, graph, _ = explore(CORRIDOR, DOWN_THE_CORRIDOR, beams=400, noise_sigma_m=sigma_m,
                          averager=RangeAverager())
    _, unread, _ = explore(CORRIDOR, DOWN_THE_CORRIDOR, beams=400, noise_sigma_m=sigma_m,
                           averager=RangeAverager(), reading_sigma=False)
    assert graph.node_count <= 1.4 * clean.node_count < unread.node_count, \
        (graph.node_count, clean.node_count, unread.node_count)


def test_a_noisy_corner_keeps_its_arc():
    """Longer chords and the hysteresis do not smooth a real corner away (up to 2 cm)."""
    # two faces of a box seen at once: its near corner (1, 1) turns inside one boundary
    square = box(1.0, 1.0, 1.6, 1.6)
    poses = [Pose2D(float(x), 0.0) for x in np.linspace(-0.3, 0.3, 10)]
    for sigma_m in (0.0, 0.01, 0.02):
        memory, graph, _ = explore(square, poses, beams=400, noise_sigma_m=sigma_m)
        off = graph.nodes_xy - np.array([1.0, 1.0])
        dist = np.hypot(off[:, 0], off[:, 1])
        near = off[(dist > R) & (dist < R + memory.angular_m.max() + EPS + 0.1)]
        heading = np.degrees(np.arctan2(near[:, 1], near[:, 0]))
        # round the corner's outside, from its lower face's normal (-90 degrees) to its left
        # face's (-180, the end of arctan2's range): nodes in at least 3 directions 10 degrees
        # apart (4 without noise)
        turn = heading[heading < -85.0]
        assert np.unique(np.round(turn / 10.0)).size >= 3, (sigma_m, np.sort(heading))


def test_a_corner_node_stands_on_its_spans_outermost_point_and_clears_all_of_it():
    rng = np.random.default_rng(3)
    points = rng.normal(0.0, 0.05, (200, 2)) + np.column_stack((np.linspace(0, 2, 200),
                                                                 np.zeros(200)))
    first = rng.integers(0, 150, 40)
    last = first + rng.integers(0, 50, 40)
    angle = rng.uniform(-math.pi, math.pi, 40)
    normals = np.column_stack((np.cos(angle), np.sin(angle)))
    best = outermost_points(points, first, last, normals)
    d = 0.17
    for j in range(40):
        span = points[first[j]:last[j] + 1]
        assert first[j] <= best[j] <= last[j]
        assert points[best[j]] @ normals[j] == pytest.approx((span @ normals[j]).max())
        node = points[best[j]] + d * normals[j]
        assert np.hypot(*(span - node).T).min() >= d - 1e-12
    # a span of one point is that point
    assert outermost_points(points, np.array([7]), np.array([7]), normals[:1])[0] == 7


def test_dropped_nodes_leave_the_arrays_between_searches_and_no_chain_changes(monkeypatch):
    # Range noise makes nodes come and go with every scan; without compaction the arrays
    # keep every node ever made. With it they hold at most the live nodes and as many
    # dropped ones (or COMPACT_MIN_DROPPED), and the live nodes, their order and every
    # chain planned are those of the arrays that keep everything.
    import nav_subgoal.planner.subgoal_graph as module
    wall = np.concatenate((polyline((0.0, -3.0), (0.0, 0.5)), polyline((0.0, 1.1), (0.0, 3.0)),
                           circle((-1.0, 1.5), 0.3)))
    poses = [Pose2D(-2.0 + 0.02 * k, -1.0 + 0.01 * k, 0.05 * k) for k in range(60)]
    goal = np.array([2.0, -1.0])
    runs = {}
    for minimum in (10**9, 16):
        monkeypatch.setattr(module, 'COMPACT_MIN_DROPPED', minimum)
        memory, graph, opf = explore(wall, poses[:30], noise_sigma_m=0.01, seed=4)
        first = graph.plan(np.array([poses[29].x_m, poses[29].y_m]), goal, P, opf)
        bound_ok = []
        for k, pose in enumerate(poses[30:], start=30):
            scan = noisy(cast(pose, wall, beams=720), 0.01, np.random.default_rng(k))
            opf = build_obstacle_point_field(scan, pose, P)
            update = memory.update(scan, opf, P)
            added = graph.add_scan(opf, build_boundary_field(opf, P), P, update)
            bound_ok.append(graph.stored_count <= added + max(minimum, 2 * graph.node_count))
        c = np.array([poses[-1].x_m, poses[-1].y_m])
        runs[minimum] = (first, graph.plan(c, goal, P, opf), graph.nodes_xy.copy(),
                         graph.stored_count, all(bound_ok))
    kept, compacted = runs[10**9], runs[16]
    assert compacted[3] < kept[3] / 2          # nodes came and went, and were let go
    assert compacted[4]                          # the bound held after every scan
    np.testing.assert_array_equal(compacted[2], kept[2])
    for a, b in zip(compacted[:2], kept[:2]):
        assert a.found and b.found
        np.testing.assert_array_equal(a.waypoints_xy, b.waypoints_xy)


def test_rule_17_of_two_chains_of_nearly_one_length_the_one_through_seen_space_wins():
    """A wall between C and G, 5 cm longer above than below; the space above was seen.

    Without rule 17's cost the chain goes below, the shorter way by 5.5 cm, through the
    wall's shadow that no beam crossed (bench rooms 7 went so through a thick wall's unseen
    inside); with it, above, where a scan with a 200 deg field of view looked.
    """
    wall = polyline((2.0, -1.0), (2.0, 1.05))
    start, goal = np.array([0.0, 0.0]), np.array([4.0, 0.0])
    memory = ObstacleMemory(P)
    graph = SubgoalGraph(memory, P)
    for pose, fov in ((Pose2D(3.0, 0.7, math.radians(56.0)), math.radians(200.0)),
                      (Pose2D(*start), 2 * math.pi)):
        scan = cast(pose, wall, beams=720, fov_rad=fov)
        opf = build_obstacle_point_field(scan, pose, P)
        graph.add_scan(opf, build_boundary_field(opf, P), P, memory.update(scan, opf, P))
    crossings = {}
    for cost in (0.0, 0.25):
        plan = graph.plan(start, goal, P.with_changes(memory_unseen_cost=cost), opf)
        assert plan.found
        assert_chain_safe(memory, start, plan, opf)
        pts = np.vstack((start, plan.waypoints_xy))
        crossings[cost] = [a + (b - a) * ((2.0 - a[0]) / (b[0] - a[0]))
                           for a, b in zip(pts[:-1], pts[1:]) if a[0] < 2.0 <= b[0]][0][1]
    assert crossings[0.0] < -1.0 and crossings[0.25] > 1.05
    below = np.array([[2.0, -1.2], [3.0, -0.6]])
    above = np.array([[2.0, 1.25], [3.0, 0.6]])
    seen = memory.seen_space
    assert seen.unseen_length_m(*below) > seen.unseen_length_m(*above) + 0.25


def search_steps(graph, start, goal, params, opf):
    """Return the steps a search takes (advance_search one step at a time) and its plan."""
    graph.start_search(start, goal, params, opf)
    steps = 1
    while (plan := graph.advance_search(1)) is None:
        steps += 1
    return steps, plan


def test_rule_17_costs_the_search_few_steps_more_than_lengths_alone():
    """The witnesses go to every candidate parent, those whose unseen cost is known too.

    Rule 17 works an edge's unseen cost out when the edge comes off the open list, so a node
    is often re-parented. Its re-parenting tried the known witnesses only on the parents
    whose cost was not worked out yet: one whose cost was, and whose edge a witness found
    since blocks, went to the lane test (the edge cache's blocking point) and cost a search
    step and a re-parenting each time. Bench `maze` 3 took some 22 000 steps a search
    instead of 7 000 without the cost, 5-10 s of holding still at 400 a scan. Same chains.
    """
    rule_17 = P.with_changes(memory_unseen_cost=0.02)
    assert rule_17.memory_unseen_cost == PlannerParams().memory_unseen_cost
    lengths_only = P.with_changes(memory_unseen_cost=0.0)
    steps = {0.0: 0, 0.02: 0}
    for seed in (8, 10, 12, 13):
        memory, graph, opf, start = cluttered_world(seed)
        for g in (-start, start * [1.0, -1.0], start * [-1.0, 1.0], np.array([14.0, 0.5])):
            if not np.all(np.hypot(*(memory.points_xy - g).T) > R + 0.1):
                continue
            for params in (lengths_only, rule_17):
                graph._cache.clear()                # each search starts with no edge known
                n, plan = search_steps(graph, start, g, params, opf)
                again, replan = search_steps(graph, start, g, params, opf)   # cache kept
                assert replan.length_m == plan.length_m
                steps[params.memory_unseen_cost] += n + again
    assert steps[0.0] > 1000
    assert steps[0.02] <= 1.2 * steps[0.0]


def serpentine(walls=4, width_m=4.0, gap_m=0.8, pitch_m=1.0):
    """Parallel walls across a box, each open at alternate ends: one way, back and forth."""
    segs = list(box(-0.5 * width_m, 0.0, 0.5 * width_m, walls * pitch_m + pitch_m))
    for k in range(walls):
        y = (k + 1) * pitch_m
        if k % 2:
            segs.extend(polyline((-0.5 * width_m + gap_m, y), (0.5 * width_m, y)))
        else:
            segs.extend(polyline((-0.5 * width_m, y), (0.5 * width_m - gap_m, y)))
    return np.array(segs, dtype=float).reshape(-1, 2, 2)


def seen_serpentine():
    """Return the serpentine seen from every lane of it: C in the first lane, G in the last."""
    segments = serpentine()
    poses = [Pose2D(x, y + 0.5) for y in range(5) for x in (-1.5, 0.0, 1.5)]
    memory, graph, opf = explore(segments, poses[1:] + poses[:1])
    return memory, graph, opf, np.array([-1.5, 0.5]), np.array([1.5, 4.5])


class _NoBound(sg.FreeSpaceBound):
    """The search without rule 20: no raster (Euclid alone, every edge offered)."""

    def __init__(self, points_xy, radius_m, goal_xy, extent_xy):
        super().__init__(points_xy[:0], radius_m, goal_xy, extent_xy)


def test_rule_20_round_the_walls_the_search_tests_far_fewer_lanes(monkeypatch):
    """In a serpentine the straight line to G runs through four walls.

    With Euclid alone A* offers every node in reach and tries the lanes through the walls
    first; with the bound round the walls it goes down the lanes. Same chain, far fewer
    steps and lane tests.
    """
    memory, graph, opf, start, goal = seen_serpentine()
    steps, plan = search_steps(graph, start, goal, P, opf)
    assert plan.found
    assert_chain_safe(memory, start, plan, opf)
    checks = plan.edge_checks
    monkeypatch.setattr(sg, 'FreeSpaceBound', _NoBound)
    graph._cache.clear()
    steps_without, without = search_steps(graph, start, goal, P, opf)
    assert without.found and without.length_m == pytest.approx(plan.length_m, abs=1e-9)
    assert 2 * steps < steps_without and 2 * checks < without.edge_checks, \
        (steps, steps_without, checks, without.edge_checks)


def test_rule_20_the_bound_at_c_never_exceeds_the_cheapest_chain():
    """The brute-force worlds: s max(0, k - 2) at C is at most the cheapest chain's cost."""
    checked = 0
    for seed in (6, 7, 8, 9):
        memory, graph, opf, start = cluttered_world(seed)
        for g in (-start, start * [1.0, -1.0], start * [-1.0, 1.0]):
            expected = reference_length(memory, graph, start, g, P, opf)
            # the search's radius: the least lane limit, r + eq. 2's floor (0) - tolerance
            bound = sg.FreeSpaceBound(memory.points_xy, R - LANE_TOLERANCE_M, g,
                                      start[None, :])
            got = float(bound.lower_bound_m(start[None, :])[0])
            assert got <= expected + 1e-9
            checked += math.isfinite(expected) and got > 0.0
    assert checked >= 3


def reverse_costs(memory, graph, c, g, params, opf):
    """Per search row (nodes, C, G as plan() lays them out), the cheapest cost to G.

    Dijkstra from G over every safe edge (brute-force lanes, as reference_length; edges to
    C also against C's scan), lengths only.
    """
    r = params.effective_radius_m
    field = memory.field(c, params)
    nodes = graph.nodes_xy
    nodes = nodes[np.hypot(*(nodes - c).T) > params.subgoal_tolerance_m]
    pts = np.vstack((nodes, c, g))
    m = len(nodes)
    start, goal = m, m + 1
    lim2 = np.maximum(r + field.uncertainty_m - 1e-9, 0.0) ** 2
    scan_lim2 = np.maximum(r + opf.uncertainty_m - 1e-9, 0.0) ** 2

    def blocked(q, l2, a, ab):
        ap = q - a
        len2 = np.maximum((ab ** 2).sum(axis=1), 1e-300)
        t = np.clip(ap @ ab.T / len2, 0.0, 1.0)
        d2 = (ap[:, None, 0] - t * ab[None, :, 0]) ** 2 + \
            (ap[:, None, 1] - t * ab[None, :, 1]) ** 2
        return (d2 < l2[:, None]).any(axis=0)

    safe = np.array([~blocked(field.points_xy, lim2, pts[i], pts - pts[i])
                     for i in range(len(pts))])
    safe[start] &= ~blocked(opf.points_xy, scan_lim2, pts[start], pts - pts[start])
    safe[:, start] = safe[start]
    dist = np.full(len(pts), np.inf)
    dist[goal] = 0.0
    done = np.zeros(len(pts), dtype=bool)
    while True:
        n = int(np.argmin(np.where(done, np.inf, dist)))
        if done[n] or not np.isfinite(dist[n]):
            return pts, dist
        done[n] = True
        d = np.hypot(*(pts - pts[n]).T)
        dist = np.where(safe[n] & ~done, np.minimum(dist, dist[n] + d), dist)


@pytest.mark.parametrize('seed', [6, 7, 8])
def test_rule_20_an_inconsistent_bound_still_gives_the_cheapest_chain(seed, monkeypatch):
    """A node closed on a dearer way is re-opened when a cheaper one turns up.

    The raster's bound is admissible but not consistent (a short edge's ends can differ by
    a cell in it). Here the bound is the exact cost to G at the nodes of the cheapest chain
    but one, S_k, and 0 elsewhere: admissible, and as inconsistent as that can be. A* then
    takes S_k off the list by a dearer way first (the chain's own nodes wait at the full
    cost), and without re-opening it ends on a dearer chain.
    """
    params = P.with_changes(memory_edge_max_m=100.0, memory_unseen_cost=0.0)   # one pass
    memory, graph, opf, start = cluttered_world(seed)
    tried = 0
    for g in (-start, start * [1.0, -1.0], start * [-1.0, 1.0]):
        if not np.all(np.hypot(*(memory.points_xy - g).T) > R + 0.1):
            continue
        pts, to_goal = reverse_costs(memory, graph, start, g, params, opf)
        best = graph.plan(start, g, params, opf)
        assert best.found == np.isfinite(to_goal[-2])
        if not best.found:
            continue
        assert best.length_m == pytest.approx(to_goal[-2], abs=1e-9)
        rows = [int(np.argmin(np.hypot(*(pts - w).T))) for w in best.waypoints_xy[:-1]]
        for k in range(1, len(rows)):            # S_1 is seen from C: not that one
            bound = np.zeros(len(pts))
            bound[rows] = to_goal[rows]
            bound[rows[k]] = 0.0

            def lower_bound_m(self, xy, bound=bound, pts=pts):
                near = np.argmin(np.hypot(xy[:, None, 0] - pts[None, :, 0],
                                          xy[:, None, 1] - pts[None, :, 1]), axis=1)
                return bound[near]
            monkeypatch.setattr(sg.FreeSpaceBound, 'lower_bound_m', lower_bound_m)
            graph._cache.clear()
            plan = graph.plan(start, g, params, opf)
            monkeypatch.undo()
            assert plan.found
            assert plan.length_m == pytest.approx(to_goal[-2], abs=1e-9)
            tried += 1
    assert tried >= 1


def corridor_world(width_m, length_m=1.6, bend_rad=0.0):
    """Two blocks with a corridor between them, from x = 0 along y = 0, bent halfway.

    Returns the segments and the corridor's centre line (its mouth, bend and exit).
    """
    h = 0.5 * width_m
    c0, c1 = np.zeros(2), np.array([0.5 * length_m, 0.0])
    c2 = c1 + 0.5 * length_m * np.array([math.cos(bend_rad), math.sin(bend_rad)])
    n1, n2 = np.array([0.0, 1.0]), np.array([-math.sin(bend_rad), math.cos(bend_rad)])
    miter = (n1 + n2) / (1.0 + math.cos(bend_rad))
    segs = list(box(-3.0, -3.0, length_m + 3.0, 3.0))
    for side in (1.0, -1.0):
        wall = [c0 + side * h * n1, c1 + side * h * miter, c2 + side * h * n2]
        segs.extend(polyline((wall[0][0], 3.0 * side), *map(tuple, wall),
                             (wall[2][0], 3.0 * side)))
    return np.array(segs, dtype=float).reshape(-1, 2, 2), np.array([c0, c1, c2])


@pytest.mark.parametrize('rule_21', [True, False])
def test_rule_21_a_bent_corridor_2_2_r_wide_gets_nodes_on_its_axis_and_a_chain_through(
        rule_21, monkeypatch):
    """A corridor 2.2 r wide and 1.6 m long, bent 12 degrees halfway: no node keeps epsilon in it.

    Rule 21 puts nodes at the middles of its walls' returns: on its axis, each kept while
    every point leaves it PASSAGE_MIN_MARGIN_M over r + u_i. The chain from a C west of it
    to a G east of it runs through them. Without the rule the only edges through would run
    from a node before the mouth to one after the exit, and round the bend there is none:
    no chain (a straight corridor needs those two nodes within a few mm of its axis).
    """
    if not rule_21:
        monkeypatch.setattr(sg, '_passage_middles', lambda *a: None)
    width = 2.2 * R
    segments, axis = corridor_world(width, bend_rad=math.radians(12.0))
    c0, c1, c2 = axis
    out = (c2 - c1) / np.hypot(*(c2 - c1))
    poses = [Pose2D(-0.4, 0.0), Pose2D(0.3, 0.0), Pose2D(*(c1 + 0.3 * out)),
             Pose2D(*(c2 + 0.4 * out))]
    memory, graph, opf = explore(segments, poses, beams=1080)
    start, goal = np.array([-1.0, 0.4]), c2 + 1.0 * out + np.array([0.0, -0.4])
    xy = graph.nodes_xy
    # distance of each node to the centre line, and whether it lies along the corridor
    t1 = np.clip(xy[:, 0] / c1[0], 0.0, 1.0)
    d1 = np.hypot(xy[:, 0] - t1 * c1[0], xy[:, 1])
    s2 = (xy - c1) @ out
    d2 = np.abs((xy - c1) @ np.array([-out[1], out[0]]))
    along = ((xy[:, 0] > 0.0) & (xy[:, 0] < c1[0]) & (d1 < 0.5 * width)) | \
        ((s2 > 0.0) & (s2 < np.hypot(*(c2 - c1))) & (d2 < 0.5 * width))
    inside = xy[along]
    plan = graph.plan(start, goal, P, None)
    if not rule_21:
        assert inside.shape[0] == 0
        assert not plan.found
        return
    assert inside.shape[0] >= 10
    assert np.minimum(d1, d2)[along].max() < 0.003
    d = np.hypot(inside[:, None, 0] - memory.points_xy[None, :, 0],
                 inside[:, None, 1] - memory.points_xy[None, :, 1])
    assert (d - R - memory.angular_m[None, :]).min() >= sg.PASSAGE_MIN_MARGIN_M - 1e-9
    assert plan.found
    pts = np.vstack((start, plan.waypoints_xy))
    field = memory.field(start, P)
    for a, b in zip(pts[:-1], pts[1:]):
        assert segment_is_safe(field, P, a, b)


@pytest.mark.parametrize('width_r', [1.9, 2.8])
def test_rule_21_no_passage_nodes_where_the_gap_is_closed_or_wide_enough_for_epsilon(width_r):
    """Narrower than 2 r (closed even with u = 0) or wider than 2 (r + u + epsilon): none."""
    segments, _ = corridor_world(width_r * R)
    memory, graph, opf = explore(segments, [Pose2D(-0.4, 0.0), Pose2D(2.0, 0.0)], beams=1080)
    runs = sg._Runs(opf.points_xy, build_boundary_field(opf, P), opf.size - opf.remembered_count)
    u = sg.angular_term(opf.range_m, opf.angular_resolution_rad, P, opf.noise_margin_m)
    assert sg._passage_middles(runs, u[runs.idx], R, EPS) is None


@pytest.mark.parametrize('sigma_m, expect', [(0.001, True), (0.005, False)])
def test_rule_21_under_range_noise_a_passage_must_leave_three_sigmas_more(sigma_m, expect):
    """A middle is off the axis by its pair's noise: the margin must be 3 sigma over 2 mm.

    The corridor of 2.2 r leaves 1.3 cm less u_i: with sigma 1 mm its nodes are made, with
    sigma 5 mm (3 sigma + 2 mm = 1.7 cm) none.
    """
    segments, _ = corridor_world(2.2 * R)
    memory = ObstacleMemory(P)
    graph = SubgoalGraph(memory, P)
    for pose in (Pose2D(-0.4, 0.0), Pose2D(0.3, 0.0), Pose2D(1.3, 0.0)):
        scan = cast(pose, segments, beams=1080)
        opf = build_obstacle_point_field(scan, pose, P)
        graph.add_scan(opf, build_boundary_field(opf, P), P, memory.update(scan, opf, P),
                       reading_sigma_m=sigma_m)
    xy = graph.nodes_xy
    inside = (xy[:, 0] > 0.0) & (xy[:, 0] < 1.6) & (np.abs(xy[:, 1]) < 1.1 * R)
    assert inside.any() == expect
