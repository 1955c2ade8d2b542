"""The bench's baseline planners, each with the Navigator's interface (sim.runner.Planner).

Each is built as ``Planner(params, bounds)``: the run's PlannerParams (robot radius, safety
clearance, speed and acceleration limits, goal tolerance) and the world's bounds.
"""
from __future__ import annotations

BASELINES: dict = {}
