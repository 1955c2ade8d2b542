"""Subgoal-obstacle pairs: Algorithm 1 (LEFT) and Algorithm 2 (RIGHT) of Sec. 6.

One function serves both: ``side = LEFT`` is Algorithm 1 as written; ``side = RIGHT`` is
Algorithm 2, the same steps with left and right exchanged.

Termination: every pass of Steps 3-11 moves one boundary from the non-blocking set into the
blocking set B, so there are at most n_B passes; the inner loop of Steps 7-8 never visits a
boundary twice in one pass (a repeat means the gap cannot be threaded and is handed to Steps
10-11), so it runs at most n_B times per pass.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nav_subgoal.boundaries import BoundaryField
from nav_subgoal.exits import LEFT, RIGHT, boundary_exit
from nav_subgoal.obstacle_points import ObstaclePointField
from nav_subgoal.params import PlannerParams
from nav_subgoal.safety import hit_obstacle, unsafe_mask


@dataclass(frozen=True)
class SubgoalPair:
    """A subgoal S and its associated obstacle point (OPAS), or the closed outcome."""

    side: int                         # LEFT or RIGHT
    closed: bool                      # Step 5: the blocking boundary set is closed
    subgoal_xy: np.ndarray | None     # S_L or S_R
    obstacle_index: int | None        # OPAS: index of O_L / O_R in the OPF
    view_ahead: bool                  # the ViewAhead flag of Step 12
    blocking_set: tuple[int, ...]     # B, in the order the boundaries joined it
    candidate_xy: np.ndarray | None   # the other side's exit of the first b* (Step 2)
    iterations: int                   # passes of Steps 3-11


def subgoal_pair(opf: ObstaclePointField, obf: BoundaryField, params: PlannerParams,
                 center_xy: np.ndarray, blocking: int, side: int) -> SubgoalPair:
    """Generate a LEFT (Alg. 1) or RIGHT (Alg. 2) subgoal-obstacle pair from b* = blocking."""
    c = np.asarray(center_xy, dtype=float)
    other = RIGHT if side == LEFT else LEFT
    labels = obf.labels
    in_b = labels == blocking                      # Step 1: B = {b*}; B-bar = Lambda - B
    b_set = [blocking]
    view_ahead = False
    candidate = boundary_exit(opf, obf, params, c, blocking, other).exit_xy  # Step 2
    current = blocking
    for iteration in range(1, obf.count + 1):
        first = boundary_exit(opf, obf, params, c, current, side)            # Step 3
        s, obstacle = first.exit_xy, first.obstacle_index
        if unsafe_mask(opf, params, c, s, subset=in_b).any():                # Step 4
            if unsafe_mask(opf, params, c, candidate, subset=in_b).any():    # Step 5
                return SubgoalPair(side, True, None, None, view_ahead, tuple(b_set),
                                   candidate, iteration)
            s, view_ahead = candidate, True                                  # Step 6
        marked = None
        visited: set[int] = set()
        while True:
            hit = hit_obstacle(opf, params, c, s, subset=~in_b)              # Step 7
            if hit is None:
                break
            marked = int(labels[hit])
            if marked in visited:
                break  # the gap on this boundary's near side is blocked: Steps 10-11
            visited.add(marked)
            s = boundary_exit(opf, obf, params, c, marked, other).exit_xy    # Step 8
            view_ahead = True
        if hit is None and not unsafe_mask(opf, params, c, s, subset=in_b).any():  # Step 9
            if view_ahead:                                                   # Step 12
                relocated = hit_obstacle(opf, params, c, s, open_lane=True, subset=in_b)
                obstacle = obstacle if relocated is None else relocated
            return SubgoalPair(side, False, s, obstacle, view_ahead, tuple(b_set),
                               candidate, iteration)
        if marked is None:  # unreachable by Steps 4-6; kept so the loop cannot misread B
            break
        in_b |= labels == marked                                             # Step 10
        b_set.append(marked)
        current = marked                                                     # Step 11
    # Every boundary joined B without a safe subgoal: the blocking set is closed.
    return SubgoalPair(side, True, None, None, view_ahead, tuple(b_set), candidate, obf.count)
