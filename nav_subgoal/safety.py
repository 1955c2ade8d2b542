"""Path safety (Sec. 3), the first hit obstacle point (eq. 7-8) and boundary matching (eq. 9).

This module is the collision checker of the planner: every subgoal it returns has passed
``segment_is_safe`` for the points it was planned on.

Readings: O is in the lane Gamma([AB], R) iff its distance to the segment AB is < R (an
open lane [AB uses the ray). HitObst orders the unsafe points by the distance from C of their
projection on the line CG, as eq. 8 states.
"""
from __future__ import annotations

import numpy as np

from nav_subgoal.boundaries import BoundaryField
from nav_subgoal.obstacle_points import ObstaclePointField
from nav_subgoal.params import PlannerParams


def lane_distances(points_xy: np.ndarray, a_xy: np.ndarray, b_xy: np.ndarray,
                   open_lane: bool = False) -> np.ndarray:
    """Return the distance of every point to the segment [AB] (or the ray [AB when open)."""
    ab = np.asarray(b_xy, dtype=float) - a_xy
    ap = points_xy - a_xy
    length2 = float(ab @ ab)
    if length2 == 0.0:
        return np.hypot(ap[:, 0], ap[:, 1])
    t = (ap @ ab) / length2
    t = np.maximum(t, 0.0) if open_lane else np.clip(t, 0.0, 1.0)
    dx = ap[:, 0] - t * ab[0]
    dy = ap[:, 1] - t * ab[1]
    return np.sqrt(dx * dx + dy * dy)


def unsafe_mask(opf: ObstaclePointField, params: PlannerParams, c_xy: np.ndarray,
                s_xy: np.ndarray, open_lane: bool = False,
                subset: np.ndarray | None = None) -> np.ndarray:
    """Return the points O_i in Gamma([CS], r + u_i) (Sec. 3), optionally among ``subset``."""
    radius = opf.expanded_radius_m(params)
    inside = lane_distances(opf.points_xy, c_xy, s_xy, open_lane) < radius
    return inside if subset is None else inside & subset


def segment_is_safe(opf: ObstaclePointField, params: PlannerParams, c_xy: np.ndarray,
                    s_xy: np.ndarray, open_lane: bool = False,
                    subset: np.ndarray | None = None) -> bool:
    """Return True if [CS] (or [CS) is safe for every point considered (Sec. 3)."""
    return not unsafe_mask(opf, params, c_xy, s_xy, open_lane, subset).any()


def boundary_mask(obf: BoundaryField, boundary_set) -> np.ndarray:
    """Return the OPF mask of the points that belong to any boundary of a set."""
    return np.isin(obf.labels, np.fromiter(boundary_set, dtype=int))


def hit_obstacle(opf: ObstaclePointField, params: PlannerParams, c_xy: np.ndarray,
                 g_xy: np.ndarray, open_lane: bool = False,
                 subset: np.ndarray | None = None) -> int | None:
    """HitObst([CG], Omega) of eq. 7-8: the unsafe point whose projection on CG is nearest C.

    Returns the OPF index of O*, or None when the path is safe.
    """
    unsafe = np.flatnonzero(unsafe_mask(opf, params, c_xy, g_xy, open_lane, subset))
    if unsafe.size == 0:
        return None
    direction = np.asarray(g_xy, dtype=float) - c_xy
    norm = float(np.hypot(*direction))
    direction = direction / norm if norm > 0.0 else direction
    projection = (opf.points_xy[unsafe] - c_xy) @ direction  # signed Dist(C, Pro(O_i, CG))
    return int(unsafe[np.argmin(projection)])


def blocking_boundary(opf: ObstaclePointField, obf: BoundaryField, params: PlannerParams,
                      c_xy: np.ndarray, g_xy: np.ndarray) -> tuple[int, int] | None:
    """Eq. 7: the boundary b* holding the first hit point O* along [CG], as (b*, O*)."""
    hit = hit_obstacle(opf, params, c_xy, g_xy)
    return None if hit is None else (int(obf.labels[hit]), hit)


def match_boundary(opf: ObstaclePointField, obf: BoundaryField, params: PlannerParams,
                   point_xy: np.ndarray, point_uncertainty_m: float) -> int | None:
    """Eq. 9: the boundary holding a point O_k with |O_k O^| <= rho + u_k + u^.

    Among several matching boundaries the one with the nearest such point is returned; None
    when no boundary matches.
    """
    if opf.size == 0:
        return None
    d = np.hypot(*(opf.points_xy - point_xy).T)
    slack = d - (params.rho_m + opf.uncertainty_m + point_uncertainty_m)
    k = int(np.argmin(np.where(slack <= 0.0, d, np.inf)))
    return int(obf.labels[k]) if slack[k] <= 0.0 else None
