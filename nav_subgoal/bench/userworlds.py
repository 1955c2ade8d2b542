"""``--worlds DIR``: the user's own worlds (our YAML or map_server maps).

Every ``*.yaml`` in DIR that loads as a world becomes cases of the family ``worlds``: the
PlannerParams defaults and LaserSettings defaults, with the world's own ``robot`` and ``laser``
keys on top, 300 s (``max_time_s``) or TIME_LIMIT_FACTOR x the optimum's time at full speed; a
map is closed at its bounds (walls), as its ground truth is. A world with a goal is one case. A
world without one (a public map as map_server reads it has no start or goal) gets ``pairs``
start/goal pairs drawn from its known free space (:func:`draw_start_goal`, seeded by the suite
seed and the file name): both where a disc of START_CLEARANCE_FACTOR (r + margin) fits, the
goal at least PAIR_MIN_SPAN of the bounds' diagonal from the start, and the pair reachable.
Each case is labelled like a generated world; one whose label is ambiguous (reachable for the
body but not for r with the margin), or a world that does not load or has no such pair, is
skipped with the reason.
"""
from __future__ import annotations

from dataclasses import replace
import math
from pathlib import Path
import zlib

import numpy as np

from nav_subgoal.bench.optimum import AMBIGUOUS, FineGrid, GroundTruth, ground_truth, REACHABLE
from nav_subgoal.bench.worlds import BenchCase, Family, label_case
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.types import Pose2D
from nav_subgoal.sim.world import load_world, World, WorldError

PAIRS_PER_MAP = 3             # start/goal pairs drawn on a world that has no goal
PAIR_MIN_SPAN = 0.3           # a drawn goal lies this part of the bounds' diagonal from the start
PAIR_ATTEMPTS = 20            # draws per pair before the world is given up
START_CLEARANCE_FACTOR = 1.5  # drawn starts and goals clear every obstacle by 1.5 (r + margin)
TIME_LIMIT_FACTOR = 4.0       # a reachable case may take 4 x optimum / max speed, if over 300 s

USER_FAMILY = Family('worlds', 'worlds from --worlds DIR (their robot and laser keys)', None,
                     body_radius_m=PlannerParams.body_radius_m,
                     safety_clearance_m=PlannerParams.safety_clearance_m, laser={},
                     max_time_s=300.0, max_speed_mps=PlannerParams.max_linear_speed_mps,
                     goal_tolerance_m=PlannerParams.goal_tolerance_m, full=0, quick=0)


def pair_grid(world: World, fam: Family) -> FineGrid:
    """Return the labelling grid that start/goal pairs are drawn and labelled on.

    At the family's labelling resolution, its clearance capped two cells above what a drawn
    start needs (START_CLEARANCE_FACTOR (r + margin)), which also covers the ground truth's.
    """
    res = fam.label_resolution_m
    need = START_CLEARANCE_FACTOR * (fam.effective_radius_m + fam.margin_m)
    return FineGrid(world, res, need + 2.0 * res)


def draw_start_goal(world: World, fam: Family, rng: np.random.Generator,
                    grid: FineGrid | None = None) -> tuple[Pose2D, np.ndarray, GroundTruth] | None:
    """Return a reachable start pose, goal and ground truth drawn on a world, or None.

    Start and goal are centres of cells of the labelling grid whose clearance is at least
    START_CLEARANCE_FACTOR (r + margin) and, on a map, that the map knows to be free (not
    unknown: a map's outside is often unknown space); the goal at least PAIR_MIN_SPAN of the
    bounds' diagonal from the start; the start's yaw uniform. ``grid``: the world's FineGrid at
    the family's labelling resolution, built here when not given.
    """
    need = START_CLEARANCE_FACTOR * (fam.effective_radius_m + fam.margin_m)
    res = fam.label_resolution_m
    grid = grid if grid is not None else pair_grid(world, fam)
    cells = np.argwhere(grid.clearance >= need)
    centres = grid.centres(cells)
    if world.grid is not None and world.grid.unknown is not None and centres.size:
        col_row = np.floor(world.grid.to_cells(centres)).astype(np.int64)
        rows, cols = world.grid.unknown.shape
        inside = (col_row[:, 0] >= 0) & (col_row[:, 0] < cols) & (col_row[:, 1] >= 0) & \
            (col_row[:, 1] < rows)
        known = inside.copy()
        known[inside] = ~world.grid.unknown[col_row[inside, 1], col_row[inside, 0]]
        centres = centres[known]
    if centres.shape[0] < 2:
        return None
    x0, y0, x1, y1 = world.bounds
    span = PAIR_MIN_SPAN * math.hypot(x1 - x0, y1 - y0)
    for _ in range(PAIR_ATTEMPTS):
        start = centres[rng.integers(centres.shape[0])]
        far = centres[np.hypot(*(centres - start).T) >= span]
        if far.shape[0] == 0:
            continue
        goal = far[rng.integers(far.shape[0])]
        truth = ground_truth(world, start, goal, body_radius_m=fam.body_radius_m,
                             effective_radius_m=fam.effective_radius_m,
                             goal_tolerance_m=fam.goal_tolerance_m, margin_m=fam.margin_m,
                             resolution_m=res, grid=grid)
        if truth.verdict == REACHABLE:
            yaw = float(rng.uniform(-math.pi, math.pi))
            return Pose2D(float(start[0]), float(start[1]), yaw), goal, truth
    return None


def time_limit_s(truth: GroundTruth, max_speed_mps: float, floor_s: float) -> float:
    """Return a user case's time limit: ``floor_s``, or TIME_LIMIT_FACTOR x the optimum's time.

    A large map's optimum can alone take most of 300 s (75 m at 0.4 m/s is 190 s), and a robot
    that has to find its way takes a few times that.
    """
    if truth.verdict != REACHABLE or not math.isfinite(truth.optimum_m):
        return floor_s
    return max(floor_s, TIME_LIMIT_FACTOR * truth.optimum_m / max_speed_mps)


def load_user_cases(directory: Path, *, pairs: int = PAIRS_PER_MAP, seed: int = 0,
                    max_time_s: float = USER_FAMILY.max_time_s,
                    ) -> tuple[list[BenchCase], dict[str, Family], list[str]]:
    """Return the labelled cases of DIR, the family they run in, and what was skipped, why.

    ``pairs``: start/goal pairs drawn on each world without a goal (0: such worlds are
    skipped); ``seed``: the suite seed they are drawn with; ``max_time_s``: each case's time
    limit (at least TIME_LIMIT_FACTOR x its optimum's time at full speed).
    """
    if not max_time_s > 0.0:
        raise ValueError(f'--max-time: must be > 0, got {max_time_s}')
    family = replace(USER_FAMILY, max_time_s=float(max_time_s))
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
        if world.grid is not None and not world.walls:
            # A map's bounds close it: the ground truth plans inside them only, so a robot
            # that drove round the map's outside would beat the "optimum" (nothing is known
            # beyond a map).
            world = replace(world, walls=True)
        params = PlannerParams().with_changes(**{**USER_FAMILY.robot(), **world.robot})
        fam = replace(USER_FAMILY, body_radius_m=params.body_radius_m,
                      safety_clearance_m=params.safety_clearance_m,
                      goal_tolerance_m=params.goal_tolerance_m)
        if world.goal is None:
            if pairs <= 0:
                skipped.append(f'{path.name}: no goal key (and --pairs 0)')
                continue
            rng = np.random.default_rng((seed, zlib.crc32(path.name.encode('utf-8'))))
            grid = pair_grid(world, fam)
            for k in range(pairs):
                drawn = draw_start_goal(world, fam, rng, grid)
                if drawn is None:
                    skipped.append(f'{path.name}: no goal key, and no reachable start/goal pair '
                                   f'{PAIR_MIN_SPAN:g} of its diagonal apart found in '
                                   f'{PAIR_ATTEMPTS} draws (pair {k + 1} of {pairs})')
                    break
                start, goal, truth = drawn
                pair = replace(world, start=start, goal=(float(goal[0]), float(goal[1])),
                               name=f'worlds_{path.stem}_{k}')
                limit = time_limit_s(truth, params.max_linear_speed_mps, family.max_time_s)
                cases.append(BenchCase(case_id=pair.name, family='worlds', index=len(cases),
                                       world=pair, expected='reached', truth=truth,
                                       noise_seed=len(cases), kind=f'{path.stem}_{k}',
                                       meta={'drawn': True, 'max_time_s': limit}))
            continue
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
                               truth=truth, noise_seed=len(cases), kind=path.stem,
                               meta={'max_time_s': time_limit_s(
                                   truth, params.max_linear_speed_mps, family.max_time_s)}))
    return cases, {'worlds': family}, skipped
