"""What the baselines share: returns in the odom frame, a boundary follower, a heading controller.

Every baseline sees the same scan as nav_subgoal (REP 117 ranges; only finite returns within
[range_min, range_max] are obstacles) and drives the same robot through the same speed and
acceleration limits (planner.controller.limit). Returns are inflated by the effective radius
r = body + safety clearance, which is how a point-robot planner is used for a disc robot.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from nav_subgoal.planner.controller import limit, STOP
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.types import LaserScan, Mode, NavigatorOutput, Pose2D
from nav_subgoal.planner.types import VelocityCommand, wrap_angle

TURN_GAIN = 2.5              # 1/s, yaw rate per radian of heading error
DRIVE_CONE_RAD = math.pi / 3  # beyond this heading error the robot turns in place
FOLLOW_FACTOR = 1.08         # a followed boundary is kept at FOLLOW_FACTOR * r from C
FOLLOW_GAIN = 2.0            # heading correction per unit of relative distance error
LOOP_LEAVE_FACTOR = 4.0      # a loop counts once the robot went this many r away
LOOP_RETURN_FACTOR = 2.0     # ... and came back within this many r


@dataclass
class ScanPoints:
    """The returns of one scan in the odom frame."""

    sensor_xy: np.ndarray
    points_xy: np.ndarray       # (N, 2) finite returns
    angles_rad: np.ndarray      # (B,) world angle of every beam
    ranges_m: np.ndarray        # (B,) the scan's ranges as given (REP 117: inf, -inf, NaN)
    valid: np.ndarray           # (B,) finite return within [range_min, range_max]
    range_min_m: float
    range_max_m: float

    def free_ranges(self) -> np.ndarray:
        """Return per beam the free range (inf: no return or unknown; -inf: range_min)."""
        rng = np.where(self.valid, self.ranges_m, np.inf)
        return np.where(np.isneginf(self.ranges_m), self.range_min_m, rng)


def scan_points(scan: LaserScan, pose: Pose2D, params: PlannerParams) -> ScanPoints:
    """Return the scan's returns in odom, through the pose and the laser mount."""
    sensor = pose.compose(Pose2D(params.laser_x_m, params.laser_y_m, params.laser_yaw_rad))
    ranges = np.asarray(scan.ranges_m, dtype=float)
    angles = sensor.yaw_rad + scan.angle_min_rad + scan.angle_increment_rad * \
        np.arange(len(ranges))
    valid = np.isfinite(ranges) & (ranges >= scan.range_min_m) & (ranges <= scan.range_max_m)
    r = ranges[valid]
    pts = sensor.xy + np.stack([r * np.cos(angles[valid]), r * np.sin(angles[valid])], axis=1)
    return ScanPoints(sensor.xy, pts, angles, ranges, valid, float(scan.range_min_m),
                      float(scan.range_max_m))


def lane_blocked(points: np.ndarray, c: np.ndarray, target: np.ndarray, radius_m: float) -> bool:
    """Return True if a return lies within radius_m of the segment [c, target]."""
    if not len(points):
        return False
    e = target - c
    length2 = float(e @ e)
    if length2 < 1e-12:
        return bool((np.hypot(*(points - c).T) < radius_m).any())
    t = np.clip((points - c) @ e / length2, 0.0, 1.0)
    d = np.hypot(*(points - (c + t[:, None] * e)).T)
    return bool((d < radius_m).any())


def free_distance(points: np.ndarray, c: np.ndarray, direction: np.ndarray, radius_m: float,
                  max_m: float) -> float:
    """Return how far a disc of radius_m moves from c along a unit direction before a return."""
    if not len(points):
        return max_m
    rel = points - c
    along = rel @ direction
    across = rel @ np.array([-direction[1], direction[0]])
    hit = (np.abs(across) < radius_m) & (along > 0.0)
    if not hit.any():
        return max_m
    stop = along[hit] - np.sqrt(np.maximum(radius_m ** 2 - across[hit] ** 2, 0.0))
    return float(min(max(stop.min(), 0.0), max_m))


def heading_command(pose: Pose2D, heading_rad: float, params: PlannerParams,
                    previous: VelocityCommand, dt_s: float, points: np.ndarray, *,
                    distance_m: float = math.inf) -> VelocityCommand:
    """Turn toward heading_rad, driving while the error is small; brake to stop at distance_m.

    The speed also lets the robot stop before the body (plus half the safety clearance) would
    touch a return straight ahead along its current heading, the way it actually moves.
    """
    error = float(wrap_angle(heading_rad - pose.yaw_rad))
    v = 0.0
    if abs(error) < DRIVE_CONE_RAD:
        ahead = np.array([math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)])
        room = free_distance(points, pose.xy, ahead,
                             params.body_radius_m + 0.5 * params.safety_clearance_m, 2.0)
        stop = max(min(distance_m, room), 0.0)
        v = params.max_linear_speed_mps * math.cos(error) ** 2
        v = min(v, math.sqrt(2.0 * params.max_linear_accel_mps2 * stop))
        if dt_s > 0:
            v = min(v, stop / dt_s)
    return limit(VelocityCommand(v, TURN_GAIN * error), previous, params, dt_s)


class BoundaryFollower:
    """Follow the nearest return at FOLLOW_FACTOR * r, the boundary on a fixed side.

    side +1: the robot goes round counter-clockwise, the boundary on its right ("left" in
    nav_subgoal's words: it turns left at the obstacle); side -1 the other way. The heading is
    the tangent at the nearest return, bent toward or away from it by the distance error; a
    concave corner turns it, because the wall ahead becomes the nearest return.
    """

    def __init__(self, params: PlannerParams, side: int):
        self.params = params
        self.side = side
        self.distance_m = FOLLOW_FACTOR * params.effective_radius_m
        self.last_nearest: np.ndarray | None = None

    def heading(self, points: np.ndarray, c: np.ndarray) -> float | None:
        """Return the heading that follows the boundary, or None with nothing to follow."""
        nearest = None
        if len(points):
            d = np.hypot(*(points - c).T)
            k = int(np.argmin(d))
            if d[k] < 3.0 * self.distance_m:
                nearest = points[k]
        if nearest is None:
            nearest = self.last_nearest
        if nearest is None:
            return None
        self.last_nearest = nearest.copy()
        rel = nearest - c
        dist = max(float(np.hypot(*rel)), 1e-9)
        u = rel / dist
        tangent = self.side * np.array([-u[1], u[0]])
        error = (dist - self.distance_m) / self.distance_m
        h = tangent + FOLLOW_GAIN * np.clip(error, -1.0, 1.0) * u
        return math.atan2(h[1], h[0])


class LoopWatch:
    """Detect a lap: the robot went LOOP_LEAVE_FACTOR r away from a point and came back."""

    def __init__(self, point: np.ndarray, radius_m: float):
        self.point = np.asarray(point, dtype=float).copy()
        self.radius_m = radius_m
        self.left = False

    def back(self, c: np.ndarray) -> bool:
        """Return True once the robot is back at the point after having left it."""
        d = float(np.hypot(*(c - self.point)))
        self.left |= d > LOOP_LEAVE_FACTOR * self.radius_m
        return self.left and d < LOOP_RETURN_FACTOR * self.radius_m


class Baseline:
    """The Planner interface, the goal test and the output of a baseline."""

    name = 'baseline'

    def __init__(self, params: PlannerParams, bounds: tuple[float, float, float, float]):
        self.params = params
        self.bounds = bounds
        self._goal: np.ndarray | None = None
        self._mode = Mode.IDLE
        self._reason = 'no goal'
        self._command = STOP

    @property
    def mode(self) -> Mode:
        """Return the current mode."""
        return self._mode

    def set_goal(self, x_m: float, y_m: float) -> None:
        """Start a run toward (x, y)."""
        self._goal = np.array([float(x_m), float(y_m)])
        self._mode = Mode.MOVING_TO_GOAL
        self._reason = 'new goal'
        self.reset()

    def reset(self) -> None:
        """Forget the previous run (subclasses)."""

    def step(self, scan: LaserScan, pose: Pose2D, dt_s: float) -> NavigatorOutput:
        """Process one scan; the goal test first, then the baseline's own decision."""
        if self._goal is None or self._mode.is_final:
            return self.output(STOP)
        c = pose.xy
        if float(np.hypot(*(self._goal - c))) <= self.params.goal_tolerance_m:
            self._mode, self._reason = Mode.GOAL_REACHED, 'goal reached'
            return self.output(STOP)
        return self.decide(scan_points(scan, pose, self.params), pose, dt_s)

    def decide(self, sp: ScanPoints, pose: Pose2D, dt_s: float) -> NavigatorOutput:
        """Return the decision on one scan (subclasses)."""
        raise NotImplementedError

    def finish(self, mode: Mode, reason: str) -> NavigatorOutput:
        """End the run with a verdict."""
        self._mode, self._reason = mode, reason
        return self.output(STOP)

    def output(self, command: VelocityCommand, subgoal_xy: np.ndarray | None = None,
               draw=None) -> NavigatorOutput:
        """Return the NavigatorOutput of this cycle (draw: a callable for failure plots)."""
        self._command = command
        return NavigatorOutput(mode=self._mode, command=command, reason=self._reason,
                               subgoal_xy=None if subgoal_xy is None else
                               np.asarray(subgoal_xy, dtype=float).copy(),
                               extra={'draw': draw} if draw else {})
