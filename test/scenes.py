"""Small hand-built worlds for the core's tests: wall segments, a ray caster and a kinematic loop.

Kept apart from nav_subgoal.sim on purpose: the core's tests must not depend on the simulator.
"""
from __future__ import annotations

import math

import numpy as np

from nav_subgoal.planner.navigator import Navigator
from nav_subgoal.planner.obstacle_points import ObstaclePointField
from nav_subgoal.planner.types import LaserScan, Mode, Pose2D


def cast(sensor: Pose2D, segments: np.ndarray, *, beams: int = 360, fov_rad: float = 2 * math.pi,
         max_range_m: float = 8.0) -> LaserScan:
    """Cast a scan from a sensor pose against (M, 2, 2) wall segments; no echo is +inf."""
    full = fov_rad >= 2 * math.pi - 1e-9
    inc = fov_rad / beams if full else fov_rad / (beams - 1)
    angle_min = -math.pi if full else -fov_rad / 2
    ang = sensor.yaw_rad + angle_min + inc * np.arange(beams)
    d = np.column_stack((np.cos(ang), np.sin(ang)))[:, None, :]            # (B, 1, 2)
    a, e = segments[None, :, 0, :], (segments[:, 1] - segments[:, 0])[None]  # (1, M, 2)
    w = a - sensor.xy
    den = d[..., 0] * -e[..., 1] + d[..., 1] * e[..., 0]
    with np.errstate(divide='ignore', invalid='ignore'):
        t = (w[..., 0] * -e[..., 1] + w[..., 1] * e[..., 0]) / den
        s = (d[..., 0] * w[..., 1] - d[..., 1] * w[..., 0]) / den
    hit = (den != 0) & (t > 0) & (s >= 0) & (s <= 1)
    ranges = np.where(hit, t, np.inf).min(axis=1, initial=np.inf)
    ranges[ranges >= max_range_m] = np.inf
    return LaserScan(angle_min, inc, 0.02, max_range_m, ranges)


def polyline(*xy: tuple[float, float], closed: bool = False) -> np.ndarray:
    """Return the segments of a polyline (optionally closed) as an (M, 2, 2) array."""
    p = np.asarray(xy, dtype=float)
    q = np.roll(p, -1, axis=0)
    segs = np.stack((p, q), axis=1)
    return segs if closed else segs[:-1]


def box(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    """Return the four walls of an axis-aligned rectangle."""
    return polyline((x0, y0), (x1, y0), (x1, y1), (x0, y1), closed=True)


def clearance(xy: np.ndarray, segments: np.ndarray) -> float:
    """Return the distance from a point to the nearest wall."""
    a, b = segments[:, 0], segments[:, 1]
    ab = b - a
    t = np.clip(((xy - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-12), 0, 1)
    return float(np.hypot(*(a + t[:, None] * ab - xy).T).min())


def opf_from_points(points_xy, uncertainty_m, center_xy=(0.0, 0.0),
                    full_circle: bool = False) -> ObstaclePointField:
    """Build an obstacle point field from explicit points (for hand-computed cases)."""
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    c = np.asarray(center_xy, dtype=float)
    d = np.hypot(*(p - c).T)
    return ObstaclePointField(
        points_xy=p, beam_index=np.arange(len(p)), range_m=d, distance_m=d,
        uncertainty_m=np.asarray(uncertainty_m, dtype=float) * np.ones(len(p)), center_xy=c,
        sensor_pose=Pose2D(*c, 0.0), angle_min_rad=-math.pi, angle_max_rad=math.pi,
        angular_resolution_rad=2 * math.pi / max(len(p), 1), full_circle=full_circle,
        beam_count=len(p), invalid_count=0)


def integrate(pose: Pose2D, v: float, w: float, dt: float) -> Pose2D:
    """Integrate a differential-drive command exactly over dt."""
    if abs(w) < 1e-9:
        return Pose2D(pose.x_m + v * dt * math.cos(pose.yaw_rad),
                      pose.y_m + v * dt * math.sin(pose.yaw_rad), pose.yaw_rad)
    th = pose.yaw_rad + w * dt
    return Pose2D(pose.x_m + v / w * (math.sin(th) - math.sin(pose.yaw_rad)),
                  pose.y_m - v / w * (math.cos(th) - math.cos(pose.yaw_rad)), th)


def drive(nav: Navigator, segments: np.ndarray, start: Pose2D, *, max_steps: int = 3000,
          dt: float = 0.1, **scan_kw) -> dict:
    """Run the navigator closed loop; return the outputs, the path and the least clearance."""
    pose, outputs, path = start, [], [start.xy]
    mount = Pose2D(nav.params.laser_x_m, nav.params.laser_y_m, nav.params.laser_yaw_rad)
    least = math.inf
    for _ in range(max_steps):
        out = nav.step(cast(pose.compose(mount), segments, **scan_kw), pose, dt)
        outputs.append(out)
        if out.mode.is_final:
            break
        pose = integrate(pose, out.command.linear_mps, out.command.angular_radps, dt)
        path.append(pose.xy)
        least = min(least, clearance(pose.xy, segments))
    modes = [o.mode for o in outputs]
    return {'outputs': outputs, 'modes': modes, 'final': modes[-1], 'pose': pose,
            'path': np.array(path), 'min_clearance': least,
            'mode_set': set(modes), 'contact': Mode.CONTACT in modes}


def bend() -> np.ndarray:
    """Rule 16's corridor bend (the bench's maze 4 round its goal, scaled by 0.6).

    The inner corner is at the origin, its block's faces run west and north from it; a wall
    stands east of the goal's corridor; the floor runs under the robot. Start (0.07, -0.14)
    heading east, goal (0.3, 0.9) round the corner.
    """
    return np.concatenate((polyline((-1.8, 0.0), (0.0, 0.0), (0.0, 1.2), (1.8, 1.2)),
                           polyline((-1.8, -0.6), (0.6, -0.6), (0.6, 0.6), (1.2, 0.6))))
