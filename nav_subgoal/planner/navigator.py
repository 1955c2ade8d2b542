"""The sensor-based navigator: Algorithm 3 and Fig. 7 as a state machine fed one scan at a time.

Modes: moving toward the goal (Step 1), following a boundary left or right (Steps 2-5), goal
reached, goal unreachable (with a reason) and stopped for contact (recovery).

Readings (../shared/paper-notes.md):
- While each new subgoal is closer to the goal than the robot, the robot is still moving
  toward the goal (S -> a -> b -> c in Sec. 8). When the subgoal would take it farther, it
  starts boundary following: d_min is recorded, the direction is fixed for the episode, and
  it leaves only when d(C, G) < d_min - progress (progress = subgoal tolerance, so d_min
  strictly decreases from episode to episode: this is what makes the run end).
- The current segment is re-checked against every new scan and re-planned when unsafe.
- Reachability: unreachable when the blocking boundary set is closed (Alg. 1/2 Step 5), when
  the goal lies inside an obstacle's expanded circle, or when boundary following returns to
  where it began without getting closer than d_min.
- A scanner of less than 360 degrees: the robot drives only toward a direction it sees;
  otherwise it turns in place (always safe for a disc) to look first.
- A return closer than r to C: stop planning and move away from the returns, never across one.
- A run of NaN beams (REP 117: no information) is a sector the scan did not see: as with a
  partial scanner, the robot drives only toward what it sees and turns to look otherwise.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from nav_subgoal.planner.boundaries import BoundaryField, build_boundary_field
from nav_subgoal.planner.controller import STOP, limit, track_segment
from nav_subgoal.planner.exits import LEFT, RIGHT
from nav_subgoal.planner.obstacle_points import (
    ObstaclePointField,
    build_obstacle_point_field,
    contact_points,
)
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.scan_memory import ScanMemory
from nav_subgoal.planner.safety import (
    blocking_boundary,
    hit_obstacle,
    lane_distances,
    match_boundary,
    segment_is_safe,
)
from nav_subgoal.planner.subgoals import ExitCache, SubgoalPair, subgoal_pair
from nav_subgoal.planner.types import (
    LaserScan,
    Mode,
    NavigatorOutput,
    Pose2D,
    VelocityCommand,
    wrap_angle,
)

VIEW_MARGIN_RAD = 0.2       # a direction counts as seen this far inside the scanned sector
RECOVERY_SPEED_FRACTION = 0.25
BLIND_REASON = ('the way to the subgoal lies in a run of invalid beams (NaN, 0 or below '
                'range_min: not seen): not driving until it is seen')


@dataclass
class _Plan:
    """The segment being driven: subgoal S and the OPAS that finds the boundary next scan."""

    subgoal_xy: np.ndarray
    obstacle_xy: np.ndarray | None
    obstacle_uncertainty_m: float
    start_xy: np.ndarray
    pairs: tuple[SubgoalPair, ...] = ()
    chosen: SubgoalPair | None = None

    @property
    def length_m(self) -> float:
        return float(np.hypot(*(self.subgoal_xy - self.start_xy)))


class Navigator:
    """Algorithm 3: drive a disc robot to a goal from laser scans alone."""

    def __init__(self, params: PlannerParams):
        self._params = params
        self._goal: np.ndarray | None = None
        self._reset_episode(Mode.IDLE, 'no goal')
        self._command = STOP
        self._memory = ScanMemory()
        self._clock_s = 0.0

    # -- goal and parameters -------------------------------------------------------------
    @property
    def params(self) -> PlannerParams:
        """Return the parameters in use."""
        return self._params

    @property
    def mode(self) -> Mode:
        """Return the current mode."""
        return self._mode

    @property
    def goal_xy(self) -> np.ndarray | None:
        """Return the goal in the odom frame, or None."""
        return None if self._goal is None else self._goal.copy()

    def set_params(self, params: PlannerParams) -> None:
        """Use new parameters from the next scan on; the current segment is re-planned."""
        self._params = params
        self._replan_needed = True

    def set_goal(self, x_m: float, y_m: float) -> None:
        """Start a new run toward (x, y) in the odom frame."""
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            raise ValueError(f'goal must be finite, got ({x_m}, {y_m})')
        self._goal = np.array([float(x_m), float(y_m)])
        self._reset_episode(Mode.MOVING_TO_GOAL, 'new goal')

    def cancel_goal(self) -> None:
        """Drop the goal; the robot stops."""
        self._goal = None
        self._reset_episode(Mode.IDLE, 'goal cancelled')

    def stop_output(self, reason: str) -> NavigatorOutput:
        """Return a zero command in the current mode (stale data, shutdown)."""
        self._command = STOP
        return NavigatorOutput(self._mode, STOP, reason, d_min_m=self._d_min)

    def _reset_episode(self, mode: Mode, reason: str) -> None:
        self._mode = mode
        self._reason = reason
        self._d_min = math.nan
        self._side: int | None = None
        self._plan: _Plan | None = None
        self._replan_needed = False
        self._follow_start: np.ndarray | None = None
        self._follow_heading = np.zeros(2)
        self._left_start = False
        self._reversed = False
        self._recent_subgoals: list[np.ndarray] = []
        self._resume_mode = mode

    # -- one cycle -----------------------------------------------------------------------
    def step(self, scan: LaserScan, pose: Pose2D, dt_s: float) -> NavigatorOutput:
        """Process one scan taken at ``pose`` (base_link in odom) and return the decision."""
        if not self._active(pose, dt_s):
            return self.stop_output(self._reason)
        return self._decide(build_obstacle_point_field(scan, pose, self._params), None, pose,
                            dt_s)

    def step_fields(self, opf: ObstaclePointField, obf: BoundaryField | None, pose: Pose2D,
                    dt_s: float) -> NavigatorOutput:
        """Like :meth:`step`, for a scan whose OPF (and OBF) are already built.

        ``opf`` and ``obf`` must be what build_obstacle_point_field(scan, pose, params) and
        build_boundary_field give with this navigator's parameters; offline replay builds them
        for many scans at once (obstacle_point_fields_flat). ``obf`` may be None.
        """
        if not self._active(pose, dt_s):
            return self.stop_output(self._reason)
        return self._decide(opf, obf, pose, dt_s)

    def _active(self, pose: Pose2D, dt_s: float) -> bool:
        """Refuse a non-finite pose or period; return False when there is nothing to drive."""
        if not (math.isfinite(pose.x_m) and math.isfinite(pose.y_m)
                and math.isfinite(pose.yaw_rad) and math.isfinite(dt_s)):
            raise ValueError(f'pose and dt_s must be finite, got {pose}, dt_s={dt_s}')
        if self._goal is None or self._mode.is_final:
            return False
        self._clock_s += max(dt_s, 0.0)
        return True

    def _decide(self, scan_opf: ObstaclePointField, scan_obf: BoundaryField | None,
                pose: Pose2D, dt_s: float) -> NavigatorOutput:
        """Alg. 3 on one scan's fields (the scan memory fills a partial scan's blind sector)."""
        p = self._params
        opf = self._memory.merge(scan_opf, self._clock_s, p)
        obf = scan_obf if scan_obf is not None and opf is scan_opf else \
            build_boundary_field(opf, p)
        c, g = opf.center_xy, self._goal          # C is base_link's position, as pose.xy
        d = math.hypot(g[0] - c[0], g[1] - c[1])
        if d <= p.goal_tolerance_m:                                   # Alg. 3 Step 1(a)
            return self._finish(Mode.GOAL_REACHED, 'goal reached', opf, obf, d)
        close = contact_points(opf, p)
        if close is not None:
            return self._recover(opf, obf, pose, close, d, dt_s)
        if self._mode is Mode.CONTACT:
            self._mode = self._resume_mode   # re-plan, from the last plan's OPAS (Step 5)
        if self._goal_inside(opf, d):
            return self._finish(Mode.UNREACHABLE, "the goal lies inside an obstacle's "
                                'expanded circle', opf, obf, d)
        following = self._mode in (Mode.FOLLOWING_LEFT, Mode.FOLLOWING_RIGHT)
        if following and d < self._d_min - p.subgoal_tolerance_m:    # Alg. 3 Step 4(b)
            if self._toward_goal_is_open(opf, obf, c, d):             # Fig. 7
                self._mode, self._plan, following = Mode.MOVING_TO_GOAL, None, False
            else:  # closer than ever, but the goal side is still blocked: a new d_min
                self._d_min = d
                if self._plan is not None:
                    self._start_following(c, self._plan.subgoal_xy)
        if following:
            away = float(np.hypot(*(c - self._follow_start)))
            self._left_start |= away > 3.0 * p.effective_radius_m
            # Back at the start, travelling the way it left (not a turn-around in a pocket).
            heading = np.array([math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)])
            if self._left_start and away < p.effective_radius_m and \
                    float(heading @ self._follow_heading) > 0.5 and self._command.linear_mps > 0:
                return self._finish(Mode.UNREACHABLE, 'boundary following came back to where '
                                    'it began without getting closer than d_min', opf, obf, d)
        replanned = False
        plan = self._plan
        if plan is None or self._replan_needed or self._reached(plan, c) or \
                not segment_is_safe(opf, p, c, plan.subgoal_xy):
            self._replan_needed = False
            plan = self._replan(opf, obf, c, d)
            replanned = True
            if plan is None:
                return self._finish(Mode.UNREACHABLE, self._reason, opf, obf, d)
        heading = math.atan2(plan.subgoal_xy[1] - c[1], plan.subgoal_xy[0] - c[0])
        seen = opf.in_view(heading, VIEW_MARGIN_RAD)
        if not seen and opf.blind_toward(heading, VIEW_MARGIN_RAD):
            self._reason = BLIND_REASON       # REP 117 NaN: nothing is known that way
        elif self._reason == BLIND_REASON:
            self._reason = _describe(self._mode)
        command = track_segment(pose, plan.start_xy, plan.subgoal_xy, p, self._command, dt_s,
                                may_drive=seen)
        return self._output(command, opf, obf, d, replanned)

    def _reached(self, plan: _Plan, c: np.ndarray) -> bool:
        tolerance = min(self._params.subgoal_tolerance_m, 0.5 * plan.length_m)
        s = plan.subgoal_xy
        return math.hypot(s[0] - c[0], s[1] - c[1]) <= max(tolerance, 1e-3)

    def _goal_inside(self, opf: ObstaclePointField, d: float) -> bool:
        """Return True if |O_i G| + goal tolerance < r + u_i for some point (unreachable).

        Only points with abs(d - |C O_i|) < r + u_i - tolerance can pass (triangle
        inequality), so the exact test runs on those alone.
        """
        if opf.size == 0:
            return False
        p = self._params
        tol = p.goal_tolerance_m
        radius = opf.expanded_radius_m(p)
        near = np.flatnonzero(np.abs(opf.distance_m - d) < radius - tol)
        if near.size == 0:
            return False
        o = opf.points_xy[near]
        g = self._goal
        return bool((np.hypot(o[:, 0] - g[0], o[:, 1] - g[1]) + tol < radius[near]).any())

    # -- planning ------------------------------------------------------------------------
    def _replan(self, opf: ObstaclePointField, obf: BoundaryField, c: np.ndarray,
                d: float) -> _Plan | None:
        """Return the next plan, switching modes as Alg. 3 says; None when unreachable."""
        p = self._params
        if self._mode is Mode.MOVING_TO_GOAL:
            blocked = blocking_boundary(opf, obf, p, c, self._goal)   # Step 1, eq. 7
            if blocked is None:
                self._plan = _Plan(self._goal.copy(), None, 0.0, c.copy())
                return self._plan
            pairs = self._pairs(opf, obf, c, blocked[0], self._strategy_sides())
            if pairs is None:
                return None
            chosen = min(pairs, key=lambda q: float(np.hypot(*(q.subgoal_xy - self._goal))))
            if float(np.hypot(*(chosen.subgoal_xy - self._goal))) >= d:  # Fig. 7
                # Step 2: start following; fix the direction and record d_min.
                self._side, self._d_min = chosen.side, d
                self._mode = Mode.FOLLOWING_LEFT if chosen.side == LEFT else Mode.FOLLOWING_RIGHT
                self._start_following(c, chosen.subgoal_xy)
                self._reversed = False
            return self._set_plan(opf, c, pairs, chosen)
        # Following, Step 5: b* is the boundary that matches the OPAS of the last subgoal.
        previous = self._plan
        b_star = None
        if previous is not None and previous.obstacle_xy is not None:
            b_star = match_boundary(opf, obf, p, previous.obstacle_xy,
                                    previous.obstacle_uncertainty_m)       # eq. 9
        if b_star is None:
            target = previous.subgoal_xy if previous is not None else self._goal
            hit = hit_obstacle(opf, p, c, target)
            if hit is None:
                blocked = blocking_boundary(opf, obf, p, c, self._goal)
                if blocked is None:  # nothing in the way: head for the goal, still following
                    self._plan = _Plan(self._goal.copy(), None, 0.0, c.copy())
                    return self._plan
                hit = blocked[1]
            b_star = int(obf.labels[hit])
        pairs = self._pairs(opf, obf, c, b_star, (self._side,))           # Step 3
        if pairs is None:
            return None
        if self._back_and_forth(pairs[0].subgoal_xy) and not self._reversed:
            # The subgoals go back and forth between two places (a pocket that occlusion
            # splits into boundaries whose extreme exits face each other): follow the other
            # way, once per episode, from here; d_min is kept.
            reverse = RIGHT if self._side == LEFT else LEFT
            other = self._pairs(opf, obf, c, b_star, (reverse,))
            if other is not None:
                self._side, self._reversed, pairs = reverse, True, other
                self._mode = Mode.FOLLOWING_LEFT if reverse == LEFT else Mode.FOLLOWING_RIGHT
                self._start_following(c, pairs[0].subgoal_xy)
                self._reason = 'subgoals went back and forth: following the other way'
        self._remember_subgoal(pairs[0].subgoal_xy)
        return self._set_plan(opf, c, pairs, pairs[0])

    def _start_following(self, c: np.ndarray, subgoal_xy: np.ndarray) -> None:
        """Record where and which way a following episode (or its reversal) starts."""
        self._follow_start, self._left_start = c.copy(), False
        self._follow_heading = (subgoal_xy - c) / max(float(np.hypot(*(subgoal_xy - c))), 1e-9)
        self._recent_subgoals = [subgoal_xy.copy()]

    def _remember_subgoal(self, subgoal_xy: np.ndarray) -> None:
        """Keep the episode's last distinct subgoals (a re-plan near the last replaces it)."""
        recent, r = self._recent_subgoals, self._params.effective_radius_m
        if recent and float(np.hypot(*(recent[-1] - subgoal_xy))) < r:
            recent[-1] = subgoal_xy.copy()
        else:
            recent.append(subgoal_xy.copy())
            del recent[:-3]

    def _back_and_forth(self, subgoal_xy: np.ndarray) -> bool:
        """Return True if a new subgoal returns to the one before the last (A, B, A)."""
        recent, r = self._recent_subgoals, self._params.effective_radius_m
        if len(recent) < 2:
            return False
        a, b = recent[-2], recent[-1]
        return (float(np.hypot(*(subgoal_xy - a))) < r and float(np.hypot(*(b - a))) > 2 * r
                and float(np.hypot(*(subgoal_xy - b))) > 2 * r)

    def _toward_goal_is_open(self, opf, obf, c: np.ndarray, d: float) -> bool:
        """Return True if moving toward the goal would make progress (Fig. 7's test).

        [CG] is safe, or the subgoal that Step 1 would choose is closer to the goal than C.
        """
        blocked = blocking_boundary(opf, obf, self._params, c, self._goal)
        if blocked is None:
            return True
        sides = self._strategy_sides()
        exits = ExitCache(opf, obf, self._params, c)   # both sides share one cycle's exits
        pairs = [subgoal_pair(opf, obf, self._params, c, blocked[0], side, exits)
                 for side in sides]
        return any(not q.closed and float(np.hypot(*(q.subgoal_xy - self._goal))) < d
                   for q in pairs)

    def _strategy_sides(self) -> tuple[int, ...]:
        return {'left': (LEFT,), 'right': (RIGHT,), 'closer': (LEFT, RIGHT)}[
            self._params.strategy]

    def _pairs(self, opf, obf, c, b_star: int, sides) -> tuple[SubgoalPair, ...] | None:
        exits = ExitCache(opf, obf, self._params, c)
        pairs = tuple(subgoal_pair(opf, obf, self._params, c, b_star, side, exits)
                      for side in sides)
        open_pairs = tuple(q for q in pairs if not q.closed)
        if not open_pairs:
            self._reason = 'the blocking boundary set is closed (no safe subgoal)'
            self._last_pairs = pairs
            return None
        return open_pairs

    def _set_plan(self, opf: ObstaclePointField, c: np.ndarray, pairs, chosen) -> _Plan:
        o = chosen.obstacle_index
        self._plan = _Plan(chosen.subgoal_xy.copy(), opf.points_xy[o].copy(),
                           float(opf.uncertainty_m[o]), c.copy(), pairs, chosen)
        return self._plan

    # -- outputs -------------------------------------------------------------------------
    def _recover(self, opf, obf, pose: Pose2D, close: np.ndarray, d: float,
                 dt_s: float) -> NavigatorOutput:
        """Move away from returns closer than r, never across a return."""
        p = self._params
        if self._mode is not Mode.CONTACT:
            self._resume_mode = self._mode
        self._mode, self._replan_needed = Mode.CONTACT, True
        c = pose.xy
        push = (c - opf.points_xy[close]) / np.maximum(opf.distance_m[close], 1e-9)[:, None]
        away = push.sum(axis=0)
        norm = float(np.hypot(*away))
        command = STOP
        if norm > 1e-9:
            away /= norm
            heading = math.atan2(away[1], away[0])
            error = float(wrap_angle(heading - pose.yaw_rad))
            step_xy = c + away * 0.5 * p.effective_radius_m
            ahead = (opf.points_xy - c) @ away > 0.0
            clear = not (ahead & (lane_distances(opf.points_xy, c, step_xy)
                                  < p.body_radius_m)).any()
            v = RECOVERY_SPEED_FRACTION * p.max_linear_speed_mps
            if abs(error) > p.heading_tolerance_rad or not opf.in_view(heading, VIEW_MARGIN_RAD):
                command = VelocityCommand(0.0, 2.5 * error)
            elif clear:
                command = VelocityCommand(v, 0.0)
        self._reason = 'a return lies closer than r: moving away'
        command = limit(command, self._command, p, dt_s)
        return self._output(command, opf, obf, d, False)

    def _finish(self, mode: Mode, reason: str, opf, obf, d: float) -> NavigatorOutput:
        self._mode, self._reason = mode, reason
        return self._output(STOP, opf, obf, d, False)

    def _output(self, command: VelocityCommand, opf, obf, d: float,
                replanned: bool) -> NavigatorOutput:
        self._command = command
        plan = None if self._mode is Mode.CONTACT else self._plan
        if plan is not None and self._mode in (Mode.MOVING_TO_GOAL, Mode.FOLLOWING_LEFT,
                                               Mode.FOLLOWING_RIGHT):
            if (replanned and self._reason != BLIND_REASON) or \
                    self._reason in ('new goal', 'goal cancelled'):
                self._reason = _describe(self._mode)
        pairs = plan.pairs if plan is not None else ()
        left = next((q.subgoal_xy for q in pairs if q.side == LEFT), None)
        right = next((q.subgoal_xy for q in pairs if q.side == RIGHT), None)
        chosen = plan.chosen if plan is not None else None
        return NavigatorOutput(
            mode=self._mode, command=command, reason=self._reason,
            subgoal_xy=None if plan is None else plan.subgoal_xy.copy(),
            subgoal_obstacle_xy=None if plan is None or plan.obstacle_xy is None
            else plan.obstacle_xy.copy(),
            d_min_m=self._d_min, distance_to_goal_m=d, opf=opf, obf=obf,
            blocking_set=() if chosen is None else chosen.blocking_set,
            left_exit_xy=left, right_exit_xy=right,
            segment=None if plan is None else np.array((opf.center_xy, plan.subgoal_xy)),
            replanned=replanned)


def _describe(mode: Mode) -> str:
    return {Mode.MOVING_TO_GOAL: 'moving toward the goal',
            Mode.FOLLOWING_LEFT: 'following the blocking boundary on the left',
            Mode.FOLLOWING_RIGHT: 'following the blocking boundary on the right'}[mode]
