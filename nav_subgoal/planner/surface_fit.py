"""Rule 15: a return on a straight stretch of surface is placed on the line fitted to it.

Rule 9 averages a beam's readings over time (sigma / sqrt(n)); its neighbours on the same
surface read that surface too. Where a window of W neighbouring returns (one surface: no jump
between them, none grazing) lies on a straight line as closely as the noise allows, each
return's point moves along its own beam onto the line fitted to the window, and its noise is
the line's there. With sigma = 2 cm this takes the 1.3 cm clearance of a corridor 2.2 r wide,
which single readings (and 16 averaged ones, sigma / 4 = 5 mm) close at random, to the
millimetre scale.

- **The line** is the total-least-squares line of the window (its centroid m and the
  eigenvector of the smaller eigenvalue lambda of its scatter matrix: lambda is the mean
  squared distance of the window's points from it). Point j moves to where its beam meets it:
  range r_j' = n . (m - S) / (n . d_j), S the sensor, d_j the beam.
- **Straight within the noise** (the test, per window): a range error e moves a point by
  e cos(theta) off the surface, theta the incidence, so on a straight surface lambda is about
  sigma^2 v cos^2(theta) (W - 2) / W, v the window's mean variance factor (1 / n of rule 9).
  The window is taken when lambda is within ``FIT_TEST_Z`` standard deviations of that (the
  chi-square's normal approximation, one-sided 99 %), and the point moves by no more than its
  own k sigma sqrt(v_j). Corners, curves and jumps fail it; their returns stay as read. A
  curve whose sagitta over the window is below about 2 sigma sqrt(v) (3.7 sigma sqrt(v) at
  the smallest window) can pass, and the line then lies up to a third of that sagitta behind
  its apex; the safety clearance has to hold that much, as it holds the noise the paper
  leaves out.
- **The noise of the fitted point** (in variance factors of sigma^2): the line's offset at
  the centroid, v / W, plus its slope's, v t_j^2 / sum(t^2), t the positions along the line.
  Rule 9's noise term k sigma sqrt(v) in u_i becomes k sigma sqrt(v_j') (the contact test
  keeps the beam's own); without a told sigma it is 0 as before (rule 14: u_i is eq. 2's).
- The largest window of ``FIT_HALF_WIDTHS`` centred on the return that passes is used (the
  most readings, and the strictest test); windows stay inside one run of returns, so the few
  returns at a run's ends keep their own. It is vectorised: each window's sums come from
  cumulative sums over the run.
- A scan that shows less noise than range_average's ``NOISE_FLOOR_M`` is not fitted (the
  paper's points).
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from nav_subgoal.planner.params import RANGE_NOISE_SIGMAS

FIT_HALF_WIDTHS = (32, 16, 8, 4)  # centred windows of 2h + 1 returns, the largest first
FIT_TEST_Z = 2.33                 # the straightness test's one-sided 99 % quantile (normal)
FIT_MIN_COS = 0.25                # no fit for beams more grazing than 75 degrees to the line
MAX_BEAM_STEP = 2                 # one invalid beam between two returns keeps them in one run


@dataclass(frozen=True)
class SurfaceFit:
    """The returns after the fit: their ranges and variance factors (of sigma^2)."""

    range_m: np.ndarray       # (N,) along each return's own beam
    variance: np.ndarray      # (N,) the reading's variance / sigma^2 (1 / n before the fit)
    window: np.ndarray        # (N,) the window fitted (0: the return kept as read)


def runs_of_returns(points_xy: np.ndarray, beam_index: np.ndarray, range_m: np.ndarray,
                    delta_rad: float, sigma_m: float) -> np.ndarray:
    """Return a run number per return: neighbours in one run read one surface.

    Two returns in beam order are in one run when at most MAX_BEAM_STEP beams apart and no
    farther apart than their beams' spread at FIT_MIN_COS incidence plus twice k sigma.
    """
    n = points_xy.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    step = np.diff(beam_index)
    gap = np.hypot(*np.diff(points_xy, axis=0).T)
    far = np.maximum(range_m[1:], range_m[:-1])
    limit = step * far * delta_rad / FIT_MIN_COS + 2.0 * RANGE_NOISE_SIGMAS * sigma_m
    joined = (step >= 1) & (step <= MAX_BEAM_STEP) & (gap <= limit)
    return np.concatenate(([0], np.cumsum(~joined)))


def fit_surfaces(points_xy: np.ndarray, beam_index: np.ndarray, range_m: np.ndarray,
                 variance: np.ndarray, sensor_xy: np.ndarray, delta_rad: float,
                 sigma_m: float) -> SurfaceFit:
    """Return each return moved onto the line of its straight neighbourhood (module doc).

    ``points_xy`` are the returns in beam order (counter-clockwise), ``range_m`` their ranges
    from ``sensor_xy``, ``variance`` each reading's noise variance in units of sigma_m^2.
    """
    n = points_xy.shape[0]
    out_range = np.asarray(range_m, dtype=float).copy()
    out_var = np.asarray(variance, dtype=float).copy()
    window = np.zeros(n, dtype=np.int64)
    if n < 2 * min(FIT_HALF_WIDTHS) + 1 or not sigma_m > 0.0:
        return SurfaceFit(out_range, out_var, window)
    rel = points_xy - sensor_xy
    beam = rel / np.maximum(out_range, 1e-12)[:, None]
    run = runs_of_returns(points_xy, beam_index, out_range, delta_rad, sigma_m)
    x, y = rel[:, 0], rel[:, 1]
    sums = np.zeros((n + 1, 6))
    sums[1:] = np.cumsum(np.column_stack((x, y, x * x, x * y, y * y, out_var)), axis=0)
    j = np.arange(n)
    k_sigma = RANGE_NOISE_SIGMAS * sigma_m
    for half in FIT_HALF_WIDTHS:
        w = 2 * half + 1
        lo, hi = np.clip(j - half, 0, n - 1), np.clip(j + half, 0, n - 1)
        todo = (j - half >= 0) & (j + half < n) & (window == 0) & (run[lo] == run[hi])
        if not todo.any():
            continue
        s = (sums[hi + 1] - sums[lo])[todo] / w
        mx, my, v_mean = s[:, 0], s[:, 1], s[:, 5]
        sxx, sxy, syy = s[:, 2] - mx * mx, s[:, 3] - mx * my, s[:, 4] - my * my
        half_tr = 0.5 * (sxx + syy)
        root = np.sqrt(np.maximum(half_tr * half_tr - (sxx * syy - sxy * sxy), 0.0))
        lam, lam_big = half_tr - root, half_tr + root
        # the normal: the eigenvector of lam (either form; the longer one is well-conditioned)
        n1 = np.column_stack((sxy, lam - sxx))
        n2 = np.column_stack((lam - syy, sxy))
        normal = np.where((np.hypot(*n1.T) >= np.hypot(*n2.T))[:, None], n1, n2)
        normal /= np.maximum(np.hypot(*normal.T), 1e-300)[:, None]
        at = j[todo]
        along = np.einsum('ij,ij->i', normal, beam[at])
        cos = np.abs(along)
        expected = sigma_m ** 2 * v_mean * cos * cos * (w - 2) / w
        straight = lam <= expected * (1.0 + FIT_TEST_Z * math.sqrt(2.0 / (w - 2)))
        with np.errstate(divide='ignore', invalid='ignore'):
            fitted = (normal[:, 0] * mx + normal[:, 1] * my) / along
        ok = straight & (cos >= FIT_MIN_COS) & \
            (np.abs(fitted - out_range[at]) <= k_sigma * np.sqrt(out_var[at]))
        if not ok.any():
            continue
        # the fitted point's variance factor: the line's offset and slope at its position
        t = (x[at] - mx) * -normal[:, 1] + (y[at] - my) * normal[:, 0]
        slope = t * t / np.maximum(w * lam_big, 1e-300)
        new_var = v_mean * (1.0 / w + slope)
        take = at[ok]
        out_range[take] = fitted[ok]
        out_var[take] = np.minimum(new_var[ok], out_var[take])
        window[take] = w
    return SurfaceFit(out_range, out_var, window)
