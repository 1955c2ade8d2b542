"""The bench's baseline planners, each with the Navigator's interface (sim.runner.Planner).

Each is built as ``Planner(params, bounds)``: the run's PlannerParams (robot radius, safety
clearance, speed and acceleration limits, goal tolerance) and the world's bounds.
"""
from __future__ import annotations

from nav_subgoal.bench.baselines.bug2 import Bug2
from nav_subgoal.bench.baselines.grid_replanner import GridReplanner
from nav_subgoal.bench.baselines.tangent_bug import TangentBug

BASELINES: dict = {'bug2': Bug2, 'tangent_bug': TangentBug, 'grid_replanner': GridReplanner}
