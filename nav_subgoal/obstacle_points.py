"""Obstacle point field (OPF), eq. 1-3, with the distance uncertainty u_i of eq. 2.

Readings of the paper (see ../shared/paper-notes.md):
- every return is transformed into the odom frame first; distances to the robot are from its
  centre C, while the angular term r_i * delta uses the beam's own range;
- only finite returns with range_min <= r_i < range_max are obstacle points (REP 117: +inf no
  return, NaN invalid; a reading at range_max is the scanner's "no echo"); a -inf reading
  ("too close") is an obstacle point at range_min, the nearest place it can be;
- a negative angle_increment is reversed on input so that indices run counter-clockwise.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np

from nav_subgoal.params import PlannerParams
from nav_subgoal.types import LaserScan, Pose2D


class ScanError(ValueError):
    """A scan that cannot be used (mismatched or non-finite fields)."""


@dataclass(frozen=True)
class ObstaclePointField:
    """Omega = {O_i}: the valid returns of one scan, counter-clockwise (eq. 3)."""

    points_xy: np.ndarray       # (N, 2) O_i in the odom frame
    beam_index: np.ndarray      # (N,) index of the beam in the original message
    range_m: np.ndarray         # (N,) r_i as measured by the sensor
    distance_m: np.ndarray      # (N,) |C O_i|, from the robot centre
    uncertainty_m: np.ndarray   # (N,) u_i of eq. 2, never negative
    center_xy: np.ndarray       # (2,) C
    sensor_pose: Pose2D         # the laser in the odom frame
    angle_min_rad: float        # counter-clockwise scan, sensor frame
    angle_max_rad: float
    angular_resolution_rad: float  # delta = |angle_increment|
    full_circle: bool           # the points go all round: the last and the first are adjacent
    beam_count: int
    invalid_count: int          # beams that are not obstacle points
    range_max_m: float = math.inf
    nan_count: int = 0          # beams with no valid reading at all (NaN)
    remembered_count: int = 0   # points from the scan memory, appended after the scan's own
    _radius_cache: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def size(self) -> int:
        """Return n_O, the number of obstacle points."""
        return int(self.points_xy.shape[0])

    def expanded_radius_m(self, params: PlannerParams) -> np.ndarray:
        """Return r + u_i for every point: the radius of its lane (Sec. 3)."""
        r = params.effective_radius_m
        cached = self._radius_cache.get(r)
        if cached is None:
            cached = self._radius_cache[r] = r + self.uncertainty_m
        return cached

    @property
    def sees_all_round(self) -> bool:
        """Return True if the scanner itself covers the full circle."""
        delta = self.angular_resolution_rad
        return self.angle_max_rad - self.angle_min_rad + delta >= 2 * math.pi - 0.5 * delta

    def in_view(self, direction_rad: float, margin_rad: float = 0.0) -> bool:
        """Return True if a bearing in the odom frame lies inside the scanned sector."""
        if self.sees_all_round:
            return True
        rel = (direction_rad - self.sensor_pose.yaw_rad - self.angle_min_rad) % (2 * math.pi)
        return margin_rad <= rel <= (self.angle_max_rad - self.angle_min_rad) - margin_rad


def uncertainty(range_m: np.ndarray, distance_m: np.ndarray, delta_rad: float,
                radius_m: float, extra_m: float = 0.0) -> np.ndarray:
    """Eq. 2: u_i = min(r_i * delta (+ extra), |C O_i| - r), clamped at 0.

    The second term keeps the expanded circle (O_i, r + u_i) off the centre C; a point closer
    than r to C gives 0 (contact), never a negative radius.
    """
    return np.maximum(np.minimum(range_m * delta_rad + extra_m, distance_m - radius_m), 0.0)


def check_scan(scan: LaserScan) -> None:
    """Raise ScanError if the scan's fields cannot describe a scan."""
    ranges = np.asarray(scan.ranges_m)
    if ranges.ndim != 1:
        raise ScanError(f'ranges must be one-dimensional, got shape {ranges.shape}')
    for name in ('angle_min_rad', 'angle_increment_rad', 'range_min_m', 'range_max_m'):
        if not math.isfinite(getattr(scan, name)):
            raise ScanError(f'{name} must be finite, got {getattr(scan, name)!r}')
    if scan.angle_increment_rad == 0.0 and ranges.size > 1:
        raise ScanError('angle_increment is 0')
    if abs(scan.angle_increment_rad) * max(ranges.size - 1, 0) > 2 * math.pi + 1e-6:
        raise ScanError('the scan covers more than a full circle')
    if scan.range_min_m < 0.0 or scan.range_max_m <= scan.range_min_m:
        raise ScanError(f'bad range limits [{scan.range_min_m}, {scan.range_max_m}]')


def build_obstacle_point_field(scan: LaserScan, pose: Pose2D,
                               params: PlannerParams) -> ObstaclePointField:
    """Build Omega (eq. 1-3) from a scan taken with the robot at ``pose`` (base_link in odom)."""
    check_scan(scan)
    ranges = np.asarray(scan.ranges_m, dtype=float)
    n = ranges.size
    inc = float(scan.angle_increment_rad)
    beam = np.arange(n)
    angle_min = float(scan.angle_min_rad)
    if inc < 0.0:  # reversed scanner: make the indices counter-clockwise
        ranges, beam = ranges[::-1], beam[::-1]
        angle_min, inc = angle_min + inc * (n - 1), -inc
    delta = inc
    # Eq. 1: O_i = (r_i, theta_i); keep only real returns.
    finite = np.isfinite(ranges)
    nan_count = 0
    if not finite.all():
        nan_count = int(np.isnan(ranges).sum())
        too_close = np.isneginf(ranges)
        if too_close.any():
            ranges = np.where(too_close, scan.range_min_m, ranges)
            finite |= too_close
    valid = finite & (ranges >= scan.range_min_m) & (ranges < scan.range_max_m)
    index = np.flatnonzero(valid)
    r_i = ranges[index]
    sensor = pose.compose(Pose2D(params.laser_x_m, params.laser_y_m, params.laser_yaw_rad))
    theta = (sensor.yaw_rad + angle_min) + inc * index
    points = np.empty((index.size, 2))
    np.multiply(r_i, np.cos(theta), out=points[:, 0])
    np.multiply(r_i, np.sin(theta), out=points[:, 1])
    points[:, 0] += sensor.x_m
    points[:, 1] += sensor.y_m
    center = pose.xy
    distance = np.hypot(points[:, 0] - center[0], points[:, 1] - center[1])
    u = uncertainty(r_i, distance, delta, params.effective_radius_m,
                    params.extra_range_uncertainty_m)
    full = n > 2 and delta * n >= 2 * math.pi - 0.5 * delta
    return ObstaclePointField(
        points_xy=points, beam_index=beam[index], range_m=r_i, distance_m=distance,
        uncertainty_m=u, center_xy=center, sensor_pose=sensor, angle_min_rad=angle_min,
        angle_max_rad=angle_min + inc * max(n - 1, 0), angular_resolution_rad=delta,
        full_circle=bool(full), beam_count=n, invalid_count=int(n - r_i.size),
        nan_count=nan_count,
        range_max_m=float(scan.range_max_m))
