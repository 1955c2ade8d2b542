"""The closed loop: scan the world, step the planner, drive the robot, until an outcome.

One control cycle per scan (``control_period_s``, 10 Hz by default, as a SICK scanner
delivers): the laser scans the true pose, the navigator (Alg. 3) returns a command, the robot
integrates it on the exact arc for one period and checks its disc against the world. The run
ends when the navigator reports the goal reached or unreachable, when the robot's disc touches
an obstacle (outcome ``collision``), or at ``max_time_s`` (outcome ``timeout``).

The planner is the Navigator by default; any object with the :class:`Planner` interface
(``set_goal``, ``step`` returning a NavigatorOutput, ``mode``) runs in the same loop, with the
same laser, robot and limits: the bench's baselines do.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
import time
from typing import Callable, Protocol

import numpy as np

from nav_subgoal.planner.navigator import Navigator
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.sim.laser import LaserModel, LaserSettings
from nav_subgoal.sim.robot import DiffDriveRobot
from nav_subgoal.sim.world import World, WorldError
from nav_subgoal.planner.types import json_numbers, LaserScan, Mode, NavigatorOutput, Pose2D

OUTCOMES = ('reached', 'unreachable', 'collision', 'timeout')
JSON_KEYS = ('outcome', 'reason', 'path_length_m', 'time_s', 'cycles', 'subgoals',
             'min_clearance_m', 'planner_ms_median', 'planner_ms_p99', 'mode_changes')


class Planner(Protocol):
    """What the closed loop drives: the Navigator's interface."""

    @property
    def mode(self) -> Mode:
        """Return the current mode (GOAL_REACHED and UNREACHABLE end a run)."""

    def set_goal(self, x_m: float, y_m: float) -> None:
        """Start a run toward (x, y) in the odom frame."""

    def step(self, scan: LaserScan, pose: Pose2D, dt_s: float) -> NavigatorOutput:
        """Process one scan taken at ``pose`` and return the decision and command."""


@dataclass
class Snapshot:
    """What one cycle saw and decided, kept for plots (Fig. 9-11)."""

    cycle: int
    time_s: float
    pose: Pose2D
    output: NavigatorOutput


@dataclass
class RunResult:
    """The outcome and figures of one closed-loop run (the JSON keys of ``nav-subgoal sim``)."""

    outcome: str
    reason: str
    path_length_m: float
    time_s: float
    cycles: int
    subgoals: int
    min_clearance_m: float
    planner_ms_median: float
    planner_ms_p99: float
    mode_changes: int
    contacts: int = 0
    world: str = ''
    strategy: str = ''
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    goal: tuple[float, float] = (0.0, 0.0)
    final_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    final_mode: str = ''
    trajectory: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)), repr=False)
    subgoal_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    modes: list[tuple[float, str]] = field(default_factory=list, repr=False)
    snapshots: dict[str, Snapshot] = field(default_factory=dict, repr=False)
    cpu_s: float = 0.0
    max_range_m: float = math.inf
    params: PlannerParams | None = field(default=None, repr=False)
    planner: str = 'nav_subgoal'
    planner_ms: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)

    def to_dict(self) -> dict:
        """Return the JSON summary: the issue's keys first, then a few more."""
        out = {key: getattr(self, key) for key in JSON_KEYS}
        out.update(contacts=self.contacts, world=self.world, strategy=self.strategy,
                   start=list(self.start), goal=list(self.goal),
                   final_pose=list(self.final_pose), final_mode=self.final_mode,
                   cpu_s=self.cpu_s, max_range_m=self.max_range_m, memory=self.memory)
        return json_numbers(out)

    @property
    def memory(self) -> bool:
        """Return True if the run planned over memory (PlannerParams.memory)."""
        return bool(self.params is not None and self.params.memory)

    def summary_line(self) -> str:
        """Return the one-line summary printed at the end of a run."""
        mode = f'{self.strategy}, memory' if self.memory else self.strategy
        return (f'{self.world} [{mode}]: {self.outcome} ({self.reason}) after '
                f'{self.time_s:.1f} s, path {self.path_length_m:.2f} m, {self.cycles} cycles, '
                f'{self.subgoals} subgoals, {self.mode_changes} mode changes, '
                f'min clearance {self.min_clearance_m:.3f} m, contacts {self.contacts}, '
                f'planner {self.planner_ms_median:.2f}/{self.planner_ms_p99:.2f} ms '
                f'(median/p99)')


def run_closed_loop(world: World, params: PlannerParams, laser_settings: LaserSettings, *,
                    max_time_s: float = 300.0, seed: int | None = 0,
                    start: Pose2D | None = None, goal: tuple[float, float] | None = None,
                    control_period_s: float = 0.1, stop_on_contact: bool = True,
                    keep_cycles: tuple[int, ...] = (),
                    progress: Callable[[str], None] | None = None,
                    progress_every_s: float = 10.0, planner: Planner | None = None,
                    planner_timer: Callable[[], float] = time.perf_counter) -> RunResult:
    """Drive the navigator in ``world`` until it reaches the goal, gives up, touches or times out.

    The laser's mounting pose is passed to the planner (params.laser_*), as on the robot (Sec.
    8: the sensor is off the robot's centre). Snapshots of the first cycle, of the first cycle
    with a blocking boundary set (Fig. 11), of the last cycle and of ``keep_cycles`` are kept
    for plots. ``planner`` replaces the Navigator (it must be built for ``params``: the robot
    radius, speed limits and accelerations of the run); ``planner_timer`` is the clock of the
    planner's time per cycle (time.thread_time gives CPU time).
    """
    if not (max_time_s > 0 and math.isfinite(max_time_s)):
        raise ValueError(f'max_time_s: must be a positive number, got {max_time_s!r}')
    if not control_period_s > 0:
        raise ValueError(f'control_period_s: must be > 0, got {control_period_s!r}')
    start = start if start is not None else world.start
    goal = goal if goal is not None else world.goal
    if goal is None:
        raise WorldError(world.source, 'goal', 'the world has no goal: give one (--goal X Y)')
    if not bool(world.contains(np.asarray(goal, dtype=float))[0]):
        raise WorldError(world.source, 'goal', f'{list(goal)} is outside the world bounds')
    world.check_start(start, params.body_radius_m)
    params = params.with_changes(laser_x_m=laser_settings.mount_x_m,
                                 laser_y_m=laser_settings.mount_y_m,
                                 laser_yaw_rad=laser_settings.mount_yaw_rad)
    navigator = planner if planner is not None else Navigator(params)
    navigator.set_goal(float(goal[0]), float(goal[1]))
    laser = LaserModel(laser_settings, seed=seed)
    robot = DiffDriveRobot(params.body_radius_m, start)
    cpu0 = time.process_time()
    trajectory = [(start.x_m, start.y_m, start.yaw_rad)]
    planner_ms: list[float] = []
    subgoal_points: list[np.ndarray] = []
    modes: list[tuple[float, str]] = [(0.0, navigator.mode.value)]
    snapshots: dict[str, Snapshot] = {}
    last_subgoal: np.ndarray | None = None
    goal_xy = np.asarray(goal, dtype=float)
    min_clearance = float(world.clearance(start.xy)[0]) - params.body_radius_m
    mode_changes = 0
    outcome, reason = 'timeout', f'no outcome within {max_time_s:g} s'
    cycles = 0
    t = 0.0
    next_progress = progress_every_s
    n_max = int(math.ceil(max_time_s / control_period_s - 1e-9))
    output: NavigatorOutput | None = None
    for cycle in range(n_max + 1):
        pose = robot.pose
        scan = laser.scan(world, pose, stamp_s=t)
        tic = planner_timer()
        output = navigator.step(scan, pose, control_period_s)
        planner_ms.append(1e3 * (planner_timer() - tic))
        cycles += 1
        if output.mode.value != modes[-1][1]:
            modes.append((t, output.mode.value))
            mode_changes += 1
        snap = Snapshot(cycle, t, pose, output)
        snapshots.setdefault('first', snap)
        snapshots['last'] = snap
        if output.blocking_set and 'first_blocked' not in snapshots:
            snapshots['first_blocked'] = snap
        if cycle in keep_cycles:
            snapshots[f'cycle_{cycle}'] = snap
        sub = output.subgoal_xy
        if sub is not None and (last_subgoal is None or
                                float(np.hypot(*(sub - last_subgoal))) > 1e-6):
            last_subgoal = np.asarray(sub, dtype=float).copy()
            if float(np.hypot(*(last_subgoal - goal_xy))) > 1e-6:
                subgoal_points.append(last_subgoal)
        if output.mode is Mode.GOAL_REACHED:
            outcome, reason = 'reached', output.reason
            break
        if output.mode is Mode.UNREACHABLE:
            outcome, reason = 'unreachable', output.reason
            break
        if cycle == n_max:
            break
        contact = robot.step(output.command, control_period_s, world)
        t = (cycle + 1) * control_period_s
        p = robot.pose
        trajectory.append((p.x_m, p.y_m, p.yaw_rad))
        min_clearance = min(min_clearance,
                            float(world.clearance(p.xy)[0]) - params.body_radius_m)
        if contact and stop_on_contact:
            outcome = 'collision'
            reason = (f'the robot disc touched an obstacle at ({p.x_m:.3f}, {p.y_m:.3f}) in '
                      f'mode {output.mode.value}')
            break
        if progress is not None and t >= next_progress - 1e-9:
            next_progress += progress_every_s
            d = float(np.hypot(*(p.xy - goal_xy)))
            progress(f't={t:6.1f} s  pose=({p.x_m:6.2f}, {p.y_m:6.2f}, {p.yaw_rad:+.2f})  '
                     f'{output.mode.value}  d_goal={d:.2f} m  subgoals={len(subgoal_points)}')
    if outcome == 'timeout':
        reason = (f'no outcome within {max_time_s:g} s (mode '
                  f'{output.mode.value if output else "none"})')
    ms = np.asarray(planner_ms) if planner_ms else np.zeros(1)
    final = robot.pose
    return RunResult(
        outcome=outcome, reason=reason, path_length_m=robot.distance_m, time_s=t,
        cycles=cycles, subgoals=len(subgoal_points), min_clearance_m=min_clearance,
        planner_ms_median=float(np.median(ms)), planner_ms_p99=float(np.percentile(ms, 99)),
        mode_changes=mode_changes, contacts=robot.contacts,
        world=world.name or (world.source.stem if world.source else ''),
        strategy=params.strategy, start=(start.x_m, start.y_m, start.yaw_rad),
        goal=(float(goal_xy[0]), float(goal_xy[1])),
        final_pose=(final.x_m, final.y_m, final.yaw_rad),
        final_mode=output.mode.value if output else '',
        trajectory=np.asarray(trajectory),
        subgoal_points=np.asarray(subgoal_points).reshape(-1, 2),
        modes=modes, snapshots=snapshots, cpu_s=time.process_time() - cpu0,
        max_range_m=laser_settings.max_range_m, params=params,
        planner=str(getattr(navigator, 'name', 'nav_subgoal')),
        planner_ms=np.asarray(planner_ms, dtype=np.float32))


def params_for_world(world: World, base: PlannerParams | None = None,
                     **overrides) -> PlannerParams:
    """Return PlannerParams with the world's robot settings, then ``overrides``, applied."""
    params = base if base is not None else PlannerParams()
    changes = dict(world.robot)
    changes.update({k: v for k, v in overrides.items() if v is not None})
    return params.with_changes(**changes) if changes else params


def laser_for_world(world: World, **overrides) -> LaserSettings:
    """Return LaserSettings with the world's laser settings, then ``overrides``, applied."""
    settings = dict(world.laser)
    settings.update({k: v for k, v in overrides.items() if v is not None})
    return LaserSettings(**settings)
