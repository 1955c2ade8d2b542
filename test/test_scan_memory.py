"""The scan memory for scanners of less than 360 degrees."""
import math

import numpy as np
from scenes import cast, drive, polyline

from nav_subgoal.planner.navigator import Navigator
from nav_subgoal.planner.obstacle_points import build_obstacle_point_field
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.scan_memory import ScanMemory
from nav_subgoal.planner.types import Mode, Pose2D

P = PlannerParams()
WALLS = np.concatenate([polyline((1.0, -1.0), (1.0, 1.0)), polyline((-1.0, -1.0), (-1.0, 1.0))])


def half_scan_opf(pose):
    return build_obstacle_point_field(cast(pose, WALLS, beams=181, fov_rad=math.pi), pose, P)


def test_returns_that_leave_the_view_are_remembered_behind_the_scan():
    memory = ScanMemory()
    facing_x = half_scan_opf(Pose2D(0, 0, 0.0))
    assert memory.merge(facing_x, 0.0, P).remembered_count == 0
    turned = half_scan_opf(Pose2D(0, 0, math.pi))   # now the wall at x = 1 is behind
    merged = memory.merge(turned, 1.0, P)
    assert merged.remembered_count > 0 and merged.full_circle
    behind = merged.points_xy[turned.size:]
    np.testing.assert_allclose(behind[:, 0], 1.0, atol=1e-9)
    assert np.all(merged.beam_index[turned.size:] == -1)
    # counter-clockwise order continues past the scan's own points
    bearings = np.arctan2(*(merged.points_xy - merged.center_xy).T[::-1]) - math.pi
    assert np.all(np.diff(np.unwrap(bearings)) > 0)
    # u_i of eq. 2 at the current range
    np.testing.assert_allclose(merged.uncertainty_m[turned.size:],
                               np.minimum(merged.range_m[turned.size:] * math.pi / 180,
                                          merged.distance_m[turned.size:] - 0.13))


def test_remembered_returns_expire_and_the_view_always_wins():
    memory = ScanMemory()
    memory.merge(half_scan_opf(Pose2D(0, 0, 0.0)), 0.0, P)
    late = memory.merge(half_scan_opf(Pose2D(0, 0, math.pi)), P.scan_memory_s + 1.0, P)
    assert late.remembered_count == 0
    memory = ScanMemory()
    memory.merge(half_scan_opf(Pose2D(0, 0, 0.0)), 0.0, P)
    same = memory.merge(half_scan_opf(Pose2D(0, 0, 0.0)), 0.1, P)
    assert same.remembered_count == 0      # nothing in view is taken from memory


def test_memory_is_off_for_360_degree_scans_and_when_disabled():
    full = build_obstacle_point_field(cast(Pose2D(), WALLS), Pose2D(), P)
    memory = ScanMemory()
    assert memory.merge(full, 0.0, P) is full
    off = P.with_changes(scan_memory_s=0.0)
    memory.merge(half_scan_opf(Pose2D()), 0.0, off)
    assert memory.merge(half_scan_opf(Pose2D(0, 0, math.pi)), 0.5, off).remembered_count == 0


def test_a_180_degree_robot_in_clutter_reaches_the_goal_with_memory():
    rng = np.random.default_rng(1)
    centers = rng.uniform([0.8, -2], [5.2, 2], size=(25, 2))
    angles = rng.uniform(0, np.pi, 25)
    half = rng.uniform(0.1, 0.35, 25)[:, None] * np.column_stack((np.cos(angles),
                                                                  np.sin(angles)))
    clutter = np.stack((centers - half, centers + half), axis=1)
    for strategy in ('left', 'right'):
        nav = Navigator(PlannerParams(strategy=strategy))
        nav.set_goal(6.0, 0.3)
        r = drive(nav, clutter, Pose2D(), fov_rad=math.pi, beams=361, max_steps=3000)
        assert r['final'] is Mode.GOAL_REACHED and not r['contact']
