"""Rule 23: a lone return counts once rule 9 has read it in SPECKLE_READINGS scans.

A lone return lies in a run of at most two that no neighbouring beam continues. Spurious
short returns (dust, rain, mixed pixels) fall anywhere short of the true surface, one beam at
a time, sometimes two adjacent beams at once; a surface gives long runs and is read again
scan after scan.
"""
import math

import numpy as np
import pytest
from scenes import cast, polyline

from nav_subgoal.planner.obstacle_points import (LONE_RUN_BEAMS, build_obstacle_point_field,
                                                 lone_returns)
from nav_subgoal.planner.params import ParameterError, PlannerParams
from nav_subgoal.planner.range_average import SPECKLE_READINGS, RangeAverager
from nav_subgoal.planner.types import LaserScan, Pose2D

P = PlannerParams(body_radius_m=0.10, safety_clearance_m=0.03, surface_fit=False)
BEAMS = 360


def ring_scan(ranges_m: np.ndarray) -> LaserScan:
    return LaserScan(-math.pi, 2 * math.pi / BEAMS, 0.05, 8.0, ranges_m)


def lone_beams(ranges_m: np.ndarray, noise_m: float = 0.0) -> set[int]:
    opf = build_obstacle_point_field(ring_scan(ranges_m), Pose2D(), P)
    lone = lone_returns(opf, np.full(opf.size, noise_m))
    return {int(b) for b in opf.beam_index[lone]}


def test_rule_23_lone_returns_are_the_runs_of_at_most_two_beams():
    ranges = np.full(BEAMS, 3.0)                # a ring of wall 3 m round the robot
    ranges[100] = 0.5                           # one short return
    ranges[200:202] = (0.30, 0.31)              # two adjacent short returns
    ranges[300:303] = (0.30, 0.305, 0.31)       # three: a surface, however small
    assert LONE_RUN_BEAMS == 2
    assert lone_beams(ranges) == {100, 200, 201}
    # the first and the last beam of a full circle are neighbours: one run across them
    across = np.full(BEAMS, 3.0)
    across[[359, 0]] = 0.3
    assert lone_beams(across) == {359, 0}
    across[358] = 0.3
    assert lone_beams(across) == set()
    # a surface at the grazing incidence of 80 degrees still joins (r delta / cos 80 apart)
    grazing = cast(Pose2D(), polyline((-3.0, 0.3), (3.0, 0.3)), beams=BEAMS)
    opf = build_obstacle_point_field(grazing, Pose2D(), P)
    incidence = np.abs(np.arctan2(opf.points_xy[:, 0], opf.points_xy[:, 1]))
    inside = incidence <= math.radians(79.0)
    assert not lone_returns(opf, np.zeros(opf.size))[inside].any()


def test_rule_23_the_noise_term_joins_a_noisy_surface():
    ranges = np.full(BEAMS, 0.5) + np.where(np.arange(BEAMS) % 2 == 0, 0.04, -0.04)
    # 8 cm from beam to beam, r delta / cos 80 = 5 cm: every return alone without the noise term
    assert len(lone_beams(ranges)) == BEAMS
    assert lone_beams(ranges, noise_m=0.03) == set()      # 3 sigma of 1 cm each side


def spurious_scans(count: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Return scans of a ring at 3 m, a two-beam pole at 0.8 m and new short returns in each."""
    scans = []
    for _ in range(count):
        ranges = np.full(BEAMS, 3.0)
        ranges[50:52] = 0.8                                # the pole, in every scan
        one, pair = rng.choice(np.arange(100, 340, 4), size=2, replace=False)
        ranges[one] = rng.uniform(0.2, 2.5)                # a spurious return alone
        ranges[pair:pair + 2] = rng.uniform(0.2, 2.5) + np.array([0.0, 0.01])   # and a pair
        scans.append(ranges)
    return scans


@pytest.mark.parametrize('sigma', [0.0, 0.01])
def test_rule_23_a_lone_return_counts_once_read_in_three_scans(sigma):
    params = P.with_changes(speckle_filter=True, range_noise_sigma_m=sigma)
    averager = RangeAverager()
    rng = np.random.default_rng(4)
    for k, ranges in enumerate(spurious_scans(6, rng)):
        opf = build_obstacle_point_field(ring_scan(ranges), Pose2D(), params)
        out = averager.average(opf, 0.1 * k, params)
        kept = set(out.beam_index.tolist())
        assert set(range(BEAMS)) - kept == {
            *np.flatnonzero(ranges < 2.9).tolist()} - ({50, 51} if k >= 2 else set())
        assert ({50, 51} <= kept) == (k + 1 >= SPECKLE_READINGS)     # the pole from scan 3
        assert out.invalid_count == BEAMS - out.size
    # off (the paper): every return is a point
    plain = build_obstacle_point_field(ring_scan(ranges), Pose2D(), P)
    assert RangeAverager().average(plain, 0.0, P).size == BEAMS


def test_rule_23_needs_rule_9s_window():
    with pytest.raises(ParameterError, match='speckle_filter'):
        PlannerParams(speckle_filter=True, range_average_s=0.0)
    PlannerParams(speckle_filter=False, range_average_s=0.0)
