"""Velocity commands for a differential-drive robot that keep it on the checked segment.

The robot turns toward the subgoal, in place or, where the lane has room for the arc, while it
drives, then drives along [CS]: the swept disc stays inside the lane that the planner checked.
Acceleration limits bound every increase of |v| and |omega|; a decrease is immediate, so the
robot never waits to brake.
"""
from __future__ import annotations

import math

import numpy as np

from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.types import Pose2D, VelocityCommand, wrap_angle

TURN_GAIN = 2.5      # 1/s, yaw rate per radian of heading error
LOOKAHEAD_M = 0.25   # look-ahead along the segment while driving
MAX_DRIVING_TURN_RAD = math.pi / 3   # above this heading error the robot only turns in place
SLACK_SHARE = 0.5    # part of the lane's slack a turn while driving may use
STOP = VelocityCommand(0.0, 0.0)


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
                  brake_at_target: bool = True) -> VelocityCommand:
    """Drive along [start, target]: turn toward it, then follow it and stop there.

    While driving, the robot steers toward a look-ahead point on the segment itself, so that a
    small heading error does not carry it out of the checked lane. With a heading error above
    ``heading_tolerance_rad`` it turns in place, unless ``lateral_slack_m`` (how far the disc
    may leave the segment before its lane stops being safe) lets it drive while it turns: the
    speed is then bounded so that the arc's sideways excursion, at most
    v (|e| / TURN_GAIN + e^2 / (2 omega_max)), stays within half the slack. ``may_drive``
    False keeps the robot turning in place (the direction is not yet seen).
    ``brake_at_target`` False: the lane beyond the target is safe for the stopping distance,
    so the robot need not slow down before it (it still never passes it within a period).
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
        e = abs(facing)
        excursion_per_mps = e / TURN_GAIN + e * e / (2.0 * params.max_angular_speed_radps)
        v = 0.0 if e > MAX_DRIVING_TURN_RAD or lateral_slack_m <= 0.0 else \
            min(v, SLACK_SHARE * lateral_slack_m / excursion_per_mps)
        w = TURN_GAIN * facing
    if not may_drive or v <= 0.0:
        return limit(VelocityCommand(0.0, TURN_GAIN * facing), previous, params, dt_s)
    # Braking so as to stop at the target (v <= sqrt(2 a d)) where the lane ends there, and
    # never further than the target within one control period.
    if brake_at_target:
        v = min(v, math.sqrt(2.0 * params.max_linear_accel_mps2 * distance))
    if dt_s > 0.0:
        v = min(v, distance / dt_s)
    return limit(VelocityCommand(v, w), previous, params, dt_s)


def stopping_distance_m(params: PlannerParams) -> float:
    """Return the distance the robot needs to stop from top speed (v^2 / 2a)."""
    return params.max_linear_speed_mps ** 2 / (2.0 * params.max_linear_accel_mps2)
