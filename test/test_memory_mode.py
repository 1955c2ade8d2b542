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
from nav_subgoal.planner.navigator import Navigator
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
    assert out.reason.startswith('planning over memory')
    nav.clear_memory()
    assert nav.remembered_points == 0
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
