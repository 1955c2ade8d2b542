"""Velocity commands for a differential-drive robot that keep it on the checked segment.

The robot turns toward the subgoal, in place or, where there is room for the arc, while it
drives, then drives along [CS]. Room for the arc is either the lane's slack (the swept disc
stays inside the lane that the planner checked) or, faster, the predicted path itself checked
against the obstacle points (rule 7, ``path_is_safe``). Acceleration limits bound every
increase of |v| and |omega|; a decrease is immediate, so the robot never waits to brake.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.types import Pose2D, VelocityCommand, wrap_angle

TURN_GAIN = 2.5      # 1/s, yaw rate per radian of heading error
LOOKAHEAD_M = 0.25   # look-ahead along the segment while driving
MAX_SLACK_TURN_RAD = math.pi / 3   # above this heading error the lane's slack allows no drive
SLACK_SHARE = 0.5    # part of the lane's slack a turn while driving may use
ORBIT_SHARE = 0.5    # part of the turning radius whose circle would pass through the target
TURN_SPEED_SHARES = (1.0, 0.5, 0.25)  # of the top speed, tried fastest first on a checked path
PREDICTION_HORIZON_S = 3.0   # s, how far ahead a turn while driving is predicted and checked
PREDICTION_STEP_S = 0.05     # s, the step of that prediction after its first control period
STOP = VelocityCommand(0.0, 0.0)

# path_is_safe(path_xy, margin_m): True if the disc swept along the polyline path_xy (K, 2)
# keeps r + u_i + margin_m from every obstacle point.
PathCheck = Callable[[np.ndarray, float], bool]


def _ramp(target: float, previous: float, max_step: float) -> float:
    """Limit the growth of |target| relative to previous by max_step; shrinking is free."""
    if abs(target) <= abs(previous) and target * previous >= 0.0:
        return target
    start = previous if target * previous > 0.0 else 0.0
    return math.copysign(min(abs(target), abs(start) + max_step), target)


def limit(command: VelocityCommand, previous: VelocityCommand, params: PlannerParams,
          dt_s: float) -> VelocityCommand:
    """Apply the speed and acceleration limits to a command."""
    v_max, w_max = params.max_linear_speed_mps, params.max_angular_speed_radps
    v = min(max(float(command.linear_mps), -v_max), v_max)
    w = min(max(float(command.angular_radps), -w_max), w_max)
    dt = max(dt_s, 0.0)
    v = _ramp(v, previous.linear_mps, params.max_linear_accel_mps2 * dt)
    w = _ramp(w, previous.angular_radps, params.max_angular_accel_radps2 * dt)
    return VelocityCommand(v, w)


def track_segment(pose: Pose2D, start_xy: np.ndarray, target_xy: np.ndarray,
                  params: PlannerParams, previous: VelocityCommand, dt_s: float,
                  may_drive: bool = True, lateral_slack_m: float = 0.0,
                  brake_at_target: bool = True,
                  path_is_safe: PathCheck | None = None) -> VelocityCommand:
    """Drive along [start, target]: turn toward it, then follow it and stop there.

    While driving, the robot steers toward a look-ahead point on the segment itself, so that a
    small heading error does not carry it out of the checked lane. With a heading error above
    ``heading_tolerance_rad`` it turns in place, unless it may drive while it turns:
    - ``lateral_slack_m`` (how far the disc may leave the segment before its lane stops being
      safe), up to ``MAX_SLACK_TURN_RAD`` of heading error: the speed is bounded so that the
      arc's sideways excursion, at most v (|e| / TURN_GAIN + e^2 / (2 omega_max)), stays
      within half the slack;
    - ``path_is_safe`` (rule 7), up to ``params.max_driving_turn_rad``: a faster speed, top speed
      first, whose path predicted by this same law (``predict_path``, the first control
      period exactly) is safe for the points; above ``MAX_SLACK_TURN_RAD`` a speed whose
      turning circle would hold the target is skipped (``_orbits``).
    ``may_drive`` False keeps the robot turning in place (the direction is not yet seen).
    ``brake_at_target`` False: the lane beyond the target is safe for the stopping distance,
    so the robot need not slow down before it (it still never passes it within a period).
    """
    facing = wrap_angle(math.atan2(float(target_xy[1]) - pose.y_m,
                                   float(target_xy[0]) - pose.x_m) - pose.yaw_rad)
    e = abs(facing)
    slack_turn = min(MAX_SLACK_TURN_RAD, params.max_driving_turn_rad)
    turn_speed, max_turn = 0.0, slack_turn
    if may_drive and params.heading_tolerance_rad < e <= slack_turn:
        excursion_per_mps = e / TURN_GAIN + e * e / (2.0 * params.max_angular_speed_radps)
        turn_speed = max(0.0, SLACK_SHARE * lateral_slack_m / excursion_per_mps)
    if may_drive and path_is_safe is not None and \
            params.heading_tolerance_rad < e <= params.max_driving_turn_rad:
        distance = math.hypot(float(target_xy[0]) - pose.x_m, float(target_xy[1]) - pose.y_m)
        for share in TURN_SPEED_SHARES:
            speed = share * params.max_linear_speed_mps
            if speed <= turn_speed:
                break
            if e > MAX_SLACK_TURN_RAD and _orbits(speed, distance, facing, params):
                continue
            path_xy, sagitta_m = predict_path(pose, start_xy, target_xy, params, previous,
                                              dt_s, speed, brake_at_target)
            if path_is_safe(path_xy, sagitta_m):
                turn_speed, max_turn = speed, params.max_driving_turn_rad
                break
    return _steer(pose, start_xy, target_xy, params, previous, dt_s, turn_speed, may_drive,
                  brake_at_target, max_turn)


def _orbits(speed_mps: float, distance_m: float, facing_rad: float,
            params: PlannerParams) -> bool:
    """Return True if driving at speed_mps while turning would circle the target.

    A unicycle orbits a target inside the circle it turns on: above the slack's angle the
    robot drives only if that circle, radius v / omega_max, is within ORBIT_SHARE of the one
    through the target (d away, e off the heading), d / (2 sin e); else it turns in place.
    """
    return speed_mps > ORBIT_SHARE * params.max_angular_speed_radps * distance_m / \
        (2.0 * math.sin(abs(facing_rad)))


def _steer(pose: Pose2D, start_xy: np.ndarray, target_xy: np.ndarray, params: PlannerParams,
           previous: VelocityCommand, dt_s: float, turn_speed_mps: float, may_drive: bool,
           brake_at_target: bool, max_turn_rad: float) -> VelocityCommand:
    """Return the command of ``track_segment``'s law, given the speed allowed while turning.

    Above ``max_turn_rad`` of heading error the robot turns in place whatever that speed.
    """
    cx, cy = pose.x_m, pose.y_m
    tx, ty = float(target_xy[0]), float(target_xy[1])
    sx, sy = float(start_xy[0]), float(start_xy[1])
    distance = math.hypot(tx - cx, ty - cy)
    if distance < 1e-9:
        return limit(STOP, previous, params, dt_s)
    gx, gy = tx - sx, ty - sy
    length = math.hypot(gx, gy)
    ax, ay = tx, ty
    if length > 1e-9:
        along = min(max(((cx - sx) * gx + (cy - sy) * gy) / length, 0.0), length)
        ahead = min(along + LOOKAHEAD_M, length) / length
        ax, ay = sx + gx * ahead, sy + gy * ahead
    error = wrap_angle(math.atan2(ay - cy, ax - cx) - pose.yaw_rad)
    facing = wrap_angle(math.atan2(ty - cy, tx - cx) - pose.yaw_rad)
    w = TURN_GAIN * error
    v = params.max_linear_speed_mps
    if abs(facing) > params.heading_tolerance_rad:
        v = min(v, turn_speed_mps) if abs(facing) <= max_turn_rad else 0.0
        w = TURN_GAIN * facing
    if abs(facing) > MAX_SLACK_TURN_RAD and _orbits(v, distance, facing, params):
        v = 0.0
    if not may_drive or v <= 0.0:
        return limit(VelocityCommand(0.0, TURN_GAIN * facing), previous, params, dt_s)
    # Braking so as to stop at the target (v <= sqrt(2 a d)) where the lane ends there, and
    # never further than the target within one control period.
    if brake_at_target:
        v = min(v, math.sqrt(2.0 * params.max_linear_accel_mps2 * distance))
    if dt_s > 0.0:
        v = min(v, distance / dt_s)
    return limit(VelocityCommand(v, w), previous, params, dt_s)


def predict_path(pose: Pose2D, start_xy: np.ndarray, target_xy: np.ndarray,
                 params: PlannerParams, previous: VelocityCommand, dt_s: float,
                 turn_speed_mps: float, brake_at_target: bool = True,
                 horizon_s: float = PREDICTION_HORIZON_S) -> tuple[np.ndarray, float]:
    """Return the disc centre's path (K, 2) under the tracking law, and its chords' sagitta.

    The first step, always predicted, is the command ``track_segment`` issues now, for the
    control period dt_s; the next ones re-apply the law every ``PREDICTION_STEP_S`` until the
    target is within ``subgoal_tolerance_m`` or ``horizon_s`` has passed. Each step moves
    along the chord of its arc (heading + omega h / 2, length v h); the arc bulges at most
    v omega h^2 / 8 from it, which is returned so that a check can add it to the radius.
    """
    x, y, yaw = pose.x_m, pose.y_m, pose.yaw_rad
    tx, ty = float(target_xy[0]), float(target_xy[1])
    command, elapsed, sagitta = previous, 0.0, 0.0
    h = dt_s if dt_s > 0.0 else PREDICTION_STEP_S
    path = [(x, y)]
    while True:                  # the first step, the command issued now, is always predicted
        command = _steer(Pose2D(x, y, yaw), start_xy, target_xy, params, command, h,
                         turn_speed_mps, True, brake_at_target, params.max_driving_turn_rad)
        v, w = command.linear_mps, command.angular_radps
        if v == 0.0 and w == 0.0:
            break
        x += v * h * math.cos(yaw + 0.5 * w * h)
        y += v * h * math.sin(yaw + 0.5 * w * h)
        yaw = wrap_angle(yaw + w * h)
        sagitta = max(sagitta, abs(v * w) * h * h / 8.0)
        path.append((x, y))
        elapsed += h
        h = PREDICTION_STEP_S
        if elapsed >= horizon_s or math.hypot(tx - x, ty - y) <= params.subgoal_tolerance_m:
            break
    return np.asarray(path, dtype=float), sagitta


def stopping_distance_m(params: PlannerParams) -> float:
    """Return the distance the robot needs to stop from top speed (v^2 / 2a)."""
    return params.max_linear_speed_mps ** 2 / (2.0 * params.max_linear_accel_mps2)
