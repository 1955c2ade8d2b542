"""TangentBug (Kamon, Rivlin and Rimon) for a disc robot: returns inflated by r.

Motion to goal: if the disc's lane toward the goal is free within the sensor range, head for
the goal; otherwise, among the endpoints O_i of the range function's continuous segments (a
jump of the range, or the edge of no return), each moved sideways by r + margin toward its free
side, head for the one with the least heuristic distance d(C, O_i) + d(O_i, G). When that
heuristic distance stops decreasing (by MINIMUM_SLACK_M within MINIMUM_PATIENCE_S: a local
minimum), follow the boundary on the side of the
last endpoint. d_followed is the least distance to the goal of the followed boundary's returns
seen while following; leave when a free straight move toward the goal reaches a point closer
than d_followed (d_reach < d_followed). Back where following began: the goal is unreachable.
"""
from __future__ import annotations

import math

import numpy as np

from nav_subgoal.bench.baselines.common import (
    Baseline,
    BoundaryFollower,
    free_distance,
    heading_command,
    lane_blocked,
    LoopWatch,
    ScanPoints,
)
from nav_subgoal.planner.types import Mode, NavigatorOutput, Pose2D

ENDPOINT_MARGIN_FACTOR = 0.5   # endpoints are moved (1 + this) * r off the jump
JUMP_FACTOR = 2.0              # a range jump larger than this many r ends a segment ...
JUMP_RELATIVE = 0.3            # ... and than this fraction of the nearer range (a wall seen
                               # at a grazing angle steps by range * dtheta / tan(grazing))
MINIMUM_SLACK_M = 0.05         # the heuristic distance must fall this much ...
MINIMUM_PATIENCE_S = 2.0       # ... within this time, or it is at a local minimum; and
RISE_FACTOR = 1.0              # a rise of this many r above the least is one (the sampled
                               # endpoints of a curved edge jitter by centimetres)
LEAVE_PROGRESS_M = 0.05
FOLLOWED_RANGE_FACTOR = 1.5    # returns this many follow distances away are the followed boundary


class TangentBug(Baseline):
    """TangentBug with the local tangent graph of one scan."""

    name = 'tangent_bug'

    def reset(self) -> None:
        self._best_h = self._h_mark = math.inf
        self._since_better_s = 0.0
        self._side = +1
        self._follower: BoundaryFollower | None = None
        self._loop: LoopWatch | None = None
        self._d_followed = math.inf
        self._endpoints = np.zeros((0, 2))
        self._target: np.ndarray | None = None

    def endpoints(self, sp: ScanPoints, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the moved endpoints (K, 2) and the side (+1 left, -1 right) each lies on."""
        r = self.params.effective_radius_m
        rng = sp.free_ranges()
        n = len(rng)
        if n < 2:
            return np.zeros((0, 2)), np.zeros(0)
        nxt = np.roll(rng, -1)
        pairs = np.arange(n) if self._full_circle(sp) else np.arange(n - 1)
        a, b = rng[pairs], nxt[pairs]
        with np.errstate(invalid='ignore'):
            gap = np.abs(a - b)
        jump = (np.isfinite(a) != np.isfinite(b)) | \
            (np.isfinite(a) & np.isfinite(b) & (gap > JUMP_FACTOR * r) &
             (gap > JUMP_RELATIVE * np.minimum(a, b)))
        out, sides = [], []
        off = (1.0 + ENDPOINT_MARGIN_FACTOR) * r
        for i in pairs[jump]:
            j = (i + 1) % n
            # The nearer return is the endpoint; its free side is toward the other beam.
            k, sign = (i, +1.0) if rng[i] < rng[j] else (j, -1.0)
            if not math.isfinite(rng[k]) or rng[k] <= off:
                continue
            alpha = math.asin(min(1.0, off / rng[k]))
            theta = sp.angles_rad[k] + sign * alpha
            out.append(sp.sensor_xy + rng[k] * np.array([math.cos(theta), math.sin(theta)]))
            sides.append(sign)
        if not out:
            return np.zeros((0, 2)), np.zeros(0)
        pts, sides = np.asarray(out), np.asarray(sides)
        # Which side of the goal direction each endpoint is on.
        g = self._goal - c
        rel = pts - c
        side = np.sign(g[0] * rel[:, 1] - g[1] * rel[:, 0])
        return pts, np.where(side == 0.0, sides, side)

    @staticmethod
    def _full_circle(sp: ScanPoints) -> bool:
        step = sp.angles_rad[1] - sp.angles_rad[0] if len(sp.angles_rad) > 1 else 0.0
        return abs(step * len(sp.angles_rad) - 2.0 * math.pi) < 1e-6

    def decide(self, sp: ScanPoints, pose: Pose2D, dt_s: float) -> NavigatorOutput:
        p = self.params
        c = pose.xy
        r = p.effective_radius_m
        to_goal = self._goal - c
        d_goal = float(np.hypot(*to_goal))
        u = to_goal / max(d_goal, 1e-9)
        reach = free_distance(sp.points_xy, c, u, r, d_goal)
        if self._mode is Mode.MOVING_TO_GOAL:
            if reach >= d_goal - 1e-9:
                self._target = self._goal
                return self._drive(pose, sp, self._goal, d_goal, dt_s)
            pts, sides = self.endpoints(sp, c)
            self._endpoints = pts
            ok = np.array([not lane_blocked(sp.points_xy, c, q, r) for q in pts], dtype=bool) \
                if len(pts) else np.zeros(0, dtype=bool)
            if ok.any():
                h = np.hypot(*(pts - c).T) + np.hypot(*(pts - self._goal).T)
                h = np.where(ok, h, np.inf)
                # Keep to the endpoint chosen (the one nearest the last target) unless another
                # is better by the slack: two nearly equal endpoints, as round a disc, must not
                # take turns from one scan to the next.
                k = int(np.argmin(h))
                if self._target is not None and not np.array_equal(self._target, self._goal):
                    near = np.hypot(*(pts - self._target).T)
                    j = int(np.argmin(np.where(ok, near, np.inf)))
                    if near[j] < 2.0 * r and h[j] <= h[k] + MINIMUM_SLACK_M:
                        k = j
                if h[k] < self._h_mark - MINIMUM_SLACK_M:
                    self._h_mark, self._since_better_s = float(h[k]), 0.0
                else:
                    self._since_better_s += dt_s
                self._best_h = min(self._best_h, float(h[k]))
                if h[k] <= self._best_h + RISE_FACTOR * r and \
                        self._since_better_s < MINIMUM_PATIENCE_S:
                    self._side = int(sides[k]) or self._side
                    self._target = pts[k]
                    return self._drive(pose, sp, pts[k], math.inf, dt_s)
            # A local minimum of the heuristic distance (or no endpoint): follow.
            self._follower = BoundaryFollower(p, self._side)
            self._loop = None     # the lap is counted from where the boundary is reached
            self._d_followed = math.inf
            self._mode = Mode.FOLLOWING_LEFT if self._side > 0 else Mode.FOLLOWING_RIGHT
            self._reason = 'TangentBug: local minimum, following the boundary'
        # d_followed: the least distance to the goal of the followed boundary's returns seen.
        near = sp.points_xy[np.hypot(*(sp.points_xy - c).T) < FOLLOWED_RANGE_FACTOR *
                            self._follower.distance_m] if len(sp.points_xy) else sp.points_xy
        if len(near):
            self._d_followed = min(self._d_followed,
                                   float(np.hypot(*(near - self._goal).T).min()))
            if self._loop is None:
                self._loop = LoopWatch(c, r)
        d_reach = d_goal - reach
        if math.isfinite(self._d_followed) and d_reach < self._d_followed - LEAVE_PROGRESS_M \
                and reach > 0.25 * r:
            self._mode, self._reason = Mode.MOVING_TO_GOAL, 'TangentBug: d_reach < d_followed'
            self._best_h = self._h_mark = math.inf
            self._since_better_s = 0.0
            return self._drive(pose, sp, self._goal, d_goal, dt_s)
        if self._loop is not None and self._loop.back(c):
            return self.finish(Mode.UNREACHABLE, 'TangentBug: went round the followed boundary '
                               'without d_reach < d_followed')
        heading = self._follower.heading(sp.points_xy, c)
        if heading is None:
            heading = math.atan2(u[1], u[0])
        self._target = None
        return self.output(heading_command(pose, heading, p, self._command, dt_s,
                                           sp.points_xy), None, self._draw)

    def _drive(self, pose: Pose2D, sp: ScanPoints, target: np.ndarray, dist: float,
               dt_s: float) -> NavigatorOutput:
        heading = math.atan2(target[1] - pose.y_m, target[0] - pose.x_m)
        return self.output(heading_command(pose, heading, self.params, self._command, dt_s,
                                           sp.points_xy, distance_m=dist), target, self._draw)

    def _draw(self, ax) -> None:
        if len(self._endpoints):
            e = self._endpoints
            ax.plot(e[:, 0], e[:, 1], 'D', color='tab:green', markersize=5,
                    label='endpoints O_i')
        if self._target is not None:
            ax.plot(*self._target, marker='o', color='tab:orange', markersize=8,
                    label='heading for')
        ax.legend(loc='lower right', fontsize=8)
