"""Pictures of worlds and runs, like the paper's Fig. 8-13 (matplotlib, Agg backend, PNG).

The left panel shows the world, the start S, the goal G, the robot's path and its subgoals
(Fig. 12-13). The right panel shows one cycle: the obstacle point field with each point's
uncertainty circle u_i (Fig. 9), the boundaries in distinct colours (Fig. 10), the blocking
boundary set drawn thick and both exits of the chosen subgoal pairs (Fig. 11).
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use('Agg')
from matplotlib import pyplot as plt  # noqa: E402
from matplotlib.collections import EllipseCollection, PatchCollection  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402
import matplotlib.transforms as mtransforms  # noqa: E402
import numpy as np  # noqa: E402

from nav_subgoal.planner.exits import LEFT, RIGHT  # noqa: E402
from nav_subgoal.planner.params import PlannerParams  # noqa: E402
from nav_subgoal.planner.safety import blocking_boundary  # noqa: E402
from nav_subgoal.sim.runner import RunResult, Snapshot  # noqa: E402
from nav_subgoal.sim.world import World  # noqa: E402
from nav_subgoal.planner.subgoals import subgoal_pair  # noqa: E402
from nav_subgoal.planner.types import Pose2D  # noqa: E402

_OBSTACLE = '#8c8c8c'


def draw_world(ax, world: World, *, alpha: float = 1.0) -> None:
    """Draw the obstacles, walls and occupancy grid of ``world`` on ``ax``."""
    patches = [Polygon(p, closed=True) for p in world.polygons]
    patches += [Circle((x, y), r) for x, y, r in world.circles]
    if patches:
        ax.add_collection(PatchCollection(patches, facecolor=_OBSTACLE, edgecolor='#404040',
                                          linewidth=0.5, alpha=alpha, zorder=1))
    if world.grid is not None:
        g = world.grid
        h, w = g.shape
        rgba = np.zeros((h, w, 4))
        rgba[g.occupied] = (0.45, 0.45, 0.45, alpha)
        if g.unknown is not None:
            rgba[g.unknown & ~g.occupied] = (0.85, 0.85, 0.95, 0.5 * alpha)
        res = g.resolution_m
        im = ax.imshow(rgba, origin='lower', extent=(0.0, w * res, 0.0, h * res),
                       interpolation='nearest', zorder=0)
        im.set_transform(mtransforms.Affine2D().rotate(g.origin.yaw_rad)
                         .translate(g.origin.x_m, g.origin.y_m) + ax.transData)
    x0, y0, x1, y1 = world.bounds
    if world.walls:
        ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color='#404040', linewidth=2.0,
                zorder=1)
    pad = 0.03 * max(x1 - x0, y1 - y0)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect('equal')


def _draw_start_goal(ax, start_xy, goal_xy, radius_m: float) -> None:
    ax.add_patch(Circle(start_xy, radius_m, fill=False, color='tab:blue', linewidth=1.5,
                        zorder=5))
    ax.annotate('S', start_xy, xytext=(6, 6), textcoords='offset points', color='tab:blue',
                fontweight='bold', zorder=6)
    if goal_xy is not None:
        ax.plot(*goal_xy, marker='*', markersize=14, color='tab:red', zorder=6)
        ax.annotate('G', goal_xy, xytext=(6, 6), textcoords='offset points', color='tab:red',
                    fontweight='bold', zorder=6)


def draw_path(ax, result: RunResult, radius_m: float) -> None:
    """Draw the path, the subgoals (a, b, c, ...), S and G (Fig. 12-13)."""
    traj = result.trajectory
    if len(traj):
        ax.plot(traj[:, 0], traj[:, 1], color='tab:blue', linewidth=1.5, zorder=4,
                label='path')
        ax.add_patch(Circle(traj[-1, :2], radius_m, fill=False, color='tab:blue',
                            linestyle='--', zorder=5))
    subs = result.subgoal_points
    if len(subs):
        ax.plot(subs[:, 0], subs[:, 1], 'o', color='tab:orange', markersize=4, zorder=5,
                label=f'subgoals ({len(subs)})')
        if len(subs) <= 26:
            for i, xy in enumerate(subs):
                ax.annotate(chr(ord('a') + i), xy, xytext=(3, -10), textcoords='offset points',
                            fontsize=8, color='tab:orange', zorder=6)
    _draw_start_goal(ax, np.asarray(result.start[:2]), np.asarray(result.goal), radius_m)


def both_pairs(snap: Snapshot, params: PlannerParams, goal_xy) -> dict:
    """Return the left and right subgoal pairs (Alg. 1 and 2) of a cycle, as in Fig. 11.

    The navigator computes only the side its strategy asks for; the figure shows both, from
    the same OPF/OBF, the blocking boundary b* of [CG] (eq. 7) and the core's own functions.
    """
    out = snap.output
    if out.opf is None or out.obf is None or goal_xy is None or not out.opf.size:
        return {}
    c = snap.pose.xy
    blocked = blocking_boundary(out.opf, out.obf, params, c, np.asarray(goal_xy, dtype=float))
    if blocked is None:
        return {}
    return {side: subgoal_pair(out.opf, out.obf, params, c, blocked[0], side)
            for side in (LEFT, RIGHT)}


def draw_cycle(ax, world: World, snap: Snapshot, radius_m: float, goal_xy=None, *,
               params: PlannerParams | None = None, max_range_m: float | None = None) -> None:
    """Draw one cycle: OPF with uncertainty circles, OBF colours, blocking set and exits."""
    draw_world(ax, world, alpha=0.35)
    out = snap.output
    opf, obf = out.opf, out.obf
    c = snap.pose.xy
    ax.add_patch(Circle(c, radius_m, fill=False, color='tab:blue', linewidth=1.5, zorder=5))
    if max_range_m is not None and np.isfinite(max_range_m):
        sensor = opf.sensor_pose.xy if opf is not None else c
        ax.add_patch(Circle(sensor, max_range_m, fill=False, color='tab:blue', alpha=0.4,
                            linestyle='--', linewidth=0.8, zorder=2))
    pairs = both_pairs(snap, params, goal_xy) if params is not None else {}
    if pairs:
        blocking = list(dict.fromkeys(k for q in pairs.values() for k in q.blocking_set))
        exits = [(None if q.closed else q.subgoal_xy, name, colour)
                 for q, name, colour in ((pairs[LEFT], 'S_L', 'tab:green'),
                                         (pairs[RIGHT], 'S_R', 'tab:purple'))]
    else:
        blocking = list(out.blocking_set)
        exits = [(out.left_exit_xy, 'S_L', 'tab:green'),
                 (out.right_exit_xy, 'S_R', 'tab:purple')]
    if opf is not None and opf.size:
        pts = opf.points_xy
        u = np.asarray(opf.uncertainty_m)
        ax.add_collection(EllipseCollection(2 * u, 2 * u, np.zeros(len(u)), units='xy',
                                            offsets=pts, offset_transform=ax.transData,
                                            facecolors='none', edgecolors='#b0b0b0',
                                            linewidths=0.4, zorder=2))
        labels = np.asarray(obf.labels) if obf is not None else np.zeros(len(pts), int)
        cmap = plt.get_cmap('tab20')
        colours = cmap(labels % 20)
        ax.scatter(pts[:, 0], pts[:, 1], s=4, c=colours, zorder=3)
        if obf is not None:
            for k in range(obf.count):
                members = obf.members(k)
                if len(members) == 0:
                    continue
                mid = pts[members[len(members) // 2]]
                ax.annotate(f'b{k + 1}', mid, fontsize=7, color=cmap(k % 20), zorder=6,
                            xytext=(2, 2), textcoords='offset points')
            for k in blocking:
                members = obf.members(int(k))
                ax.plot(pts[members, 0], pts[members, 1], color='black', linewidth=2.5,
                        alpha=0.6, zorder=2.5)
    for xy, name, colour in exits:
        if xy is not None:
            ax.plot([c[0], xy[0]], [c[1], xy[1]], color=colour, linewidth=1.0, zorder=4)
            ax.plot(*xy, marker='D', color=colour, markersize=6, zorder=6)
            ax.annotate(name, xy, xytext=(4, 4), textcoords='offset points', color=colour,
                        fontweight='bold', zorder=6)
    if goal_xy is not None:
        ax.plot([c[0], goal_xy[0]], [c[1], goal_xy[1]], color='tab:red', linewidth=0.8,
                linestyle=':', zorder=4)
        ax.plot(*goal_xy, marker='*', markersize=14, color='tab:red', zorder=6)
    n_b = obf.count if obf is not None else 0
    names = ', '.join(f'b{k + 1}' for k in blocking) or 'none'
    ax.set_title(f'cycle {snap.cycle} (t = {snap.time_s:.1f} s): {opf.size if opf else 0} '
                 f'points, {n_b} boundaries, blocking set {{{names}}}', fontsize=9)


def plot_run(world: World, result: RunResult, path: str | Path, *, radius_m: float,
             snapshot: str = 'first_blocked', title: str | None = None) -> Path:
    """Write a PNG of a run: the path (left) and one cycle's OPF/OBF (right). Return its path."""
    path = Path(path)
    if path.parent and not path.parent.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
    snap = result.snapshots.get(snapshot) or result.snapshots.get('first')
    ncols = 2 if snap is not None else 1
    fig, axes = plt.subplots(1, ncols, figsize=(7.5 * ncols, 6.5), squeeze=False)
    ax = axes[0, 0]
    draw_world(ax, world)
    draw_path(ax, result, radius_m)
    ax.legend(loc='lower right', fontsize=8)
    ax.set_title(title or f'{result.world}: strategy {result.strategy}, {result.outcome}, '
                          f'path {result.path_length_m:.2f} m', fontsize=10)
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    if snap is not None:
        draw_cycle(axes[0, 1], world, snap, radius_m, goal_xy=np.asarray(result.goal),
                   params=result.params, max_range_m=result.max_range_m)
        axes[0, 1].set_xlabel('x [m]')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_world(world: World, path: str | Path, *, radius_m: float = 0.13) -> Path:
    """Write a PNG of a world with its start and goal (Fig. 8)."""
    path = Path(path)
    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    draw_world(ax, world)
    _draw_start_goal(ax, world.start.xy, world.goal, radius_m)
    mount = Pose2D(float(world.laser.get('mount_x_m', 0.0)),
                   float(world.laser.get('mount_y_m', 0.0)), 0.0)
    sensor = world.start.compose(mount)
    ax.add_patch(Circle(sensor.xy, 0.25 * radius_m, fill=False, color='black', linewidth=2.0,
                        zorder=6))   # the laser, off the robot's centre (Fig. 8)
    ax.set_title(world.name, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


__all__ = ['both_pairs', 'draw_cycle', 'draw_path', 'draw_world', 'plot_run', 'plot_world']
