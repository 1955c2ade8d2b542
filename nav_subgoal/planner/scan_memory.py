"""A short memory of returns for scanners of less than 360 degrees (an extension of the paper).

The paper's robot has a 360 degree laser. A SICK 180 or 270 degree scanner does not see
behind it, and a planner that forgets what it saw a moment ago turns back and forth between
views. The memory keeps, for a few seconds, the returns that now lie in the sector the
scanner does not cover, and appends them to the obstacle point field in counter-clockwise
order after the scan's own points (eq. 3), with u_i from eq. 2 at their current range.
Returns inside the covered sector always come from the current scan: fresh data wins. With a
360 degree scan the memory is empty and the planner is the paper's.
"""
from __future__ import annotations

from dataclasses import replace
import math

import numpy as np

from nav_subgoal.planner.obstacle_points import ObstaclePointField, uncertainty
from nav_subgoal.planner.params import PlannerParams


class ScanMemory:
    """Recent returns in the odom frame, one per angular bin of the scanner's resolution."""

    def __init__(self):
        self.points_xy = np.zeros((0, 2))
        self.stamps_s = np.zeros(0)

    def clear(self) -> None:
        """Forget every remembered return."""
        self.points_xy, self.stamps_s = np.zeros((0, 2)), np.zeros(0)

    def merge(self, opf: ObstaclePointField, time_s: float,
              params: PlannerParams) -> ObstaclePointField:
        """Return the OPF completed with remembered returns in the unseen sector; update."""
        horizon = params.scan_memory_s
        if horizon <= 0.0 or opf.sees_all_round:
            self.clear()
            return opf
        sensor = opf.sensor_pose
        delta = opf.angular_resolution_rad
        v = self.points_xy - sensor.xy
        rel = (np.arctan2(v[:, 1], v[:, 0]) - sensor.yaw_rad - opf.angle_min_rad) % (2 * math.pi)
        rng = np.hypot(v[:, 0], v[:, 1])
        span = opf.angle_max_rad - opf.angle_min_rad
        keep = ((rel > span + 0.5 * delta) & (rel < 2 * math.pi - 0.5 * delta)
                & (time_s - self.stamps_s <= horizon) & (rng < opf.range_max_m))
        rel, rng, idx = rel[keep], rng[keep], np.flatnonzero(keep)
        # One return per bin of width delta: the nearest, in counter-clockwise order.
        bins = np.floor(rel / delta).astype(int)
        order = np.lexsort((rng, bins))
        first = order[np.unique(bins[order], return_index=True)[1]]
        kept = idx[first]
        old_xy, old_t = self.points_xy[kept], self.stamps_s[kept]
        self.points_xy = np.concatenate((opf.points_xy[:opf.size - opf.remembered_count], old_xy))
        self.stamps_s = np.concatenate((np.full(opf.size - opf.remembered_count, time_s), old_t))
        if kept.size == 0:
            return opf
        c = opf.center_xy
        distance = np.hypot(*(old_xy - c).T)
        u = uncertainty(rng[first], distance, delta, params)
        noise = None if opf.noise_margin_m is None else np.concatenate(
            (opf.noise_margin_m, np.full(kept.size, params.range_noise_margin_m)))
        return replace(
            opf, points_xy=np.concatenate((opf.points_xy, old_xy)), noise_margin_m=noise,
            beam_index=np.concatenate((opf.beam_index, np.full(kept.size, -1))),
            range_m=np.concatenate((opf.range_m, rng[first])),
            distance_m=np.concatenate((opf.distance_m, distance)),
            uncertainty_m=np.concatenate((opf.uncertainty_m, u)),
            full_circle=True, remembered_count=int(kept.size), _derived={})
