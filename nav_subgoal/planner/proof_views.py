"""Rule 4 from several places: the views kept while following, and the returns they refute.

While following, memoryless mode keeps the returns of one scan from each of up to a few
places (navigator.PROOF_VIEWS) and asks whether the returns of all the views together wall
the goal off (separation.py). A return that no other view confirms can close a gap that is
open: a spurious short reading (dust, a mixed pixel) that the speckle filter let through,
kept from one place, bridges a corridor in the proof (rule 24). So each view also keeps how
far each of its beams saw free space, and a view's return that another view saw through (the
ray clearing of obstacle_memory.seen_through, with every beam that passes within the angular
terms and the noise terms of it passing beyond it) no longer counts in the proof. A return
that no view saw through still counts, so a wall seen from one place alone still walls off.
A kept return is tested at its own place (no cell term): the returns thinned out beside it
are not in the proof.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from nav_subgoal.planner.obstacle_memory import angular_term, seen_through
from nav_subgoal.planner.obstacle_points import ObstaclePointField
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.types import Pose2D


@dataclass
class ProofView:
    """One place's returns for rule 4's proof, with what its beams saw through."""

    center_xy: np.ndarray           # (2,) C where the scan was taken
    points_xy: np.ndarray           # (K, 2) its returns, one per thinning cell
    noise_margin_m: np.ndarray | None  # (K,) their noise terms (None: the parameters')
    angular_m: np.ndarray           # (K,) their angular terms from this view (eq. 2, |CO| = inf)
    sensor_pose: Pose2D
    angle_min_rad: float            # the beams, counter-clockwise in the sensor frame
    delta_rad: float
    full_circle: bool               # the scanner's beams go all round (not the merged field)
    free_m: np.ndarray              # (beam_count,) how far each beam saw free space (0: unknown)
    counted: np.ndarray             # (K,) bool: not seen through by another view

    @property
    def counted_xy(self) -> np.ndarray:
        """Return the returns that still count in the proof."""
        return self.points_xy[self.counted]

    @property
    def counted_noise_margin_m(self) -> np.ndarray | None:
        return None if self.noise_margin_m is None else self.noise_margin_m[self.counted]


def view_of(opf: ObstaclePointField, params: PlannerParams, cell_m: float) -> ProofView:
    """Return the view of one scan's field: one return per cell of ``cell_m`` and its beams.

    A beam's free range is the distance to its own return (a beam with none, or a point of
    the scan memory, says nothing here: 0).
    """
    cells = np.floor(opf.points_xy / cell_m)
    keep = np.sort(np.unique(cells, axis=0, return_index=True)[1])
    sensor = opf.sensor_pose
    s_xy = np.array([sensor.x_m, sensor.y_m])
    own = opf.points_xy[:opf.size - opf.remembered_count]
    delta = opf.angular_resolution_rad
    free = np.zeros(max(opf.beam_count, 0))
    if own.shape[0] and free.size and delta > 0.0:
        v = own - s_xy
        rel = (np.arctan2(v[:, 1], v[:, 0]) - sensor.yaw_rad - opf.angle_min_rad) % (2 * math.pi)
        beam = np.rint(rel / delta).astype(np.int64) % free.size
        np.maximum.at(free, beam, np.hypot(v[:, 0], v[:, 1]))
    points = opf.points_xy[keep]
    ranges = np.hypot(*(points - s_xy).T)
    noise = None if opf.noise_margin_m is None else opf.noise_margin_m[keep]
    return ProofView(center_xy=opf.center_xy.copy(), points_xy=points, noise_margin_m=noise,
                     angular_m=angular_term(ranges, delta, params, noise), sensor_pose=sensor,
                     angle_min_rad=opf.angle_min_rad, delta_rad=delta,
                     full_circle=opf.sees_all_round, free_m=free,
                     counted=np.ones(points.shape[0], dtype=bool))


def refute(views: list[ProofView], new: ProofView, params: PlannerParams) -> None:
    """Uncount the returns of ``views`` that ``new`` saw through, and those of ``new`` they did.

    Points nearer a sensor than the body radius are left alone: a scanner may not see so near.
    """
    for old in views:
        old.counted &= ~_seen_by(new, old, params)
        new.counted &= ~_seen_by(old, new, params)


def _seen_by(looker: ProofView, seen: ProofView, params: PlannerParams) -> np.ndarray:
    if seen.points_xy.shape[0] == 0 or looker.free_m.size < 2 or looker.delta_rad <= 0.0:
        return np.zeros(seen.points_xy.shape[0], dtype=bool)
    return seen_through(seen.points_xy, seen.angular_m, 0.0, looker.sensor_pose,   # no cell
                        looker.angle_min_rad, looker.delta_rad, looker.full_circle,
                        looker.free_m, params.body_radius_m, params, across=True)
