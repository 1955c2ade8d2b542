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
import functools
import math
from typing import Callable, Sequence

import numpy as np

from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.types import LaserScan, Pose2D


FROM_CENTER = 'from_center'   # derived-array key of O_i - C as two contiguous arrays (eq. 1)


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
    blind_beams: np.ndarray | None = None  # (beam_count,) ccw: in a run of NaN beams (or None)
    # Arrays derived from the fields above (lane radii, O_i - C, tangents), computed once per
    # field by whoever needs them first; read and filled only through derived().
    _derived: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def size(self) -> int:
        """Return n_O, the number of obstacle points."""
        return int(self.points_xy.shape[0])

    def derived(self, key: object, compute: Callable[[], object]) -> object:
        """Return the array derived from this field under ``key``, computing it on first use.

        The field is immutable, so anything computed from it once (for one planning cycle's
        many lanes and exits) stays valid; ``key`` names what it is and the parameters it
        depends on, e.g. ('tangents', r).
        """
        value = self._derived.get(key)
        if value is None:
            value = self._derived[key] = compute()
        return value

    def expanded_radius_m(self, params: PlannerParams) -> np.ndarray:
        """Return r + u_i for every point: the radius of its lane (Sec. 3)."""
        r = params.effective_radius_m
        return self.derived(('expanded_radius', r), lambda: r + self.uncertainty_m)

    @property
    def sees_all_round(self) -> bool:
        """Return True if the scanner itself covers the full circle."""
        delta = self.angular_resolution_rad
        return self.angle_max_rad - self.angle_min_rad + delta >= 2 * math.pi - 0.5 * delta

    def in_view(self, direction_rad: float, margin_rad: float = 0.0) -> bool:
        """Return True if a bearing in the odom frame lies inside the scanned sector.

        A bearing within ``margin_rad`` of a run of NaN beams (see :attr:`blind_beams`) is not
        in view either: those beams said nothing about what lies there.
        """
        rel = (direction_rad - self.sensor_pose.yaw_rad - self.angle_min_rad) % (2 * math.pi)
        if not self.sees_all_round and not \
                margin_rad <= rel <= (self.angle_max_rad - self.angle_min_rad) - margin_rad:
            return False
        return not self.blind_toward(direction_rad, margin_rad)

    def blind_toward(self, direction_rad: float, margin_rad: float = 0.0) -> bool:
        """Return True if a run of NaN beams lies within ``margin_rad`` of a bearing (odom)."""
        blind = self.blind_beams
        if blind is None:
            return False
        n, delta = blind.size, self.angular_resolution_rad
        rel = (direction_rad - self.sensor_pose.yaw_rad - self.angle_min_rad) % (2 * math.pi)
        half = int(math.ceil(margin_rad / delta)) if delta > 0.0 else n
        middle = int(round(rel / delta)) if delta > 0.0 else 0
        window = np.arange(middle - half, middle + half + 1)
        if self.sees_all_round:
            window %= n
        else:
            window = window[(window >= 0) & (window < n)]
        return bool(blind[window].any())


def uncertainty(range_m: np.ndarray, distance_m: np.ndarray, delta_rad: float,
                radius_m: float, extra_m: float = 0.0) -> np.ndarray:
    """Eq. 2: u_i = min(r_i * delta (+ extra), |C O_i| - r), clamped at 0.

    The second term keeps the expanded circle (O_i, r + u_i) off the centre C; a point closer
    than r to C gives 0 (contact), never a negative radius.
    """
    return np.maximum(np.minimum(range_m * delta_rad + extra_m, distance_m - radius_m), 0.0)


BLIND_RUN_BEAMS = 3   # NaN beams in a row that make a blind sector (single dropouts do not)


def blind_beams(nan: np.ndarray, full_circle: bool) -> np.ndarray:
    """Mark the NaN beams that lie in a run of at least BLIND_RUN_BEAMS (last axis, ccw).

    An isolated NaN is a dropout between two returns that eq. 2's angular term already
    spans; a longer run is a sector that the scan did not see, into which the robot must
    not drive. A full circle's runs continue across the wrap.
    """
    k = BLIND_RUN_BEAMS
    n = nan.shape[-1]
    if full_circle:
        ext = np.concatenate((nan[..., n - (k - 1):], nan, nan[..., :k - 1]), axis=-1) \
            if n >= k else nan
    else:
        pad = np.zeros(nan.shape[:-1] + (k - 1,), dtype=bool)
        ext = np.concatenate((pad, nan, pad), axis=-1)
    if ext.shape[-1] < k:
        return np.zeros_like(nan)
    # a run of k starts at each j with ext[j .. j+k-1] all NaN; mark every beam it covers
    starts = ext[..., :ext.shape[-1] - k + 1].copy()
    for i in range(1, k):
        starts &= ext[..., i:ext.shape[-1] - k + 1 + i]
    covered = starts.copy()
    for i in range(1, k):
        covered[..., i:] |= starts[..., :starts.shape[-1] - i]
    return covered[..., k - 1:k - 1 + n] if ext is not nan else covered[..., :n]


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


@functools.lru_cache(maxsize=16)
def beam_directions(angle_min_rad: float, increment_rad: float,
                    beams: int) -> tuple[np.ndarray, np.ndarray]:
    """Return cos and sin of each beam's angle in the sensor frame (counter-clockwise).

    The angles of a scanner do not change from scan to scan; eq. 1 then only rotates these
    unit vectors by the sensor's yaw.
    """
    angles = angle_min_rad + increment_rad * np.arange(beams)
    cos_a, sin_a = np.cos(angles), np.sin(angles)
    cos_a.setflags(write=False)
    sin_a.setflags(write=False)
    return cos_a, sin_a


def _to_odom(r_i, cos_a, sin_a, cos_yaw, sin_yaw, offset_x, offset_y, center_x, center_y):
    """Eq. 1: O_i = C + m + r_i (cos(yaw + a_i), sin(yaw + a_i)), |C O_i| and O_i - C.

    m is the sensor's offset from C in the odom frame. |C O_i| comes from r_i, m and the
    beam direction (law of cosines), not from subtracting odom coordinates: it is exactly
    r_i for a sensor at the centre and keeps its precision far from the odom origin.
    Element-wise only (the yaw and offsets may be per-point arrays), so that one scan and a
    batch of scans give the same bits.
    """
    ux = cos_a * cos_yaw
    ux -= sin_a * sin_yaw
    uy = sin_a * cos_yaw
    uy += cos_a * sin_yaw
    # |C O|^2 = r^2 + 2 r (m . u) + |m|^2
    along = ux * offset_x
    along += uy * offset_y
    along *= 2.0
    along += r_i
    along *= r_i
    along += offset_x * offset_x + offset_y * offset_y
    distance = np.sqrt(np.maximum(along, 0.0, out=along), out=along)
    ux *= r_i
    ux += offset_x             # O_i - C, in the odom frame's axes
    uy *= r_i
    uy += offset_y
    points = np.empty((r_i.size, 2))
    np.add(ux, center_x, out=points[:, 0])
    np.add(uy, center_y, out=points[:, 1])
    return points, distance, (ux, uy)


@dataclass(frozen=True)
class _Returns:
    """A scan's (or a batch's) readings in ccw order, filtered by REP 117 (last axis)."""

    ranges: np.ndarray          # -inf replaced by range_min
    beam: np.ndarray            # the message's index of each ccw beam
    angle_min_rad: float
    delta_rad: float            # |angle_increment|
    full_circle: bool
    valid: np.ndarray           # finite and within [range_min, range_max): obstacle points
    nan: np.ndarray | None      # NaN readings (None when there is none)


def _returns(ranges: np.ndarray, geometry: LaserScan) -> _Returns:
    """Eq. 1's input: ccw order (a negative increment reversed) and the valid returns.

    REP 117: +inf is no return, NaN invalid, -inf "too close", i.e. a point at range_min; a
    reading at range_max is the scanner's "no echo". One scan or a batch (last axis).
    """
    n = ranges.shape[-1]
    inc = float(geometry.angle_increment_rad)
    beam = np.arange(n)
    angle_min = float(geometry.angle_min_rad)
    if inc < 0.0:  # reversed scanner: make the indices counter-clockwise
        ranges, beam = ranges[..., ::-1], beam[::-1]
        angle_min, inc = angle_min + inc * (n - 1), -inc
    full = bool(n > 2 and inc * n >= 2 * math.pi - 0.5 * inc)
    finite = np.isfinite(ranges)
    nan = None
    if not finite.all():
        nan = np.isnan(ranges)
        too_close = np.isneginf(ranges)
        if too_close.any():
            ranges = np.where(too_close, geometry.range_min_m, ranges)
            finite |= too_close
    valid = finite & (ranges >= geometry.range_min_m) & (ranges < geometry.range_max_m)
    return _Returns(ranges, beam, angle_min, inc, full, valid, nan)


def build_obstacle_point_field(scan: LaserScan, pose: Pose2D,
                               params: PlannerParams) -> ObstaclePointField:
    """Build Omega (eq. 1-3) from a scan taken with the robot at ``pose`` (base_link in odom)."""
    check_scan(scan)
    ret = _returns(np.asarray(scan.ranges_m, dtype=float), scan)
    n, angle_min, delta, full = ret.beam.size, ret.angle_min_rad, ret.delta_rad, ret.full_circle
    nan_count = 0 if ret.nan is None else int(ret.nan.sum())
    blind = blind_beams(ret.nan, full) if nan_count >= BLIND_RUN_BEAMS else None
    index = np.flatnonzero(ret.valid)              # eq. 1: O_i = (r_i, theta_i), real returns
    r_i = ret.ranges[index]
    beam = ret.beam
    sensor = pose.compose(Pose2D(params.laser_x_m, params.laser_y_m, params.laser_yaw_rad))
    cos_a, sin_a = beam_directions(angle_min, delta, n)
    c, s = cos_a[index], sin_a[index]
    points, distance, local = _to_odom(r_i, c, s, math.cos(sensor.yaw_rad),
                                       math.sin(sensor.yaw_rad), sensor.x_m - pose.x_m,
                                       sensor.y_m - pose.y_m, pose.x_m, pose.y_m)
    center = pose.xy
    u = uncertainty(r_i, distance, delta, params.effective_radius_m,
                    params.extra_range_uncertainty_m)
    return ObstaclePointField(
        points_xy=points, beam_index=beam[index], range_m=r_i, distance_m=distance,
        uncertainty_m=u, center_xy=center, sensor_pose=sensor, angle_min_rad=angle_min,
        angle_max_rad=angle_min + delta * max(n - 1, 0), angular_resolution_rad=delta,
        full_circle=full, beam_count=n, invalid_count=int(n - r_i.size),
        nan_count=nan_count, range_max_m=float(scan.range_max_m), blind_beams=blind,
        _derived={FROM_CENTER: local})


@dataclass(frozen=True)
class FlatFields:
    """The OPFs of a batch and the arrays their own arrays are slices of."""

    fields: list            # ObstaclePointField per scan
    points_xy: np.ndarray   # (P, 2) every scan's points, scan after scan
    uncertainty_m: np.ndarray
    offsets: np.ndarray     # (M + 1,): scan k holds points offsets[k] .. offsets[k + 1] - 1


def obstacle_point_fields_flat(ranges_m: np.ndarray, geometry: LaserScan,
                               poses: Sequence[Pose2D], params: PlannerParams) -> FlatFields:
    """Build Omega (eq. 1-3) for many scans of one geometry at once (offline replay).

    ``ranges_m`` is (M, N): M scans of N beams that share ``geometry``'s angles and range
    limits (its own ranges are not used); ``poses`` are the M robot poses. Element for
    element this does the arithmetic of :func:`build_obstacle_point_field`, so each field is
    bit for bit the one that function gives for that scan alone; the arrays of the fields are
    views into arrays shared by the batch.
    """
    check_scan(geometry)
    ranges = np.asarray(ranges_m, dtype=float)
    if ranges.ndim != 2 or ranges.shape[0] != len(poses):
        raise ScanError(f'ranges must be (scans, beams) with one pose per scan, got shape '
                        f'{ranges.shape} for {len(poses)} poses')
    m, n = ranges.shape
    if n != len(geometry.ranges_m):
        raise ScanError(f'{n} beams per scan, but the geometry has {len(geometry.ranges_m)}')
    ret = _returns(ranges, geometry)
    ranges, beam, valid = ret.ranges, ret.beam, ret.valid
    angle_min, delta, full = ret.angle_min_rad, ret.delta_rad, ret.full_circle
    nan_counts = np.zeros(m, dtype=int) if ret.nan is None else \
        np.count_nonzero(ret.nan, axis=1)
    blind = blind_beams(ret.nan, full) if nan_counts.max() >= BLIND_RUN_BEAMS else None
    flat = np.flatnonzero(valid)                               # scan by scan, ccw
    counts = np.count_nonzero(valid, axis=1)
    offsets = np.concatenate(([0], np.cumsum(counts)))
    index = flat - np.repeat(np.arange(0, m * n, n), counts)   # the beam of each point
    r_i = ranges.reshape(-1)[flat] if ranges.flags.c_contiguous else \
        ranges[np.repeat(np.arange(m), counts), index]
    mount = Pose2D(params.laser_x_m, params.laser_y_m, params.laser_yaw_rad)
    sensors = [pose.compose(mount) for pose in poses]
    per_scan = np.array([(math.cos(s.yaw_rad), math.sin(s.yaw_rad), s.x_m - pose.x_m,
                          s.y_m - pose.y_m, pose.x_m, pose.y_m)
                         for s, pose in zip(sensors, poses)], dtype=float)
    per_scan = per_scan.reshape(m, 6)
    cos_a, sin_a = beam_directions(angle_min, delta, n)
    points, distance, (local_x, local_y) = _to_odom(
        r_i, cos_a[index], sin_a[index],                        # per point, contiguous
        *(np.repeat(per_scan[:, j], counts) for j in range(6)))
    center = per_scan[:, 4:6]
    u = uncertainty(r_i, distance, delta, params.effective_radius_m,
                    params.extra_range_uncertainty_m)
    beams = beam[index]
    angle_max = angle_min + delta * max(n - 1, 0)
    fields = []
    for k in range(m):
        a, b = int(offsets[k]), int(offsets[k + 1])
        fields.append(ObstaclePointField(
            points_xy=points[a:b], beam_index=beams[a:b], range_m=r_i[a:b],
            distance_m=distance[a:b], uncertainty_m=u[a:b], center_xy=center[k].copy(),
            sensor_pose=sensors[k], angle_min_rad=angle_min, angle_max_rad=angle_max,
            angular_resolution_rad=delta, full_circle=full, beam_count=n,
            invalid_count=n - (b - a), nan_count=int(nan_counts[k]),
            range_max_m=float(geometry.range_max_m),
            blind_beams=blind[k] if blind is not None and nan_counts[k] >= BLIND_RUN_BEAMS
            else None,
            _derived={FROM_CENTER: (local_x[a:b], local_y[a:b])}))
    return FlatFields(fields, points, u, offsets)
