"""``--worlds DIR``: the user's own worlds (our YAML or map_server maps with start and goal).

Every ``*.yaml`` in DIR that loads as a world with a goal becomes a case of the family
``worlds``: the PlannerParams defaults and LaserSettings defaults, with the world's own
``robot`` and ``laser`` keys on top, 300 s. Each is labelled like a generated world; one whose
label is ambiguous (reachable for the body but not for r with the margin) or that does not load
is skipped with the reason.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from nav_subgoal.bench.optimum import AMBIGUOUS, REACHABLE
from nav_subgoal.bench.worlds import BenchCase, Family, label_case
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.sim.world import load_world, WorldError

USER_FAMILY = Family('worlds', 'worlds from --worlds DIR (their robot and laser keys)', None,
                     body_radius_m=PlannerParams.body_radius_m,
                     safety_clearance_m=PlannerParams.safety_clearance_m, laser={},
                     max_time_s=300.0, max_speed_mps=PlannerParams.max_linear_speed_mps,
                     goal_tolerance_m=PlannerParams.goal_tolerance_m, full=0, quick=0)


def load_user_cases(directory: Path) -> tuple[list[BenchCase], dict[str, Family], list[str]]:
    """Return the labelled cases of DIR, the family they run in, and what was skipped, why."""
    directory = Path(directory)
    if not directory.is_dir():
        raise ValueError(f'--worlds: {directory} is not a directory')
    cases, skipped = [], []
    for path in sorted(directory.glob('*.yaml')):
        try:
            world = load_world(path)
        except WorldError as error:
            skipped.append(f'{path.name}: {error}')
            continue
        if world.goal is None:
            skipped.append(f'{path.name}: no goal key')
            continue
        params = PlannerParams().with_changes(**{**USER_FAMILY.robot(), **world.robot})
        fam = replace(USER_FAMILY, body_radius_m=params.body_radius_m,
                      safety_clearance_m=params.safety_clearance_m,
                      goal_tolerance_m=params.goal_tolerance_m)
        truth = label_case(world, fam)
        if truth.verdict == AMBIGUOUS:
            skipped.append(f'{path.name}: ambiguous: the body disc can reach the goal but a disc '
                           f'of r + {fam.margin_m:g} m cannot (the verdict would depend on the '
                           'safety clearance)')
            continue
        world.name = f'worlds_{path.stem}'
        cases.append(BenchCase(case_id=world.name, family='worlds', index=len(cases),
                               world=world,
                               expected='reached' if truth.verdict == REACHABLE else 'unreachable',
                               truth=truth, noise_seed=len(cases), kind=path.stem))
    return cases, {'worlds': USER_FAMILY}, skipped
