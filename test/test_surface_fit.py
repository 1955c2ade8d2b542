"""Rule 15: a noisy return on a straight stretch of surface is put on the line fitted to it."""
from dataclasses import replace
import math

import numpy as np
from scenes import cast, polyline

from nav_subgoal.bench.suite import case_laser, case_params, variant_params
from nav_subgoal.bench.worlds import FAMILIES, generate_case, STRESS_KINDS
from nav_subgoal.planner.obstacle_points import build_obstacle_point_field
from nav_subgoal.planner.params import RANGE_NOISE_SIGMAS, PlannerParams
from nav_subgoal.planner.range_average import RangeAverager
from nav_subgoal.planner.surface_fit import FIT_HALF_WIDTHS, fit_surfaces, runs_of_returns
from nav_subgoal.planner.types import Pose2D
from nav_subgoal.sim.runner import run_closed_loop

SIGMA = 0.02
P = PlannerParams()
POSE = Pose2D(0.0, 0.0, 0.0)


def fitted(segments, sigma=SIGMA, beams=720, seed=0, scans=20):
    """Return per noisy scan of the segments: (field, fit, true ranges of its returns)."""
    clean = cast(POSE, segments, beams=beams)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(scans):
        scan = replace(clean, ranges_m=clean.ranges_m + rng.normal(0.0, sigma,
                                                                   clean.ranges_m.shape))
        opf = build_obstacle_point_field(scan, POSE, P)
        fit = fit_surfaces(opf.points_xy, opf.beam_index, opf.range_m, np.ones(opf.size),
                           opf.sensor_pose.xy, opf.angular_resolution_rad, sigma)
        out.append((opf, fit, clean.ranges_m[opf.beam_index]))
    return out


def bearings(opf):
    return np.arctan2(opf.points_xy[:, 1], opf.points_xy[:, 0])


def test_a_noisy_straight_wall_is_put_on_its_line_within_the_noise_the_fit_predicts():
    for tilt_deg in (0.0, 30.0, 55.0):
        t = math.radians(tilt_deg)
        wall = polyline((1.0 - 3.0 * math.sin(t), -3.0 * math.cos(t)),
                        (1.0 + 3.0 * math.sin(t), 3.0 * math.cos(t)))
        runs = fitted(wall)
        error = np.concatenate([fit.range_m - true for _o, fit, true in runs])
        raw = np.concatenate([opf.range_m - true for opf, _f, true in runs])
        taken = np.concatenate([fit.window > 0 for _o, fit, _t in runs])
        z = error / (SIGMA * np.sqrt(np.concatenate([fit.variance for _o, fit, _t in runs])))
        assert taken.mean() > 0.7                       # all but the grazing ends and the rim
        assert 0.9 * SIGMA < raw.std() < 1.1 * SIGMA
        assert error[taken].std() < SIGMA / 4.0         # 33 or 65 readings: sigma / 6 or so
        assert np.mean(np.abs(z[taken]) > 3.0) < 0.01   # the noise term the fit gives holds
        np.testing.assert_array_equal(error[~taken], raw[~taken])   # the rest: as read


def test_without_noise_no_return_moves():
    wall = polyline((1.0, -3.0), (1.0, 3.0))
    for sigma in (0.0, SIGMA):
        for opf, fit, _true in fitted(wall, sigma=0.0, scans=1):
            out = fit_surfaces(opf.points_xy, opf.beam_index, opf.range_m, np.ones(opf.size),
                               opf.sensor_pose.xy, opf.angular_resolution_rad, sigma)
            np.testing.assert_allclose(out.range_m, opf.range_m, rtol=0, atol=1e-12)
    # and a noisy scan with no sigma given is left alone
    opf, _fit, _true = fitted(wall, scans=1)[0]
    out = fit_surfaces(opf.points_xy, opf.beam_index, opf.range_m, np.ones(opf.size),
                       opf.sensor_pose.xy, opf.angular_resolution_rad, 0.0)
    assert not out.window.any() and np.array_equal(out.range_m, opf.range_m)


def apex_error(runs, half_angle_rad):
    """Return the fitted minus the true range of the returns within half_angle of bearing 0."""
    return np.concatenate([fit.range_m[np.abs(bearings(opf)) < half_angle_rad]
                           - true[np.abs(bearings(opf)) < half_angle_rad]
                           for opf, fit, true in runs])


def test_a_corner_or_a_bump_the_noise_cannot_hide_is_not_flattened():
    # a square's corner toward the robot at 1 m (a 90 degree kink): the returns within 5 cm of
    # it are pushed back by under 0.4 sigma on average (by the small windows that pass there)
    corner = polyline((1.0, 0.0), (1.5, -0.5), (2.0, 0.0), (1.5, 0.5), closed=True)
    for sigma in (0.01, 0.02):
        assert abs(apex_error(fitted(corner, sigma=sigma), 0.05).mean()) < 0.4 * sigma
    # a bump on a wall, 10 cm wide: 10 cm deep (5 sigma), its face (straight too) keeps its
    # place within 0.1 sigma; 5 cm deep (2.5 sigma) loses under 0.35 sigma of its depth
    for depth, bound in ((0.10, 0.1), (0.05, 0.35)):
        bump = polyline((1.0, -2.0), (1.0, -0.05), (1.0 - depth, -0.05), (1.0 - depth, 0.05),
                        (1.0, 0.05), (1.0, 2.0))
        assert abs(apex_error(fitted(bump), 0.04).mean()) < bound * SIGMA


def test_a_pillar_that_passes_the_test_is_flattened_by_a_small_fraction_of_sigma():
    # r = 0.15 m at 0.6 m and 1 m: the windows that pass span a few cm (sagittas of mm)
    a = np.linspace(0.0, 2 * math.pi, 181)
    for d in (0.6, 1.0):
        pillar = polyline(*zip(d + 0.15 * np.cos(a), 0.15 * np.sin(a)))
        runs = fitted(pillar)
        apex = [fit.window[np.abs(bearings(opf)) < 0.075 / d] > 0 for opf, fit, _t in runs]
        assert np.mean(np.concatenate(apex)) > 0.5                # the test lets most pass
        assert 0.0 < apex_error(runs, 0.075 / d).mean() < 0.35 * SIGMA


def test_a_jump_between_surfaces_ends_a_run_and_no_window_spans_it():
    # a near wall (x = 1) to y = 0, a far one (x = 1.5) beyond: two runs
    walls = np.concatenate((polyline((1.0, -3.0), (1.0, 0.0)), polyline((1.5, 0.0),
                                                                         (1.5, 3.0))))
    for opf, fit, true in fitted(walls, scans=5):
        run = runs_of_returns(opf.points_xy, opf.beam_index, opf.range_m,
                              opf.angular_resolution_rad, SIGMA)
        near = opf.points_xy[:, 0] < 1.25
        # the returns of each wall share runs with no return of the other
        assert not set(run[near]) & set(run[~near])
        # the near wall's last returns before the jump are put on the near wall's line
        edge = near & (opf.points_xy[:, 1] > -0.1)
        assert np.all(np.abs(fit.range_m[edge] - true[edge]) < RANGE_NOISE_SIGMAS * SIGMA)


def test_told_the_fitted_returns_carry_the_lines_noise_term_in_u_and_contact_keeps_the_beams():
    told = PlannerParams(range_noise_sigma_m=SIGMA)
    wall = polyline((1.0, -3.0), (1.0, 3.0))
    opf = fitted(wall, scans=1)[0][0]
    out = RangeAverager().average(opf, 0.0, told)                 # one scan: n = 1
    fit = fit_surfaces(opf.points_xy, opf.beam_index, opf.range_m, np.ones(opf.size),
                       opf.sensor_pose.xy, opf.angular_resolution_rad, SIGMA)
    k_sigma = RANGE_NOISE_SIGMAS * SIGMA
    term = k_sigma * np.sqrt(fit.variance)
    ahead = np.abs(opf.points_xy[:, 1]) < 1.0
    # all but a reading more than 3 sigma off its line (which keeps k sigma) are fitted
    assert np.mean(term[ahead] < k_sigma / 4.0) > 0.99
    assert np.all(term >= k_sigma / math.sqrt(2 * max(FIT_HALF_WIDTHS) + 1) - 1e-12)
    np.testing.assert_allclose(out.range_m, fit.range_m)
    np.testing.assert_allclose(out.uncertainty_m,
                               np.minimum(out.range_m * out.angular_resolution_rad + term,
                                          out.distance_m - told.effective_radius_m))
    # the contact test keeps the beam's own readings' term: one reading, k sigma
    np.testing.assert_array_equal(out.noise_margin_m, k_sigma)
    off = RangeAverager().average(opf, 0.0, told.with_changes(surface_fit=False))
    assert off is opf                                              # rule 9 alone: k sigma


def slot_run(surface_fit):
    fam = FAMILIES['stress_noisy']
    case = generate_case('stress_noisy', STRESS_KINDS.index('slot_2.2r'))
    laser = case_laser(case, fam)
    params = variant_params(case_params(case, fam), 'nav_subgoal-closer', laser)
    return run_closed_loop(case.world, params.with_changes(surface_fit=surface_fit), laser,
                           max_time_s=120.0, seed=case.noise_seed,
                           control_period_s=fam.control_period_s)


def test_the_noisy_slot_2_2_r_wide_is_passed_untold_with_the_fit_and_not_without():
    # sigma 2 cm, 2 % dropouts, range_noise_sigma_m 0 (the paper's eq. 2): 1.3 cm a side
    with_fit = slot_run(True)
    assert with_fit.outcome == 'reached' and with_fit.contacts == 0
    assert slot_run(False).outcome != 'reached'
