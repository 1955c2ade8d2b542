"""Left and right exits of obstacle points and boundaries (Sec. 5, Fig. 5-6).

For the circle (O_i, R_i = r + u_i) seen from C at distance d, the tangent points lie at
+-asin(R_i / d) from the bearing of O_i (left = counter-clockwise); the exit is the tangent
point pushed outward along the radius by epsilon: E = T + eps * (T - O_i) / R_i, where eps is
``params.exit_margin_m``: the paper's epsilon, plus 3 sigma with range noise (the next scan reads
the same surface with new noise, eq. 2 extended).

The left exit of a boundary is the point exit with the most counter-clockwise bearing. The
bearings are unwrapped along the boundary's counter-clockwise points, so that a boundary
spanning more than half a turn around C still has a well-defined left-most exit.
LeftObst / RightObst are the points that produce them, not necessarily the end points.

Our rule (narrow gaps): where the exit would lie inside another point's circle, it moves back
toward its own circle to the middle of the gap's free band (``gap_exit_margin``).
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from nav_subgoal.planner.boundaries import BoundaryField
from nav_subgoal.planner.geometry import inside_polygon
from nav_subgoal.planner.obstacle_points import ObstaclePointField
from nav_subgoal.planner.params import PlannerParams

LEFT = 1
RIGHT = -1
GAP_MARGIN_STEPS = 16   # a narrow gap's exit margin is chosen in steps of epsilon / 16
GAP_TOLERANCE_M = 1e-6  # nearer than epsilon by less (its own circle, rounding): no count


@dataclass(frozen=True)
class Exit:
    """An exit point and the obstacle point that produces it."""

    exit_xy: np.ndarray     # E_L or E_R
    obstacle_index: int     # index of LeftObst(b) / RightObst(b) in the OPF
    bearing_rad: float      # bearing of the tangent C->T (unwrapped along the boundary)


def unwrap(bearing_rad: np.ndarray) -> np.ndarray:
    """Unwrap bearings along a sequence so that consecutive ones differ by less than pi."""
    step = np.diff(bearing_rad)
    step = (step + np.pi) % (2 * np.pi) - np.pi
    out = np.empty_like(bearing_rad)
    out[0] = bearing_rad[0]
    np.cumsum(step, out=out[1:])
    out[1:] += bearing_rad[0]
    return out


def tangent_angles(center_xy: np.ndarray, points_xy: np.ndarray, radii_m: np.ndarray,
                   distance_m: np.ndarray | None = None,
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return (bearing of O_i, half-angle asin(R_i/d), tangent length) seen from C.

    ``distance_m``: |C O_i| when known (the OPF's own, so that r + u_i = d of eq. 2's second
    term compares with the very d it came from).
    """
    vx = points_xy[:, 0] - center_xy[0]
    vy = points_xy[:, 1] - center_xy[1]
    d = np.hypot(vx, vy) if distance_m is None else distance_m
    bearing = np.arctan2(vy, vx)
    ratio = np.minimum(radii_m / np.maximum(d, 1e-12), 1.0)
    return bearing, np.arcsin(ratio), np.sqrt(np.maximum(d * d - radii_m * radii_m, 0.0))


def point_exits(center_xy: np.ndarray, points_xy: np.ndarray, radii_m: np.ndarray,
                clearance_m: float, side: int) -> tuple[np.ndarray, np.ndarray]:
    """Return the exits (M, 2) of each circle on one side, and their bearings (Fig. 5)."""
    bearing, half, tangent = tangent_angles(center_xy, points_xy, radii_m)
    phi = bearing + side * half
    t = center_xy + tangent[:, None] * np.column_stack((np.cos(phi), np.sin(phi)))
    outward = (t - points_xy) / np.maximum(radii_m, 1e-12)[:, None]
    return t + clearance_m * outward, phi


def _exit(opf: ObstaclePointField, params: PlannerParams, center_xy, point_xy,
          radius_m: float, tangent_m: float, phi: float) -> np.ndarray:
    """One point exit from its tangent bearing and length, the margin shared in a narrow gap."""
    t = np.array([center_xy[0] + tangent_m * math.cos(phi),
                  center_xy[1] + tangent_m * math.sin(phi)])
    outward = (t - point_xy) / max(radius_m, 1e-12)
    return t + gap_exit_margin(opf, params, t, outward, params.exit_margin_m) * outward


def gap_exit_margin(opf: ObstaclePointField, params: PlannerParams, tangent_xy: np.ndarray,
                    outward: np.ndarray, margin_m: float) -> float:
    """Return the margin t <= epsilon of the exit E = T + t n in a narrow gap (our rule).

    An exit must be a place the robot can be: the paper's exit (t = epsilon) stands unless it
    lies inside another point's circle, in a gap narrower than 2 (r + u) + epsilon. Then E
    keeps t from its own circle and f(t) = min_j |E O_j| - (r + u_j) from the others, and t (in
    steps of epsilon / GAP_MARGIN_STEPS, the first best) maximises min(t, f(t)): midway across
    the gap's free band. A gap with no free band (f(t) <= 0 for every t) keeps epsilon: Steps
    7-8 find the far side in the way.
    """
    radii = opf.expanded_radius_m(params)
    paper_exit = tangent_xy + margin_m * outward
    clearance = np.hypot(*(opf.points_xy - paper_exit).T) - radii
    if clearance.min() >= 0.0:
        return margin_m
    # A circle at least epsilon from the paper's exit is at least t from T + t n for every
    # t <= epsilon (E moves by epsilon - t): only the nearer ones can decide.
    near = clearance < margin_m - GAP_TOLERANCE_M
    t = margin_m * np.arange(1, GAP_MARGIN_STEPS + 1) / GAP_MARGIN_STEPS
    e = tangent_xy + t[:, None] * outward
    gap = np.hypot(e[:, None, 0] - opf.points_xy[near, 0],
                   e[:, None, 1] - opf.points_xy[near, 1]) - radii[near]
    balanced = np.minimum(t, gap.min(axis=1))
    best = int(np.argmax(balanced))
    return margin_m if balanced[best] <= 0.0 else float(t[best])


def _tangents_from(opf: ObstaclePointField, params: PlannerParams, center_xy: np.ndarray,
                   idx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """tangent_angles of the points idx; from the OPF's own centre C they are computed once."""
    radii = opf.expanded_radius_m(params)
    if center_xy is opf.center_xy or np.array_equal(center_xy, opf.center_xy):
        cached = opf.derived(('tangents', params.effective_radius_m),
                             lambda: tangent_angles(opf.center_xy, opf.points_xy, radii,
                                                    opf.distance_m))
        return cached[0][idx], cached[1][idx], cached[2][idx]
    return tangent_angles(center_xy, opf.points_xy[idx], radii[idx])


def boundary_exits(opf: ObstaclePointField, obf: BoundaryField, params: PlannerParams,
                   center_xy: np.ndarray, k: int) -> tuple[Exit, Exit]:
    """(LeftExit(b), RightExit(b)) with LeftObst(b) / RightObst(b), for boundary k (Fig. 6)."""
    idx = obf.members(k)
    p = opf.points_xy[idx]
    radii = opf.expanded_radius_m(params)[idx]
    bearing, half, tangent = _tangents_from(opf, params, center_xy, idx)
    base = unwrap(bearing)
    out = []
    for side in (LEFT, RIGHT):
        phi = base + side * half
        j = int(np.argmax(phi) if side == LEFT else np.argmin(phi))
        e = _exit(opf, params, center_xy, p[j], float(radii[j]), float(tangent[j]),
                  float(phi[j]))
        out.append(Exit(e, int(idx[j]), float(phi[j])))
    return out[0], out[1]


def point_exit_toward(opf: ObstaclePointField, params: PlannerParams, center_xy: np.ndarray,
                      i: int, bearing_rad: float) -> Exit:
    """Return point O_i's exit (Sec. 5) on the side whose tangent bearing is nearer bearing_rad."""
    bearing, half, tangent = _tangents_from(opf, params, center_xy, np.array([i]))
    radius = float(opf.expanded_radius_m(params)[i])
    phis = (float(bearing[0] + half[0]), float(bearing[0] - half[0]))
    phi = min(phis, key=lambda a: abs(math.remainder(a - bearing_rad, 2.0 * math.pi)))
    e = _exit(opf, params, center_xy, opf.points_xy[i], radius, float(tangent[0]), phi)
    return Exit(e, int(i), phi)


def goal_in_pocket(opf: ObstaclePointField, obf: BoundaryField, params: PlannerParams,
                   center_xy: np.ndarray, k: int, side: int, goal_xy: np.ndarray) -> bool:
    """Return True if the goal lies in the pocket that boundary k's side exit cuts off (rule 5).

    Walking boundary k toward ``side`` to its extreme point (the one that gives the side's
    exit, boundary_exits), the walk and C enclose a region: the lane [C, extreme exit] cuts
    across its mouth. A goal inside it is in a pocket of the wall on that side.
    """
    idx = obf.members(k)
    if idx.size < 3:
        return False
    bearing, half, _ = _tangents_from(opf, params, center_xy, idx)
    phi = unwrap(bearing) + side * half
    extreme = int(np.argmax(side * phi))
    walk = idx[:extreme + 1] if side == LEFT else idx[extreme:][::-1]
    if walk.size < 3:
        return False
    return inside_polygon(goal_xy, np.vstack((center_xy, opf.points_xy[walk])))
