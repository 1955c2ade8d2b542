"""Rule 9: a beam's range is averaged with the recent returns along it (range noise, eq. 2).

With ``range_noise_sigma_m`` = sigma set, eq. 2 extended gives every return a noise term
k sigma (``params.range_noise_margin_m``): with sigma = 2 cm that is 6 cm on each side of every
lane, and gaps a little wider than 2 r look closed. But the scanner reads the same surface
scan after scan with new noise each time, and the mean of n independent readings has the
deviation sigma / sqrt(n). So the current return of a beam is averaged with the returns of
the last ``range_average_s`` seconds that now lie along that beam (seen from where the sensor
is now, within one beam width) and whose range agrees with it (``AGREEMENT_SIGMAS``); the
point's noise term is k sigma / sqrt(n), n the number of readings averaged.

- Fresh data wins: a beam without a valid return now is not filled from the past, and a past
  return that disagrees with the current one (an object that moved, a surface now hidden, a
  spurious echo) is left out, so the average is of readings of one surface.
- The returns remembered are the raw ones of each scan, never averages, so that the readings
  averaged are independent.
- At most ``MAX_READINGS`` readings are averaged per beam (the newest), and the returns of at
  most MAX_READINGS - 1 past scans are kept, so the work per scan is bounded at any scan rate.
- It assumes that odometry over ``range_average_s`` is good to well below sigma and that the
  world stands still for that long; 0 switches it off (every return has k sigma, eq. 2
  extended).

Rule 14: the noise is read off the scans when it is not told. With ``range_noise_sigma_m`` = 0
(the paper's eq. 2: no noise term) the readings are still averaged, with the sigma that the
scans themselves show (:func:`scan_noise_sigma_m`, the median over the scans kept) in the
agreement gate; the noise term stays 0, so u_i is eq. 2's. A mean of n readings is nearer the
surface than one reading, so this only takes away error. A scan that shows less than
``NOISE_FLOOR_M`` (an ideal or a clean laser) is left as it is: the paper's eq. 2, exactly.
"""
from __future__ import annotations

from collections import deque
from dataclasses import replace
import math

import numpy as np

from nav_subgoal.planner.obstacle_points import (lone_returns, ObstaclePointField,
                                                 contact_radii_m, uncertainty_from_term,
                                                 without_returns)
from nav_subgoal.planner.params import RANGE_NOISE_SIGMAS, PlannerParams
from nav_subgoal.planner.surface_fit import fit_surfaces

# Two readings of one surface differ by N(0, 2 sigma^2): a past return within this many sigma
# (times sqrt 2) of the current one is taken for the same surface, as often as the noise margin
# itself holds (RANGE_NOISE_SIGMAS).
AGREEMENT_SIGMAS = RANGE_NOISE_SIGMAS
MAX_READINGS = 16   # at most this many readings per beam: the noise term is k sigma / 4 at best
NOISE_MIN_COS = 0.5       # the noise estimate leaves out beams more grazing than 60 degrees
NOISE_MIN_TRIPLES = 20    # and needs this many point triples, else it reads no noise
MAD_TO_SIGMA = 1.4826     # sigma of a Gaussian per median absolute deviation
NOISE_FLOOR_M = 0.002     # rule 14: scans that show less noise than this are not averaged
# Rule 23: a lone return counts once read this often along its beam, itself included. With
# noisy_safety.py's laser (5 % spurious, sigma 1 cm), 2 let 2.8 % of the spurious returns far
# from any surface through (an earlier spurious one agreed by chance), 3 let 0.06 % through.
SPECKLE_READINGS = 3


def triple_noise_sigma_m(a: np.ndarray, b: np.ndarray, c: np.ndarray, sensor_xy: np.ndarray,
                         valid: np.ndarray) -> float:
    """Return the range noise sigma that point triples (a, b, c) of surfaces show (0: none).

    b's distance from the line a-c over the cosine of b's beam's incidence on that line is, on
    a straight surface at any incidence, b's range error less the mean of a's and c's
    (variance 1.5 sigma^2). Beams more grazing than NOISE_MIN_COS are left out; corners,
    curves and jumps between surfaces are the few outliers that the median leaves out.
    ``valid`` marks the triples to use; fewer than NOISE_MIN_TRIPLES read no noise.
    """
    line, ab, ray = c - a, b - a, b - sensor_xy
    length = np.hypot(line[..., 0], line[..., 1])
    ray_m = np.hypot(ray[..., 0], ray[..., 1])
    with np.errstate(divide='ignore', invalid='ignore'):
        off = np.abs(line[..., 0] * ab[..., 1] - line[..., 1] * ab[..., 0]) / length
        cos = np.abs(line[..., 0] * ray[..., 1] - line[..., 1] * ray[..., 0]) / (length * ray_m)
    keep = valid & (length > 1e-9) & (ray_m > 1e-9) & (cos >= NOISE_MIN_COS)
    if int(keep.sum()) < NOISE_MIN_TRIPLES:
        return 0.0
    return float(np.median(off[keep] / cos[keep])) * MAD_TO_SIGMA / math.sqrt(1.5)


def scan_noise_sigma_m(opf: ObstaclePointField) -> float:
    """Return the range noise sigma read off a scan's own points (rule 14; 0: none read).

    The triples are three returns of neighbouring beams (:func:`triple_noise_sigma_m`).
    """
    own = opf.size - opf.remembered_count
    if own < 3:
        return 0.0
    p, beam = opf.points_xy[:own], opf.beam_index[:own]
    step = np.diff(beam)
    return triple_noise_sigma_m(p[:-2], p[1:-1], p[2:], opf.sensor_pose.xy,
                                (step[:-1] == 1) & (step[1:] == 1))


class RangeAverager:
    """The raw returns of the last scans, in the odom frame, with their stamps.

    At most MAX_READINGS - 1 scans are kept, none older than ``range_average_s``.
    """

    def __init__(self):
        self._scans: deque[tuple[float, np.ndarray, float]] = deque(maxlen=MAX_READINGS - 1)
        self.sigma_m = 0.0      # the last scan's sigma of one reading, told or read (rule 14);
        #                         0 when none is told and less than NOISE_FLOOR_M is read

    def clear(self) -> None:
        """Forget every remembered return."""
        self._scans.clear()

    def average(self, opf: ObstaclePointField, time_s: float,
                params: PlannerParams) -> ObstaclePointField:
        """Return the OPF with each return averaged along its beam; remember its raw returns.

        The field's points keep their beams' bearings; their ranges become the means of the
        readings that agree, and their noise terms (``noise_margin_m``) k sigma / sqrt(n) (0
        when the noise is not told: rule 14). A field without noise comes back as it is. With
        ``params.speckle_filter`` the lone returns not yet read SPECKLE_READINGS times are no
        points (rule 23).
        """
        own = opf.size - opf.remembered_count
        horizon = params.range_average_s
        if horizon <= 0.0:
            self.clear()
        while self._scans and time_s - self._scans[0][0] > horizon:
            self._scans.popleft()
        past = list(self._scans)
        # the sigma of the agreement gate: the told one, else the median of the ones read
        told = params.range_noise_sigma_m > 0.0
        if told:
            sigma = read = params.range_noise_sigma_m
        else:
            read = scan_noise_sigma_m(opf)
            sigma = float(np.median([read] + [s for _t, _xy, s in past]))
        self.sigma_m = sigma if told or sigma >= NOISE_FLOOR_M else 0.0
        if horizon > 0.0:
            self._scans.append((time_s, opf.points_xy[:own].copy(), read))
        sensor, delta = opf.sensor_pose, opf.angular_resolution_rad
        speckles = params.speckle_filter
        if own == 0 or delta <= 0.0 or (self.sigma_m == 0.0 and not speckles):
            return opf                        # no noise told, and none read (rule 14)
        cur = opf.points_xy[:own] - sensor.xy
        cur_range = np.hypot(cur[:, 0], cur[:, 1])
        # a clean scanner (rule 14 reads no noise) still reads a surface again within the floor
        gate_sigma = sigma if self.sigma_m > 0.0 else NOISE_FLOOR_M
        count, mean = _along_beams(opf, cur, cur_range, past, gate_sigma)
        if speckles:
            # Rule 23: a lone return is an obstacle point once rule 9 finds it SPECKLE_READINGS
            # times along its beam (itself and earlier scans' readings that agree with it).
            noise = np.full(own, RANGE_NOISE_SIGMAS * self.sigma_m)    # told, or read
            drop = lone_returns(opf, noise) & (count < SPECKLE_READINGS)
            if drop.any():
                opf, kept = without_returns(opf, drop), ~drop
                own = own - int(drop.sum())
                cur, cur_range, count, mean = cur[kept], cur_range[kept], count[kept], mean[kept]
            if self.sigma_m == 0.0 or own == 0:
                return opf                    # nothing to average (rule 14)
        variance = beam_variance = 1.0 / count
        if params.surface_fit:                                                  # rule 15
            fit = fit_surfaces(sensor.xy + cur * (mean / np.maximum(cur_range, 1e-12))[:, None],
                               opf.beam_index[:own], mean, variance, sensor.xy, delta, sigma)
            if fit.window.any():
                mean, variance = fit.range_m, fit.variance
        if np.all(variance == 1.0):
            return opf                        # nothing averaged, nothing fitted
        points = opf.points_xy.copy()
        points[:own] = sensor.xy + cur * (mean / np.maximum(cur_range, 1e-12))[:, None]
        k_sigma = params.range_noise_margin_m
        # the noise term of u_i is the fitted one; the contact test keeps each beam's own
        # readings' (rule 9's), so that a fitted line read a little short is no contact
        noise, beam_noise = np.full(opf.size, k_sigma), np.full(opf.size, k_sigma)
        noise[:own] *= np.sqrt(variance)
        beam_noise[:own] *= np.sqrt(beam_variance)
        c = opf.center_xy
        distance = np.hypot(points[:, 0] - c[0], points[:, 1] - c[1])
        range_m = opf.range_m.copy()
        range_m[:own] = mean
        u = uncertainty_from_term(range_m * delta + noise, distance, params.effective_radius_m,
                                  contact_radii_m(beam_noise, params)
                                  - params.effective_radius_m)
        return replace(opf, points_xy=points, range_m=range_m, distance_m=distance,
                       uncertainty_m=u, noise_margin_m=beam_noise, _derived={})


def _along_beams(opf: ObstaclePointField, cur: np.ndarray, cur_range: np.ndarray,
                 past: list, sigma_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Return per current return the readings averaged (n) and their mean range (rule 9)."""
    own = cur.shape[0]
    count, mean = np.ones(own), cur_range
    if not past:
        return count, mean
    sensor, delta = opf.sensor_pose, opf.angular_resolution_rad
    old_xy = np.concatenate([xy for _t, xy, _s in past])
    old_t = np.concatenate([np.full(len(xy), t) for t, xy, _s in past])
    # The current returns by their bin (beam) as seen from the sensor now.
    bins = opf.beam_count
    cur_bin = _bins(cur, sensor.yaw_rad, opf.angle_min_rad, delta, bins)
    slot = np.full(bins, -1)
    binned = cur_bin >= 0
    slot[cur_bin[binned]] = np.flatnonzero(binned)
    # The past returns that now lie along a beam with a current return, and agree with it.
    v = old_xy - sensor.xy
    old_range = np.hypot(v[:, 0], v[:, 1])
    old_bin = _bins(v, sensor.yaw_rad, opf.angle_min_rad, delta, bins)
    inside = old_bin >= 0
    point = np.where(inside, slot[np.where(inside, old_bin, 0)], -1)
    along = point >= 0
    point, old_range, old_t = point[along], old_range[along], old_t[along]
    gate = AGREEMENT_SIGMAS * math.sqrt(2.0) * sigma_m
    agree = np.abs(old_range - cur_range[point]) <= gate
    point, old_range, old_t = point[agree], old_range[agree], old_t[agree]
    if point.size == 0:
        return count, mean
    # The newest MAX_READINGS - 1 past readings per beam, besides the current one.
    order = np.lexsort((-old_t, point))
    point, old_range = point[order], old_range[order]
    first = np.searchsorted(point, point, side='left')
    rank = np.arange(point.size) - first
    keep = rank < MAX_READINGS - 1
    point, old_range = point[keep], old_range[keep]
    count = 1.0 + np.bincount(point, minlength=own)
    mean = (cur_range + np.bincount(point, weights=old_range, minlength=own)) / count
    return count, mean


def _bins(v: np.ndarray, yaw_rad: float, angle_min_rad: float, delta_rad: float,
          bins: int) -> np.ndarray:
    """Return the counter-clockwise beam bin of each vector from the sensor, -1 outside."""
    rel = (np.arctan2(v[:, 1], v[:, 0]) - yaw_rad - angle_min_rad) % (2 * math.pi)
    b = np.rint(rel / delta_rad).astype(int)
    b = np.where(b == bins, 0, b) if bins * delta_rad >= 2 * math.pi - 0.5 * delta_rad else b
    return np.where((b >= 0) & (b < bins), b, -1)
