"""Path safety (Sec. 3), the first hit obstacle point (eq. 7-8) and boundary matching (eq. 9).

This module is the collision checker of the planner: every subgoal it returns has passed
``segment_is_safe`` for the points it was planned on.

Readings: O is in the lane Gamma([AB], R) iff its distance to the segment AB is < R (an
open lane [AB uses the ray). A point at exactly R, such as one whose expanded circle passes
through C (eq. 2's second term), is on the lane's edge, not in it; distances are compared with
``LANE_TOLERANCE_M`` so that rounding cannot move a point across that edge. HitObst orders
the unsafe points by the distance from C of their projection on the line CG, as eq. 8 states.
"""
from __future__ import annotations

import numpy as np

from nav_subgoal.planner.boundaries import BoundaryField
from nav_subgoal.planner.obstacle_points import FROM_CENTER, ObstaclePointField
from nav_subgoal.planner.params import PlannerParams

LANE_TOLERANCE_M = 1e-9


def lane_distances(points_xy: np.ndarray, a_xy: np.ndarray, b_xy: np.ndarray,
                   open_lane: bool = False) -> np.ndarray:
    """Return the distance of every point to the segment [AB] (or the ray [AB when open)."""
    return np.sqrt(_lane_sq_distances(points_xy[:, 0], points_xy[:, 1], a_xy, b_xy, open_lane))


def _lane_sq_distances(px: np.ndarray, py: np.ndarray, a_xy, b_xy,
                       open_lane: bool, relative: bool = False) -> np.ndarray:
    """Squared distances to [AB]; with ``relative`` px, py are already O - A."""
    ax, ay = float(a_xy[0]), float(a_xy[1])
    abx, aby = float(b_xy[0]) - ax, float(b_xy[1]) - ay
    apx, apy = (px, py) if relative else (px - ax, py - ay)
    length2 = abx * abx + aby * aby
    if length2 == 0.0:
        return apx * apx + apy * apy
    t = (apx * abx + apy * aby) * (1.0 / length2)
    np.maximum(t, 0.0, out=t)
    if not open_lane:
        np.minimum(t, 1.0, out=t)
    dx = apx - t * abx
    dy = apy - t * aby
    return dx * dx + dy * dy


def _limits_sq(opf: ObstaclePointField, params: PlannerParams) -> np.ndarray:
    """Return (r + u_i - tolerance)^2, cached on the OPF."""
    def compute():
        limit = np.maximum(opf.expanded_radius_m(params) - LANE_TOLERANCE_M, 0.0)
        return limit * limit
    return opf.derived(('limit2', params.effective_radius_m), compute)


def unsafe_mask(opf: ObstaclePointField, params: PlannerParams, c_xy: np.ndarray,
                s_xy: np.ndarray, open_lane: bool = False,
                subset: np.ndarray | None = None) -> np.ndarray:
    """Return the points O_i in Gamma([CS], r + u_i) (Sec. 3), optionally among ``subset``."""
    if c_xy is opf.center_xy or np.array_equal(c_xy, opf.center_xy):
        vx, vy = _from_center(opf)  # every lane of a planning cycle starts at C
        d2 = _lane_sq_distances(vx, vy, c_xy, s_xy, open_lane, relative=True)
    else:
        d2 = _lane_sq_distances(opf.points_xy[:, 0], opf.points_xy[:, 1], c_xy, s_xy,
                                open_lane)
    inside = d2 < _limits_sq(opf, params)
    return inside if subset is None else inside & subset


def _from_center(opf: ObstaclePointField) -> tuple[np.ndarray, np.ndarray]:
    """Return O_i - C as two contiguous arrays, cached on the OPF."""
    def compute():   # a field built elsewhere (scan memory, tests): subtract
        v = opf.points_xy - opf.center_xy
        return np.ascontiguousarray(v[:, 0]), np.ascontiguousarray(v[:, 1])
    return opf.derived(FROM_CENTER, compute)


def unsafe_indices(opf: ObstaclePointField, params: PlannerParams, c_xy: np.ndarray,
                   s_xy: np.ndarray, indices: np.ndarray, open_lane: bool = False) -> np.ndarray:
    """Return the OPF indices among ``indices`` whose points are in Gamma([CS], r + u_i)."""
    p = opf.points_xy[indices]
    inside = _lane_sq_distances(p[:, 0], p[:, 1], c_xy, s_xy, open_lane) < _limits_sq(
        opf, params)[indices]
    return indices[inside]


def lane_slack_m(opf: ObstaclePointField, params: PlannerParams, c_xy: np.ndarray,
                 s_xy: np.ndarray) -> float:
    """Return min_i (dist(O_i, [CS]) - (r + u_i)): how far the disc may stray from [CS] (Sec. 3).

    Negative when [CS] is unsafe; +inf with no points.
    """
    if opf.size == 0:
        return float('inf')
    d = lane_distances(opf.points_xy, np.asarray(c_xy, dtype=float),
                       np.asarray(s_xy, dtype=float))
    return float(np.min(d - opf.expanded_radius_m(params)))


def segment_is_safe(opf: ObstaclePointField, params: PlannerParams, c_xy: np.ndarray,
                    s_xy: np.ndarray, open_lane: bool = False,
                    subset: np.ndarray | None = None) -> bool:
    """Return True if [CS] (or [CS) is safe for every point considered (Sec. 3)."""
    return not unsafe_mask(opf, params, c_xy, s_xy, open_lane, subset).any()


def first_hit(opf: ObstaclePointField, c_xy: np.ndarray, g_xy: np.ndarray,
              unsafe: np.ndarray) -> int | None:
    """Eq. 8: among the unsafe OPF indices, the one whose projection on CG is nearest C."""
    if unsafe.size == 0:
        return None
    d = np.asarray(g_xy, dtype=float) - c_xy
    projection = (opf.points_xy[unsafe] - c_xy) @ d  # Dist(C, Pro(O_i, CG)) times |CG|
    return int(unsafe[np.argmin(projection)])


def hit_obstacle(opf: ObstaclePointField, params: PlannerParams, c_xy: np.ndarray,
                 g_xy: np.ndarray, open_lane: bool = False,
                 subset: np.ndarray | None = None) -> int | None:
    """HitObst([CG], Omega) of eq. 7-8: the unsafe point whose projection on CG is nearest C.

    Returns the OPF index of O*, or None when the path is safe.
    """
    unsafe = np.flatnonzero(unsafe_mask(opf, params, c_xy, g_xy, open_lane, subset))
    return first_hit(opf, c_xy, g_xy, unsafe)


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


def path_is_safe(opf: ObstaclePointField, params: PlannerParams, path_xy: np.ndarray,
                 margin_m: float = 0.0) -> bool:
    """Return True if the disc swept along the polyline path_xy is safe for every point.

    Sec. 3's lane for a bent path (rule 7, a turn while driving): every O_i keeps at least
    r + u_i + margin_m from each of the polyline's pieces (a lane's edge, as in
    ``segment_is_safe``, is not in it). Only the points within reach of the path are compared.
    """
    path_xy = np.asarray(path_xy, dtype=float).reshape(-1, 2)
    if opf.size == 0 or path_xy.shape[0] == 0:
        return True
    radius = opf.expanded_radius_m(params) + margin_m
    reach = float(np.max(radius))
    lo, hi = path_xy.min(axis=0) - reach, path_xy.max(axis=0) + reach
    pts = opf.points_xy
    near = np.flatnonzero(np.all((pts >= lo) & (pts <= hi), axis=1))
    if near.size == 0:
        return True
    a = path_xy[:-1] if path_xy.shape[0] > 1 else path_xy
    b = path_xy[1:] if path_xy.shape[0] > 1 else path_xy
    ab = b - a                                                    # (K, 2)
    ap = pts[near, None, :] - a[None, :, :]                        # (M, K, 2)
    length2 = np.einsum('kd,kd->k', ab, ab)
    with np.errstate(divide='ignore', invalid='ignore'):
        t = np.clip(np.einsum('mkd,kd->mk', ap, ab) / length2, 0.0, 1.0)
    t = np.where(length2 > 0.0, t, 0.0)
    gap = ap - t[:, :, None] * ab[None, :, :]
    d2 = np.einsum('mkd,mkd->mk', gap, gap).min(axis=1)
    limit = np.maximum(radius[near] - LANE_TOLERANCE_M, 0.0)
    return bool(np.all(d2 >= limit * limit))
