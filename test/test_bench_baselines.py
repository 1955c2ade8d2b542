"""The bench's baselines (Bug2, TangentBug, the grid replanner) on worlds known by hand."""
import math

import numpy as np
import pytest

from nav_subgoal.bench.baselines import BASELINES
from nav_subgoal.bench.baselines.common import free_distance, scan_points
from nav_subgoal.bench.baselines.grid_replanner import CELL_M, GridReplanner
from nav_subgoal.bench.baselines.tangent_bug import TangentBug
from nav_subgoal.bench.worlds import rectangle, thick_segment
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.types import LaserScan, Mode, Pose2D
from nav_subgoal.sim.laser import LaserModel
from nav_subgoal.sim.laser_settings import LaserSettings
from nav_subgoal.sim.runner import run_closed_loop
from nav_subgoal.sim.world import World

PARAMS = PlannerParams(body_radius_m=0.1, safety_clearance_m=0.03, goal_tolerance_m=0.05,
                       max_linear_speed_mps=0.4)
LASER = LaserSettings(beams=360, fov_deg=360.0, max_range_m=8.0)


def world(polygons, start, goal, bounds=(0.0, 0.0, 8.0, 5.0)):
    return World(bounds=bounds, polygons=polygons, walls=True,
                 start=Pose2D(*start, math.atan2(goal[1] - start[1], goal[0] - start[0])),
                 goal=goal)


def run(name, w, max_time_s=120.0):
    planner = BASELINES[name](PARAMS, w.bounds)
    return run_closed_loop(w, PARAMS, LASER, max_time_s=max_time_s, planner=planner)


CORRIDOR = world([], (0.5, 0.5), (7.5, 0.5), bounds=(0.0, 0.0, 8.0, 1.0))
SQUARE = world([rectangle(3.5, 2.0, 4.5, 3.0)], (1.0, 2.5), (7.0, 2.5))
DOOR = world([rectangle(3.95, 0.0, 4.05, 2.0), rectangle(3.95, 2.6, 4.05, 5.0)],
             (1.5, 1.0), (6.5, 1.0))
_BOX = [(5.5, 1.5), (7.0, 1.5), (7.0, 3.5), (5.5, 3.5)]
ENCLOSED = world([thick_segment(a, b) for a, b in zip(_BOX, _BOX[1:] + _BOX[:1])],
                 (1.0, 2.5), (6.25, 2.5))


@pytest.mark.parametrize('name', sorted(BASELINES))
def test_every_baseline_drives_a_straight_corridor_straight(name):
    result = run(name, CORRIDOR)
    assert result.outcome == 'reached' and result.contacts == 0, result.summary_line()
    assert result.path_length_m == pytest.approx(7.0, abs=0.1)
    assert result.planner == name
    assert result.time_s < 7.0 / PARAMS.max_linear_speed_mps + 3.0


@pytest.mark.parametrize('name', sorted(BASELINES))
def test_every_baseline_goes_round_one_square_obstacle(name):
    result = run(name, SQUARE)
    assert result.outcome == 'reached' and result.contacts == 0, result.summary_line()
    assert not SQUARE.disc_overlaps(result.trajectory[:, :2], PARAMS.body_radius_m).any()
    # The optimum for the body is about 6.3 m; a boundary follower goes round half the square.
    assert 6.0 < result.path_length_m < 10.0


@pytest.mark.parametrize('name', sorted(BASELINES))
def test_every_baseline_finds_the_door_in_a_wall(name):
    result = run(name, DOOR, max_time_s=200.0)
    assert result.outcome == 'reached' and result.contacts == 0, result.summary_line()
    assert (result.trajectory[:, 0] > 4.2).any() and (result.trajectory[:, 1] > 2.0).any()


@pytest.mark.parametrize('name', sorted(BASELINES))
def test_every_baseline_reports_an_enclosed_goal_unreachable(name):
    result = run(name, ENCLOSED, max_time_s=200.0)
    assert result.outcome == 'unreachable' and result.contacts == 0, result.summary_line()
    assert result.reason


def test_bug2_leaves_the_boundary_on_the_m_line_past_the_obstacle():
    result = run('bug2', SQUARE)
    # Bug2 turns left at the hit point and comes back to the M-line (y = 2.5) beyond x = 4.5.
    traj = result.trajectory
    assert (traj[:, 1] > 3.0).any() and not (traj[:, 1] < 2.0).any()
    after = traj[traj[:, 0] > 5.5]
    assert np.abs(after[:, 1] - 2.5).max() < 0.15


def test_tangent_bug_endpoints_lie_beside_the_obstacle_edges():
    planner = TangentBug(PARAMS, SQUARE.bounds)
    planner.set_goal(7.0, 2.5)
    pose = Pose2D(1.0, 2.5, 0.0)
    scan = LaserModel(LaserSettings(beams=720, fov_deg=360.0, max_range_m=3.2)).scan(
        World(bounds=SQUARE.bounds, polygons=SQUARE.polygons, walls=False), pose)
    pts, sides = planner.endpoints(scan_points(scan, pose, PARAMS), pose.xy)
    # The square's near corners (3.5, 2.0) and (3.5, 3.0) end the only continuous segment.
    r = PARAMS.effective_radius_m
    for corner, side in (((3.5, 3.0), +1), ((3.5, 2.0), -1)):
        d = np.hypot(*(pts - np.asarray(corner)).T)
        k = int(np.argmin(d))
        assert d[k] == pytest.approx(1.5 * r, abs=0.05) and sides[k] == side
        assert abs(pts[k, 1] - 2.5) > 0.5   # moved off the edge, outward


def test_free_distance_of_a_disc_toward_a_point():
    pts = np.array([[2.0, 0.05], [1.0, 1.0], [-0.5, 0.0]])
    d = free_distance(pts, np.zeros(2), np.array([1.0, 0.0]), 0.1, 10.0)
    assert d == pytest.approx(2.0 - math.sqrt(0.1 ** 2 - 0.05 ** 2))
    assert free_distance(np.zeros((0, 2)), np.zeros(2), np.array([1.0, 0.0]), 0.1, 3.0) == 3.0


def scan_of(ranges, angle_min=0.0, increment=math.pi / 2):
    return LaserScan(angle_min_rad=angle_min, angle_increment_rad=increment, range_min_m=0.05,
                     range_max_m=5.0, ranges_m=np.asarray(ranges, dtype=float))


def test_grid_replanner_marks_returns_clears_what_beams_pass_and_inflates_by_r():
    planner = GridReplanner(PARAMS, (0.0, 0.0, 6.0, 6.0))
    planner.set_goal(5.0, 5.0)
    pose = Pose2D(1.0, 1.0, 0.0)
    # One return 2 m ahead (along +x); the other three beams see nothing (REP 117 +inf).
    sp = scan_points(scan_of([2.0, np.inf, np.inf, np.inf]), pose, PARAMS)
    assert planner.update_map(sp)
    occ = np.argwhere(planner.occupied)
    assert len(occ) == 1
    centre = planner._centres(occ)[0]
    assert centre[0] == pytest.approx(3.0, abs=CELL_M) and centre[1] == pytest.approx(1.0,
                                                                                     abs=CELL_M)
    blocked = np.argwhere(planner.inflation > 0)
    reach = np.hypot(*(planner._centres(blocked) - centre).T).max()
    assert PARAMS.effective_radius_m <= reach <= PARAMS.effective_radius_m + 2 * CELL_M
    # The obstacle moved away: a beam along +x now returns at 4 m and passes the old cell.
    sp = scan_points(scan_of([4.0, np.inf, np.inf, np.inf]), pose, PARAMS)
    planner.update_map(sp)
    centres = planner._centres(np.argwhere(planner.occupied))
    assert len(centres) == 1 and centres[0][0] == pytest.approx(5.0, abs=CELL_M)
    assert (planner.inflation >= 0).all()
    # A dropout (NaN) clears nothing.
    planner.update_map(scan_points(scan_of([np.nan, np.inf, np.inf, np.inf]), pose, PARAMS))
    assert planner.occupied.sum() == 1


def test_grid_replanner_path_goes_round_what_it_has_seen():
    planner = GridReplanner(PARAMS, SQUARE.bounds)
    planner.set_goal(7.0, 2.5)
    pose = Pose2D(1.0, 2.5, 0.0)
    scan = LaserModel(LASER).scan(SQUARE, pose)
    out = planner.step(scan, pose, 0.1)
    assert out.mode is Mode.MOVING_TO_GOAL and planner.path_xy is not None
    path = planner.path_xy
    assert np.allclose(path[0], pose.xy) and np.hypot(*(path[-1] - (7.0, 2.5))) < 0.1
    seg = np.concatenate([a + np.linspace(0, 1, 40)[:, None] * (b - a)
                          for a, b in zip(path[:-1], path[1:])])
    # Clear of every return seen by r (the square's far side is unknown, so free, to it).
    seen = scan_points(scan, pose, PARAMS).points_xy
    gaps = np.hypot(seg[:, None, 0] - seen[None, :, 0], seg[:, None, 1] - seen[None, :, 1])
    assert gaps.min() >= PARAMS.effective_radius_m
    assert (seg[:, 1] > 3.0).any() or (seg[:, 1] < 2.0).any()
