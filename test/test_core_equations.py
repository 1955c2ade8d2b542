"""Eq. 1-9 and Sec. 5 of the paper on hand-computed numbers."""
import math

import numpy as np
import pytest
from scenes import opf_from_points

from nav_subgoal.planner.boundaries import build_boundary_field
from nav_subgoal.planner.exits import LEFT, RIGHT, boundary_exits, point_exits
from nav_subgoal.planner.obstacle_points import (ScanError, build_obstacle_point_field,
                                         uncertainty)
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.safety import (hit_obstacle, lane_distances, match_boundary,
                                path_is_safe, segment_is_safe, unsafe_mask)
from nav_subgoal.planner.types import LaserScan, Pose2D

P = PlannerParams(body_radius_m=0.10, safety_clearance_m=0.03)  # r = 0.13, rho = 0.26
R = 0.13


def scan(ranges, angle_min=0.0, inc=math.pi / 360, rmin=0.02, rmax=10.0):
    return LaserScan(angle_min, inc, rmin, rmax, np.asarray(ranges, dtype=float))


# -- eq. 1-3: the obstacle point field ---------------------------------------------------------
def test_eq1_points_in_odom_frame_with_robot_pose_and_sensor_mount():
    params = P.with_changes(laser_x_m=0.2, laser_y_m=0.0, laser_yaw_rad=math.pi / 2)
    pose = Pose2D(1.0, 2.0, math.pi / 2)
    opf = build_obstacle_point_field(scan([1.0], angle_min=0.0), pose, params)
    # Sensor at (1, 2.2) facing -x (yaw pi); the beam at 0 rad points along -x.
    np.testing.assert_allclose(opf.sensor_pose.xy, [1.0, 2.2], atol=1e-12)
    np.testing.assert_allclose(opf.points_xy, [[0.0, 2.2]], atol=1e-12)
    assert opf.distance_m[0] == pytest.approx(math.hypot(1.0, 0.2))
    assert opf.range_m[0] == pytest.approx(1.0)


def test_eq2_uncertainty_takes_the_smaller_term_with_sick_resolution():
    delta = math.pi / 360  # SICK: 360 beams per half circle, delta = 0.008727
    assert delta == pytest.approx(0.008727, abs=1e-6)
    u = uncertainty(np.array([2.0, 0.135, 0.131, 0.12]), np.array([2.0, 0.135, 0.131, 0.12]),
                    delta, P)
    np.testing.assert_allclose(u, [2.0 * delta, 0.135 * delta, 0.001, 0.0], atol=1e-12)


def test_eq2_safety_term_uses_the_distance_from_the_centre_not_the_beam_range():
    # Sensor 0.1 m ahead of C; a beam straight back with range 0.25 hits 0.15 m behind C.
    # 10 beams per turn make r_i * delta = 0.157 large, so the safety term decides:
    # |C O| - r = 0.02, whereas r_i - r would give 0.12.
    params = P.with_changes(laser_x_m=0.1)
    ranges = np.full(10, np.inf)
    ranges[0] = 0.25  # the beam at -pi
    opf = build_obstacle_point_field(
        LaserScan(-math.pi, 2 * math.pi / 10, 0.02, 10.0, ranges), Pose2D(), params)
    np.testing.assert_allclose(opf.points_xy, [[0.1 - 0.25, 0.0]], atol=1e-12)
    assert opf.uncertainty_m[0] == pytest.approx(0.02)


def test_eq2_delta_is_the_magnitude_of_a_negative_increment_and_u_is_never_negative():
    opf = build_obstacle_point_field(scan([3.0, 0.05, 1.0], inc=-0.01), Pose2D(), P)
    assert np.all(opf.uncertainty_m >= 0.0)
    assert opf.angular_resolution_rad == pytest.approx(0.01)
    # reversed: the beam with the largest angle (index 0) comes last
    assert list(opf.beam_index) == [2, 1, 0]
    np.testing.assert_allclose(opf.uncertainty_m, [0.01, 0.0, 0.03], atol=1e-12)


def test_eq2_extended_range_noise_adds_three_sigma_to_the_angular_term():
    params = P.with_changes(range_noise_sigma_m=0.01)
    assert params.range_noise_margin_m == pytest.approx(0.03)
    opf = build_obstacle_point_field(scan([2.0]), Pose2D(), params)
    assert opf.uncertainty_m[0] == pytest.approx(2.0 * math.pi / 360 + 0.03)
    # the second term still keeps the circle off C: a point 0.15 m from C gets 0.15 - r
    delta = math.pi / 360
    u = uncertainty(np.array([0.15, 0.12, 0.11, 0.09]), np.array([0.15, 0.12, 0.11, 0.09]),
                    delta, params)
    # r = 0.13, contact radius = max(0.13 - 0.03, 0.10) = 0.10: between it and r, u < 0 (the
    # circle through C); below it, u is floored at contact - r (contact, recovery)
    np.testing.assert_allclose(u, [0.02, -0.01, -0.02, -0.03], atol=1e-12)
    assert P.contact_radius_m == R                       # no noise: the paper's r
    assert params.contact_radius_m == pytest.approx(0.10)
    assert P.with_changes(range_noise_sigma_m=0.05).contact_radius_m == 0.10   # body radius


def test_exits_keep_epsilon_plus_three_sigma_outside_the_widened_circle():
    params = P.with_changes(range_noise_sigma_m=0.01)
    assert params.exit_margin_m == pytest.approx(0.02 + 0.03)
    assert P.exit_margin_m == P.exit_clearance_m
    opf = build_obstacle_point_field(scan([1.0, 1.0, 1.0], angle_min=-0.01, inc=0.01), Pose2D(),
                                     params)
    obf = build_boundary_field(opf, params)
    left, _right = boundary_exits(opf, obf, params, opf.center_xy, 0)
    o = opf.points_xy[left.obstacle_index]
    radius = R + opf.uncertainty_m[left.obstacle_index]
    assert np.hypot(*(left.exit_xy - o)) == pytest.approx(radius + 0.05)


def test_eq3_rep117_values_and_out_of_range_returns_are_not_points():
    ranges = [1.0, math.nan, math.inf, -math.inf, 0.01, 10.0, 11.0, 2.0]
    opf = build_obstacle_point_field(scan(ranges, rmin=0.02, rmax=10.0), Pose2D(), P)
    # NaN, +inf, below range_min, at and above range_max: no point. -inf ("too close") is a
    # point at range_min, the nearest place the obstacle can be.
    assert list(opf.beam_index) == [0, 3, 7]
    assert opf.range_m[1] == pytest.approx(0.02)
    assert opf.invalid_count == 5 and opf.unknown_count == 2
    assert opf.size == 3


def test_eq3_points_are_counter_clockwise_for_a_reversed_scanner():
    ranges = [1.0, 1.1, 1.2, 1.3]
    fwd = build_obstacle_point_field(scan(ranges, angle_min=-0.3, inc=0.2), Pose2D(), P)
    rev = build_obstacle_point_field(scan(ranges[::-1], angle_min=0.3, inc=-0.2), Pose2D(), P)
    np.testing.assert_allclose(rev.points_xy, fwd.points_xy, atol=1e-12)
    bearings = np.arctan2(rev.points_xy[:, 1], rev.points_xy[:, 0])
    assert np.all(np.diff(bearings) > 0)


@pytest.mark.parametrize('bad', [
    dict(angle_increment_rad=0.0), dict(angle_min_rad=math.nan),
    dict(range_min_m=5.0, range_max_m=1.0), dict(angle_increment_rad=0.1)])
def test_malformed_scans_are_refused_with_a_clear_error(bad):
    fields = dict(angle_min_rad=0.0, angle_increment_rad=0.01, range_min_m=0.1, range_max_m=5.0,
                  ranges_m=np.ones(100))
    fields.update(bad)
    with pytest.raises(ScanError):
        build_obstacle_point_field(LaserScan(**fields), Pose2D(), P)


def test_full_circle_is_detected_for_360_degree_scans_only():
    full = build_obstacle_point_field(scan(np.ones(400), -math.pi, 2 * math.pi / 400),
                                      Pose2D(), P)
    half = build_obstacle_point_field(scan(np.ones(361), -math.pi / 2, math.pi / 360),
                                      Pose2D(), P)
    assert full.full_circle and not half.full_circle


# -- eq. 4-6: the obstacle boundary field --------------------------------------------------
def test_eq4_partition_threshold_includes_both_uncertainties():
    # gaps 0.20, 0.30, 0.26; thresholds rho + u_i + u_i+1 = 0.28, 0.29, 0.30
    opf = opf_from_points([(1, 0), (1, 0.2), (1, 0.5), (1, 0.76)], [0.01, 0.01, 0.02, 0.02])
    obf = build_boundary_field(opf, P)
    assert [list(b) for b in obf.boundaries] == [[0, 1], [2, 3]]
    # Without the uncertainties (u = 0) the last gap, 0.26, is not < rho = 0.26: it splits.
    plain = build_boundary_field(opf_from_points(opf.points_xy, 0.0), P)
    assert [list(b) for b in plain.boundaries] == [[0, 1], [2], [3]]


def test_eq5_rho_is_twice_r_and_follows_its_factor():
    assert P.rho_m == pytest.approx(0.26)
    opf = opf_from_points([(1, 0), (1, 0.3)], 0.0)
    assert build_boundary_field(opf, P).count == 2
    assert build_boundary_field(opf, P.with_changes(rho_factor=2.5)).count == 1


def test_eq4_gap_narrower_than_the_robot_is_no_gap_even_across_missing_beams():
    ranges = np.full(40, 2.0)
    ranges[18:21] = np.inf  # three beams with no return: a gap of about 0.2 m at 2 m
    opf = build_obstacle_point_field(scan(ranges, inc=math.pi / 120), Pose2D(), P)
    assert build_boundary_field(opf, P).count == 1


def test_eq6_full_circle_merges_the_boundary_that_wraps_around():
    angles = np.linspace(-math.pi, math.pi, 400, endpoint=False)
    ranges = np.where(np.abs(angles) > 2.5, 1.0, np.where(np.abs(angles) < 0.5, 2.0, np.inf))
    full = build_obstacle_point_field(scan(ranges, -math.pi, 2 * math.pi / 400), Pose2D(), P)
    obf = build_boundary_field(full, P)
    assert obf.count == 2
    behind = obf.members(int(obf.labels[0]))
    assert len(behind) == int((np.abs(angles) > 2.5).sum())
    # counter-clockwise order through the wrap: the run from the scan's end comes first
    assert full.beam_index[behind[0]] > full.beam_index[behind[-1]]


def test_eq6_partial_scan_does_not_wrap():
    ranges = np.full(361, np.inf)
    ranges[:5] = 1.0
    ranges[-5:] = 1.0   # -90 and +90 degrees: far apart in space anyway, never merged
    opf = build_obstacle_point_field(scan(ranges, -math.pi / 2, math.pi / 360), Pose2D(), P)
    assert build_boundary_field(opf, P).count == 2


def test_fig1_one_boundary_can_span_several_obstacles():
    # Three small obstacles 0.2 m apart (< rho + u + u): one sensed boundary, like b3 of Fig. 1.
    pts = [(2.0, y) for y in (0.0, 0.05, 0.25, 0.30, 0.50, 0.55)]
    obf = build_boundary_field(opf_from_points(pts, 0.01), P)
    assert obf.count == 1


# -- Sec. 3: lanes and path safety ---------------------------------------------------------
def test_lane_membership_segment_versus_open_lane():
    pts = np.array([[0.5, 0.1], [1.2, 0.0], [-0.1, 0.0]])
    seg = lane_distances(pts, np.zeros(2), np.array([1.0, 0.0]))
    ray = lane_distances(pts, np.zeros(2), np.array([1.0, 0.0]), open_lane=True)
    np.testing.assert_allclose(seg, [0.1, 0.2, 0.1])
    np.testing.assert_allclose(ray, [0.1, 0.0, 0.1])


def test_fig3_point_is_unsafe_only_once_its_uncertainty_counts():
    # C = (0, 0), S = (2, 0). O_i at 0.20 from CS, O_j at 0.14 (in r + u_j = 0.15, not in r),
    # O_k at 0.10 (inside r).
    opf = opf_from_points([(1.0, 0.20), (1.0, -0.14), (1.5, 0.10)], [0.02, 0.02, 0.02])
    mask = unsafe_mask(opf, P, np.zeros(2), np.array([2.0, 0.0]))
    assert list(mask) == [False, True, True]
    no_u = opf_from_points(opf.points_xy, 0.0)
    assert list(unsafe_mask(no_u, P, np.zeros(2), np.array([2.0, 0.0]))) == [False, False, True]


def test_path_safety_for_a_boundary_set_is_safety_for_each_point_in_it():
    opf = opf_from_points([(1.0, 0.05), (1.0, 1.0)], 0.0)
    assert not segment_is_safe(opf, P, np.zeros(2), np.array([2.0, 0.0]))
    assert segment_is_safe(opf, P, np.zeros(2), np.array([2.0, 0.0]),
                           subset=np.array([False, True]))



def test_a_bent_path_is_safe_only_if_each_of_its_pieces_is():
    # Rule 7 checks a turn while driving along its predicted path: Sec. 3's lane, piece by
    # piece. The path bends at (1, 0) toward (1, 1); r + u = 0.15.
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    at = opf_from_points([(1.0 + math.sqrt(0.5) * 0.15, -math.sqrt(0.5) * 0.15)], 0.02)
    assert path_is_safe(at, P, path)                      # 0.15 from the elbow: on the edge
    assert not path_is_safe(at, P, path, margin_m=0.001)  # the margin widens the lane
    # 0.14 from the second piece only: the straight [C S] of the first piece is safe for it
    inner = opf_from_points([(1.14, 0.6)], 0.02)
    assert segment_is_safe(inner, P, path[0], path[1])
    assert not path_is_safe(inner, P, path)
    # inside the bend's corner, 0.16 from both pieces: safe, as each lane says
    corner = opf_from_points([(0.84, 0.16)], 0.02)
    assert path_is_safe(corner, P, path) == (segment_is_safe(corner, P, path[0], path[1]) and
                                             segment_is_safe(corner, P, path[1], path[2]))
    assert path_is_safe(corner, P, path)
    assert path_is_safe(opf_from_points([(5.0, 5.0)], 0.0), P, path[:1])   # a path of one pose


# -- eq. 7-9: first hit and match ------------------------------------------------------------
def test_eq8_first_hit_is_the_smallest_projection_on_cg():
    # P1 on the line at x = 1.0; P2 at x = 0.95 but 0.12 off the line. By eq. 8 (projection)
    # P2 is first; the disc's first contact would be P1 (1 - 0.13 < 0.95 - 0.05).
    opf = opf_from_points([(1.0, 0.0), (0.95, 0.12), (0.5, 0.5)], 0.0)
    assert hit_obstacle(opf, P, np.zeros(2), np.array([4.0, 0.0])) == 1
    assert hit_obstacle(opf, P, np.zeros(2), np.array([-4.0, 0.0])) is None


def test_eq9_match_uses_rho_plus_both_uncertainties():
    opf = opf_from_points([(1, 0), (1, 0.05), (3, 0), (3, 0.05)], [0.01, 0.01, 0.0, 0.0])
    obf = build_boundary_field(opf, P)
    # distance 0.28 to (1, 0.05): 0.28 <= 0.26 + 0.01 + 0.01 matches; 0.26 + 0.01 + 0 does not
    assert match_boundary(opf, obf, P, np.array([1.0, 0.33]), 0.01) == obf.labels[0]
    assert match_boundary(opf, obf, P, np.array([1.0, 0.33]), 0.0) is None
    assert match_boundary(opf, obf, P, np.array([3.0, -0.1]), 0.0) == obf.labels[2]


# -- Sec. 5: exits ---------------------------------------------------------------------------
def test_point_exits_are_tangent_points_pushed_out_by_epsilon():
    eps = 0.02
    o = np.array([[1.0, 0.0]])
    left, _ = point_exits(np.zeros(2), o, np.array([R]), eps, LEFT)
    right, _ = point_exits(np.zeros(2), o, np.array([R]), eps, RIGHT)
    alpha, t = math.asin(R), math.sqrt(1 - R * R)
    tl = np.array([t * math.cos(alpha), t * math.sin(alpha)])
    np.testing.assert_allclose(left[0], tl + eps * (tl - o[0]) / R, atol=1e-12)
    assert left[0][1] > 0 > right[0][1]          # left is counter-clockwise
    assert np.hypot(*(left[0] - o[0])) == pytest.approx(R + eps)
    # the segment C E clears the expanded circle
    assert lane_distances(o, np.zeros(2), left[0])[0] > R


def test_boundary_left_obstacle_need_not_be_an_end_point():
    # Fig. 1, O_L1: the nearer point (0.8, 0.22) sticks out further to the left than the end
    # point (1, 0.3): bearings of the left tangents 0.2679 + asin(0.13 / 0.8297) = 0.4252 and
    # 0.2915 + asin(0.13 / 1.0440) = 0.4163.
    opf = opf_from_points([(1, 0), (1, 0.2), (0.8, 0.22), (1, 0.3)], 0.0)
    obf = build_boundary_field(opf, P)
    assert obf.count == 1
    left = boundary_exits(opf, obf, P, np.zeros(2), 0)[0]
    right = boundary_exits(opf, obf, P, np.zeros(2), 0)[1]
    assert left.obstacle_index == 2
    assert left.bearing_rad == pytest.approx(0.4252, abs=1e-3)
    assert right.obstacle_index == 0
    assert segment_is_safe(opf, P, np.zeros(2), left.exit_xy)
    assert segment_is_safe(opf, P, np.zeros(2), right.exit_xy)


def test_boundary_exit_is_well_defined_across_the_minus_pi_bearing():
    pts = [(-1.0, -0.1), (-1.0, 0.0), (-1.0, 0.1)]     # behind the robot, bearings +-pi
    pts = sorted(pts, key=lambda p: math.atan2(p[1], p[0]) % (2 * math.pi))
    opf = opf_from_points(pts, 0.0)
    obf = build_boundary_field(opf, P)
    left = boundary_exits(opf, obf, P, np.zeros(2), 0)[0]
    assert left.exit_xy[1] < -0.1   # counter-clockwise of the points behind C is -y
    assert segment_is_safe(opf, P, np.zeros(2), left.exit_xy)


def test_a_lone_return_inside_r_is_no_contact_two_are():
    from nav_subgoal.planner.obstacle_points import build_obstacle_point_field, contact_points
    beams = 360
    ranges = np.full(beams, 3.0)
    ranges[100] = 0.08                                 # inside r = 0.13, one beam
    scan = LaserScan(-math.pi, 2 * math.pi / beams, 0.05, 8.0, ranges)
    assert contact_points(build_obstacle_point_field(scan, Pose2D(), P), P) is None
    ranges[101] = 0.081
    both = contact_points(build_obstacle_point_field(LaserScan(
        -math.pi, 2 * math.pi / beams, 0.05, 8.0, ranges), Pose2D(), P), P)
    assert both is not None and both.sum() == 2
