"""Thousands of random, often broken, LaserScans at the conversion and at the core (issue 11).

Properties, checked against a literal reading of REP 117 written here (not the core's masks):

- nothing raises except the documented refusal: ScanError with one of the documented kinds;
- a scan the conversion accepts is never refused by the core;
- every command is finite and within the speed limits;
- a forward (or backward) command never moves the body toward a valid return that is closer
  than the robot can stop (the period's travel plus the braking distance at the acceleration
  limit), and never heads into a run of invalid readings (NaN, 0, negative, below range_min)
  or out of the scanned sector.

Hypothesis draws the scan's geometry and a seed; numpy draws the readings from the seed, so
that thousands of beams per scan cost little. Derandomised: CI runs the same examples.
"""
import array
import dataclasses
import math

from hypothesis import event, HealthCheck, given, settings, strategies as st
import numpy as np
from sensor_msgs.msg import LaserScan as LaserScanMsg

from nav_subgoal.planner.navigator import Navigator
from nav_subgoal.planner.obstacle_points import SCAN_ERROR_KINDS, ScanError
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.types import LaserScan, Pose2D
from nav_subgoal.ros import conversions as conv

CONVERSION_KINDS = set(SCAN_ERROR_KINDS) | {'ranges', 'count_mismatch'}
SETTINGS = settings(max_examples=1000, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
HEADING_MARGIN_RAD = 0.1   # the navigator's VIEW_MARGIN_RAD 0.2 less its heading tolerance
FLOAT32_MAX = 3.4e38
TOL_M = 1e-6

# Reading kinds and how a scan mixes them.
VALID, NAN, POS_INF, NEG_INF, ZERO, NEGATIVE, ABOVE_MAX, AT_MIN, AT_MAX, BELOW_MIN = range(10)


def readings(rng, n, range_min, range_max, weights, angles):
    """Return n readings: a scene of circles (or pure noise) with every kind mixed in."""
    lo = range_min if math.isfinite(range_min) else 0.0
    hi = range_max if math.isfinite(range_max) and range_max > lo else lo + 10.0
    kinds = rng.choice(10, n, p=weights / weights.sum())
    if rng.random() < 0.5:                     # runs of one kind, as real scanners give
        run = max(1, int(rng.integers(1, 40)))
        kinds = np.repeat(kinds[::run], run)[:n]
    if rng.random() < 0.6:                     # a scene: circles ray-cast from the sensor
        k = int(rng.integers(0, 12))
        near = rng.random(k) < 0.5             # half of them close around the robot
        centre = np.where(near, rng.uniform(0.12, 0.5, k), rng.uniform(0.2, 6.0, k)) * \
            np.exp(1j * rng.uniform(-np.pi, np.pi, k))
        radius = np.where(near, rng.uniform(0.01, 0.12, k), rng.uniform(0.03, 0.8, k))
        with np.errstate(invalid='ignore'):
            u = np.exp(1j * np.nan_to_num(angles))[:, None]
            along = (np.conj(u) * centre[None, :]).real
            miss2 = np.abs(centre[None, :]) ** 2 - along ** 2
            t = along - np.sqrt(radius[None, :] ** 2 - miss2)
            t = np.where((miss2 <= radius[None, :] ** 2) & (t > 0), t, np.inf).min(axis=1,
                                                                                    initial=np.inf)
        valid = np.where(t < hi, np.maximum(t, lo), np.inf)
        keep = rng.random(n) < rng.choice([0.6, 0.95, 1.0])    # most beams as the scene says
        kinds[keep] = VALID
    else:
        near = rng.random() < 0.3              # obstacles close around the robot
        valid = rng.uniform(lo, min(hi, lo + 0.6) if near else hi, n)
    values = np.choose(kinds, [
        valid, np.full(n, np.nan), np.full(n, np.inf), np.full(n, -np.inf), np.zeros(n),
        -rng.uniform(0.0, 5.0, n), hi + rng.uniform(0.0, 50.0, n), np.full(n, lo),
        np.full(n, hi), lo * rng.uniform(0.0, 1.0, n)])
    return values


FAULTS = ('none',) * 30 + ('reversed',) * 6 + (
    'angle_nan', 'angle_inf', 'increment_zero', 'increment_nan', 'increment_inf',
    'increment_tiny', 'increment_huge', 'range_min_negative', 'range_min_nan',
    'range_max_equal', 'range_max_below', 'range_max_inf', 'range_max_nan')


@st.composite
def geometries(draw):
    """Draw (angle_min, increment, range_min, range_max, n, seed, weights); some broken."""
    n = draw(st.one_of(st.integers(1, 5), st.integers(6, 800), st.integers(6, 800),
                       st.integers(801, 4000)))
    fov = draw(st.sampled_from([2 * math.pi, math.pi, 1.5 * math.pi]) | st.floats(0.01, 6.3))
    full = fov >= 2 * math.pi
    inc = fov / n if full else fov / max(n - 1, 1)
    angle_min = draw(st.floats(-4.0, 4.0))
    range_min = draw(st.sampled_from([0.0, 0.02, 0.05, 0.1]) | st.floats(0.0, 0.5))
    range_max = range_min + draw(st.sampled_from([4.0, 10.0, 30.0]) | st.floats(0.05, 30.0))
    fault = draw(st.sampled_from(FAULTS))
    inc = {'reversed': -inc, 'increment_zero': 0.0, 'increment_nan': math.nan,
           'increment_inf': math.inf, 'increment_tiny': 1e-9,
           'increment_huge': 7.0}.get(fault, inc)
    angle_min = {'angle_nan': math.nan, 'angle_inf': -math.inf}.get(fault, angle_min)
    range_min = {'range_min_negative': -0.1, 'range_min_nan': math.nan}.get(fault, range_min)
    range_max = {'range_max_equal': range_min, 'range_max_below': range_min - 1.0,
                 'range_max_inf': math.inf, 'range_max_nan': math.nan}.get(fault, range_max)
    seed = draw(st.integers(0, 2**32 - 1))
    weights = np.array(draw(st.lists(st.floats(0.0, 1.0), min_size=10, max_size=10)))
    weights[VALID] += draw(st.sampled_from([0.5, 3.0, 10.0]))
    return angle_min, inc, range_min, range_max, n, seed, weights


@st.composite
def situations(draw):
    """Draw a navigator's parameters, the robot's pose (often facing the goal) and a goal."""
    params = PlannerParams(
        strategy=draw(st.sampled_from(['left', 'right', 'closer'])),
        range_noise_sigma_m=draw(st.sampled_from([0.0, 0.0, 0.01, 0.02])),
        laser_x_m=draw(st.sampled_from([0.0, 0.0, 0.06, -0.05])),
        laser_yaw_rad=draw(st.sampled_from([0.0, 0.0, math.pi, 0.4])),
        scan_memory_s=draw(st.sampled_from([0.0, 10.0])))
    x, y = draw(st.floats(-5, 5)), draw(st.floats(-5, 5))
    goal = (x + draw(st.floats(-6, 6)), y + draw(st.floats(-6, 6)))
    facing = math.atan2(goal[1] - y, goal[0] - x)
    yaw = draw(st.sampled_from([facing, facing, facing + 0.02]) | st.floats(-4, 4))
    dt = draw(st.sampled_from([0.025, 0.1, 0.5]))
    steps = draw(st.integers(1, 12))
    return params, Pose2D(x, y, yaw), goal, dt, steps


def _core_scan(geometry) -> LaserScan:
    angle_min, inc, range_min, range_max, n, seed, weights = geometry
    rng = np.random.default_rng(seed)
    with np.errstate(invalid='ignore', over='ignore'):
        angles = angle_min + inc * np.arange(n)
    return LaserScan(angle_min, inc, range_min, range_max,
                     readings(rng, n, range_min, range_max, weights, angles))


def _message(geometry) -> LaserScanMsg:
    """Return a sensor_msgs/LaserScan (float32 as on the wire; angle_max not always right)."""
    angle_min, inc, range_min, range_max, n, seed, weights = geometry
    rng = np.random.default_rng(seed)

    def f32(x):
        return x if not math.isfinite(x) else float(np.clip(x, -FLOAT32_MAX, FLOAT32_MAX))
    msg = LaserScanMsg()
    msg.header.frame_id = 'laser'
    msg.angle_min, msg.angle_increment = f32(angle_min), f32(inc)
    with np.errstate(all='ignore'):
        angle_max = angle_min + inc * (n - 1)
    if rng.random() < 0.2:
        angle_max += rng.choice([1.0, -0.5, np.nan, 3 * (inc if math.isfinite(inc) else 1.0)])
    msg.angle_max = f32(float(angle_max))
    msg.range_min, msg.range_max = f32(range_min), f32(range_max)
    with np.errstate(invalid='ignore', over='ignore'):
        angles = angle_min + inc * np.arange(n)
    values = readings(rng, n, range_min, range_max, weights, angles).astype(np.float32)
    msg.ranges = array.array('f', values.tobytes())
    extra = int(rng.choice([0, 0, n, n + 3, 1]))
    msg.intensities = array.array('f', np.ones(extra, dtype=np.float32).tobytes())
    return msg


# --------------------------------------------------------------------- the literal reading

def _sweep_violation(scan: LaserScan, pose: Pose2D, params: PlannerParams, v: float,
                     w: float, dt: float) -> str | None:
    """Return why the command moves the body toward a return it cannot stop before, or None."""
    ranges = np.asarray(scan.ranges_m, dtype=float)
    n = ranges.size
    beam = np.arange(n)
    angles = scan.angle_min_rad + scan.angle_increment_rad * beam
    point_ranges = np.where(np.isneginf(ranges), scan.range_min_m, ranges)
    with np.errstate(invalid='ignore'):
        valid = np.isfinite(point_ranges) & (point_ranges >= scan.range_min_m) & \
            (point_ranges < scan.range_max_m)
    sensor = pose.compose(Pose2D(params.laser_x_m, params.laser_y_m, params.laser_yaw_rad))
    a = sensor.yaw_rad + angles[valid]
    pts = np.column_stack((sensor.x_m + point_ranges[valid] * np.cos(a),
                           sensor.y_m + point_ranges[valid] * np.sin(a)))
    # The body's centre over the period (the exact arc), then braking straight ahead.
    ts = np.linspace(0.0, dt, 21)
    th = pose.yaw_rad + w * ts
    if abs(w) < 1e-9:
        xs = pose.x_m + v * ts * math.cos(pose.yaw_rad)
        ys = pose.y_m + v * ts * math.sin(pose.yaw_rad)
    else:
        xs = pose.x_m + v / w * (np.sin(th) - math.sin(pose.yaw_rad))
        ys = pose.y_m - v / w * (np.cos(th) - math.cos(pose.yaw_rad))
    brake = v * abs(v) / (2.0 * params.max_linear_accel_mps2)
    bs = np.linspace(0.0, brake, 21)[1:]
    path = np.concatenate((np.column_stack((xs, ys)),
                           np.column_stack((xs[-1] + bs * math.cos(th[-1]),
                                            ys[-1] + bs * math.sin(th[-1])))))
    if len(pts) == 0:
        return None
    d = np.hypot(pts[:, None, 0] - path[None, :, 0], pts[:, None, 1] - path[None, :, 1])
    start = d[:, 0]
    outside = start >= params.body_radius_m
    # A return the body is clear of must stay clear; one already inside it must not get nearer.
    bad = (outside & (d.min(axis=1) < params.body_radius_m - TOL_M)) | \
        (~outside & (d.min(axis=1) < start - TOL_M))
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        return (f'v={v:.3f} w={w:.3f} brings the body to {d[k].min():.4f} m of the return at '
                f'{pts[k]} (from {start[k]:.4f} m)')
    return None


def _heading_violation(scan: LaserScan, pose: Pose2D, params: PlannerParams,
                       v: float) -> str | None:
    """Return why a moving robot heads into an invalid run or out of the scan, or None."""
    ranges = np.asarray(scan.ranges_m, dtype=float)
    n = ranges.size
    inc = scan.angle_increment_rad
    with np.errstate(invalid='ignore'):
        invalid = np.isnan(ranges) | (np.isfinite(ranges) & (ranges < scan.range_min_m))
    full = n > 2 and abs(inc) * n >= 2 * math.pi - 0.5 * abs(inc)
    # every beam in a run of 3 or more invalid beams (in index order; round a full circle)
    padded = np.concatenate((invalid[-2:], invalid, invalid[:2])) if full and n >= 3 else \
        np.concatenate(([False, False], invalid, [False, False]))
    starts = padded[:-2] & padded[1:-1] & padded[2:]          # a run of 3 begins here
    covered = starts.copy()
    covered[1:] |= starts[:-1]
    covered[2:] |= starts[:-2]
    blind = covered[2:2 + n]
    sensor_yaw = pose.yaw_rad + params.laser_yaw_rad
    motion = pose.yaw_rad + (0.0 if v > 0 else math.pi)
    angles = scan.angle_min_rad + inc * np.arange(n)
    off = np.abs((angles - (motion - sensor_yaw) + math.pi) % (2 * math.pi) - math.pi)
    if (blind & (off < HEADING_MARGIN_RAD)).any():
        return f'v={v:.3f} heads {np.degrees(off[blind].min()):.1f} deg from an invalid run'
    if not full and off.min() > abs(inc) + 1e-9:
        lo, hi = sorted((angles[0], angles[-1]))
        rel = (motion - sensor_yaw - lo) % (2 * math.pi)
        if rel > hi - lo:
            return f'v={v:.3f} heads out of the scanned sector'
    return None


def _check_output(scan, pose, params, out, dt):
    v, w = out.command.linear_mps, out.command.angular_radps
    assert math.isfinite(v) and math.isfinite(w)
    assert abs(v) <= params.max_linear_speed_mps + 1e-9
    assert abs(w) <= params.max_angular_speed_radps + 1e-9
    event('drives' if v != 0.0 else 'turns in place' if w != 0.0 else 'stands still')
    if v != 0.0:
        problem = _sweep_violation(scan, pose, params, v, w, dt) or \
            _heading_violation(scan, pose, params, v)
        assert problem is None, f'{problem}; mode {out.mode.value}: {out.reason}'


def _drive(scan, params, pose, goal, dt, steps):
    """Step the navigator; while it turns in place, turn the robot in the same world.

    Turning by dyaw leaves every return where it is when the scan's angles turn by -dyaw,
    so the same readings describe the same world from the turned robot. The first command
    that moves the robot ends the example (the readings would change).
    """
    nav = Navigator(params)
    nav.set_goal(*goal)
    for _ in range(steps):
        out = nav.step(scan, pose, dt)
        _check_output(scan, pose, params, out, dt)
        if out.command.linear_mps != 0.0 or out.mode.is_final:
            return
        turn = out.command.angular_radps * dt
        pose = Pose2D(pose.x_m, pose.y_m, pose.yaw_rad + turn)
        scan = dataclasses.replace(scan, angle_min_rad=scan.angle_min_rad - turn)


@SETTINGS
@given(geometries(), situations())
def test_random_scans_at_the_core_raise_only_the_refusal_and_command_only_safe_motion(
        geometry, situation):
    scan = _core_scan(geometry)
    params, pose, goal, dt, steps = situation
    try:
        _drive(scan, params, pose, goal, dt, steps)
    except ScanError as error:
        assert error.kind in SCAN_ERROR_KINDS, error.kind
        event(f'refused: {error.kind}')


@SETTINGS
@given(geometries(), situations())
def test_random_messages_at_the_conversion_then_the_core(geometry, situation):
    msg = _message(geometry)
    params, pose, goal, dt, steps = situation
    notes = []
    try:
        scan = conv.scan_from_msg(msg, notes)
    except ScanError as error:
        assert error.kind in CONVERSION_KINDS, error.kind
        assert str(error).startswith('scan: ')
        event(f'refused: {error.kind}')
        return
    kinds = [k for k, _t in notes]
    assert len(kinds) == len(set(kinds))                # one note per kind
    _drive(scan, params, pose, goal, dt, steps)         # accepted: the core must not refuse it
