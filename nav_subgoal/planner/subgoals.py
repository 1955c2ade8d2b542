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
import math

import numpy as np

from nav_subgoal.planner.boundaries import BoundaryField
from nav_subgoal.planner.exits import (boundary_exits, Exit, goal_in_pocket, LEFT,
                                       point_exit_toward, RIGHT)
from nav_subgoal.planner.obstacle_points import ObstaclePointField
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.safety import first_hit, unsafe_indices, unsafe_mask


POCKET_DETOURS = 3      # rule 5: the way into a pocket rounds at most this many points of B
CORNER_MAX_TURN_RAD = 0.5 * math.pi  # rule 16: a ray turned this far from [CG] turns back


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


class ExitCache:
    """Both exits of each boundary seen from C, computed once per planning cycle."""

    def __init__(self, opf: ObstaclePointField, obf: BoundaryField, params: PlannerParams,
                 center_xy: np.ndarray):
        self._args = (opf, obf, params, center_xy)
        self._exits: dict[int, tuple[Exit, Exit]] = {}

    def get(self, k: int, side: int) -> Exit:
        """Return LeftExit(b_k) or RightExit(b_k)."""
        pair = self._exits.get(k)
        if pair is None:
            pair = self._exits[k] = boundary_exits(*self._args, k)
        return pair[0] if side == LEFT else pair[1]


def subgoal_pair(opf: ObstaclePointField, obf: BoundaryField, params: PlannerParams,
                 center_xy: np.ndarray, blocking: int, side: int,
                 exits: ExitCache | None = None,
                 track_toward_xy: np.ndarray | None = None) -> SubgoalPair:
    """Generate a LEFT (Alg. 1) or RIGHT (Alg. 2) subgoal-obstacle pair from b* = blocking.

    ``track_toward_xy`` (boundary following, rule 5: the goal): when it lies in the pocket of
    b* that Step 3's extreme exit cuts off, Step 3's first exit is the way into the pocket
    (:func:`_tracked`), where the extreme exits lie across the pocket's mouth.
    """
    c = np.asarray(center_xy, dtype=float)
    exits = exits or ExitCache(opf, obf, params, c)
    other = RIGHT if side == LEFT else LEFT
    labels = obf.labels
    in_b = labels == blocking                    # Step 1: B = {b*}; B-bar = Lambda - B
    b_set = [blocking]
    view_ahead = False
    candidate = exits.get(blocking, other).exit_xy                # Step 2
    current = blocking
    for iteration in range(1, obf.count + 1):
        first = exits.get(current, side)                          # Step 3
        if track_toward_xy is not None and iteration == 1:      # rule 5
            first = _tracked(opf, obf, params, c, blocking, side, first, in_b,
                             track_toward_xy)
        s, obstacle = first.exit_xy, first.obstacle_index
        unsafe = unsafe_mask(opf, params, c, s)
        if (unsafe & in_b).any():                                 # Step 4
            unsafe = unsafe_mask(opf, params, c, candidate)
            if (unsafe & in_b).any():                             # Step 5: closed
                return SubgoalPair(side, True, None, None, view_ahead, tuple(b_set),
                                   candidate, iteration)
            s, view_ahead = candidate, True                       # Step 6
        marked = None
        visited: set[int] = set()
        repeated = False
        while True:
            hit = first_hit(opf, c, s, np.flatnonzero(unsafe & ~in_b))  # Step 7
            if hit is None:
                break
            marked = int(labels[hit])
            if marked in visited:
                repeated = True  # the gap on this boundary's near side is blocked: Step 10
                break
            visited.add(marked)
            s = exits.get(marked, other).exit_xy                  # Step 8
            unsafe = unsafe_mask(opf, params, c, s)
            view_ahead = True
        if not repeated and not (unsafe & in_b).any():            # Step 9
            if view_ahead:                                        # Step 12
                relocated = first_hit(opf, c, s, unsafe_indices(
                    opf, params, c, s, np.flatnonzero(in_b), open_lane=True))
                obstacle = obstacle if relocated is None else relocated
            return SubgoalPair(side, False, s, obstacle, view_ahead, tuple(b_set),
                               candidate, iteration)
        # Here Step 7 marked a boundary (an unmarked S is safe for B by Steps 4-6, and Step 9
        # returned it): it joins B.
        in_b |= labels == marked                                  # Step 10
        b_set.append(marked)
        current = marked                                          # Step 11
    # Every boundary joined B without a safe subgoal: the blocking set is closed.
    return SubgoalPair(side, True, None, None, view_ahead, tuple(b_set), candidate, obf.count)


def _tracked(opf, obf, params, c, blocking: int, side: int, extreme: Exit, in_b: np.ndarray,
             goal_xy: np.ndarray) -> Exit:
    """Return the exit into b*'s pocket that holds the goal, else the extreme exit (rule 5).

    When the goal lies in the pocket whose mouth the extreme exit's lane cuts across
    (exits.goal_in_pocket), the way in is toward the goal: round the first point of B that
    the lane meets (eq. 8), by that point's exit (Sec. 5) on the side nearer the lane's
    bearing, up to POCKET_DETOURS times. It is taken when its lane is safe for B and it is
    closer to the goal than the extreme exit.
    """
    if not goal_in_pocket(opf, obf, params, c, blocking, side, goal_xy):
        return extreme
    members = np.flatnonzero(in_b)
    target_xy = np.asarray(goal_xy, dtype=float)
    bearing = math.atan2(target_xy[1] - c[1], target_xy[0] - c[0])
    way = None
    for _ in range(POCKET_DETOURS + 1):
        hit = first_hit(opf, c, target_xy, unsafe_indices(opf, params, c, target_xy, members))
        if hit is None:
            break
        way = point_exit_toward(opf, params, c, hit, bearing)
        target_xy, bearing = way.exit_xy, way.bearing_rad
    else:
        return extreme                       # still blocked after the last detour
    if way is None:                          # [CG] is clear of B: Step 3 as written
        return extreme
    closer = np.hypot(*(way.exit_xy - goal_xy)) < np.hypot(*(extreme.exit_xy - goal_xy))
    return way if closer else extreme


def corner_detour(opf: ObstaclePointField, params: PlannerParams, center_xy: np.ndarray,
                  goal_xy: np.ndarray) -> np.ndarray | None:
    """Rule 16: the corner X of a safe two-lane way C -> X -> G round what blocks [CG].

    H is the set of points in [CG]'s lane (Sec. 3). On each side, the ray from C that
    clears every circle of H (radius r + u_i + epsilon, the exits' of Sec. 5) by the least
    turn, and the ray from G that does the same, meet at X: C -> X -> G goes round H on that
    side. X is returned when [CX] and [XG] are safe for every point of the OPF; a point that
    blocks one of them joins H and the corner is drawn again, up to POCKET_DETOURS times.
    The shortest such way of the two sides wins; None when there is none. Boundary exits are
    a boundary's extreme points and may lie the other way, down the corridor the robot came
    along, while the goal is round the corner the robot stands at.
    """
    c = np.asarray(center_xy, dtype=float)
    g = np.asarray(goal_xy, dtype=float)
    everything = np.arange(opf.size)
    held = unsafe_indices(opf, params, c, g, everything)
    if held.size == 0:
        return None
    radius_all = opf.expanded_radius_m(params) + params.exit_margin_m
    best, best_m = None, math.inf
    for side in (1.0, -1.0):
        members = held
        for _ in range(POCKET_DETOURS + 1):
            x = _corner(opf.points_xy[members], radius_all[members], c, g, side)
            if x is None:
                break
            blocked = np.concatenate((unsafe_indices(opf, params, c, x, everything),
                                      unsafe_indices(opf, params, x, g, everything)))
            if blocked.size == 0:
                length = float(np.hypot(*(x - c)) + np.hypot(*(g - x)))
                if length < best_m:
                    best, best_m = x, length
                break
            members = np.union1d(members, blocked)
    return best


def _corner(points_xy: np.ndarray, radius_m: np.ndarray, c: np.ndarray, g: np.ndarray,
            side: float) -> np.ndarray | None:
    """Return where C's and G's least-turning rays clear of every circle on ``side`` meet."""
    rays = []
    for start, end, turn in ((c, g, side), (g, c, -side)):
        to_p = points_xy - start
        distance = np.hypot(to_p[:, 0], to_p[:, 1])
        if np.any(distance <= radius_m):
            return None                         # inside a circle: no tangent from here
        base = math.atan2(end[1] - start[1], end[0] - start[0])
        rel = np.remainder(np.arctan2(to_p[:, 1], to_p[:, 0]) - base + math.pi,
                           2.0 * math.pi) - math.pi
        angle = float(np.max(turn * rel + np.arcsin(radius_m / distance)))
        if angle >= CORNER_MAX_TURN_RAD:
            return None                         # the way round turns back: not a corner
        heading = base + turn * angle
        rays.append(np.array([math.cos(heading), math.sin(heading)]))
    u, v = rays
    det = u[1] * v[0] - u[0] * v[1]             # C + t u = G + s v
    if abs(det) < 1e-12:
        return None
    w = g - c
    t, s = (w[1] * v[0] - w[0] * v[1]) / det, (u[0] * w[1] - u[1] * w[0]) / det
    return c + t * u if t > 0.0 and s > 0.0 else None
