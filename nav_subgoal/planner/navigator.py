"""The sensor-based navigator: Algorithm 3 and Fig. 7 as a state machine fed one scan at a time.

Modes: moving toward the goal (Step 1), following a boundary left or right (Steps 2-5), goal
reached, goal unreachable (with a reason and its evidence) and stopped for contact (recovery).

Readings (../shared/paper-notes.md) and our rules (README, "Readings"):
- Moving toward the goal continues while the chosen subgoal is closer to the goal than the
  robot by ``progress_margin_m`` and d(C, G) really decreases (by that margin within
  ``progress_timeout_s``); otherwise boundary following starts (Step 2): d_min is recorded and
  the direction fixed for the episode.
- Following ends (Step 4(b), Fig. 7) when moving toward the goal would get closer than d_min
  by the margin: [CG] is safe, or the subgoal Step 1 would choose is that close (the
  TangentBug leave rule, which also enters a pocket the goal lies in as soon as it is seen).
- The 'closer' side holds unless the other side is closer by ``side_hysteresis_m`` or the held
  side is closed; the following direction is reversed at most ``max_reversals`` times a run.
- Unreachable only when proven: a blocking set that is closed even with every u_i = 0 (a set
  closed only by the uncertainty of far returns is approached and looked at again), the goal
  inside an obstacle's expanded circle, or the returns seen from the places followed from
  walling the goal off. A lap of the followed boundary (a full turn around the goal back to
  where following began, never closer than d_min) is no proof by itself: following goes the
  other way, or on (rule 4 (c), :meth:`_unproven_lap`).
- A stall (neither d(C, G) nor the position changing for ``stall_timeout_s``, staying within
  ``CONFINED_RADII`` r of one place that long without getting closer, or more than a full
  turn in place) makes the robot follow the other way, or re-plan from the last OPAS.
  In memory mode a stall re-plans the chain; a second stall where that one was (within
  ``STALL_PLACE_RADII`` r) hands over to Alg. 3 and its stall rule for ``stall_timeout_s``.
- A loop of the path once round the followed boundary and not round the goal (an island the
  follower circles: rule 12) ends the episode where the loop comes nearest the goal: Step 1
  from there, and following the other way from then on (one of the run's reversals).
- Before following starts (unless for want of progress), the corner of a safe way C -> X -> G
  round what blocks [CG] is a subgoal when X is closer by the margin (rule 16,
  subgoals.corner_detour): at a corridor's bend both extreme exits may lie back down it.
- The current segment is re-checked against every new scan and re-planned when unsafe.
- A scanner of less than 360 degrees, or a run of NaN beams: the robot drives only toward a
  direction it sees; otherwise it turns in place (always safe for a disc) to look first.
- A return closer than r to C: stop planning and move away from the returns, never across one.
- Memory mode (``memory``, issue 12): the same modes and outputs, but the subgoal is the first
  node of the shortest safe chain over everything seen (obstacle_memory.ObstacleMemory,
  subgoal_graph.SubgoalGraph). No chain with the real u_i but one with u = 0: the way is looked
  at from closer (rule 4). No chain even with u = 0: unreachable only if the points seen wall
  the goal off (separation.separated); otherwise the memoryless Alg. 3 drives until a chain
  appears. With ``memory_search_steps`` the search runs a bounded number of steps per cycle:
  meanwhile the robot keeps to the part of its chain that still holds, else it holds still,
  and a chain from an earlier C is taken up only from a node whose lanes hold from C now.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import Callable

import numpy as np

from nav_subgoal.planner.boundaries import BoundaryField, build_boundary_field
from nav_subgoal.planner.controller import limit, STOP, stopping_distance_m, track_segment
from nav_subgoal.planner.episode import (FollowingEpisode, FULL_TURN_RAD, ProgressWatch,
                                         PathRepeat, RunPath, VisitedPlaces)
from nav_subgoal.planner.exits import boundary_exits, LEFT, RIGHT
from nav_subgoal.planner.obstacle_memory import MemoryUpdate, ObstacleMemory
from nav_subgoal.planner.obstacle_points import (
    build_obstacle_point_field,
    contact_beyond_noise,
    contact_points,
    ObstaclePointField,
)
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.proof_views import ProofView, refute, view_of
from nav_subgoal.planner.range_average import RangeAverager
from nav_subgoal.planner.safety import (
    blocking_boundary,
    hit_obstacle,
    LANE_TOLERANCE_M,
    lane_distances,
    lane_slack_m,
    match_boundary,
    path_is_safe,
    segment_is_safe,
)
from nav_subgoal.planner.scan_memory import ScanMemory
from nav_subgoal.planner.separation import separated
from nav_subgoal.planner.subgoal_graph import chain_length_m, ChainPlan, SubgoalGraph
from nav_subgoal.planner.subgoals import corner_detour, ExitCache, SubgoalPair, subgoal_pair
from nav_subgoal.planner.types import (
    LaserScan,
    Mode,
    NavigatorOutput,
    Pose2D,
    VelocityCommand,
    wrap_angle,
)

VIEW_MARGIN_RAD = 0.2       # a direction counts as seen this far inside the scanned sector
HEADING_VIEW_MARGIN_RAD = 0.1   # to drive (also while turning) the robot's heading is seen too
RECOVERY_SPEED_FRACTION = 0.25      # contact recovery backs off at this part of the top speed
RECOVERY_STEP_RADII = 0.5           # ... checking a step of this many r ahead for returns
RECOVERY_TURN_GAIN = 2.5            # 1/s, yaw rate per radian while turning away from a contact
# Back and forth: a subgoal within one r of the one before the last, the two more than
# BACK_AND_FORTH_RADII r apart, is the A, B, A of a pocket seen from alternate sides.
BACK_AND_FORTH_RADII = 2.0
APPROACH_BISECTIONS = 20    # resolution of the farthest safe point on an approach segment
# An unreachable verdict drawn from what the scans show (a closed set, the goal inside a
# circle, a wall of remembered points) must hold on this many scans in a row, the robot
# standing still meanwhile: a phantom return of one scan is no proof. A chain search spread
# over several scans (memory_search_steps) gives one answer for them: the scans it spans
# keep the streak and do not add to it, so each of the verdicts is a search of its own.
VERDICT_SCANS = 5
# The separation proof gathers the points into cells of this many r (its discs shrink by half
# a cell's diagonal: 0.82 r at 1/4).
SEPARATION_CELL_RADII = 0.25
# One scan's points are few: its proof gathers them into cells of r / 16 (discs of 0.96 r),
# so that it can tell a gap narrower than 2 r, as eq. 4 with u = 0 does, within 1 cm at r=0.13.
SCAN_SEPARATION_CELL_RADII = 1.0 / 16.0
DISC_MARGIN = 1e-6          # a proof's discs stop this fraction short of C and G
# Rule 4 from several places: while following, the scans of up to PROOF_VIEWS places, each
# this many r from the others, are kept for the separation proof (memoryless mode).
PROOF_VIEWS = 16
PROOF_VIEW_SPACING_RADII = 4.0
VIEW_CELL_RADII = 0.25          # a kept view: one return per cell of r / 4
VIEW_PROOF_CELL_RADII = 0.125   # the views' proof: cells of body / 8 (discs of 0.91 body)
# With no exit in view and no proof, the robot turns counter-clockwise in place toward a
# target this far round from its heading, at this fraction of the subgoal tolerance.
LOOK_ROUND_RAD = 0.75 * math.pi
LOOK_ROUND_FRACTION = 0.5
# Rule 6: staying within this many r of one place for stall_timeout_s without getting closer
# to the goal is a stall (a small loop: a lap round a pillar of radius r takes 2 pi 2 r).
CONFINED_RADII = 2.0
# Rule 12: the path kept for the island test, one place per this many r of travel.
PATH_PLACE_RADII = 0.25
# Memory mode, rule 6: a stall within this many r of where the last one re-planned the chain
# is the same stall again (the chain leads back to it), and Alg. 3 takes over for a while.
STALL_PLACE_RADII = 1.0
# Rule 13: the memoryless path repeats itself when it comes back, a second time, within
# REPEAT_RADII r of a place, each pass at least REPEAT_PATH_RADII r of path after the last (two
# turns round a disc of r: smaller loops are rule 6's), going within REPEAT_HEADING_RAD of the
# way it went then.
REPEAT_RADII = 1.0
REPEAT_PATH_RADII = 4.0 * math.pi
REPEAT_HEADING_RAD = math.pi / 6
# Parameters whose change invalidates the remembered field (its cells and circles).
MEMORY_SHAPE = ('memory', 'memory_spacing_factor', 'body_radius_m', 'safety_clearance_m',
                'memory_corner_step_rad')
CONTACT_LOOK_REASON = ('a return reads inside the contact radius by less than its noise: '
                       'stopped, looking again')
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


@dataclass(frozen=True)
class _Closed:
    """Why no safe subgoal exists, and whether that is proven (Alg. 1/2 Step 5, our rule)."""

    reason: str
    approach: _Plan | None = None     # a closer look that may open the set (not proven yet)


class Navigator:
    """Algorithm 3: drive a disc robot to a goal from laser scans alone."""

    def __init__(self, params: PlannerParams):
        self._params = params
        self._goal: np.ndarray | None = None
        self._memory = ScanMemory()
        self._averager = RangeAverager()                 # rules 9 and 14 (range noise)
        self._scan_clock_s = 0.0                         # the time of every scan (rule 9)
        self._remembered = ObstacleMemory(params)
        self._graph = SubgoalGraph(self._remembered, params)
        self._clock_s = 0.0
        self._yaw_rad = 0.0
        self._cycle = 0                                  # scans processed with a goal
        self._command = STOP
        self._reset_run(Mode.IDLE, 'no goal')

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
        """Use new parameters from the next scan on; the current segment is re-planned.

        A change of the remembered field's shape (its cells, r, memory on or off) forgets it.
        """
        if any(getattr(params, name) != getattr(self._params, name) for name in MEMORY_SHAPE):
            self._remembered = ObstacleMemory(params)
            self._graph = SubgoalGraph(self._remembered, params)
            self._chain = None
        self._params = params
        self._watch.margin_m, self._watch.stall_s = (params.progress_margin_m,
                                                     params.stall_timeout_s)
        self._watch.confined_m = CONFINED_RADII * params.effective_radius_m
        self._replan_needed = True

    def set_goal(self, x_m: float, y_m: float) -> None:
        """Start a new run toward (x, y) in the odom frame."""
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            raise ValueError(f'goal must be finite, got ({x_m}, {y_m})')
        self._goal = np.array([float(x_m), float(y_m)])
        self._reset_run(Mode.MOVING_TO_GOAL, 'new goal')

    def clear_memory(self) -> None:
        """Forget every remembered point and subgoal node (memory mode); re-plan the chain."""
        self._remembered.clear()
        self._graph.clear()
        self._chain = None
        self._replan_needed = True

    @property
    def remembered_points(self) -> int:
        """Return how many points the remembered obstacle field holds."""
        return self._remembered.size

    @property
    def subgoal_nodes(self) -> int:
        """Return how many nodes the safe subgoal graph over the memory holds."""
        return self._graph.node_count

    def cancel_goal(self) -> None:
        """Drop the goal; the robot stops."""
        self._goal = None
        self._reset_run(Mode.IDLE, 'goal cancelled')

    def stop_output(self, reason: str) -> NavigatorOutput:
        """Return a zero command in the current mode (stale data, shutdown)."""
        self._command = STOP
        return NavigatorOutput(self._mode, STOP, reason, d_min_m=self._d_min)

    def _reset_run(self, mode: Mode, reason: str) -> None:
        p = self._params
        self._mode = self._resume_mode = mode
        self._reason, self._reason_time_s = reason, -1.0
        self._plan: _Plan | None = None
        self._replan_needed = False
        self._episode: FollowingEpisode | None = None
        self._reversals = 0
        self._held_side: int | None = None
        self._side_reversed = False          # rule 12: the strategy's side, the other way
        self._force_follow = False
        self._looked_at_ways: list[tuple[np.ndarray, float]] = []
        self._looks_granted = 0              # closer looks granted in the run (rule 4)
        self._visited = VisitedPlaces(p.progress_margin_m)
        self._recent_subgoals: list[np.ndarray] = []
        self._watch = ProgressWatch(p.progress_margin_m, p.stall_timeout_s,
                                    CONFINED_RADII * p.effective_radius_m)
        self._graph.cancel_search()
        self._chain: np.ndarray | None = None          # memory mode: S_1 .. G
        self._chain_cells = np.zeros(0, dtype=np.int64)
        self._chain_time_s = -math.inf
        self._fallback_until_s = -math.inf
        self._stalled_at: np.ndarray | None = None      # memory mode: C at the last stall
        self._walled_off = False
        self._verdict_scans, self._verdict_cycle = 0, -2
        self._contact_look_cycle = -2                   # rule 22: the last cycle held for it
        self._views: list[ProofView] = []              # rule 4 (a'), rule 24
        self._views_wall: str | None = None
        self._path = RunPath(PATH_PLACE_RADII * p.effective_radius_m)     # rule 13
        self._repeat: PathRepeat | None = None          # rule 13 engaged: memory from here

    @property
    def plans_over_memory(self) -> bool:
        """Return True when the run plans over memory: memory mode, or rule 13 engaged."""
        return self._params.memory or self._repeat is not None

    @property
    def _d_min(self) -> float:
        return self._episode.d_min_m if self._episode is not None else math.nan

    @property
    def _side(self) -> int | None:
        return self._episode.side if self._episode is not None else None

    # -- one cycle -----------------------------------------------------------------------
    def step(self, scan: LaserScan, pose: Pose2D, dt_s: float) -> NavigatorOutput:
        """Process one scan taken at ``pose`` (base_link in odom) and return the decision."""
        _check_pose(pose, dt_s)
        if not (self.plans_over_memory or self._has_work):
            return self.stop_output(self._reason)
        return self.step_fields(build_obstacle_point_field(scan, pose, self._params), None,
                                pose, dt_s, scan=scan)

    def step_fields(self, opf: ObstaclePointField, obf: BoundaryField | None, pose: Pose2D,
                    dt_s: float, scan: LaserScan | None = None) -> NavigatorOutput:
        """Like :meth:`step`, for a scan whose OPF (and OBF) are already built.

        ``opf`` and ``obf`` must be what build_obstacle_point_field(scan, pose, params) and
        build_boundary_field give with this navigator's parameters; offline replay builds them
        for many scans at once (obstacle_point_fields_flat). ``obf`` may be None. Memory mode
        also needs the ``scan`` itself (its beams clear what they saw through); it remembers
        every scan, with or without a goal.
        """
        _check_pose(pose, dt_s)
        # Rule 9 averages each beam's readings (rule 14: with the noise the scans show), for
        # the memory as for one cycle's decision.
        self._scan_clock_s += max(dt_s, 0.0)
        averaged = self._averager.average(opf, self._scan_clock_s, self._params)
        obf = obf if averaged is opf else None
        opf = averaged
        update = None
        if self.plans_over_memory:
            if scan is None:
                raise ValueError('memory mode needs the scan with its fields')
            update = self._remembered.update(scan, opf, self._params)
            obf = obf if obf is not None else build_boundary_field(opf, self._params)
            self._graph.add_scan(opf, obf, self._params, update, self._averager.sigma_m)
        if not self._has_work:
            return self.stop_output(self._reason)
        self._clock_s += max(dt_s, 0.0)
        self._cycle += 1
        return self._decide(opf, obf, pose, dt_s, update)

    @property
    def _has_work(self) -> bool:
        """Return True while a goal is set and not yet reached or found unreachable."""
        return self._goal is not None and not self._mode.is_final

    def _decide(self, scan_opf: ObstaclePointField, scan_obf: BoundaryField | None,
                pose: Pose2D, dt_s: float, update: MemoryUpdate | None) -> NavigatorOutput:
        """Alg. 3 on one scan's fields (the scan memory fills a partial scan's blind sector)."""
        p = self._params
        # The short scan memory fills a partial scan's blind sector; memory mode remembers all.
        over_memory = self.plans_over_memory
        opf = scan_opf if over_memory else self._memory.merge(scan_opf, self._clock_s, p)
        obf = scan_obf if scan_obf is not None and opf is scan_opf else \
            build_boundary_field(opf, p)
        c, g = opf.center_xy, self._goal          # C is base_link's position, as pose.xy
        self._yaw_rad = pose.yaw_rad
        self._visited.add(c)
        d = math.hypot(g[0] - c[0], g[1] - c[1])
        if d <= p.goal_tolerance_m:                                   # Alg. 3 Step 1(a)
            return self._finish(Mode.GOAL_REACHED, 'goal reached', opf, obf, d)
        close = contact_points(opf, p)
        if close is not None:
            if self._mode is Mode.CONTACT or self._contact_look_cycle == self._cycle - 1 or \
                    contact_beyond_noise(opf, close, p):
                return self._recover(opf, obf, pose, close, d, dt_s)
            return self._look_again_at_contact(opf, obf, d)                   # rule 22
        if self._mode is Mode.CONTACT:
            self._mode = self._resume_mode   # re-plan, from the last plan's OPAS (Step 5)
        if self._goal_inside(opf, d):
            return self._verdict("the goal lies inside an obstacle's expanded circle", opf,
                                 obf, d)
        self._watch.update(c, d, self._clock_s, pose.yaw_rad)
        if not over_memory and self._following and self._views_wall is None and \
                self._add_view(opf, c):
            self._views_wall = self._wall_of_views(c)
        if self._views_wall is not None:
            return self._verdict(self._views_wall, opf, obf, d)
        if over_memory and update is not None and self._clock_s >= self._fallback_until_s:
            out = self._over_memory(opf, obf, c, d, pose, dt_s, update)
            if out is not None:
                return out
        if self._following:
            self._episode.advance(c)
            if self._leave_following(opf, obf, c, d):                  # Step 4(b), Fig. 7
                self._start_moving(c, d, pose.yaw_rad)
            elif d < self._d_min - p.progress_margin_m:
                # Closer than d_min, but the goal side is still blocked: following goes on
                # from here with the new, smaller d_min (which re-arms the lap test).
                self._start_following(c, d, self._side, self._plan.subgoal_xy
                                      if self._plan is not None else self._goal, pose.yaw_rad)
            elif self._episode.lap_complete(c, self._lap_return_m):
                self._unproven_lap(c, d, pose.yaw_rad)                  # rule 4 (c)
            else:
                self._leave_island(c, d, pose.yaw_rad)                   # rule 12
        if not over_memory and p.memory_on_repeat:                      # rule 13
            self._path.add(c, d, self._reversals + self._looks_granted)
            self._plan_over_memory_on_repeat(c, d, pose.yaw_rad)
        stall = self._watch.stalled(self._clock_s)
        if stall is not None:
            self._recover_from_stall(stall, c, d, pose.yaw_rad)
        replanned = False
        plan = self._plan
        if plan is None or self._replan_needed or self._reached(plan, c) or \
                not segment_is_safe(opf, p, c, plan.subgoal_xy):
            self._replan_needed = False
            plan = self._replan(opf, obf, c, d, pose.yaw_rad)
            replanned = True
            if plan is None:
                return self._verdict(self._reason, opf, obf, d)
        elif self._mode is Mode.MOVING_TO_GOAL and self._no_progress():
            # Rule 1: the subgoals seemed closer, but d(C, G) did not really decrease.
            plan = self._replan(opf, obf, c, d, pose.yaw_rad, force_follow=True)
            replanned = True
            if plan is None:
                return self._verdict(self._reason, opf, obf, d)
        heading = math.atan2(plan.subgoal_xy[1] - c[1], plan.subgoal_xy[0] - c[0])
        seen = opf.in_view(heading, VIEW_MARGIN_RAD)
        if not seen and opf.blind_toward(heading, VIEW_MARGIN_RAD):
            self._reason = BLIND_REASON       # REP 117 NaN: nothing is known that way
        elif self._reason == BLIND_REASON:
            self._reason = _describe(self._mode)
        command = track_segment(pose, plan.start_xy, plan.subgoal_xy, p, self._command, dt_s,
                                may_drive=seen and opf.in_view(pose.yaw_rad,
                                                               HEADING_VIEW_MARGIN_RAD),
                                lateral_slack_m=lane_slack_m(
                                    opf, p, c, plan.subgoal_xy),
                                brake_at_target=self._brake_at(opf, c, plan.subgoal_xy),
                                path_is_safe=lambda path, margin: path_is_safe(
                                    opf, p, path, margin))
        return self._output(command, opf, obf, d, replanned)

    # -- memory mode (issue 12) -----------------------------------------------------------
    def _over_memory(self, opf: ObstaclePointField, obf: BoundaryField, c: np.ndarray,
                     d: float, pose: Pose2D, dt_s: float,
                     update: MemoryUpdate) -> NavigatorOutput | None:
        """Drive along the shortest safe chain over everything seen; None: use Alg. 3 now.

        The chain is re-planned when there is none, when its first segment [C S_1] is no
        longer safe for the memory and the scan, when new or cleared points near it spoil it,
        after a stall, and ``memory_replan_s`` after a search ended (a shorter chain may have
        appeared). A search longer than ``memory_search_steps`` goes on over the next cycles.
        """
        p, g, graph = self._params, self._goal, self._graph
        stall = self._watch.stalled(self._clock_s)
        if stall is not None:
            self._chain = None
            self._watch.restart(c, d, self._clock_s, pose.yaw_rad)
            again = self._stalled_at is not None and math.hypot(*(c - self._stalled_at)) <= \
                STALL_PLACE_RADII * p.effective_radius_m
            self._stalled_at = None if again else c.copy()
            if again:
                # Rule 6 over memory: the re-planned chain led to the same stall. Alg. 3 takes
                # over for a bounded time, its own stall rule first (follow the boundary).
                self._fallback_until_s = self._clock_s + p.stall_timeout_s
                self._force_follow, self._replan_needed = True, True
                self._say(f'stalled again ({stall}) where the re-planned chain stalled: '
                          f"following the boundary by the paper's Alg. 3 for "
                          f'{p.stall_timeout_s:g} s')
                return None
            self._say(f'stalled ({stall}): re-planning the chain')
        chain = self._chain
        while chain is not None and len(chain) > 1 and \
                math.hypot(*(chain[0] - c)) <= p.subgoal_tolerance_m:
            chain = chain[1:]                                   # S_1 reached
        if chain is not None and not np.array_equal(chain[-1], g) and \
                math.hypot(*(chain[0] - c)) <= p.subgoal_tolerance_m:
            chain = None                                        # a closer look ended there
        chain = self._passed(chain, c, opf)
        drivable = chain is not None and graph.segment_is_safe(c, chain[0], p, c, opf)
        target = chain[0] if drivable else self._approach(chain, c, opf)
        nearer = not drivable and target is not None           # rule 18: [C S_1] in part
        drivable = target is not None
        due = not drivable or self._replan_needed or \
            self._clock_s - self._chain_time_s >= p.memory_replan_s or \
            (bool(np.isin(update.changed_coarse, self._chain_cells).any())
             and not graph.chain_is_safe(c, chain, p, None if nearer else opf))
        plan = self._search_chain(c, opf) if due or graph.searching else None
        replanned = plan is not None
        if plan is None and not drivable:
            # The search goes on over the next cycles (memory_search_steps). Meanwhile the
            # robot drives on along the rest of its chain where that still holds from here,
            # else it holds still (Alg. 3 would drive it toward the goal, often back into the
            # dead end the chain leads out of), and the stall rule waits with it.
            chain = _joined(graph, p, c, opf, chain[1:]) \
                if chain is not None and len(chain) > 1 else None
            if chain is not None and not graph.chain_is_safe(c, chain, p, opf):
                chain = None                       # the rest of this chain does not hold
            if chain is None:
                self._chain, self._plan = None, None
                self._watch.restart(c, d, self._clock_s, pose.yaw_rad)
                if self._verdict_cycle == self._cycle - 1:
                    self._verdict_cycle = self._cycle    # rule 4: the streak waits for it
                self._say('searching for a chain over memory: holding still until it ends')
                return self._output(STOP, opf, obf, d, False)
            self._chain_cells = graph.chain_cells(c, chain, p)
        if replanned:
            if plan.goal_inside:
                self._chain = None
                return self._verdict("the goal lies inside a remembered obstacle point's "
                                     'expanded circle', opf, obf, d)
            self._walled_off = False
            chain = plan.waypoints_xy if plan.found else self._no_chain(plan, opf, c)
            if chain is None:
                if self._walled_off:
                    self._chain = None
                    return self._verdict(self._reason, opf, obf, d)
                self._chain = None                              # Alg. 3 until a chain appears
                self._fallback_until_s = self._clock_s + p.memory_replan_s
                return None
            self._chain_cells = graph.chain_cells(c, chain, p)
            if plan.found and self._reason_time_s != self._clock_s:
                self._say(f'planning over memory: a chain of {len(chain)} subgoals, '
                          f'{plan.length_m:.2f} m to the goal')
        self._chain = chain
        node = chain[0]
        s = target if nearer and not replanned else node          # rule 18: Q on [C S_1]
        if self._plan is None or not np.array_equal(self._plan.subgoal_xy, node):
            self._plan = _Plan(node.copy(), None, 0.0, c.copy())
        if self._mode is not Mode.MOVING_TO_GOAL:
            self._mode, self._episode = Mode.MOVING_TO_GOAL, None
        heading = math.atan2(s[1] - c[1], s[0] - c[0])
        seen = opf.in_view(heading, VIEW_MARGIN_RAD)
        near = self._remembered.field(c, p, within_m=math.hypot(*(s - c)) + 2.0 * p.rho_m)
        slack = min(lane_slack_m(opf, p, c, s), lane_slack_m(near, p, c, s))
        length = math.hypot(*(s - c))
        brake = np.array_equal(s, g) or length < 1e-9 or not graph.segment_is_safe(
            c, s + (s - c) * (stopping_distance_m(p) / max(length, 1e-9)), p, c, opf)
        command = track_segment(pose, self._plan.start_xy, s, p, self._command, dt_s,
                                may_drive=seen and opf.in_view(pose.yaw_rad,
                                                               HEADING_VIEW_MARGIN_RAD),
                                lateral_slack_m=slack, brake_at_target=brake,
                                path_is_safe=lambda path, margin: path_is_safe(
                                    opf, p, path, margin) and path_is_safe(near, p, path, margin))
        return self._output(command, opf, obf, d, replanned)

    def _passed(self, chain: np.ndarray | None, c: np.ndarray,
                opf: ObstaclePointField) -> np.ndarray | None:
        """Rule 11: drop S_1 from the chain once the lane from C to S_2 is safe.

        A chain's node is a place to pass, not to stop at: from where [C S_2] is safe for the
        memory and the scan (the test of a chain's first edge), S_1 is no longer needed, and
        |C S_2| <= |C S_1| + |S_1 S_2|. Without it the robot, which reaches S_1 only within
        ``subgoal_tolerance_m``, circles a node it passes a few cm off at speed.
        """
        p = self._params
        while chain is not None and len(chain) > 1 and \
                self._graph.segment_is_safe(c, chain[1], p, c, opf):
            chain = chain[1:]
        return chain

    def _approach(self, chain: np.ndarray | None, c: np.ndarray,
                  opf: ObstaclePointField) -> np.ndarray | None:
        """Rule 18: the point Q of [C S_1] to drive to when only this scan spoils the lane.

        The memory keeps each place's smallest u_i; this scan sees it from where it is now,
        often farther than that best view, and eq. 2's u_i then grows with the range. When
        [C S_1] is safe for the memory but not for the scan, the robot drives to the farthest
        Q of [C S_1] whose lane is safe for both (Sec. 3, the scan's own u_i), and looks
        again from there, nearer, with smaller u_i; the chain holds. None (search again) when
        the memory refuses the lane too, or when Q is within ``subgoal_tolerance_m`` of C.
        """
        p, graph = self._params, self._graph
        if chain is None or not graph.segment_is_safe(c, chain[0], p, c, None):
            return None
        q = c + graph.safe_share(c, chain[0], p, c, opf) * (chain[0] - c)
        return q if math.hypot(*(q - c)) > p.subgoal_tolerance_m else None

    def _search_chain(self, c: np.ndarray, opf: ObstaclePointField) -> ChainPlan | None:
        """Run the chain search for this cycle's steps; its plan when it ends, else None.

        A search is started when none runs. One that began at an earlier C, on the memory of
        then, hands over its chain from the cheapest node whose lane from C is safe now, and
        the chain's cells are checked against each scan's changes as always; if no lane from
        C is safe, a new search starts from C.
        """
        p, graph = self._params, self._graph
        fresh = not graph.searching
        if fresh:
            self._replan_needed = False
            graph.start_search(c, self._goal, p, opf)
        plan = graph.advance_search(p.memory_search_steps)
        if plan is not None:
            # memory_replan_s counts from the end of a search: one that spans more than that
            # would otherwise start the next at once, and the robot search for ever
            self._chain_time_s = self._clock_s
        if plan is None or fresh or not plan.found:
            return plan
        rest = _joined(graph, p, c, opf, plan.waypoints_xy)
        if rest is not None:
            return replace(plan, waypoints_xy=rest, length_m=chain_length_m(c, rest),
                           center_xy=c)
        graph.start_search(c, self._goal, p, opf)      # the next cycles run it
        return None

    def _no_chain(self, plan: ChainPlan, opf: ObstaclePointField,
                  c: np.ndarray) -> np.ndarray | None:
        """Rule 4 over memory: look closer, or a proven verdict; None without a chain.

        No chain with the real u_i but one with u = 0: drive along the u = 0 chain as far as
        the lanes with the real u_i are safe, and look again (while each look is nearer).
        Otherwise the goal is unreachable only if the points seen wall it off (a closed chain
        of overlapping r-discs between C and G); if they do not, the subgoal nodes miss a way
        (or it is one only a closer look at a tight spot can tell), and Alg. 3 drives for a
        while (None, mode unchanged).
        """
        p, graph = self._params, self._graph
        if plan.chain_without_uncertainty:
            relaxed = plan.relaxed_waypoints_xy
            gap = plan.gap
            key = relaxed[0] if gap is None else np.nanmean(gap.points_xy, axis=0)
            reach = _farthest_along(lambda a, b: graph.segment_is_safe(a, b, p, c, opf), c,
                                    relaxed, back_off_m=p.effective_radius_m)
            moved = math.hypot(*(reach - c)) > p.subgoal_tolerance_m
            if moved and self._closer_look(key, float(np.hypot(*(c - key))),
                                           float(np.hypot(*(reach - key)))):
                self._say(f'no safe chain over memory, but one with u = 0: approaching to look '
                          f'again at the gap near ({key[0]:.2f}, {key[1]:.2f})')
                return reach[None, :]
        points = np.vstack((self._remembered.points_xy, opf.points_xy))
        if self._walled_off_by(points, c, noise_margin_m=self._margins_over_memory(opf)):
            if self._repeat is not None and not p.memory:
                # Rule 13's run keeps the memoryless mode's verdicts only: the remembered
                # field keeps every first reading of a cell, noise and all, and its wall of
                # r-discs has closed noisy 2.2 r passages (bench stress_noisy, noise untold).
                self._say('no chain over memory, and the remembered points wall the goal off, '
                          'which in a run planned over memory from a repeat (rule 13) is no '
                          "verdict: following the paper's Alg. 3 for a while")
                return None
            self._walled_off = True
            self._say('no chain to the goal over everything seen, even with every u_i = 0: '
                      'the obstacles seen wall it off (a closed chain of overlapping r-discs '
                      'separates the robot from the goal)')
            return None
        self._say("no chain over memory, and no wall proven: following the paper's Alg. 3 "
                  'for a while')
        return None

    def _margins_over_memory(self, opf: ObstaclePointField) -> np.ndarray:
        """Return the noise margins of the remembered points, then of the scan's (rule 4).

        Each remembered point keeps the margin of the reading its place came from (rule 9's
        k sigma / sqrt(n)), each return of the scan its own; one reading's k sigma where the
        scan has none (no averaging); all 0 when the noise is not told.
        """
        scan = np.full(opf.size, self._params.range_noise_margin_m) \
            if opf.noise_margin_m is None else opf.noise_margin_m
        return np.concatenate((self._remembered.noise_margin_m, scan))

    def _brake_at(self, opf: ObstaclePointField, c: np.ndarray, s: np.ndarray) -> bool:
        """Return True unless S is a subgoal past which the lane is safe to stop in (rule 7).

        The robot then passes S at speed and re-plans there, instead of stopping at every
        subgoal; at the goal, and where the lane ends at S, it brakes to stop at S.
        """
        if np.array_equal(s, self._goal):
            return True
        length = float(np.hypot(*(s - c)))
        if length < 1e-9:
            return True
        beyond = s + (s - c) * (stopping_distance_m(self._params) / length)
        return not segment_is_safe(opf, self._params, c, beyond)

    @property
    def _following(self) -> bool:
        return self._mode in (Mode.FOLLOWING_LEFT, Mode.FOLLOWING_RIGHT)

    @property
    def _lap_return_m(self) -> float:
        """How near the start a lap must come back: the width of the lane followed, 2 (r + eps)."""
        p = self._params
        return 2.0 * (p.effective_radius_m + p.exit_clearance_m)

    def _reached(self, plan: _Plan, c: np.ndarray) -> bool:
        tolerance = min(self._params.subgoal_tolerance_m, 0.5 * plan.length_m)
        s = plan.subgoal_xy
        return math.hypot(s[0] - c[0], s[1] - c[1]) <= max(tolerance, 1e-3)

    def _no_progress(self) -> bool:
        """Rule 1: moving toward a blocking boundary's subgoals without d(C, G) decreasing."""
        plan = self._plan
        blocked = plan is not None and plan.chosen is not None
        return blocked and self._watch.no_progress_for_s(self._clock_s) > \
            self._params.progress_timeout_s

    def _goal_inside(self, opf: ObstaclePointField, d: float) -> bool:
        """Rule 19: return True if |O_i G| + goal tolerance < r - m_i for some return.

        With u_i = 0: eq. 2's u_i (r_i delta from afar) is no proof that G lies in an
        obstacle, only the returns themselves are, each less its noise margin m_i (rule 9; 0
        when the noise is not told). Only points with abs(d - |C O_i|) < r - m_i - tolerance
        can pass (triangle inequality), so the exact test runs on those alone.
        """
        if opf.size == 0:
            return False
        p = self._params
        tol = p.goal_tolerance_m
        margin = p.range_noise_margin_m if opf.noise_margin_m is None else opf.noise_margin_m
        radius = np.broadcast_to(p.effective_radius_m - margin, (opf.size,))
        near = np.flatnonzero(np.abs(opf.distance_m - d) < radius - tol)
        if near.size == 0:
            return False
        o = opf.points_xy[near]
        g = self._goal
        return bool((np.hypot(o[:, 0] - g[0], o[:, 1] - g[1]) + tol < radius[near]).any())

    # -- mode changes --------------------------------------------------------------------
    def _start_moving(self, c: np.ndarray, d: float, yaw_rad: float) -> None:
        """Alg. 3 Step 1 again: the episode ends, progress is watched from here."""
        self._mode, self._plan, self._episode = Mode.MOVING_TO_GOAL, None, None
        self._watch.restart(c, d, self._clock_s, yaw_rad)

    def _start_following(self, c: np.ndarray, d: float, side: int, subgoal_xy: np.ndarray,
                         yaw_rad: float, d_min: float | None = None) -> None:
        """Alg. 3 Step 2: fix the direction and record d_min (kept on a reversal)."""
        self._episode = FollowingEpisode(side, d if d_min is None else d_min, c, self._goal,
                                         place_spacing_m=PATH_PLACE_RADII *
                                         self._params.effective_radius_m)
        self._mode = Mode.FOLLOWING_LEFT if side == LEFT else Mode.FOLLOWING_RIGHT
        self._recent_subgoals = [subgoal_xy.copy()]
        self._watch.restart(c, d, self._clock_s, yaw_rad)

    def _reverse(self, c: np.ndarray, d: float, subgoal_xy: np.ndarray, yaw_rad: float,
                 why: str) -> bool:
        """Follow the other way (d_min kept), if the run's reversals are not used up."""
        if self._episode is None or self._reversals >= self._params.max_reversals:
            return False
        self._reversals += 1
        other = RIGHT if self._side == LEFT else LEFT
        self._start_following(c, d, other, subgoal_xy, yaw_rad, d_min=self._d_min)
        self._say(f'{why}: following the other way ({self._reversals} of '
                  f'{self._params.max_reversals} reversals)')
        return True

    def _unproven_lap(self, c: np.ndarray, d: float, yaw_rad: float) -> None:
        """Rule 4 (c): a lap round the goal is no verdict without the returns seen to prove it.

        A lap of the followed boundary round the goal, never closer than d_min, proves the goal
        unreachable only where the follower traced that boundary. The memoryless follower
        goes from exit to exit, and under range noise it can pass the mouth of the way in
        (bench `stress_noisy` 5, a spiral, over noise seeds 100-109: 7 of 30 runs went once
        round the goal outside its inner turns and called it unreachable, `right` seed 104 at
        190 s; benchmarks/lap_seeds.py). The proof is the returns seen from the places followed
        from (rule 4 (a'), tried at every place kept); a lap without it follows the other way
        from here, d_min kept, while the run's reversals last, else following goes on with the
        lap test begun anew.
        """
        why = ('boundary following went round the goal without getting closer than d_min ('
               + self._episode.evidence() + '), but the returns seen do not wall the goal off')
        subgoal = self._plan.subgoal_xy if self._plan is not None else self._goal
        if not self._reverse(c, d, subgoal, yaw_rad, why):
            self._start_following(c, d, self._side, subgoal, yaw_rad, d_min=self._d_min)
            self._say(f'{why}: following on')
        self._replan_needed = True

    def _leave_island(self, c: np.ndarray, d: float, yaw_rad: float) -> bool:
        """Rule 12: end an episode whose path went once round the followed boundary, not G.

        The OPAS (the point the subgoal is placed from) lies on the boundary followed. A loop
        of the path round it that does not go round the goal is an island the follower
        circles: nothing in Alg. 3 ends it (the lap test ends laps round the goal, and the
        island's points are no closer than d_min). Where the loop comes nearest the goal (by
        the progress margin), the episode ends: Step 1 from there, and from then on the
        strategy's side is the other one (one of the run's ``max_reversals``), so the next
        episode does not take up the island the same way.
        """
        p, plan = self._params, self._plan
        if plan is None or plan.obstacle_xy is None or self._reversals >= p.max_reversals:
            return False
        # the path keeps r from the island's points: a loop round one is at least 2 pi r long
        loop = self._episode.island_loop(c, plan.obstacle_xy, self._lap_return_m,
                                         min_length_m=FULL_TURN_RAD * p.effective_radius_m)
        if loop is None or d > loop.nearest_m + p.progress_margin_m:
            return False
        self._reversals += 1
        self._side_reversed = not self._side_reversed
        self._held_side = RIGHT if self._side == LEFT else LEFT
        o = plan.obstacle_xy
        self._say(f'boundary following went {abs(loop.turns):.2f} turns round the boundary at '
                  f'({o[0]:.2f}, {o[1]:.2f}) in {loop.length_m:.2f} m, not round the goal: '
                  f'moving toward the goal again, following the other way from now on '
                  f'({self._reversals} of {p.max_reversals} reversals)')
        self._start_moving(c, d, yaw_rad)
        self._replan_needed = True
        return True

    def _plan_over_memory_on_repeat(self, c: np.ndarray, d: float, yaw_rad: float) -> None:
        """Rule 13: a memoryless path that repeats itself hands the run over to memory mode.

        Back, for the second time, within REPEAT_RADII r of a place passed at least
        REPEAT_PATH_RADII r of path before, going the same way, with the run's least d(C, G)
        not lower by the progress margin since, and no closer look granted nor reversal since
        (rules 3 and 4, the state that changes what the same scan decides): the memoryless
        rules are going round the same way again (a shuttle along a wall, a loop through a
        maze's corridors). From the next scan on the run plans over everything seen (memory
        mode, from an empty memory and rule 4's record of looks begun anew), to the end of
        the run.
        """
        p = self._params
        r = p.effective_radius_m
        repeat = self._path.repeat(c, radius_m=REPEAT_RADII * r,
                                   min_back_m=REPEAT_PATH_RADII * r,
                                   heading_tolerance_rad=REPEAT_HEADING_RAD,
                                   margin_m=p.progress_margin_m)
        if repeat is None:
            return
        self._repeat = repeat
        self._remembered.clear()
        self._graph.clear()
        self._chain, self._replan_needed = None, True
        # Memory mode starts afresh, its closer looks too (rule 4's record; once a run).
        self._looked_at_ways, self._visited = [], VisitedPlaces(p.progress_margin_m)
        self._start_moving(c, d, yaw_rad)
        self._say(f'the path came back a second time to ({repeat.place_xy[0]:.2f}, '
                  f'{repeat.place_xy[1]:.2f}) '
                  f'going the same way after {repeat.back_m:.1f} m, no closer to the goal '
                  f'than {repeat.best_m:.2f} m: planning over memory from here')

    def _recover_from_stall(self, stall: str, c: np.ndarray, d: float, yaw_rad: float) -> None:
        """Rule 6: a stall starts following, reverses it, or re-plans from the last OPAS."""
        target = self._plan.subgoal_xy if self._plan is not None else self._goal
        self._replan_needed = True
        if self._mode is Mode.MOVING_TO_GOAL:
            self._force_follow = True
            self._say(f'stalled ({stall}): following the boundary')
        elif not (self._following and self._reverse(c, d, target, yaw_rad,
                                                    f'stalled ({stall})')):
            self._say(f'stalled ({stall}): re-planning from the last OPAS')
            self._recent_subgoals = []
        self._watch.restart(c, d, self._clock_s, yaw_rad)

    def _leave_following(self, opf, obf, c: np.ndarray, d: float) -> bool:
        """Return True if moving toward the goal would beat d_followed by the margin (Step 4(b)).

        [CG] is safe, or the subgoal that Step 1 would choose from here is closer to the goal
        than d_followed - margin, where d_followed (TangentBug's) is the least distance to the
        goal of d_min and of the followed boundaries' points seen in the episode. So a pocket
        that holds the goal is entered once the goal is seen through its mouth, while a dead
        end that only looks closer than d_min (the inside of a U seen from its mouth) is not.
        """
        p = self._params
        blocked = blocking_boundary(opf, obf, p, c, self._goal)
        if blocked is None:
            return self._clear_by_margin(opf, c)
        target = self._episode.followed_m - p.progress_margin_m
        if target <= 0.0:
            return False
        exits = ExitCache(opf, obf, p, c)   # both sides share one cycle's exits
        pairs = tuple(q for q in (subgoal_pair(opf, obf, p, c, blocked[0], side, exits)
                                  for side in self._strategy_sides()) if not q.closed)
        if not pairs:
            return False
        chosen = self._choose(pairs)       # the subgoal Step 1 would take
        return float(np.hypot(*(chosen.subgoal_xy - self._goal))) < \
            min(target, d - p.progress_margin_m)

    def _clear_by_margin(self, opf: ObstaclePointField, c: np.ndarray) -> bool:
        """Return True if [CG] clears every r + u_i by the exit margin epsilon (rule 5's leave).

        A safe [CG] ends following only with the slack exits keep (``exit_margin_m``: Sec. 5's
        epsilon, plus the noise term when range_noise_sigma_m is set). A lane that grazes a
        point, as [CG] from beside the tip of a pocket's mouth does, is unsafe again on the
        next scan, and following and moving toward the goal took turns every cycle. Where C
        or G itself is nearer than that to a point, that nearness is the slack asked for.
        """
        p, g = self._params, self._goal
        radius = opf.expanded_radius_m(p)
        ends = [p.exit_margin_m]
        for xy in (c, g):
            if opf.size:
                ends.append(float(np.min(np.hypot(*(opf.points_xy - xy).T) - radius)))
        return lane_slack_m(opf, p, c, g) >= min(ends) - LANE_TOLERANCE_M

    # -- planning ------------------------------------------------------------------------
    def _replan(self, opf: ObstaclePointField, obf: BoundaryField, c: np.ndarray, d: float,
                yaw_rad: float, force_follow: bool = False) -> _Plan | None:
        """Return the next plan, switching modes as Alg. 3 says; None when unreachable."""
        p = self._params
        if self._mode is Mode.MOVING_TO_GOAL:
            blocked = blocking_boundary(opf, obf, p, c, self._goal)   # Step 1, eq. 7
            if blocked is None:
                self._plan = _Plan(self._goal.copy(), None, 0.0, c.copy())
                return self._plan
            pairs = self._pairs(opf, obf, c, blocked[0], self._strategy_sides())
            if not isinstance(pairs, tuple):
                return self._closed(pairs)
            chosen = self._choose(pairs)
            self._held_side = chosen.side
            force_follow |= self._force_follow
            self._force_follow = False
            to_goal = float(np.hypot(*(chosen.subgoal_xy - self._goal)))
            if not force_follow and to_goal >= d - p.progress_margin_m:
                corner = corner_detour(opf, p, c, self._goal)              # rule 16
                if corner is not None and \
                        float(np.hypot(*(corner - self._goal))) < d - p.progress_margin_m:
                    self._plan = _Plan(corner, None, 0.0, c.copy())
                    return self._plan
            if force_follow or to_goal >= d - p.progress_margin_m:
                # Fig. 7: the subgoal is not closer to the goal. A way that is closer may be
                # closed only by the uncertainty of far returns: look at it from closer first.
                closer = self._look_closer(opf, c, min(d, to_goal) - p.progress_margin_m)
                if closer is not None:
                    self._say('a way toward the goal is closed only by the uncertainty of far '
                              'returns: approaching to look again')
                    self._plan = closer
                    return closer
                # Step 2: start following. When forced (no real progress), d_min is also what
                # moving toward the goal offered, so that only a better way ends the episode.
                # Following keeps the wall on its side from the first subgoal on (rule 5).
                tracked = subgoal_pair(opf, obf, p, c, blocked[0], chosen.side,
                                       track_toward_xy=self._goal)
                if not tracked.closed:
                    pairs, chosen = (tracked,), tracked
                self._start_following(c, d, chosen.side, chosen.subgoal_xy, yaw_rad,
                                      d_min=min(d, to_goal) if force_follow else None)
                if force_follow and self._reason_time_s != self._clock_s:   # not a stall
                    self._say(f'no progress toward the goal for {p.progress_timeout_s:g} s: '
                              'following the boundary')
            return self._set_plan(opf, obf, c, pairs, chosen)
        closer = self._look_closer(opf, c, min(d, self._d_min) - p.progress_margin_m)
        if closer is not None:   # Step 4(b) toward a way that may open when seen from closer
            self._start_moving(c, d, yaw_rad)
            self._say('a way closer than d_min is closed only by the uncertainty of far '
                      'returns: approaching to look again')
            self._plan = closer
            return closer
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
        pairs = self._pairs(opf, obf, c, b_star, (self._side,), track=True)  # Step 3
        if not isinstance(pairs, tuple):
            return self._closed(pairs)
        closer = self._follow_closer(opf, obf, c, b_star, pairs[0])
        if closer is not None:
            self._say('following: the way on along the boundary is closed only by the '
                      'uncertainty of far returns: approaching to look again')
            self._plan = closer
            return closer
        if self._back_and_forth(pairs[0].subgoal_xy):
            # The subgoals go back and forth between two places (a pocket that occlusion
            # splits into boundaries whose extreme exits face each other): follow the other
            # way from here, d_min kept, while the run's reversals last.
            reverse = RIGHT if self._side == LEFT else LEFT
            other = self._pairs(opf, obf, c, b_star, (reverse,))
            if isinstance(other, tuple) and self._reverse(
                    c, d, other[0].subgoal_xy, yaw_rad, 'subgoals went back and forth'):
                pairs = other
        self._remember_subgoal(pairs[0].subgoal_xy)
        return self._set_plan(opf, obf, c, pairs, pairs[0])

    def _choose(self, pairs: tuple[SubgoalPair, ...]) -> SubgoalPair:
        """Pick the subgoal closer to the goal; the held side wins within the hysteresis.

        Rule 2: the side chosen last holds unless the other side's subgoal is closer to the
        goal by side_hysteresis_m, or the held side is closed (not among ``pairs``).
        """
        def to_goal(q: SubgoalPair) -> float:
            return float(np.hypot(*(q.subgoal_xy - self._goal)))
        best = min(pairs, key=to_goal)
        held = next((q for q in pairs if q.side == self._held_side), None)
        if held is not None and to_goal(held) <= to_goal(best) + self._params.side_hysteresis_m:
            return held
        return best

    def _closed(self, closed: _Closed) -> _Plan | None:
        """Return None for a proven closed set, or the plan of a closer look at the gap."""
        self._say(closed.reason)
        if closed.approach is None:
            return None
        self._plan = closed.approach
        return self._plan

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
        apart = BACK_AND_FORTH_RADII * r
        return (float(np.hypot(*(subgoal_xy - a))) < r and float(np.hypot(*(b - a))) > apart
                and float(np.hypot(*(subgoal_xy - b))) > apart)

    def _strategy_sides(self) -> tuple[int, ...]:
        sides = {'left': (LEFT,), 'right': (RIGHT,), 'closer': (LEFT, RIGHT)}[
            self._params.strategy]
        if self._side_reversed and len(sides) == 1:                    # rule 12
            sides = (RIGHT if sides[0] == LEFT else LEFT,)
        return sides

    def _pairs(self, opf, obf, c, b_star: int, sides,
               track: bool = False) -> tuple[SubgoalPair, ...] | _Closed:
        """Alg. 1/2 for each side from b*; a _Closed when no side is open.

        ``track``: boundary following (rule 5), Step 3 may go into a pocket of b* that holds
        the goal.
        """
        exits = ExitCache(opf, obf, self._params, c)
        toward = self._goal if track else None
        pairs = tuple(subgoal_pair(opf, obf, self._params, c, b_star, side, exits,
                                   track_toward_xy=toward)
                      for side in sides)
        open_pairs = tuple(q for q in pairs if not q.closed)
        return open_pairs if open_pairs else self._closed_verdict(opf, c)

    def _closed_verdict(self, opf: ObstaclePointField, c: np.ndarray) -> _Closed:
        """Rule 4: Step 5's closed set is a verdict only if the scan walls the goal off.

        Far returns carry a large u_i = r_i delta (eq. 2), which can close a gap the robot
        could pass. If the way opens with u = 0, the robot looks closer first (see
        :meth:`_look_closer`). Step 5 also reports a set as closed when the lanes to its exits
        cross the set itself: the way out lies round a corner of B, out of view, which proves
        nothing. So the set counts as closed only when the scan's r-discs wall the goal off
        (:meth:`_walled_off_by`); otherwise the robot turns in place to look again, and the
        stall rule (rule 6) decides what happens next.
        """
        exact = self._exact_subgoal(opf, c)
        if exact is None:
            reason = ('the blocking boundary set is closed, even with every u_i = 0 (no gap '
                      'wide enough for the robot)')
        else:
            plan = self._look_closer(opf, c, math.inf, exact)
            s = exact[0]
            if plan is not None:
                return _Closed(f'the blocking boundary set is closed only by the uncertainty '
                               f'of far returns: approaching to look again at the way toward '
                               f'({s[0]:.2f}, {s[1]:.2f})', plan)
            reason = (f'the blocking boundary set is closed: the way toward ({s[0]:.2f}, '
                      f'{s[1]:.2f}) is closed by the uncertainty of its returns even seen from '
                      f'{float(np.hypot(*(s - c))):.2f} m, as close as is safe')
        if self._walled_off_by(opf.points_xy, c, SCAN_SEPARATION_CELL_RADII,
                               noise_margin_m=opf.noise_margin_m):
            return _Closed(reason)
        # Turn in place to look round (a target behind, within the subgoal tolerance, so
        # that it is re-planned every cycle); a partial scanner's scan memory fills in.
        behind = self._yaw_rad + LOOK_ROUND_RAD
        look = c + LOOK_ROUND_FRACTION * self._params.subgoal_tolerance_m * np.array(
            [math.cos(behind), math.sin(behind)])
        return _Closed('Alg. 1/2 find no exit in view, but the points seen do not wall the goal '
                       'off (the way out may lie round a corner of the blocking set): turning '
                       'to look again', _Plan(look, None, 0.0, c.copy()))

    def _add_view(self, opf: ObstaclePointField, c: np.ndarray) -> bool:
        """Keep this scan's points if C is PROOF_VIEW_SPACING_RADII r from every kept view.

        The last PROOF_VIEWS views of the run are kept (rule 4's proof from several places);
        return True when one was added.
        """
        spacing = PROOF_VIEW_SPACING_RADII * self._params.effective_radius_m
        if opf.size == 0 or any(float(np.hypot(*(v.center_xy - c))) < spacing
                                for v in self._views):
            return False
        # one point per cell of r / 4 (fewer discs can only open a wall)
        view = view_of(opf, self._params, VIEW_CELL_RADII * self._params.effective_radius_m)
        refute(self._views, view, self._params)                              # rule 24
        self._views.append(view)
        del self._views[:-PROOF_VIEWS]
        return True

    def _wall_of_views(self, c: np.ndarray) -> str | None:
        """Rule 4 from several places: the reason if the points of the kept views wall G off.

        A wall whose ends a single scan sees only at grazing angles (too sparse for eq. 4 to
        join) is seen whole from near each end; the points together prove it.
        """
        if len(self._views) < 2:
            return None
        # rule 24: only the returns no other view saw through
        points = np.vstack([v.counted_xy for v in self._views])
        margins = None if any(v.noise_margin_m is None for v in self._views) else \
            np.concatenate([v.counted_noise_margin_m for v in self._views])
        # discs of the body alone: the body cannot pass, whatever the safety clearance, and
        # the noise of many scans together has that clearance more to close a gap with
        if not self._walled_off_by(points, c, VIEW_PROOF_CELL_RADII,
                                   self._params.body_radius_m, margins):
            return None
        return (f'the returns seen from {len(self._views)} places along the way wall the goal '
                'off (a closed chain of overlapping discs of the body radius separates the '
                'robot from it)')

    def _walled_off_by(self, points_xy: np.ndarray, c: np.ndarray,
                       cell_radii: float = SEPARATION_CELL_RADII,
                       radius_m: float | None = None,
                       noise_margin_m: np.ndarray | None = None) -> bool:
        """Return True if discs round the points separate C from the goal (separation.py).

        The discs have radius ``radius_m`` (default r: those of every u_i = 0) less the range
        noise margin (a return may lie 3 sigma short): each return's own (``noise_margin_m``,
        rule 9's k sigma / sqrt(n) of the readings averaged) or else one reading's; all
        shrunk if need be to keep C and G outside them. A smaller disc can only open a wall,
        so a True is a proof.
        """
        p, g = self._params, self._goal
        if points_xy.shape[0] == 0:
            return False
        nearest = min(float(np.min(np.hypot(*(points_xy - c).T))),
                      float(np.min(np.hypot(*(points_xy - g).T))))
        radius_m = p.effective_radius_m if radius_m is None else radius_m
        outside = nearest * (1.0 - DISC_MARGIN)
        margin = p.range_noise_margin_m if noise_margin_m is None else noise_margin_m
        radii = np.minimum(radius_m - margin, outside)
        # gathering cells as wide as the discs of one margin for all, or of none
        cell_m = cell_radii * min(radius_m - (margin if noise_margin_m is None else 0.0),
                                  outside)
        return cell_m > 0.0 and separated(points_xy, radii, c, g, cell_m)

    def _exact_subgoal(self, opf: ObstaclePointField,
                       c: np.ndarray) -> tuple[np.ndarray, np.ndarray | None] | None:
        """Return Step 1's subgoal and OPAS as if every u_i were 0; None if closed even then.

        The subgoal is the goal itself when [CG] is safe for r alone (its OPAS is then None).
        """
        p, g = self._params, self._goal
        exact, exact_obf = _without_uncertainty(opf, p)
        blocked = blocking_boundary(exact, exact_obf, p, c, g)
        if blocked is None:
            return g.copy(), None
        exits = ExitCache(exact, exact_obf, p, c)
        pairs = [q for q in (subgoal_pair(exact, exact_obf, p, c, blocked[0], side, exits)
                             for side in self._strategy_sides()) if not q.closed]
        if not pairs:
            return None
        q = self._choose(tuple(pairs))
        return q.subgoal_xy, exact.points_xy[q.obstacle_index].copy()

    def _follow_closer(self, opf: ObstaclePointField, obf: BoundaryField, c: np.ndarray,
                       b_star: int, pair: SubgoalPair) -> _Plan | None:
        """Rule 4 while following: Step 3's way on, closed only by the uncertainty of far returns.

        A boundary that joins B (Step 10) only because far returns' u_i = r_i delta close its
        gap to b* turns following back the way it came: a corridor seen along its length looks
        closed at its far end. When Step 3 with every u_i = 0, from the same extreme point of
        b*, keeps that boundary out of B, the robot drives along [C S0] as far as the lane
        with the real u_i is safe and looks again from there (each look nearer by the
        progress margin than the last, as for Step 1's way: :meth:`_closer_look`).
        """
        if len(pair.blocking_set) < 2:
            return None
        p, side = self._params, self._side
        exact, exact_obf = _without_uncertainty(opf, p)
        start = boundary_exits(opf, obf, p, c, b_star)[0 if side == LEFT else 1].obstacle_index
        q = subgoal_pair(exact, exact_obf, p, c, int(exact_obf.labels[start]), side,
                         track_toward_xy=self._goal)
        if q.closed or segment_is_safe(opf, p, c, q.subgoal_xy):
            return None
        joined = np.isin(obf.labels, pair.blocking_set) & ~np.isin(exact_obf.labels,
                                                                   q.blocking_set)
        if not joined.any():
            return None
        anchor = exact.points_xy[q.obstacle_index].copy()
        reach = _farthest_safe(lambda a, b: segment_is_safe(opf, p, a, b), c, q.subgoal_xy,
                               back_off_m=p.effective_radius_m)
        if float(np.hypot(*(reach - c))) <= p.subgoal_tolerance_m or not self._closer_look(
                anchor, float(np.hypot(*(c - anchor))), float(np.hypot(*(reach - anchor)))):
            return None
        return _Plan(reach, anchor, 0.0, c.copy())

    def _look_closer(self, opf: ObstaclePointField, c: np.ndarray, bound_m: float,
                     exact=None) -> _Plan | None:
        """Rule 4: approach a way toward the goal that only the uncertainty of far returns closes.

        ``exact`` is :meth:`_exact_subgoal` (computed here when not given). When its subgoal
        S0 is closer to the goal than ``bound_m`` and [C S0] is not safe with the real u_i, the
        plan drives along [C S0] as far as the lane with the real u_i is safe, to look again
        from there, where u_i = r_i delta is smaller. A way that cannot be approached any
        further is remembered as looked at, and not approached again in this run.
        """
        p = self._params
        exact = self._exact_subgoal(opf, c) if exact is None else exact
        if exact is None:
            return None
        s, anchor = exact
        if float(np.hypot(*(s - self._goal))) >= bound_m:
            return None
        key = np.array(s if anchor is None else anchor, dtype=float)
        reach = _farthest_safe(lambda a, b: segment_is_safe(opf, p, a, b), c, s,
                               back_off_m=p.effective_radius_m)
        if float(np.hypot(*(reach - c))) <= p.subgoal_tolerance_m:
            reach = c                          # no closer look is possible from here
        if not self._closer_look(key, float(np.hypot(*(c - key))),
                                 float(np.hypot(*(reach - key)))) or reach is c:
            return None
        return _Plan(reach, anchor, 0.0, c.copy())

    def _closer_look(self, key: np.ndarray, seen_m: float, target_m: float) -> bool:
        """Record how near a way (its obstacle point or gap, within rho) was seen from.

        ``seen_m`` is the distance it is seen from now, ``target_m`` the distance an approach
        would see it from. Return True only if that is nearer, by progress_margin_m, than every
        look at the same way so far and than the robot has been to it in this run (the places
        visited, ``VisitedPlaces``: an approach that got there, or a pass by it, was a look
        from there). Each way is approached while that makes progress, so looking closer
        cannot go on for ever (each run keeps its own record).
        """
        p = self._params
        best = min(seen_m, self._visited.nearest_m(key))
        for k, (xy, looked_m) in enumerate(self._looked_at_ways):
            if float(np.hypot(*(key - xy))) < p.rho_m:
                best = min(best, looked_m)
                self._looked_at_ways[k] = (xy, best)
                break
        else:
            self._looked_at_ways.append((key, best))
        granted = target_m < best - p.progress_margin_m
        self._looks_granted += granted
        return granted

    def _set_plan(self, opf: ObstaclePointField, obf: BoundaryField, c: np.ndarray, pairs,
                  chosen: SubgoalPair) -> _Plan:
        if self._episode is not None:       # d_followed: the blocking set B is followed
            self._episode.saw_boundary(opf.points_xy[np.isin(obf.labels, chosen.blocking_set)])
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
            step_xy = c + away * RECOVERY_STEP_RADII * p.effective_radius_m
            ahead = (opf.points_xy - c) @ away > 0.0
            clear = not (ahead & (lane_distances(opf.points_xy, c, step_xy)
                                  < p.body_radius_m)).any()
            v = RECOVERY_SPEED_FRACTION * p.max_linear_speed_mps
            if abs(error) > p.heading_tolerance_rad or not opf.in_view(heading, VIEW_MARGIN_RAD):
                command = VelocityCommand(0.0, RECOVERY_TURN_GAIN * error)
            elif clear:
                command = VelocityCommand(v, 0.0)
        self._reason = 'a return lies closer than r: moving away'
        command = limit(command, self._command, p, dt_s)
        return self._output(command, opf, obf, d, False)

    def _look_again_at_contact(self, opf, obf, d: float) -> NavigatorOutput:
        """Rule 22: stop for one scan on a contact that the range noise alone may explain.

        A return inside the contact radius by less than its noise term enters contact
        recovery only when the next scan has one too (or one deeper than its noise): two such
        tails in a row are as rare as the square of one. Meanwhile the robot stops, which is
        safe whatever the return is; at most one scan in a row is held so.
        """
        self._contact_look_cycle = self._cycle
        self._say(CONTACT_LOOK_REASON)
        return self._output(STOP, opf, obf, d, False)

    def _verdict(self, reason: str, opf, obf, d: float) -> NavigatorOutput:
        """Rule 4: end the run as unreachable once VERDICT_SCANS scans in a row agree.

        Until then the robot stands still and looks again, and the status says so. Over
        memory, the scans a bounded search spans in between carry the streak over.
        """
        agreed = self._verdict_scans + 1 if self._verdict_cycle == self._cycle - 1 else 1
        self._verdict_scans, self._verdict_cycle = agreed, self._cycle
        if agreed >= VERDICT_SCANS:
            return self._finish(Mode.UNREACHABLE, reason, opf, obf, d)
        self._plan = None
        self._say(f'{reason}: looking again ({agreed} of {VERDICT_SCANS} scans agree)')
        return self._output(limit(STOP, self._command, self._params, 0.0), opf, obf, d, False)

    def _say(self, reason: str) -> None:
        """Set the status reason for an event of this cycle (shown until the next re-plan)."""
        self._reason, self._reason_time_s = reason, self._clock_s

    def _finish(self, mode: Mode, reason: str, opf, obf, d: float) -> NavigatorOutput:
        self._mode, self._reason = mode, reason
        return self._output(STOP, opf, obf, d, False)

    def _output(self, command: VelocityCommand, opf, obf, d: float,
                replanned: bool) -> NavigatorOutput:
        self._command = command
        plan = None if self._mode is Mode.CONTACT else self._plan
        if plan is not None and self._mode in (Mode.MOVING_TO_GOAL, Mode.FOLLOWING_LEFT,
                                               Mode.FOLLOWING_RIGHT):
            event = self._reason_time_s == self._clock_s
            if (replanned and not event and self._reason != BLIND_REASON) or \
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
            replanned=replanned,
            chain_xy=None if self._chain is None or self._mode is not Mode.MOVING_TO_GOAL
            else np.vstack((opf.center_xy, self._chain)),
            memory_xy=self._remembered.points_xy if self.plans_over_memory else None)


def _without_uncertainty(opf: ObstaclePointField,
                         params: PlannerParams) -> tuple[ObstaclePointField, BoundaryField]:
    """Return the same points with every u_i = 0, and their boundaries (rule 4's view).

    Built once per field: a following cycle asks for it in Step 4(b) and again in Step 3.
    """
    def compute():
        exact = replace(opf, uncertainty_m=np.zeros_like(opf.uncertainty_m), _derived={})
        return exact, build_boundary_field(exact, params)
    return opf.derived(('without_uncertainty', params.rho_m), compute)


def _farthest_along(is_safe: Callable[[np.ndarray, np.ndarray], bool], c: np.ndarray,
                    waypoints_xy: np.ndarray, back_off_m: float = 0.0) -> np.ndarray:
    """Return the point Q of the polyline C, W_1, W_2, .. farthest along it with [CQ] safe.

    The polyline is a chain planned with u = 0; Q is where the straight lane from C with the
    real u_i ends, ``back_off_m`` short of it (see :func:`_farthest_safe`).
    """
    start = c
    for w in waypoints_xy:
        if not is_safe(c, w):
            low, high = 0.0, 1.0            # along [start, w], with the lane from C
            for _ in range(APPROACH_BISECTIONS):
                mid = 0.5 * (low + high)
                if is_safe(c, start + mid * (w - start)):
                    low = mid
                else:
                    high = mid
            q = start + low * (w - start)
            length = float(np.hypot(*(q - c)))
            return c + max(1.0 - back_off_m / max(length, 1e-9), 0.0) * (q - c)
        start = w
    return np.array(start, dtype=float)


def _joined(graph: SubgoalGraph, params: PlannerParams, c: np.ndarray,
            opf: ObstaclePointField, chain: np.ndarray) -> np.ndarray | None:
    """Return the part S_k .. G of a chain planned from an earlier C to drive from C now.

    The cheapest node S_k (|C S_k| plus the chain after it) whose lane from C is safe for the
    memory and the scan; None if none. Only [C S_k] is driven: the later lanes are checked
    again as every chain's are, when new points near them come in (a chain whose later lanes
    had to hold too was refused for ever in noise, which adds points every scan).
    """
    after = np.concatenate((np.cumsum(np.hypot(*np.diff(chain, axis=0).T)[::-1])[::-1], [0.0]))
    cost = np.hypot(chain[:, 0] - c[0], chain[:, 1] - c[1]) + after
    for k in np.argsort(cost, kind='stable'):
        if graph.segment_is_safe(c, chain[k], params, c, opf):
            return chain[k:]
    return None


def _check_pose(pose: Pose2D, dt_s: float) -> None:
    """Refuse a non-finite pose or period with a clear error (the wrappers stop the robot)."""
    if not (math.isfinite(pose.x_m) and math.isfinite(pose.y_m)
            and math.isfinite(pose.yaw_rad) and math.isfinite(dt_s)):
        raise ValueError(f'pose and dt_s must be finite, got {pose}, dt_s={dt_s}')


def _farthest_safe(is_safe: Callable[[np.ndarray, np.ndarray], bool], c: np.ndarray,
                   s: np.ndarray, back_off_m: float = 0.0) -> np.ndarray:
    """Return the point of [CS] farthest from C whose lane from C is safe (Sec. 3).

    ``is_safe(a, b)`` checks a lane. Where the lane to S itself is unsafe, the point is
    ``back_off_m`` short of the first unsafe one, so that the next scan's sampling does not
    make the lane unsafe at once.
    """
    if is_safe(c, s):
        return np.array(s, dtype=float)
    low, high = 0.0, 1.0
    for _ in range(APPROACH_BISECTIONS):
        mid = 0.5 * (low + high)
        if is_safe(c, c + mid * (s - c)):
            low = mid
        else:
            high = mid
    length = float(np.hypot(*(s - c)))
    return c + max(low - back_off_m / max(length, 1e-9), 0.0) * (s - c)


def _describe(mode: Mode) -> str:
    return {Mode.MOVING_TO_GOAL: 'moving toward the goal',
            Mode.FOLLOWING_LEFT: 'following the blocking boundary on the left',
            Mode.FOLLOWING_RIGHT: 'following the blocking boundary on the right'}[mode]
