"""
The planner fed with ROS messages as planner_node is: recorded messages in, navigator steps out.

Offline replay (nav_subgoal.bag.offline) and the recorder of simulated runs
(nav_subgoal.bag.recorder.record_sim_run) both drive the navigator through
:class:`PlannerFeed`, so a recorded run replays bit for bit:

- the pose of a scan is the newest odometry before it; without odometry (``odom_expected``
  False) the robot stands still at the origin;
- the goal is the one given, else each goal_pose message as it comes (odom or base_link
  frame, as planner_node accepts them);
- dt is the difference of header stamps, else of log times, clamped to 0.5 s (planner_node's
  rule); a gap longer than ``gap_s`` is reported in the step and the navigator's command
  memory is reset to zero (planner_node's watchdog would have stopped the robot);
- a scan that does not convert, or that the core refuses, is answered with a zero command and
  its reason, never a traceback.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
import math
import time
from typing import Sequence

import numpy as np

from nav_subgoal.planner.boundaries import boundary_fields_flat, BoundaryField
from nav_subgoal.planner.navigator import Navigator
from nav_subgoal.planner.obstacle_points import obstacle_point_fields_flat, ObstaclePointField
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.types import LaserScan, NavigatorOutput, Pose2D
from nav_subgoal.ros.conversions import (GoalFrameError, goal_from_pose_stamped,
                                         pose_from_odometry, scan_from_msg)

ORIGIN = Pose2D(0.0, 0.0, 0.0)
DEFAULT_DT_S = 0.025      # planner_node's dt for the first scan
MAX_DT_S = 0.5            # planner_node's clamp


@dataclass
class Step:
    """One scan through the planner: the decision and what it saw."""

    output: NavigatorOutput
    pose: Pose2D
    scan: LaserScan | None
    planner_ms: float = 0.0
    rejected: str | None = None     # why the scan was refused (robot stopped), else None
    gap_s: float = 0.0              # time since the previous scan when it exceeded gap_s
    boundaries: int = 0
    invalid_returns: int = 0
    no_returns: int = 0


class PlannerFeed:
    """Drive a Navigator from ROS messages (rclpy or rosbags), deterministically."""

    def __init__(self, params: PlannerParams, *, goal_xy: Sequence[float] | None = None,
                 odom_expected: bool = False, gap_s: float = 1.0,
                 odom_frame: str = 'odom', base_frame: str = 'base_link'):
        self.navigator = Navigator(params)
        self.params = params
        self.odom_expected = odom_expected
        self.gap_s = float(gap_s)
        self.odom_frame, self.base_frame = odom_frame, base_frame
        self.pose: Pose2D | None = None
        self.goal_xy: tuple[float, float] | None = None
        self.fixed_goal = goal_xy is not None
        self.goals_refused: list[str] = []
        self.odom_rejected = 0
        self._last_stamp_s: float | None = None
        self._last_log_ns: int | None = None
        if goal_xy is not None:
            self.set_goal(float(goal_xy[0]), float(goal_xy[1]))

    def set_goal(self, x_m: float, y_m: float) -> None:
        """Start a run toward (x, y) in odom."""
        self.navigator.set_goal(x_m, y_m)
        self.goal_xy = (x_m, y_m)

    def odom(self, msg) -> bool:
        """Take a nav_msgs/Odometry; False (and counted) when it is not usable."""
        return self.odom_pose(odom_pose_or_none(msg))

    def odom_pose(self, pose: Pose2D | None) -> bool:
        """Take the pose of an odometry message (None: it was not usable, and is counted)."""
        if pose is None:
            self.odom_rejected += 1
            return False
        self.pose = pose
        return True

    def goal(self, msg) -> str | None:
        """Take a geometry_msgs/PoseStamped goal; return why it was refused, or None."""
        if self.fixed_goal:
            return 'ignored: a goal was given'
        try:
            x, y = goal_from_pose_stamped(msg, self.pose, odom_frame=self.odom_frame,
                                          base_frame=self.base_frame)
        except GoalFrameError as error:
            self.goals_refused.append(str(error))
            return str(error)
        self.set_goal(x, y)
        return None

    def _dt(self, stamp_s: float, log_ns: int | None) -> tuple[float, float]:
        """Return (dt for the navigator, raw time since the previous scan)."""
        raw = None
        if stamp_s > 0.0 and self._last_stamp_s is not None:
            raw = stamp_s - self._last_stamp_s
        if (raw is None or not raw > 0.0) and log_ns is not None and \
                self._last_log_ns is not None:
            raw = (log_ns - self._last_log_ns) * 1e-9
        self._last_stamp_s = stamp_s if stamp_s > 0.0 else None
        self._last_log_ns = log_ns
        if raw is None or not math.isfinite(raw) or raw <= 0.0:
            return DEFAULT_DT_S, 0.0
        return min(raw, MAX_DT_S), raw

    def scan(self, msg, log_time_ns: int | None = None) -> Step:
        """Run one navigator step on a sensor_msgs/LaserScan; never raises on a bad scan."""
        return self.scan_converted(scan_or_error(msg), log_time_ns)

    def scan_converted(self, scan: LaserScan | ValueError, log_time_ns: int | None = None,
                       fields: Perception | None = None) -> Step:
        """Run one navigator step on a converted scan (or the error of its conversion).

        ``fields``: the scan's OPF and OBF, built beforehand at the pose this feed now holds
        (offline replay builds them for many scans at once); None builds them here.
        """
        nav = self.navigator
        if isinstance(scan, Exception):
            return self._reject(f'bad scan: {scan}', None)
        dt, raw = self._dt(scan.stamp_s, log_time_ns)
        gap = raw if raw > self.gap_s else 0.0
        if gap:
            nav.stop_output(f'gap of {raw:.1f} s in the scans')   # the watchdog stopped it
        pose = self.pose if self.pose is not None else (None if self.odom_expected else ORIGIN)
        if pose is None:
            return Step(nav.stop_output('no odom yet'), ORIGIN, scan, gap_s=gap)
        tic = time.perf_counter()
        try:
            if fields is not None and fields.opf is not None:
                out = nav.step_fields(fields.opf, fields.obf, pose, dt, scan=scan)
            else:
                out = nav.step(scan, pose, dt)
        except ValueError as error:           # the core refuses this scan's geometry
            return self._reject(f'bad scan: {error}', scan)
        ms = 1e3 * (time.perf_counter() - tic)
        return Step(out, pose, scan, ms, None, gap)

    def _reject(self, reason: str, scan: LaserScan | None) -> Step:
        out = self.navigator.stop_output(reason)
        return Step(out, self.pose or ORIGIN, scan, rejected=reason)

    def seen(self, step: Step, fields: Perception | None = None) -> Step:
        """Fill in what the step saw (boundaries, invalid returns), building the OPF if needed.

        ``fields``: the scan's prepared Perception (replay), else it is computed here.
        """
        scan = step.scan
        if scan is None:
            return step
        if fields is None:
            fields = perceive([scan], [step.pose], self.params, fields=step.rejected is None)[0]
        step.invalid_returns, step.no_returns = fields.invalid_returns, fields.no_returns
        out = step.output
        if out.obf is None and step.rejected is None and fields.opf is not None:
            step.output = replace(out, opf=fields.opf, obf=fields.obf)
        obf = step.output.obf
        step.boundaries = int(obf.count) if obf is not None else 0
        return step


@dataclass
class Perception:
    """What one scan shows before any decision: its fields and its counts of bad readings."""

    opf: ObstaclePointField | None     # None when the scan's geometry is refused
    obf: BoundaryField | None
    invalid_returns: int = 0            # NaN, -inf or below range_min (REP 117)
    no_returns: int = 0                 # +inf or at/over range_max


def perceive(scans: Sequence[LaserScan], poses: Sequence[Pose2D | None],
             params: PlannerParams, fields: bool = True) -> list[Perception]:
    """Return each scan's Perception; scans of one geometry are done together (eq. 1-6).

    A scan without a pose (or ``fields`` False) gets only its counts; a group whose geometry
    the core refuses gets ``opf`` None (the navigator step then refuses it with the reason).
    """
    out: list[Perception | None] = [None] * len(scans)
    groups: dict[tuple, list[int]] = {}
    for k, scan in enumerate(scans):
        key = (scan.angle_min_rad, scan.angle_increment_rad, scan.range_min_m,
               scan.range_max_m, len(scan.ranges_m))
        groups.setdefault(key, []).append(k)
    for members in groups.values():
        first = scans[members[0]]
        ranges = np.stack([scans[k].ranges_m for k in members])
        with np.errstate(invalid='ignore'):
            finite = np.isfinite(ranges)
            no_return = (np.count_nonzero(ranges == np.inf, axis=1)
                         + np.count_nonzero(finite & (ranges >= first.range_max_m), axis=1))
            valid = np.count_nonzero(finite & (ranges >= first.range_min_m)
                                     & (ranges < first.range_max_m), axis=1)
        invalid = ranges.shape[1] - valid - no_return
        posed = [i for i, k in enumerate(members) if fields and poses[k] is not None]
        opfs: list = [None] * len(members)
        obfs: list = [None] * len(members)
        if posed:
            try:
                flat = obstacle_point_fields_flat(ranges[posed], first,
                                                  [poses[members[i]] for i in posed], params)
            except ValueError:      # the geometry is refused: the step says why, scan by scan
                flat = None
            if flat is not None:
                built = boundary_fields_flat(flat.points_xy, flat.uncertainty_m, flat.offsets,
                                             [f.full_circle for f in flat.fields], params)
                for i, opf, obf in zip(posed, flat.fields, built):
                    opfs[i], obfs[i] = opf, obf
        for i, k in enumerate(members):
            out[k] = Perception(opfs[i], obfs[i], int(invalid[i]), int(no_return[i]))
    return out


def scan_or_error(msg) -> LaserScan | ValueError:
    """Return the core LaserScan of a message, or the ValueError that says why it is refused."""
    try:
        return scan_from_msg(msg)
    except (ValueError, TypeError, AttributeError) as error:
        return error if isinstance(error, ValueError) else ValueError(str(error))


def odom_pose_or_none(msg) -> Pose2D | None:
    """Return base_link's pose from a nav_msgs/Odometry, or None when it is not usable."""
    try:
        return pose_from_odometry(msg)
    except (ValueError, AttributeError):
        return None
