"""Rule 9: each beam's range is averaged with the agreeing recent returns along it.

Rule 14: with the noise the scans show when none is told. Rule 15's fit across neighbouring
beams is off here (``surface_fit=False``) so that each beam's average is seen alone; it has its
own tests in test_surface_fit.py.
"""
from dataclasses import replace
import math

import numpy as np
from scenes import cast, polyline

from nav_subgoal.planner.navigator import Navigator
from nav_subgoal.planner.obstacle_points import build_obstacle_point_field, contact_points
from nav_subgoal.planner.params import RANGE_NOISE_SIGMAS, PlannerParams
from nav_subgoal.planner.range_average import (MAX_READINGS, NOISE_FLOOR_M, RangeAverager,
                                               scan_noise_sigma_m)
from nav_subgoal.planner.safety import segment_is_safe
from nav_subgoal.planner.types import Pose2D

SIGMA = 0.02
P = PlannerParams(range_noise_sigma_m=SIGMA, surface_fit=False)
K_SIGMA = RANGE_NOISE_SIGMAS * SIGMA
WALL = polyline((1.0, -3.0), (1.0, 3.0))


def noisy(scan, rng, sigma=SIGMA):
    return replace(scan, ranges_m=scan.ranges_m + rng.normal(0.0, sigma, scan.ranges_m.shape))


def wall_fields(pose, count, rng, sigma=SIGMA):
    clean = cast(pose, WALL, beams=360)
    return [build_obstacle_point_field(noisy(clean, rng, sigma), pose, P) for _ in range(count)]


def test_readings_of_one_surface_average_and_their_noise_term_shrinks_as_one_over_root_n():
    rng = np.random.default_rng(1)
    pose = Pose2D(0.0, 0.0, 0.0)
    averager = RangeAverager()
    fields = wall_fields(pose, 9, rng)
    for k, opf in enumerate(fields):
        out = averager.average(opf, 0.1 * k, P)
    # n = 9 readings, but for the few pairs that differ by more than 3 sqrt(2) sigma (0.3 %)
    nine = np.isclose(out.noise_margin_m, K_SIGMA / 3.0)
    assert nine.mean() > 0.95 and np.all(out.noise_margin_m <= K_SIGMA / math.sqrt(7.0) + 1e-12)
    # the averaged points scatter about the wall by sigma / 3, the raw ones by sigma
    raw = np.sqrt(np.mean((fields[-1].points_xy[:, 0] - 1.0) ** 2))
    error = np.sqrt(np.mean((out.points_xy[:, 0] - 1.0) ** 2))
    assert 0.8 * SIGMA < raw < 1.2 * SIGMA and 0.7 * SIGMA / 3.0 < error < 1.3 * SIGMA / 3.0
    # the bearings are the beams' own; u_i and the contact radius use the point's term (eq. 2)
    bearing = np.arctan2(*(out.points_xy - out.center_xy).T[::-1])
    np.testing.assert_allclose(bearing, np.arctan2(*(fields[-1].points_xy).T[::-1]), atol=1e-12)
    np.testing.assert_allclose(out.uncertainty_m,
                               np.minimum(out.range_m * out.angular_resolution_rad
                                          + out.noise_margin_m,
                                          out.distance_m - P.effective_radius_m))


def test_at_most_max_readings_are_averaged_and_old_ones_are_forgotten():
    rng = np.random.default_rng(2)
    pose = Pose2D(0.0, 0.0, 0.0)
    averager = RangeAverager()
    horizon = P.with_changes(range_average_s=100.0)
    for k, opf in enumerate(wall_fields(pose, MAX_READINGS + 5, rng)):
        out = averager.average(opf, 0.1 * k, horizon)
    sixteen = np.isclose(out.noise_margin_m, K_SIGMA / math.sqrt(MAX_READINGS))
    assert sixteen.mean() > 0.95 and np.all(out.noise_margin_m >= K_SIGMA / 4.0 - 1e-12)
    # 1 s of horizon: the readings of 1.0 s ago and later (11 of them) count, older ones not
    later = averager.average(wall_fields(pose, 1, rng)[0], 0.1 * (MAX_READINGS + 5) + 1.0, P)
    assert later.noise_margin_m is None      # every remembered one is 1.1 s old: k sigma
    again = averager.average(wall_fields(pose, 1, rng)[0], 0.1 * (MAX_READINGS + 5) + 1.1, P)
    assert np.mean(np.isclose(again.noise_margin_m, K_SIGMA / math.sqrt(2.0))) > 0.95
    averager.clear()
    first = averager.average(wall_fields(pose, 1, rng)[0], 0.0, P)
    assert first.noise_margin_m is None      # nothing remembered: the scan's own field


def test_a_return_that_disagrees_with_the_past_is_taken_as_it_is():
    rng = np.random.default_rng(3)
    pose = Pose2D(0.0, 0.0, 0.0)
    averager = RangeAverager()
    for k, opf in enumerate(wall_fields(pose, 5, rng)):
        averager.average(opf, 0.1 * k, P)
    # a box appears at x = 0.6 in front of part of the wall: fresh data wins there
    box = np.concatenate((WALL, polyline((0.6, -0.2), (0.6, 0.2))))
    scan = noisy(cast(pose, box, beams=360), rng)
    opf = build_obstacle_point_field(scan, pose, P)
    out = averager.average(opf, 0.5, P)
    new = np.abs(opf.points_xy[:, 0] - 0.6) < 0.1
    assert new.any()
    np.testing.assert_array_equal(out.points_xy[new], opf.points_xy[new])
    assert np.all(out.noise_margin_m[new] == K_SIGMA)
    assert np.all(out.noise_margin_m[~new] < K_SIGMA)


def test_past_returns_are_placed_on_the_beams_seen_from_where_the_sensor_is_now():
    rng = np.random.default_rng(4)
    averager = RangeAverager()
    for k in range(5):       # the robot drives toward the wall, 5 cm a scan
        pose = Pose2D(0.05 * k, 0.0, 0.1 * k)
        opf = build_obstacle_point_field(noisy(cast(pose, WALL, beams=360), rng), pose, P)
        out = averager.average(opf, 0.1 * k, P)
    ahead = np.abs(out.points_xy[:, 1]) < 0.5
    # each beam ahead has about one past return of each scan: n = 4 or 5 (2 at the least)
    assert np.median(out.noise_margin_m[ahead]) <= K_SIGMA / 2.0
    assert np.all(out.noise_margin_m[ahead] <= K_SIGMA / math.sqrt(2.0))
    error = np.sqrt(np.mean((out.points_xy[ahead, 0] - 1.0) ** 2))
    assert error < 0.65 * SIGMA


def test_without_noise_in_the_scans_or_with_no_horizon_the_field_is_the_scans_own():
    rng = np.random.default_rng(5)
    pose = Pose2D(0.0, 0.0, 0.0)
    # an ideal laser, untold (the paper), or told but with rule 9 off: nothing is averaged
    cases = ((PlannerParams(), 0.0), (P.with_changes(range_average_s=0.0), SIGMA))
    cases += ((PlannerParams(range_average_s=0.0, surface_fit=False), SIGMA),)
    for params, sigma in cases:
        averager = RangeAverager()
        for k, opf in enumerate(wall_fields(pose, 3, rng, sigma)):
            assert averager.average(opf, 0.1 * k, params) is opf
    # a sigma told is used however small: the floor is for the sigma read (rule 14)
    small = P.with_changes(range_noise_sigma_m=0.001)
    averager = RangeAverager()
    for k, opf in enumerate(wall_fields(pose, 2, rng, 0.0)):
        out = averager.average(opf, 0.1 * k, small)
    np.testing.assert_allclose(out.noise_margin_m, RANGE_NOISE_SIGMAS * 0.001 / math.sqrt(2))


def test_untold_the_noise_the_scans_show_sets_the_gate_and_the_noise_term_stays_zero():
    # Rule 14: range_noise_sigma_m = 0 (eq. 2 as the paper has it), a 2 cm noisy laser
    rng = np.random.default_rng(6)
    pose = Pose2D(0.0, 0.0, 0.0)
    untold = PlannerParams(surface_fit=False)
    fields = wall_fields(pose, 9, rng)
    assert 0.8 * SIGMA < scan_noise_sigma_m(fields[0]) < 1.2 * SIGMA
    averager = RangeAverager()
    for k, opf in enumerate(fields):
        out = averager.average(opf, 0.1 * k, untold)
    assert out is not fields[-1]
    np.testing.assert_array_equal(out.noise_margin_m, 0.0)      # u_i is eq. 2's
    np.testing.assert_allclose(out.uncertainty_m,
                               np.minimum(out.range_m * out.angular_resolution_rad,
                                          out.distance_m - untold.effective_radius_m))
    error = np.sqrt(np.mean((out.points_xy[:, 0] - 1.0) ** 2))
    assert 0.7 * SIGMA / 3.0 < error < 1.3 * SIGMA / 3.0       # nine readings averaged
    # a gate of the sigma read: a box put in front of the wall is fresh data, taken as it is
    box = np.concatenate((WALL, polyline((0.6, -0.2), (0.6, 0.2))))
    opf = build_obstacle_point_field(noisy(cast(pose, box, beams=360), rng), pose, P)
    new = np.abs(opf.points_xy[:, 0] - 0.6) < 0.1
    np.testing.assert_array_equal(averager.average(opf, 1.0, untold).points_xy[new],
                                  opf.points_xy[new])


def test_the_noise_read_off_a_scan_is_its_sigma_at_any_incidence_and_zero_without_noise():
    rng = np.random.default_rng(7)
    for tilt_deg in (0.0, 30.0, 50.0):
        t = math.radians(tilt_deg)
        wall = polyline((1.0 - 2.0 * math.sin(t), -2.0 * math.cos(t)),
                        (1.0 + 2.0 * math.sin(t), 2.0 * math.cos(t)))
        pose = Pose2D(0.0, 0.0, 0.0)
        clean = cast(pose, wall, beams=720)
        assert scan_noise_sigma_m(build_obstacle_point_field(clean, pose, P)) < 1e-6
        for sigma in (0.005, 0.02):
            opf = build_obstacle_point_field(noisy(clean, rng, sigma), pose, P)
            assert 0.8 * sigma < scan_noise_sigma_m(opf) < 1.2 * sigma
    # a room of corners and a round pillar, seen clean, shows (almost) no noise
    a = np.linspace(0.0, 2 * math.pi, 65)
    pillar = polyline(*zip(1.0 + 0.2 * np.cos(a), 0.5 + 0.2 * np.sin(a)))
    room = np.concatenate((polyline((-2, -2), (2, -2), (2, 2), (-2, 2), closed=True), pillar))
    opf = build_obstacle_point_field(cast(Pose2D(0.3, -0.4, 0.0), room, beams=1080),
                                     Pose2D(0.3, -0.4, 0.0), P)
    assert scan_noise_sigma_m(opf) < NOISE_FLOOR_M


def test_a_reading_is_in_contact_against_its_own_noise_term():
    pose = Pose2D(0.0, 0.0, 0.0)
    params = PlannerParams(range_noise_sigma_m=0.01)      # k sigma 3 cm: c = 0.10 m
    near = polyline((0.11, -0.5), (0.11, 0.5))
    opf = build_obstacle_point_field(cast(pose, near, beams=360), pose, params)
    assert contact_points(opf, params) is None            # 0.11 m > r - k sigma
    averaged = replace(opf, noise_margin_m=np.full(opf.size, 0.03 / 4.0))
    assert contact_points(averaged, params) is not None   # 0.11 m < r - k sigma / 4


def test_a_gap_that_the_noise_term_closes_opens_once_its_readings_are_averaged():
    # A wall at x = 1 with a gap of 0.38 m: r + u_i = 0.13 + 0.017 + 0.06 > 0.19 closes it
    # for one reading; averaged over 10 scans the noise term is 0.019 and the lane is free.
    walls = np.concatenate((polyline((1.0, -3.0), (1.0, -0.19)), polyline((1.0, 0.19),
                                                                           (1.0, 3.0))))
    pose = Pose2D(0.0, 0.0, 0.0)
    scan = cast(pose, walls, beams=360)

    def lane_free_after(params, scans):
        nav = Navigator(params)
        nav.set_goal(2.0, 0.0)
        for _ in range(scans):
            out = nav.step(scan, pose, 0.1)      # the robot held still: the same scan
        return segment_is_safe(out.opf, params, np.zeros(2), np.array([2.0, 0.0]))

    assert not lane_free_after(P, 1)
    assert lane_free_after(P, 10)
    assert not lane_free_after(P.with_changes(range_average_s=0.0), 10)
