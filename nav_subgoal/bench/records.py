"""The records of bench runs: one per (world, planner) run, and the suite's result."""
from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np

from nav_subgoal.bench.worlds import BenchCase, Family


@dataclass
class RunRecord:
    """What one run gives the report (small: it crosses processes)."""

    planner: str
    family: str
    case_id: str
    expected: str
    outcome: str
    reason: str
    path_length_m: float
    time_s: float
    optimum_m: float
    max_speed_mps: float
    contacts: int
    cycles: int
    planner_ms: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    failure_plot: str = ''
    cpu_s: float = 0.0          # CPU of the whole run (laser, planner, robot)

    @property
    def success(self) -> bool:
        """Return True when the run ended right: reached, or a correct 'unreachable'."""
        return self.outcome == self.expected and self.contacts == 0

    @property
    def path_ratio(self) -> float:
        """Return travelled / optimum on a reachable world (inf when it failed)."""
        if self.expected != 'reached':
            return math.nan
        return self.path_length_m / self.optimum_m if self.success else math.inf

    @property
    def time_ratio(self) -> float:
        """Return time to goal / (optimum / max speed) on a reachable world (inf if failed)."""
        if self.expected != 'reached':
            return math.nan
        return self.time_s * self.max_speed_mps / self.optimum_m if self.success else math.inf


@dataclass
class SuiteResult:
    """The records of every run, the worlds, and the wall time."""

    records: list[RunRecord]
    cases: list[BenchCase]
    families: dict[str, Family]
    planners: list[str]
    wall_s: float
    generate_s: float
    skipped: list[str] = field(default_factory=list)
