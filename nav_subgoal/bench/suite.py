"""Run the bench: every planner on every world of the suite, in parallel, in the same closed loop.

Two phases, both spread over a pool of worker processes: the worlds are drawn and labelled
(worlds.generate_case), then every (world, planner) pair runs through
sim.runner.run_closed_loop with the family's robot, laser, speed, goal tolerance and time limit.
A run gives a small record (outcome, lengths, times, the planner's CPU per cycle); the worker
draws the failure plot itself when asked, so no run's snapshots cross processes.

The nav_subgoal variants are parameter overrides of PlannerParams (NAV_VARIANTS): a variant is
one line. The baselines are other planner objects with the Navigator's interface (BASELINES).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import multiprocessing
import os
from pathlib import Path
import sys
import time
from typing import Callable


from nav_subgoal.bench.baselines import BASELINES
from nav_subgoal.bench.records import RunRecord, SuiteResult
from nav_subgoal.bench.report import plot_failure
from nav_subgoal.bench.worlds import BenchCase, Family, FAMILIES, generate_case, suite_plan
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.sim.laser_settings import LaserSettings
from nav_subgoal.sim.runner import RunResult, run_closed_loop

# The nav_subgoal variants: PlannerParams overrides, one line each.
NAV_VARIANTS: dict[str, dict] = {
    'nav_subgoal-left': {'strategy': 'left'},
    'nav_subgoal-right': {'strategy': 'right'},
    'nav_subgoal-closer': {'strategy': 'closer'},
    'nav_subgoal-memory': {'memory': True, 'strategy': 'left'},  # as in the README's tables
}


def planner_names() -> list[str]:
    """Return every planner the bench knows, nav_subgoal variants first."""
    return list(NAV_VARIANTS) + list(BASELINES)


def case_params(case: BenchCase, fam: Family, base_changes: dict | None = None) -> PlannerParams:
    """Return the PlannerParams of the family's robot (the world's robot keys on top).

    ``base_changes`` (a user's parameter file, ``-p``) apply first: the robot is the bench's.
    """
    changes = {**fam.robot(), **case.world.robot}
    return PlannerParams().with_changes(**(base_changes or {})).with_changes(**changes)


def case_laser(case: BenchCase, fam: Family) -> LaserSettings:
    """Return the LaserSettings of the family's laser (the world's laser keys on top)."""
    return LaserSettings(**{**fam.laser, **case.world.laser})


def variant_params(params: PlannerParams, planner: str, laser: LaserSettings, *,
                   tell_noise: bool = False) -> PlannerParams:
    """Return a nav_subgoal variant's parameters: its overrides, and the noise if told."""
    params = params.with_changes(**NAV_VARIANTS[planner])
    if tell_noise:
        params = params.with_changes(range_noise_sigma_m=laser.noise_sigma_m)
    return params


def mounted_params(params: PlannerParams, laser: LaserSettings) -> PlannerParams:
    """Return the params with the laser's mount: what a planner built outside the runner needs."""
    return params.with_changes(laser_x_m=laser.mount_x_m, laser_y_m=laser.mount_y_m,
                               laser_yaw_rad=laser.mount_yaw_rad)


def case_time_limit_s(case: BenchCase, fam: Family) -> float:
    """Return a case's time limit: its own (a user world's meta), else its family's."""
    return float(case.meta.get('max_time_s', fam.max_time_s))


def run_case(case: BenchCase, fam: Family, planner: str, *, keep_result: bool = False,
             tell_noise: bool = False,
             nav_changes: dict | None = None) -> tuple[RunRecord, RunResult | None]:
    """Run one planner on one world; return its record (and the full result if asked).

    With ``tell_noise`` the nav_subgoal variants are set up for the laser's range noise
    (``range_noise_sigma_m`` = its sigma), as the README tells a user with a noisy scanner to.
    ``nav_changes``: PlannerParams values for the nav_subgoal variants, under the family's
    robot and the variant's own.
    """
    params = case_params(case, fam)
    laser = case_laser(case, fam)
    obj = None
    if planner in NAV_VARIANTS:
        params = variant_params(case_params(case, fam, nav_changes), planner, laser,
                                tell_noise=tell_noise)
    elif planner in BASELINES:
        obj = BASELINES[planner](mounted_params(params, laser), case.world.bounds)
    else:
        raise ValueError(f'unknown planner {planner!r} (known: {", ".join(planner_names())})')
    result = run_closed_loop(case.world, params, laser, max_time_s=case_time_limit_s(case, fam),
                             seed=case.noise_seed, control_period_s=fam.control_period_s,
                             planner=obj, planner_timer=time.thread_time)
    record = RunRecord(planner=planner, family=case.family, case_id=case.case_id,
                       expected=case.expected, outcome=result.outcome, reason=result.reason,
                       path_length_m=result.path_length_m, time_s=result.time_s,
                       optimum_m=case.optimum_m, max_speed_mps=params.max_linear_speed_mps,
                       contacts=result.contacts, cycles=result.cycles,
                       planner_ms=result.planner_ms, cpu_s=result.cpu_s)
    return record, (result if keep_result else None)


@dataclass
class SuiteConfig:
    """The options of one bench run."""

    quick: bool = False
    seed: int = 0
    jobs: int = 0                      # 0: every core
    planners: list[str] | None = None
    families: list[str] | None = None
    failures_dir: Path | None = None
    extra_cases: list[BenchCase] = field(default_factory=list)
    extra_families: dict[str, Family] = field(default_factory=dict)
    progress: bool = True
    tell_noise: bool = False           # nav_subgoal gets range_noise_sigma_m = the laser's
    # PlannerParams values for the nav_subgoal variants (a parameter file, -p)
    nav_changes: dict = field(default_factory=dict)


class ProgressBar:
    """A one-line progress bar on stderr (a line every 10 % when stderr is not a terminal)."""

    def __init__(self, total: int, label: str, enabled: bool = True, width: int = 30):
        self.total, self.label, self.enabled, self.width = max(total, 1), label, enabled, width
        self.done = 0
        self.t0 = time.monotonic()
        self.tty = sys.stderr.isatty()
        self._last_tenth = -1

    def update(self, n: int = 1) -> None:
        """Count n more finished items and redraw."""
        self.done += n
        if not self.enabled:
            return
        frac = self.done / self.total
        tenth = int(frac * 10)
        if not self.tty and tenth == self._last_tenth and self.done < self.total:
            return
        self._last_tenth = tenth
        filled = int(round(frac * self.width))
        elapsed = time.monotonic() - self.t0
        eta = elapsed / frac - elapsed if frac > 0 else 0.0
        line = (f'{self.label} [{"#" * filled}{"." * (self.width - filled)}] '
                f'{self.done}/{self.total} {elapsed:5.0f} s elapsed, ~{eta:4.0f} s left')
        end = '' if self.tty and self.done < self.total else '\n'
        print(('\r' if self.tty else '') + line, end=end, file=sys.stderr, flush=True)


def _generate(item: tuple[str, int, int]):
    family, index, seed = item
    try:
        return generate_case(family, index, seed)
    except RuntimeError as error:
        return str(error)


_WORKER_FAMILIES: dict[str, Family] = {}


def _init_worker(families: dict[str, Family]) -> None:
    _WORKER_FAMILIES.clear()
    _WORKER_FAMILIES.update(families)


def _run(item: tuple[BenchCase, str, str | None, bool, dict]) -> RunRecord:
    case, planner, failures_dir, tell_noise, nav_changes = item
    fam = _WORKER_FAMILIES.get(case.family) or FAMILIES[case.family]
    record, result = run_case(case, fam, planner, keep_result=failures_dir is not None,
                              tell_noise=tell_noise, nav_changes=nav_changes)
    if failures_dir is not None and not record.success:
        record.failure_plot = str(plot_failure(case, fam, record, result, Path(failures_dir)))
    return record


def _map(fn: Callable, items: list, jobs: int, bar: ProgressBar,
         families: dict[str, Family]) -> list:
    """Apply fn to items in a process pool (in this process with jobs == 1), unordered."""
    out = []
    if jobs <= 1 or len(items) <= 1:
        _init_worker(families)
        for item in items:
            out.append(fn(item))
            bar.update()
        return out
    method = 'fork' if 'fork' in multiprocessing.get_all_start_methods() else None
    ctx = multiprocessing.get_context(method)
    with ctx.Pool(jobs, initializer=_init_worker, initargs=(families,)) as pool:
        for value in pool.imap_unordered(fn, items, chunksize=1):
            out.append(value)
            bar.update()
    return out


def run_suite(cfg: SuiteConfig) -> SuiteResult:
    """Draw the suite, run every planner on it, return the records."""
    t0 = time.monotonic()
    jobs = cfg.jobs if cfg.jobs and cfg.jobs > 0 else (os.cpu_count() or 1)
    planners = cfg.planners or planner_names()
    for name in planners:
        if name not in NAV_VARIANTS and name not in BASELINES:
            raise ValueError(f'unknown planner {name!r} (known: {", ".join(planner_names())})')
    for name in cfg.families or ():
        if name not in FAMILIES:
            raise ValueError(f'unknown family {name!r} (known: {", ".join(FAMILIES)})')
    PlannerParams().with_changes(**cfg.nav_changes)      # a bad value: its error, before any run
    families = {**FAMILIES, **cfg.extra_families}
    plan = suite_plan(cfg.quick, cfg.families)
    bar = ProgressBar(len(plan), 'worlds', cfg.progress)
    made = _map(_generate, [(f, i, cfg.seed) for f, i in plan], jobs, bar, families)
    skipped = [m for m in made if isinstance(m, str)]
    order = {name: k for k, name in enumerate(families)}
    cases = sorted((m for m in made if not isinstance(m, str)),
                   key=lambda c: (order[c.family], c.index))
    cases += cfg.extra_cases
    generate_s = time.monotonic() - t0
    if cfg.failures_dir is not None:
        Path(cfg.failures_dir).mkdir(parents=True, exist_ok=True)
    failures = str(cfg.failures_dir) if cfg.failures_dir is not None else None
    # Longest runs first (the time limit is a fair proxy), so that the pool ends together.
    items = sorted(((c, p, failures, cfg.tell_noise, cfg.nav_changes)
                    for c in cases for p in planners),
                   key=lambda it: -case_time_limit_s(it[0], families[it[0].family]))
    bar = ProgressBar(len(items), 'runs  ', cfg.progress)
    records = _map(_run, items, jobs, bar, families)
    rank = {c.case_id: k for k, c in enumerate(cases)}
    prank = {p: k for k, p in enumerate(planners)}
    records.sort(key=lambda r: (prank[r.planner], rank[r.case_id]))
    return SuiteResult(records=records, cases=cases, families=families, planners=planners,
                       wall_s=time.monotonic() - t0, generate_s=generate_s, skipped=skipped)
