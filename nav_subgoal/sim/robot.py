"""A differential-drive disc robot: exact arc integration of (v, omega) and contact checks."""
from __future__ import annotations

import math

import numpy as np

from nav_subgoal.planner.types import Pose2D, VelocityCommand, wrap_angle
from nav_subgoal.sim.world import World


def integrate_arc(pose: Pose2D, linear_mps: float, angular_radps: float,
                  dt_s: np.ndarray | float) -> np.ndarray:
    """Return poses (K, 3) reached after each dt in dt_s on the exact arc of (v, omega)."""
    dt = np.atleast_1d(np.asarray(dt_s, dtype=float))
    th = pose.yaw_rad
    dth = angular_radps * dt
    if abs(angular_radps) < 1e-9:
        x = pose.x_m + linear_mps * dt * math.cos(th)
        y = pose.y_m + linear_mps * dt * math.sin(th)
    else:
        radius = linear_mps / angular_radps
        x = pose.x_m + radius * (np.sin(th + dth) - math.sin(th))
        y = pose.y_m - radius * (np.cos(th + dth) - math.cos(th))
    return np.stack([x, y, wrap_angle(th + dth)], axis=1)


class DiffDriveRobot:
    """A disc of radius ``radius_m`` driven by (v, omega) commands.

    A contact is a step whose motion would make the disc overlap an obstacle. The robot then
    stops at the last sampled pose of the step that is still free, so it never moves into an
    obstacle. ``contacts`` counts contact events (a run of consecutive contact steps counts
    once); ``contact_steps`` counts every step that touched.
    """

    def __init__(self, radius_m: float, pose: Pose2D):
        if not radius_m > 0.0:
            raise ValueError(f'radius_m: must be > 0, got {radius_m!r}')
        self.radius_m = float(radius_m)
        self.pose = pose
        self.contacts = 0
        self.contact_steps = 0
        self.distance_m = 0.0
        self.in_contact = False

    def step(self, command: VelocityCommand, dt_s: float, world: World) -> bool:
        """Advance by dt_s on the commanded arc; return True when the step made contact."""
        v, w = float(command.linear_mps), float(command.angular_radps)
        if not (math.isfinite(v) and math.isfinite(w)):
            raise ValueError(f'non-finite velocity command ({v}, {w})')
        arc = abs(v) * dt_s
        samples = max(1, int(math.ceil(arc / (0.25 * self.radius_m))))
        ts = dt_s * np.arange(1, samples + 1) / samples
        poses = integrate_arc(self.pose, v, w, ts)
        touching = world.disc_overlaps(poses[:, :2], self.radius_m) if arc > 0.0 else \
            np.zeros(samples, dtype=bool)
        contact = bool(touching.any())
        if contact:
            first = int(np.argmax(touching))
            if first > 0:
                x, y, yaw = poses[first - 1]
                self.pose = Pose2D(float(x), float(y), float(yaw))
                self.distance_m += arc * first / samples
            else:
                # The first sample already touches: keep the position, still turn.
                self.pose = Pose2D(self.pose.x_m, self.pose.y_m, float(poses[-1, 2]))
            self.contact_steps += 1
            if not self.in_contact:
                self.contacts += 1
        else:
            x, y, yaw = poses[-1]
            self.pose = Pose2D(float(x), float(y), float(yaw))
            self.distance_m += arc
        self.in_contact = contact
        return contact
