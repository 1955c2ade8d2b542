"""Memory mode (issue 12): planning over a remembered obstacle field with a safe subgoal graph.

The bench cases maze:1 and rooms:1 (nav-subgoal bench's seeded grid maps, r = 0.23 m, 1080
beams) are ones the memoryless Alg. 3 does not finish within their 600 s (it follows walls for
more than 200 m); planning over memory reaches them.
"""
import math

import numpy as np
import pytest
from scenes import box, cast, drive, polyline

from nav_subgoal.bench.suite import run_case
from nav_subgoal.bench.worlds import FAMILIES, generate_case
from nav_subgoal.planner.navigator import Navigator, VERDICT_SCANS
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.types import Mode, Pose2D

MEMORY = PlannerParams(memory=True)


@pytest.mark.parametrize('family,index', [('maze', 1), ('rooms', 1)])
def test_memory_mode_reaches_grid_maps_the_memoryless_mode_does_not_finish(family, index):
    case = generate_case(family, index)
    record, _ = run_case(case, FAMILIES[family], 'nav_subgoal-memory')
    assert record.outcome == 'reached' and record.contacts == 0, record.reason
    assert record.path_length_m < 1.6 * record.optimum_m


def test_a_goal_outside_a_closed_room_is_unreachable_once_the_walls_are_seen():
    nav = Navigator(MEMORY)
    nav.set_goal(5.0, 0.0)
    r = drive(nav, box(-1.5, -1.0, 1.5, 1.0), Pose2D(), max_steps=400)
    assert r['final'] is Mode.UNREACHABLE and not r['contact']
    assert 'wall it off' in r['outputs'][-1].reason
    assert nav.remembered_points > 100


def test_a_goal_at_the_centre_of_a_disc_is_unreachable_by_the_separation_proof():
    a = np.linspace(0.0, 2 * math.pi, 49)
    disc = polyline(*zip(2.0 + 0.5 * np.cos(a), 0.5 * np.sin(a)))
    nav = Navigator(MEMORY)
    nav.set_goal(2.0, 0.0)
    r = drive(nav, disc, Pose2D(), max_steps=1500)
    assert r['final'] is Mode.UNREACHABLE and not r['contact']
    assert 'wall it off' in r['outputs'][-1].reason


def test_memory_mode_passes_the_2_2_r_corridor_a_grid_planner_cannot():
    from nav_subgoal.sim.runner import laser_for_world, params_for_world, run_closed_loop
    from nav_subgoal.sim.world import load_world
    from rosutil import WORLDS
    w = load_world(WORLDS / 'stress_corridor.yaml')
    result = run_closed_loop(w, params_for_world(w, memory=True), laser_for_world(w),
                             max_time_s=120.0, control_period_s=0.2)
    assert result.outcome == 'reached' and result.contacts == 0, result.summary_line()
    crossing = result.trajectory[np.argmin(np.abs(result.trajectory[:, 0] - 4.5))]
    assert abs(crossing[1] - 3.0) < 0.143 - 0.1                   # through the corridor


# Clutter:4 of the bench (clutter_d10), the obstacles within 1 m of the robot's way. The corners
# (5.506, 4.767) and (5.72, 5.22) leave a gap of 0.501 m: open for 2 r = 0.5 m but closed for
# 2 (r + u_i). The memory keeps one point per cell of r / 8, up to 0.18 r from the returns it
# stands for, so it showed the gap open; the chain led into it, to subgoal nodes that lie within
# r + u_i of returns the scan sees there. The lane [C S_1], checked against the scan, was then
# safe or not as the beams sampled the corner, and the chain flipped between a node ahead and
# one behind C: the robot turned in place at (5.5, 5.05) from t = 14 s to the 150 s timeout.
CLUTTER_4 = [
    [(2.187, 4.375), (2.414, 4.112), (2.555, 4.096), (2.71, 4.151), (3.303, 5.031),
     (2.232, 4.677)],
    [(2.047, 5.765), (2.289, 5.218), (2.252, 5.796), (2.23, 5.884)],
    [(8.506, 5.817), (8.894, 5.414), (9.103, 6.036), (8.559, 5.922)],
    [(6.986, 4.704), (7.114, 4.59), (7.696, 4.974), (7.57, 5.069)],
    [(7.771, 5.01), (7.775, 4.968), (8.213, 4.921), (7.993, 5.575), (7.856, 5.521)],
    [(7.243, 4.997), (7.256, 4.848), (7.537, 4.85), (7.403, 5.23), (7.371, 5.252)],
    [(7.162, 5.786), (7.194, 5.562), (7.587, 5.621), (7.336, 5.971)],
    [(3.491, 5.469), (3.517, 5.13), (3.553, 5.094), (3.553, 5.569)],
    [(5.276, 4.504), (5.456, 4.435), (5.623, 4.728), (5.506, 4.767)],
    [(4.44, 5.961), (4.518, 5.884), (5.098, 6.227), (4.693, 6.392)],
    [(4.084, 6.536), (4.127, 6.274), (5.256, 6.078), (5.265, 6.34)],
    [(5.9, 3.966), (6.081, 3.721), (6.509, 4.316), (6.345, 4.637), (6.262, 4.639), (6.067, 4.619)],
    [(2.142, 5.051), (2.183, 4.704), (2.61, 4.91), (2.614, 5.07), (2.337, 5.128)],
    [(5.631, 3.858), (5.643, 3.146), (5.947, 3.086), (6.188, 3.145), (5.852, 4.165)],
    [(5.72, 5.22), (6.242, 5.203), (6.525, 5.802)],
    [(3.858, 4.42), (4.354, 4.053), (4.639, 3.981), (4.758, 4.118), (4.738, 4.538),
     (4.376, 4.968)],
    [(5.349, 6.302), (5.552, 5.926), (6.004, 6.241), (5.852, 6.362), (5.505, 6.493)],
]


def test_memory_mode_does_not_stall_at_a_gap_that_only_the_thinned_memory_shows_open():
    segments = np.concatenate([polyline(*p, closed=True) for p in CLUTTER_4]
                              + [box(0.0, 0.0, 10.0, 7.0)])
    nav = Navigator(MEMORY.with_changes(body_radius_m=0.2, safety_clearance_m=0.05,
                                        goal_tolerance_m=0.1, max_linear_speed_mps=0.5))
    nav.set_goal(9.3, 4.479)
    r = drive(nav, segments, Pose2D(0.7, 5.794, -0.152), max_steps=600, beams=541,
              fov_rad=math.radians(270.0), max_range_m=10.0)
    assert r['final'] is Mode.GOAL_REACHED and not r['contact'], r['outputs'][-1].reason
    assert r['min_clearance'] > nav.params.body_radius_m


def test_the_chain_and_the_memory_are_in_the_output_and_the_memory_can_be_cleared():
    wall = polyline((1.5, -1.0), (1.5, 1.2))
    nav = Navigator(MEMORY)
    nav.set_goal(3.0, 0.0)
    out = nav.step(cast(Pose2D(), wall), Pose2D(), 0.1)
    assert out.chain_xy is not None and len(out.chain_xy) >= 3      # C, a subgoal, G
    np.testing.assert_allclose(out.chain_xy[0], [0.0, 0.0])
    np.testing.assert_allclose(out.chain_xy[-1], [3.0, 0.0])
    np.testing.assert_allclose(out.subgoal_xy, out.chain_xy[1])
    assert out.memory_xy is not None and len(out.memory_xy) == nav.remembered_points > 0
    assert nav.subgoal_nodes >= len(out.chain_xy) - 2          # the chain's nodes are the graph's
    assert out.reason.startswith('planning over memory')
    nav.clear_memory()
    assert nav.remembered_points == 0 and nav.subgoal_nodes == 0
    memoryless = Navigator(PlannerParams())
    memoryless.set_goal(3.0, 0.0)
    plain = memoryless.step(cast(Pose2D(), wall), Pose2D(), 0.1)
    assert plain.chain_xy is None and plain.memory_xy is None


def test_memory_mode_remembers_scans_without_a_goal_and_needs_the_scan():
    wall = polyline((1.5, -1.0), (1.5, 1.2))
    nav = Navigator(MEMORY)
    nav.step(cast(Pose2D(), wall), Pose2D(), 0.1)                  # no goal yet
    assert nav.remembered_points > 0
    from nav_subgoal.planner.obstacle_points import build_obstacle_point_field
    opf = build_obstacle_point_field(cast(Pose2D(), wall), Pose2D(), MEMORY)
    with pytest.raises(ValueError, match='needs the scan'):
        nav.step_fields(opf, None, Pose2D(), 0.1)


def test_a_chain_planned_from_an_earlier_place_is_taken_up_only_from_a_node_c_reaches_safely():
    from scenes import cast as cast_scan
    from nav_subgoal.planner.boundaries import build_boundary_field
    from nav_subgoal.planner.navigator import _joined
    from nav_subgoal.planner.obstacle_memory import ObstacleMemory
    from nav_subgoal.planner.obstacle_points import build_obstacle_point_field
    from nav_subgoal.planner.safety import segment_is_safe
    from nav_subgoal.planner.subgoal_graph import SubgoalGraph
    p = PlannerParams(memory=True)
    wall = np.concatenate((polyline((0.0, -3.0), (0.0, 0.5)), polyline((0.0, 1.1), (0.0, 3.0))))
    memory = ObstacleMemory(p)
    graph = SubgoalGraph(memory, p)

    def see(pose, segments):
        scan = cast_scan(pose, segments)
        opf = build_obstacle_point_field(scan, pose, p)
        graph.add_scan(opf, build_boundary_field(opf, p), p, memory.update(scan, opf, p))
        return opf

    start, goal = np.array([-2.0, -1.0]), np.array([2.0, -1.0])
    opf = see(Pose2D(*start), wall)
    chain = graph.plan(start, goal, p, opf).waypoints_xy
    assert len(chain) >= 2
    # from a point on the way to S_1, with the same memory: the cheapest node that holds, a
    # suffix of the chain whose lane from there is safe
    c = start + 0.5 * (chain[0] - start)
    rest = _joined(graph, p, c, opf, chain)
    assert rest is not None
    np.testing.assert_array_equal(rest, chain[len(chain) - len(rest):])
    assert segment_is_safe(memory.field(c, p), p, c, rest[0])
    # the door seen closed: the chain's nodes lie in the doorway, within r + u_i of its new
    # points, and G lies behind the wall, so no lane from C to any of them is safe
    closed = np.concatenate((wall, polyline((0.0, 0.5), (0.0, 1.1))))
    assert _joined(graph, p, c, see(Pose2D(*c), closed), chain) is None
    # walled in: no lane from C to any node is safe
    cell = box(c[0] - 0.4, c[1] - 0.4, c[0] + 0.4, c[1] + 0.4)
    assert _joined(graph, p, c, see(Pose2D(*c), np.concatenate((closed, cell))), chain) is None


def test_a_search_spread_over_cycles_holds_the_robot_still_meanwhile_and_reaches_the_goal():
    # a cup open to the west between the start and the goal: the chain runs round it
    cup = polyline((1.0, -1.0), (2.0, -1.0), (2.0, 1.0), (1.0, 1.0))
    nav = Navigator(MEMORY.with_changes(memory_search_steps=1))
    budgets = []
    advance = nav._graph.advance_search

    def counted(max_steps):
        budgets.append(max_steps)
        return advance(max_steps)

    nav._graph.advance_search = counted
    nav.set_goal(3.5, 0.0)
    r = drive(nav, cup, Pose2D(), max_steps=1500)
    assert r['final'] is Mode.GOAL_REACHED and not r['contact'], r['outputs'][-1].reason
    assert set(budgets) == {1}
    waiting = [o for o in r['outputs'] if o.reason.startswith('searching for a chain')]
    assert waiting and all(o.chain_xy is None and o.command.is_zero for o in waiting)
    assert any(o.reason.startswith('planning over memory') for o in r['outputs'])


def test_the_periodic_re_plan_counts_from_the_end_of_the_last_search():
    # memory_replan_s after the last search ended, not after it began: a search that spans
    # more than memory_replan_s (1 step per scan here, 15-130 scans a search) would otherwise
    # start the next at once, and the robot would search for ever (bench maze 3 did: 400
    # steps in every scan for 57 s). A search may still start sooner where the chain is
    # spoilt, so the test is on the median wait.
    scene = np.concatenate([box(x, y, x + 0.4, y + 0.4) for x, y in (
        (1.0, -0.3), (2.0, 0.4), (2.2, -1.0), (3.2, -0.2), (4.0, 0.8), (4.3, -0.9))])
    p = MEMORY.with_changes(memory_search_steps=1, memory_replan_s=0.5)
    nav = Navigator(p)
    events, cycle = [], [0]
    advance, start = nav._graph.advance_search, nav._graph.start_search

    def counted_advance(max_steps):
        plan = advance(max_steps)
        if plan is not None:
            events.append(('end', cycle[0]))
        return plan

    def counted_start(*args, **kwargs):
        events.append(('start', cycle[0]))
        return start(*args, **kwargs)

    nav._graph.advance_search, nav._graph.start_search = counted_advance, counted_start
    step = nav.step

    def counted_step(*args, **kwargs):
        cycle[0] += 1
        return step(*args, **kwargs)

    nav.step = counted_step
    nav.set_goal(6.0, 0.0)
    r = drive(nav, scene, Pose2D(), max_steps=1500)
    assert r['final'] is Mode.GOAL_REACHED and not r['contact'], r['outputs'][-1].reason
    waits = [b[1] - a[1] for a, b in zip(events, events[1:]) if a[0] == 'end' and b[0] == 'start']
    assert len(waits) >= 4
    assert np.median(waits) >= p.memory_replan_s / 0.1 - 1, waits


def test_a_search_spread_over_cycles_still_proves_a_walled_off_goal_unreachable():
    # Each search spans several scans: the verdict counts agreeing searches, and the scans
    # a search spans in between neither break the streak of VERDICT_SCANS nor add to it.
    nav = Navigator(MEMORY.with_changes(memory_search_steps=1))
    nav.set_goal(5.0, 0.0)
    r = drive(nav, box(-1.5, -1.0, 1.5, 1.0), Pose2D(), max_steps=1500)
    assert r['final'] is Mode.UNREACHABLE and not r['contact'], r['outputs'][-1].reason
    assert 'wall it off' in r['outputs'][-1].reason
    looks = [o.reason for o in r['outputs'] if 'looking again' in o.reason]
    counts = [int(s.split('(')[-1].split(' of ')[0]) for s in looks]
    assert counts == list(range(1, VERDICT_SCANS)), counts
    first = next(i for i, o in enumerate(r['outputs']) if 'looking again' in o.reason)
    between = r['outputs'][first:-1]
    assert any(o.reason.startswith('searching for a chain') for o in between)
    assert all(o.command.is_zero for o in between)


def test_rule_11_a_chain_node_is_dropped_once_the_lane_from_c_to_the_next_one_is_safe():
    from nav_subgoal.planner.obstacle_points import build_obstacle_point_field
    wall = polyline((1.5, -1.0), (1.5, 1.2))
    nav = Navigator(MEMORY)
    nav.set_goal(3.0, 0.0)
    first = nav.step(cast(Pose2D(), wall), Pose2D(), 0.1).chain_xy[1:]  # round the wall's end
    assert len(first) >= 3
    dropped = []
    for share in (0.5, 0.8):                      # along [C S_1], no re-plan due meanwhile
        pose = Pose2D(*(share * first[0]), float(np.arctan2(first[0][1], first[0][0])))
        scan = cast(pose, wall)
        out = nav.step(scan, pose, 0.1)
        assert not out.replanned
        chain = out.chain_xy[1:]
        np.testing.assert_array_equal(chain, first[len(first) - len(chain):])   # a suffix
        c = np.array([pose.x_m, pose.y_m])
        opf = build_obstacle_point_field(scan, pose, nav.params)

        def safe(s, c=c, opf=opf):            # the test of a chain's first edge
            return nav._graph.segment_is_safe(c, s, nav.params, c, opf)

        # the robot drives to the first node whose successor C cannot reach safely
        assert safe(chain[0]) and not safe(chain[1])
        dropped.append(len(first) - len(chain))
    assert dropped[0] == 0 and dropped[1] >= 1     # S_1 kept from halfway, dropped further on


def test_rule_11_memory_mode_drives_a_forest_at_top_speed_without_circling_its_nodes():
    # bench forest:0: without rule 11 the robot passes chain nodes a few cm off at speed and
    # turns back to them (20.7 s for 17.9 s of path at top speed); with it, 18.2 s
    case = generate_case('forest', 0)
    record, _ = run_case(case, FAMILIES['forest'], 'nav_subgoal-memory')
    assert record.outcome == 'reached' and record.contacts == 0, record.reason
    assert record.time_s <= 1.05 * record.path_length_m / record.max_speed_mps


def test_rule_18_a_lane_the_memory_holds_is_driven_as_far_as_this_scan_allows():
    # A goal near a wall, 5 m off: seen from 1 m it lies outside r + u_i of the wall, and the
    # memory keeps that view's small u_i; from 5 m the scan's u_i (r_i delta) is wider and
    # its lane ends inside them. The chain holds: the robot drives to the farthest safe Q of
    # [C G] and looks again from there, instead of searching anew and holding still.
    from nav_subgoal.planner.obstacle_points import build_obstacle_point_field
    wall = polyline((-1.0, 0.0), (7.0, 0.0))
    p = MEMORY
    goal = np.array([5.0, p.effective_radius_m + 0.04])
    nav = Navigator(p)
    nav.set_goal(*goal)
    near = Pose2D(4.0, 0.6, float(np.arctan2(goal[1] - 0.6, 1.0)))
    out = nav.step(cast(near, wall), near, 0.1)
    assert out.chain_xy is not None and len(out.chain_xy) == 2      # C, G: the lane holds
    far = Pose2D(0.0, 0.6, float(np.arctan2(goal[1] - 0.6, goal[0])))
    scan = cast(far, wall)
    c = far.xy
    opf = build_obstacle_point_field(scan, far, p)
    graph = nav._graph
    out = nav.step(scan, far, 0.1)
    # the premise: safe for the memory, not for this scan
    assert graph.segment_is_safe(c, goal, p, c, None)
    assert not graph.segment_is_safe(c, goal, p, c, opf)
    assert not out.replanned and not out.reason.startswith('searching'), out.reason
    np.testing.assert_array_equal(out.chain_xy[1:], goal[None, :])
    assert out.command.linear_mps > 0.0
    q = nav._approach(out.chain_xy[1:], c, opf)
    assert q is not None and np.hypot(*(q - c)) > 1.0              # far along [C G]
    u, v = goal - c, q - c
    assert abs(u[0] * v[1] - u[1] * v[0]) < 1e-9                   # on [C G]
    assert graph.segment_is_safe(c, q, p, c, opf)
    assert not graph.segment_is_safe(c, q + 0.05 * (goal - c), p, c, opf)
    # without the close view the memory refuses the lane too: no approach, a search
    fresh = Navigator(p)
    fresh.set_goal(*goal)
    fresh.step(scan, far, 0.1)
    assert fresh._approach(goal[None, :], c, opf) is None


def test_rule_18_memory_mode_holds_still_for_searches_less_in_a_room_world():
    # bench rooms:9: lanes to nodes that the memory saw from close, which the scan from farther
    # spoils in part, sent the robot into a search 11 times (12.1 s of holding still, 117.5 s
    # to the goal); driving their safe part instead holds it still 3.0 s (106.0 s)
    from nav_subgoal.bench.suite import case_laser, case_params, case_time_limit_s, \
        mounted_params, variant_params
    from nav_subgoal.sim.runner import run_closed_loop
    fam = FAMILIES['rooms']
    case = generate_case('rooms', 9)
    laser = case_laser(case, fam)
    params = mounted_params(variant_params(case_params(case, fam), 'nav_subgoal-memory', laser),
                            laser)
    nav = Navigator(params)
    held = []
    step = nav.step

    def counted(scan, pose, dt_s):
        out = step(scan, pose, dt_s)
        held.append(out.reason.startswith('searching for a chain'))
        return out

    nav.step = counted
    result = run_closed_loop(case.world, params, laser, max_time_s=case_time_limit_s(case, fam),
                             seed=case.noise_seed, control_period_s=fam.control_period_s,
                             planner=nav)
    assert result.outcome == 'reached' and result.contacts == 0, result.reason
    assert sum(held) * fam.control_period_s <= 6.0, sum(held)

