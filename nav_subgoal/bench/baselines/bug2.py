"""Bug2 (Lumelsky and Stepanov) for a disc robot: returns inflated by r, a scan for a sensor.

Motion to goal along the M-line (start to goal) until the disc's lane ahead is blocked within
the follow distance: that is the hit point H. Then follow the boundary, turning left (the
boundary on the right), until the robot crosses the M-line closer to the goal than H with the
way to the goal open: leave and go on along the M-line. Back at H without having left: the
goal is unreachable (Bug2's termination rule).
"""
from __future__ import annotations

import math

import numpy as np

from nav_subgoal.bench.baselines.common import (
    Baseline,
    BoundaryFollower,
    free_distance,
    heading_command,
    LoopWatch,
    ScanPoints,
)
from nav_subgoal.planner.types import Mode, NavigatorOutput, Pose2D

LEAVE_PROGRESS_M = 0.05     # a leave point must be this much closer to the goal than H


class Bug2(Baseline):
    """Bug2 with a left turn at every hit point."""

    name = 'bug2'
    side = +1   # turn left: the boundary on the right

    def reset(self) -> None:
        self._mline_start: np.ndarray | None = None
        self._hit: np.ndarray | None = None
        self._hit_d = math.inf
        self._follower: BoundaryFollower | None = None
        self._loop: LoopWatch | None = None
        self._last_side = 0.0
        self._hits: list[np.ndarray] = []

    def _mline_side(self, c: np.ndarray) -> float:
        e = self._goal - self._mline_start
        w = c - self._mline_start
        return float(e[0] * w[1] - e[1] * w[0])

    def decide(self, sp: ScanPoints, pose: Pose2D, dt_s: float) -> NavigatorOutput:
        p = self.params
        c = pose.xy
        if self._mline_start is None:
            self._mline_start = c.copy()
        to_goal = self._goal - c
        d_goal = float(np.hypot(*to_goal))
        u = to_goal / max(d_goal, 1e-9)
        r = p.effective_radius_m
        follow_d = BoundaryFollower(p, self.side).distance_m
        ahead = free_distance(sp.points_xy, c, u, r, d_goal)
        if self._mode is Mode.MOVING_TO_GOAL:
            if ahead >= d_goal or ahead > follow_d - r:
                return self.output(heading_command(pose, math.atan2(u[1], u[0]), p,
                                                   self._command, dt_s,
                                                   sp.points_xy, distance_m=min(d_goal, ahead)),
                                   self._goal, self._draw)
            # Hit point: start following.
            self._hit, self._hit_d = c.copy(), d_goal
            self._hits.append(c.copy())
            self._follower = BoundaryFollower(p, self.side)
            self._loop = LoopWatch(c, r)
            self._last_side = self._mline_side(c)
            self._mode = Mode.FOLLOWING_LEFT if self.side > 0 else Mode.FOLLOWING_RIGHT
            self._reason = 'Bug2: hit point, following the boundary'
        side = self._mline_side(c)
        crossed = side == 0.0 or side * self._last_side < 0.0
        self._last_side = side if side != 0.0 else self._last_side
        if crossed and d_goal < self._hit_d - LEAVE_PROGRESS_M and \
                (ahead >= d_goal or ahead > follow_d - r + 1e-3):
            self._mode, self._reason = Mode.MOVING_TO_GOAL, 'Bug2: left the boundary on the M-line'
            return self.output(heading_command(pose, math.atan2(u[1], u[0]), p, self._command,
                                               dt_s, sp.points_xy,
                                               distance_m=min(d_goal, ahead)),
                               self._goal, self._draw)
        if self._loop.back(c):
            return self.finish(Mode.UNREACHABLE, 'Bug2: came back to the hit point without a '
                               'leave point on the M-line')
        heading = self._follower.heading(sp.points_xy, c)
        if heading is None:
            heading = math.atan2(u[1], u[0])
        return self.output(heading_command(pose, heading, p, self._command, dt_s,
                                           sp.points_xy), None, self._draw)

    def _draw(self, ax) -> None:
        if self._mline_start is None or self._goal is None:
            return
        m = np.stack([self._mline_start, self._goal])
        ax.plot(m[:, 0], m[:, 1], color='tab:red', linestyle=':', linewidth=1.0,
                label='M-line')
        if self._hits:
            h = np.asarray(self._hits)
            ax.plot(h[:, 0], h[:, 1], 'x', color='black', markersize=8, label='hit points')
        ax.legend(loc='lower right', fontsize=8)
