"""Velocity commands for a differential-drive robot that keep it on the checked segment.

The robot turns in place until it faces the subgoal, then drives along [CS]: the swept disc
stays inside the lane that the planner checked. Acceleration limits bound every increase of
|v| and |omega|; a decrease is immediate, so the robot never waits to brake.
"""
from __future__ import annotations

import math

import numpy as np

from nav_subgoal.params import PlannerParams
from nav_subgoal.types import Pose2D, VelocityCommand, wrap_angle

TURN_GAIN = 2.5      # 1/s, yaw rate per radian of heading error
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
    v = float(np.clip(command.linear_mps, -params.max_linear_speed_mps,
                      params.max_linear_speed_mps))
    w = float(np.clip(command.angular_radps, -params.max_angular_speed_radps,
                      params.max_angular_speed_radps))
    dt = max(dt_s, 0.0)
    v = _ramp(v, previous.linear_mps, params.max_linear_accel_mps2 * dt)
    w = _ramp(w, previous.angular_radps, params.max_angular_accel_radps2 * dt)
    return VelocityCommand(v, w)


def track_segment(pose: Pose2D, target_xy: np.ndarray, params: PlannerParams,
                  previous: VelocityCommand, dt_s: float, may_drive: bool = True,
                  stop_at_target: bool = True) -> VelocityCommand:
    """Turn in place towards the target, then drive to it and stop there.

    ``may_drive`` False keeps the robot turning in place (the direction is not yet seen).
    """
    dx, dy = float(target_xy[0] - pose.x_m), float(target_xy[1] - pose.y_m)
    distance = math.hypot(dx, dy)
    error = float(wrap_angle(math.atan2(dy, dx) - pose.yaw_rad)) if distance > 1e-9 else 0.0
    w = TURN_GAIN * error
    if abs(error) > params.heading_tolerance_rad or not may_drive:
        return limit(VelocityCommand(0.0, w), previous, params, dt_s)
    # Drive, braking so as to stop at the target (v <= sqrt(2 a d)), and never further than
    # the target within one control period.
    v = params.max_linear_speed_mps
    if stop_at_target:
        v = min(v, math.sqrt(2.0 * params.max_linear_accel_mps2 * distance))
        if dt_s > 0.0:
            v = min(v, distance / dt_s)
    return limit(VelocityCommand(v, w), previous, params, dt_s)
