"""Rule 24: a return of one view that another view saw through does not count in rule 4's proof.

The scene: a room whose cross wall at x = 2 has a gap 0.26 m wide (y in [-0.13, 0.13]); the
goal lies beyond it. Discs of the body radius (0.1 m) on the returns of the gap's edges leave
it open; one spurious short return in the gap closes it.
"""
import dataclasses
import math

import numpy as np
import pytest
from scenes import box, cast, polyline

from nav_subgoal.planner.navigator import VIEW_CELL_RADII
from nav_subgoal.planner.obstacle_memory import ACROSS_MAX_BEAMS, seen_through
from nav_subgoal.planner.obstacle_points import build_obstacle_point_field
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.proof_views import refute, view_of
from nav_subgoal.planner.separation import separated
from nav_subgoal.planner.types import LaserScan, Pose2D

P = PlannerParams(body_radius_m=0.10, safety_clearance_m=0.03, surface_fit=False)
BEAMS = 720
WALLS = np.concatenate((box(-1.0, -1.0, 4.0, 1.0), polyline((2.0, -1.0), (2.0, -0.13)),
                        polyline((2.0, 0.13), (2.0, 1.0))))
GOAL = np.array([3.0, 0.0])
SPURIOUS = np.array([1.95, 0.0])      # in the middle of the gap, 5 cm short of the wall


def scan_from(sensor: Pose2D, spurious: bool = False) -> LaserScan:
    scan = cast(sensor, WALLS, beams=BEAMS)
    if spurious:                       # the beam toward SPURIOUS reads its range instead
        v = SPURIOUS - sensor.xy
        rel = (math.atan2(v[1], v[0]) - sensor.yaw_rad - scan.angle_min_rad) % (2 * math.pi)
        ranges = np.array(scan.ranges_m)
        ranges[int(round(rel / scan.angle_increment_rad)) % BEAMS] = float(np.hypot(*v))
        scan = LaserScan(scan.angle_min_rad, scan.angle_increment_rad, scan.range_min_m,
                         scan.range_max_m, ranges)
    return scan


def view(sensor: Pose2D, spurious: bool = False):
    opf = build_obstacle_point_field(scan_from(sensor, spurious), sensor, P)
    return view_of(opf, P, VIEW_CELL_RADII * P.effective_radius_m)


def walled_off(points_xy: np.ndarray, c: np.ndarray) -> bool:
    return separated(points_xy, P.body_radius_m, c, GOAL, P.body_radius_m / 8)


def test_rule_24_a_spurious_return_another_view_saw_through_leaves_the_gap_open():
    a = view(Pose2D(0.0, 0.5, 0.0), spurious=True)
    b = view(Pose2D(0.0, -0.5, 0.0))
    at = np.flatnonzero(np.hypot(*(a.points_xy - SPURIOUS).T) < 0.01)   # the beam's angle
    assert at.size == 1
    c = np.array([0.0, 0.0])
    everything = np.vstack((a.points_xy, b.points_xy))
    assert walled_off(everything, c)             # the spurious return closes the gap
    assert not walled_off(np.vstack((view(Pose2D(0.0, 0.5, 0.0)).points_xy, b.points_xy)), c)
    refute([a], b, P)
    assert not a.counted[at[0]]                  # b's beams passed beyond it, through the gap
    assert not walled_off(np.vstack((a.counted_xy, b.counted_xy)), c)
    # every return of a surface still counts, the gap's edges too
    real = np.ones(a.points_xy.shape[0], dtype=bool)
    real[at] = False
    assert a.counted[real].all() and b.counted.all()


def test_rule_24_a_return_read_beside_a_gap_edge_still_counts():
    # The return of the gap's upper edge read 2 cm into the gap (noise, angular term 3 cm):
    # the beams of the other view pass through the gap beside it but not across all of it.
    a = view(Pose2D(0.0, 0.5, 0.0))
    b = view(Pose2D(0.0, -0.5, 0.0))
    k = int(np.argmin(np.hypot(*(a.points_xy - [2.0, 0.13]).T)))
    a.points_xy[k] = (2.0, 0.11)
    a.angular_m[k] = 0.03
    refute([a], b, P)
    assert a.counted.all() and b.counted.all()


@pytest.mark.parametrize('fov_rad', [2 * math.pi, math.pi])
def test_rule_24_a_closed_wall_seen_from_two_places_stays_closed(fov_rad):
    # With a partial scanner the field is full circle once the scan memory fills the blind
    # sector (ObstaclePointField.full_circle): the beams still cover only the scanner's
    # sector, and the beam indices must not wrap round the circle.
    closed = np.concatenate((box(-1.0, -1.0, 4.0, 1.0), polyline((2.0, -1.0), (2.0, 1.0))))
    views = []
    for sensor in (Pose2D(0.0, 0.5, 0.0), Pose2D(0.0, -0.5, -1.5), Pose2D(1.0, 0.0, 2.5)):
        opf = build_obstacle_point_field(cast(sensor, closed, beams=BEAMS, fov_rad=fov_rad),
                                         sensor, P)
        opf = dataclasses.replace(opf, full_circle=True)     # as merged with the scan memory
        new = view_of(opf, P, VIEW_CELL_RADII * P.effective_radius_m)
        assert new.full_circle == (fov_rad == 2 * math.pi)
        refute(views, new, P)
        views.append(new)
    assert all(v.counted.all() for v in views)
    assert walled_off(np.vstack([v.counted_xy for v in views]), np.array([0.0, 0.0]))


def free_through_gap(sensor: Pose2D) -> tuple[LaserScan, np.ndarray]:
    scan = cast(sensor, WALLS, beams=BEAMS)
    free = np.nan_to_num(np.asarray(scan.ranges_m), posinf=scan.range_max_m)
    return scan, free


def test_rule_24_across_a_point_read_beside_a_gap_edge_is_not_seen_through():
    # A return of the gap's upper edge (y = 0.13) read 2 cm into the gap by noise, with an
    # angular term of 3 cm. Both beams beside its bearing pass through the gap: the two-beam
    # rule of memory mode clears it; across its margin, beams hit the edge, so it stays.
    sensor = Pose2D(0.0, 0.0, 0.0)
    scan, free = free_through_gap(sensor)
    point = np.array([[2.0, 0.11]])
    args = (point, np.array([0.03]), 0.0, sensor, scan.angle_min_rad,
            scan.angle_increment_rad, True, free, 0.1, P)
    assert seen_through(*args)[0]
    assert not seen_through(*args, across=True)[0]
    # the middle of the gap is seen through either way
    middle = (np.array([[1.95, 0.0]]),) + args[1:]
    assert seen_through(*middle)[0] and seen_through(*middle, across=True)[0]


def test_rule_24_beams_that_say_nothing_neither_clear_nor_keep_a_point():
    sensor = Pose2D(0.0, 0.0, 0.0)
    scan, free = free_through_gap(sensor)
    point = np.array([[1.95, 0.0]])
    rel = math.atan2(0.0, 1.95) - scan.angle_min_rad
    beside = int(math.floor(rel / scan.angle_increment_rad))
    args = (point, np.array([0.01]), 0.0, sensor, scan.angle_min_rad,
            scan.angle_increment_rad, True)
    dropout = free.copy()
    dropout[beside] = 0.0                       # a NaN or filtered beam: it says nothing
    assert seen_through(*args, dropout, 0.1, P, across=True)[0]   # the others saw through
    assert not seen_through(*args, dropout, 0.1, P)[0]     # of two beams, one says nothing
    alone = np.zeros_like(free)
    alone[beside + 1] = free[beside + 1]        # one beam alone says nothing of a point
    assert not seen_through(*args, alone, 0.1, P, across=True)[0]
    # a point so near that its margin spans more than ACROSS_MAX_BEAMS beams is kept
    near = (np.array([[0.2, 0.0]]), np.array([0.2]), 0.0, sensor, scan.angle_min_rad,
            scan.angle_increment_rad, True, np.full(BEAMS, 8.0), 0.1, P)
    assert seen_through(*near)[0] and not seen_through(*near, across=True)[0]
    assert ACROSS_MAX_BEAMS < BEAMS
