"""Obstacle point field (OPF), eq. 1-3, with the distance uncertainty u_i of eq. 2.

Readings of the paper (see ../shared/paper-notes.md):
- every return is transformed into the odom frame first; distances to the robot are from its
  centre C, while the angular term r_i * delta uses the beam's own range;
- only finite returns with range_min <= r_i < range_max are obstacle points (REP 117: +inf no
  return; a reading at or above range_max is the scanner's "no echo"); a -inf reading ("too
  close") is an obstacle point at range_min, the nearest place it can be;
- REP 117 invalid readings, NaN and finite readings below range_min (the 0.0 or negative
  values many drivers send for a failed reading), say nothing about their beam: they are not
  points, and a run of them is a blind sector the robot does not drive into (``blind_beams``);
- a negative angle_increment is reversed on input so that indices run counter-clockwise.

What the planner refuses (``check_scan``, raising ScanError with a ``kind``): ranges not one
list, empty ranges, non-finite angles or range limits, angle_increment 0 (with more than one
beam), more than a full circle, range_min < 0 or range_max <= range_min, and a scan whose every
reading is invalid (nothing is known anywhere).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
import functools
import math
from typing import Callable, Sequence

import numpy as np

from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.types import LaserScan, Pose2D


FROM_CENTER = 'from_center'   # derived-array key of O_i - C as two contiguous arrays (eq. 1)


class ScanError(ValueError):
    """A scan the planner refuses (the robot stops for it); ``kind`` names the problem.

    Kinds raised by the core: SCAN_ERROR_KINDS; the ROS conversion adds its own (see
    nav_subgoal.ros.conversions.scan_from_msg).
    """

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


SCAN_ERROR_KINDS = ('shape', 'empty', 'not_finite', 'increment_zero', 'over_full_circle',
                    'range_limits', 'all_invalid')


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
    unknown_count: int = 0      # REP 117 invalid readings: NaN, or finite below range_min
    remembered_count: int = 0   # points from the scan memory, appended after the scan's own
    blind_beams: np.ndarray | None = None  # (beam_count,) ccw: in a run of invalid beams (or None)
    # (N,) each point's noise term k sigma (eq. 2 extended) in the contact test, smaller where
    # rule 9 averaged readings (u_i's own term can be smaller still: rule 15's fit);
    # None: params.range_noise_margin_m for every point.
    noise_margin_m: np.ndarray | None = None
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

        A bearing within ``margin_rad`` of a run of invalid beams (see :attr:`blind_beams`) is
        not in view either: those beams said nothing about what lies there.
        """
        rel = (direction_rad - self.sensor_pose.yaw_rad - self.angle_min_rad) % (2 * math.pi)
        if not self.sees_all_round and not \
                margin_rad <= rel <= (self.angle_max_rad - self.angle_min_rad) - margin_rad:
            return False
        return not self.blind_toward(direction_rad, margin_rad)

    def blind_toward(self, direction_rad: float, margin_rad: float = 0.0) -> bool:
        """Return True if a run of invalid beams lies within ``margin_rad`` of a bearing (odom)."""
        blind = self.blind_beams
        if blind is None:
            return False
        n, delta = blind.size, self.angular_resolution_rad
        rel = (direction_rad - self.sensor_pose.yaw_rad - self.angle_min_rad) % (2 * math.pi)
        # beams within the margin: at most all of them (a tiny increment must not make the
        # window, and its memory, huge)
        half = min(int(math.ceil(margin_rad / delta)), n) if delta > 0.0 else n
        middle = int(round(rel / delta)) if delta > 0.0 else 0
        if self.sees_all_round:
            if 2 * half + 1 >= n:
                return bool(blind.any())
            lo, hi = (middle - half) % n, (middle + half) % n
            return bool(blind[lo:hi + 1].any() if lo <= hi else
                        blind[lo:].any() or blind[:hi + 1].any())
        lo, hi = max(middle - half, 0), min(middle + half + 1, n)
        return bool(lo < hi and blind[lo:hi].any())


def uncertainty(range_m: np.ndarray, distance_m: np.ndarray, delta_rad: float,
                params: PlannerParams, noise_m: np.ndarray | None = None) -> np.ndarray:
    """Eq. 2 extended: u_i = min(r_i * delta + k sigma, |C O_i| - r), at least c - r.

    r_i * delta is the paper's term (where a return may lie between two beams); k sigma
    (``params.range_noise_margin_m``, 0 by default) is how far range noise may move it along
    its beam. The second term keeps the expanded circle (O_i, r + u_i) off the centre C. Without
    noise the floor c - r is 0 (c = r: a point closer than r to C gives 0, contact, never a
    negative radius); with noise, c is ``params.contact_radius_m`` and a point between c and r
    gets u_i = |C O_i| - r < 0, its circle through C, so that noise inside the safety
    clearance does not stop the robot from moving away. ``noise_m``: each point's own noise
    term (rule 9's averaged readings) in place of k sigma, with its own c.
    """
    r = params.effective_radius_m
    noise = params.range_noise_margin_m if noise_m is None else noise_m
    return uncertainty_from_term(range_m * delta_rad + noise, distance_m, r,
                                 contact_radii_m(noise, params) - r)


def contact_radii_m(noise_m: np.ndarray | float, params: PlannerParams) -> np.ndarray:
    """Return ``params.contact_radius_m`` for each point's own noise term: r - noise, >= body."""
    return np.maximum(params.effective_radius_m - noise_m, params.body_radius_m)


def uncertainty_from_term(first_term_m: np.ndarray, distance_m: np.ndarray, radius_m: float,
                          floor_m: float = 0.0) -> np.ndarray:
    """Eq. 2 from its first term: u_i = min(first term, |C O_i| - r), at least floor_m (<= 0).

    :func:`uncertainty` gives the first term r_i * delta + k sigma and the floor c - r; a memory
    of returns keeps each return's first term and applies this from wherever C is now.
    """
    return np.maximum(np.minimum(first_term_m, distance_m - radius_m), floor_m)


def contact_points(opf: ObstaclePointField, params: PlannerParams) -> np.ndarray | None:
    """Return the mask of the returns in contact (closer to C than the contact radius), or None.

    Contact is |C O_i| < ``params.contact_radius_m``: r as the paper reads it, r - k sigma
    with range noise (never less than the body radius), for a return that a neighbouring beam
    corroborates. The navigator then stops planning and moves away from these returns
    (recovery).
    """
    if opf.size == 0:
        return None
    c = contact_radii_m(params.range_noise_margin_m if opf.noise_margin_m is None
                        else opf.noise_margin_m, params)
    if np.all(opf.distance_m >= c):
        return None
    close = opf.distance_m < c
    # A return this near is corroborated by a neighbouring beam's (eq. 4 joins them): at
    # range r the beams are r delta apart (2 mm at r = 0.13 m, 400 beams), so anything real
    # is hit by two; a lone one is a spurious return (dust, a reflection), not a contact.
    # Remembered points (no beam of this scan) count as seen.
    own = opf.beam_index >= 0
    p, u, beam = opf.points_xy, opf.uncertainty_m, opf.beam_index
    step = np.hypot(*(p[1:] - p[:-1]).T)
    joined = (np.abs(np.diff(beam)) == 1) & (step < params.rho_m + u[1:] + u[:-1])
    if opf.full_circle and opf.size > 1:
        wrap = abs(int(beam[-1]) - int(beam[0])) == opf.beam_count - 1 and \
            float(np.hypot(*(p[0] - p[-1]))) < params.rho_m + u[0] + u[-1]
    else:
        wrap = False
    neighbour = np.zeros(opf.size, dtype=bool)
    neighbour[1:] |= joined
    neighbour[:-1] |= joined
    neighbour[[0, -1]] |= wrap
    close &= neighbour | ~own
    return close if close.any() else None


def contact_beyond_noise(opf: ObstaclePointField, close: np.ndarray,
                         params: PlannerParams) -> bool:
    """Return True if a return in contact lies inside the contact radius by more than its noise.

    Rule 22: a return within its own noise term k sigma_i inside the contact radius may be a
    surface outside it read short (a 3 sigma tail comes with every few hundred readings); one
    deeper than that is a contact whatever the noise. Without a noise term every contact is.
    """
    noise = params.range_noise_margin_m if opf.noise_margin_m is None else \
        opf.noise_margin_m[close]
    return bool(np.any(opf.distance_m[close] < contact_radii_m(noise, params) - noise))


BLIND_RUN_BEAMS = 3   # invalid beams in a row that make a blind sector (single dropouts do not)


def blind_beams(invalid: np.ndarray, full_circle: bool) -> np.ndarray:
    """Mark the invalid beams that lie in a run of at least BLIND_RUN_BEAMS (last axis, ccw).

    ``invalid`` marks the REP 117 invalid readings (NaN, or finite below range_min). An isolated
    one is a dropout between two returns that eq. 2's angular term already spans; a longer
    run is a sector that the scan did not see, into which the robot must not drive. A full
    circle's runs continue across the wrap.
    """
    k = BLIND_RUN_BEAMS
    n = invalid.shape[-1]
    if full_circle:
        ext = np.concatenate((invalid[..., n - (k - 1):], invalid, invalid[..., :k - 1]),
                             axis=-1) if n >= k else invalid
    else:
        pad = np.zeros(invalid.shape[:-1] + (k - 1,), dtype=bool)
        ext = np.concatenate((pad, invalid, pad), axis=-1)
    if ext.shape[-1] < k:
        return np.zeros_like(invalid)
    # a run of k starts at each j with ext[j .. j+k-1] all invalid; mark every beam it covers
    starts = ext[..., :ext.shape[-1] - k + 1].copy()
    for i in range(1, k):
        starts &= ext[..., i:ext.shape[-1] - k + 1 + i]
    covered = starts.copy()
    for i in range(1, k):
        covered[..., i:] |= starts[..., :starts.shape[-1] - i]
    return covered[..., k - 1:k - 1 + n] if ext is not invalid else covered[..., :n]


def check_geometry(scan: LaserScan) -> None:
    """Raise ScanError if the scan's angles and range limits cannot describe a scan."""
    ranges = np.asarray(scan.ranges_m)
    if ranges.ndim != 1:
        raise ScanError('shape', f'ranges must be one-dimensional, got shape {ranges.shape}')
    if ranges.size == 0:
        raise ScanError('empty', 'ranges is empty')
    for name in ('angle_min_rad', 'angle_increment_rad', 'range_min_m', 'range_max_m'):
        if not math.isfinite(getattr(scan, name)):
            raise ScanError('not_finite', f'{name} must be finite, got {getattr(scan, name)!r}')
    if scan.angle_increment_rad == 0.0 and ranges.size > 1:
        raise ScanError('increment_zero', 'angle_increment is 0')
    if abs(scan.angle_increment_rad) * max(ranges.size - 1, 0) > 2 * math.pi + 1e-6:
        raise ScanError('over_full_circle', 'the scan covers more than a full circle')
    if scan.range_min_m < 0.0 or scan.range_max_m <= scan.range_min_m:
        raise ScanError('range_limits', f'bad range limits [{scan.range_min_m}, '
                                        f'{scan.range_max_m}] (need 0 <= range_min < range_max)')


def invalid_readings(ranges_m: np.ndarray, range_min_m: float) -> np.ndarray:
    """Return the REP 117 invalid readings: NaN, or finite below range_min (0.0, negative)."""
    with np.errstate(invalid='ignore'):
        return np.isnan(ranges_m) | (np.isfinite(ranges_m) & (ranges_m < range_min_m))


def check_scan(scan: LaserScan) -> None:
    """Raise ScanError for a scan the planner refuses (see the module docstring)."""
    check_geometry(scan)
    check_readings(scan)


def check_readings(scan: LaserScan) -> None:
    """Raise ScanError when every reading is invalid (NaN, 0, negative, below range_min).

    Such a scan says nothing anywhere: it is refused (the robot stops) rather than planned on
    as one blind circle.
    """
    ranges = np.asarray(scan.ranges_m, dtype=float)
    if invalid_readings(ranges, scan.range_min_m).all():
        nan = int(np.count_nonzero(np.isnan(ranges)))
        parts = ([f'{nan} NaN'] if nan else []) + \
            ([f'{ranges.size - nan} below range_min {scan.range_min_m:g} (0.0 or negative: '
              'failed readings)'] if nan < ranges.size else [])
        raise ScanError('all_invalid', f'every one of the {ranges.size} readings is invalid '
                                       f'({", ".join(parts)}): nothing is known')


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
class ScanReturns:
    """A scan's (or a batch's) readings in ccw order, filtered by REP 117 (last axis)."""

    ranges: np.ndarray          # -inf replaced by range_min
    beam: np.ndarray            # the message's index of each ccw beam
    angle_min_rad: float
    delta_rad: float            # |angle_increment|
    full_circle: bool
    valid: np.ndarray           # finite and within [range_min, range_max): obstacle points
    unknown: np.ndarray | None  # invalid readings: NaN, finite below range_min (None: none)


def scan_returns(ranges: np.ndarray, geometry: LaserScan) -> ScanReturns:
    """Eq. 1's input: ccw order (a negative increment reversed) and the valid returns.

    REP 117: +inf is no return, -inf "too close", i.e. a point at range_min; a reading at or
    above range_max is the scanner's "no echo"; NaN and finite readings below range_min (0.0,
    negative) are invalid. One scan or a batch (last axis). The speckle filter needs the
    scans before (rule 23: ``lone_returns``, applied by rule 9's RangeAverager).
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
    below = ranges < geometry.range_min_m      # with -inf; finite ones are invalid readings
    unknown = None
    if not finite.all():
        unknown = np.isnan(ranges)
        below &= finite
        too_close = np.isneginf(ranges)
        if too_close.any():
            ranges = np.where(too_close, geometry.range_min_m, ranges)
            finite |= too_close
    if below.any():
        unknown = below if unknown is None else unknown | below
    valid = finite & (ranges >= geometry.range_min_m) & (ranges < geometry.range_max_m)
    return ScanReturns(ranges, beam, angle_min, inc, full, valid, unknown)


# Rule 23: two returns of adjacent beams lie on one surface when they are no farther apart
# than the beams are, at up to this incidence, plus both noise terms.
LONE_MAX_INCIDENCE_RAD = math.radians(80.0)
LONE_RUN_BEAMS = 2   # a run of at most this many joined returns is lone (a speckle candidate)


def lone_returns(opf: ObstaclePointField, noise_m: np.ndarray) -> np.ndarray:
    """Mark the scan's own returns that lie in a run of at most LONE_RUN_BEAMS (rule 23).

    Returns i and i + 1 of adjacent beams join when |O_i O_i+1| <= (r_i + r_i+1) / 2 delta /
    cos(LONE_MAX_INCIDENCE_RAD) + n_i + n_i+1: the spacing of beams on one surface, up to that
    incidence, and each return's noise term n (k sigma, eq. 2 extended). A surface gives long
    runs. Dust, a reflection or a mixed pixel gives one return, or two when two adjacent beams
    read short (at 5 % spurious returns, about one pair in every scan of 720 beams); so does an
    object narrower than a few beam spacings at its range. ``noise_m`` has one term per own
    return (the first ``opf.size - opf.remembered_count`` points).
    """
    n = opf.size - opf.remembered_count
    if n == 0:
        return np.zeros(0, dtype=bool)
    p, r, beam = opf.points_xy[:n], opf.range_m[:n], opf.beam_index[:n].astype(int)
    spacing = opf.angular_resolution_rad / math.cos(LONE_MAX_INCIDENCE_RAD)
    # pair k joins return k and return k + 1 (mod n: the last pair is the last and the first)
    after = np.roll(np.arange(n), -1)
    step = np.hypot(*(p[after] - p).T)
    limit = 0.5 * (r[after] + r) * spacing + noise_m[after] + noise_m
    gap = np.abs(beam[after] - beam)
    joins = (step <= limit) & ((gap == 1) | (opf.full_circle & (gap == opf.beam_count - 1)))
    run = np.concatenate([[0], np.cumsum(~joins[:-1])])     # run label of each return, ccw
    if n > 2 and joins[-1]:
        run = np.where(run == run[-1], 0, run)          # the last beam's run goes on at the first
    return np.bincount(run)[run] <= LONE_RUN_BEAMS


def without_returns(opf: ObstaclePointField, drop: np.ndarray) -> ObstaclePointField:
    """Return the field without the own returns marked in ``drop`` (they become no points)."""
    keep = np.concatenate([~drop, np.ones(opf.remembered_count, dtype=bool)])
    return replace(opf, points_xy=opf.points_xy[keep], beam_index=opf.beam_index[keep],
                   range_m=opf.range_m[keep], distance_m=opf.distance_m[keep],
                   uncertainty_m=opf.uncertainty_m[keep],
                   noise_margin_m=None if opf.noise_margin_m is None else
                   opf.noise_margin_m[keep],
                   invalid_count=opf.invalid_count + int(drop.sum()), _derived={})


def build_obstacle_point_field(scan: LaserScan, pose: Pose2D,
                               params: PlannerParams) -> ObstaclePointField:
    """Build Omega (eq. 1-3) from a scan taken with the robot at ``pose`` (base_link in odom)."""
    check_scan(scan)
    ret = scan_returns(np.asarray(scan.ranges_m, dtype=float), scan)
    n, angle_min, delta, full = ret.beam.size, ret.angle_min_rad, ret.delta_rad, ret.full_circle
    unknown_count = 0 if ret.unknown is None else int(ret.unknown.sum())
    blind = blind_beams(ret.unknown, full) if unknown_count >= BLIND_RUN_BEAMS else None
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
    u = uncertainty(r_i, distance, delta, params)
    return ObstaclePointField(
        points_xy=points, beam_index=beam[index], range_m=r_i, distance_m=distance,
        uncertainty_m=u, center_xy=center, sensor_pose=sensor, angle_min_rad=angle_min,
        angle_max_rad=angle_min + delta * max(n - 1, 0), angular_resolution_rad=delta,
        full_circle=full, beam_count=n, invalid_count=int(n - r_i.size),
        unknown_count=unknown_count, range_max_m=float(scan.range_max_m), blind_beams=blind,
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
    check_geometry(geometry)
    ranges = np.asarray(ranges_m, dtype=float)
    if ranges.ndim != 2 or ranges.shape[0] != len(poses):
        raise ScanError('shape', f'ranges must be (scans, beams) with one pose per scan, got '
                                 f'shape {ranges.shape} for {len(poses)} poses')
    m, n = ranges.shape
    if n != len(geometry.ranges_m):
        raise ScanError('shape', f'{n} beams per scan, but the geometry has '
                                 f'{len(geometry.ranges_m)}')
    ret = scan_returns(ranges, geometry)
    ranges, beam, valid = ret.ranges, ret.beam, ret.valid
    angle_min, delta, full = ret.angle_min_rad, ret.delta_rad, ret.full_circle
    unknown_counts = np.zeros(m, dtype=int) if ret.unknown is None else \
        np.count_nonzero(ret.unknown, axis=1)
    blind = blind_beams(ret.unknown, full) if unknown_counts.max() >= BLIND_RUN_BEAMS else None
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
    u = uncertainty(r_i, distance, delta, params)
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
            invalid_count=n - (b - a), unknown_count=int(unknown_counts[k]),
            range_max_m=float(geometry.range_max_m),
            blind_beams=blind[k] if blind is not None and unknown_counts[k] >= BLIND_RUN_BEAMS
            else None,
            _derived={FROM_CENTER: (local_x[a:b], local_y[a:b])}))
    return FlatFields(fields, points, u, offsets)
