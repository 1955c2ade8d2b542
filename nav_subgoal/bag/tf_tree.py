"""The transforms a bag holds on /tf and /tf_static, for a replay without an odometry topic.

Many recorded bags (a robot's own ``ros2 bag record -a``, public datasets) carry the robot's
motion only as tf2_msgs/TFMessage on /tf (odom -> base_footprint -> base_link ...) and the
scanner's mount on /tf_static (base_link -> laser). tf2 is not installed here, so this is the
little of it that a replay needs: the newest transform of every parent -> child edge, and the
chain of edges between two frames, composed in 3D and read as a planar pose (REP 103: x
forward, y left, yaw about z). Times are not interpolated: the newest edge counts, as for
odometry messages.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from nav_subgoal.planner.types import Pose2D

TF_MESSAGE = 'tf2_msgs/msg/TFMessage'
MAX_CHAIN = 16                  # edges between two frames, at most (a loop is no chain)
LEVEL_TOLERANCE_RAD = 0.1       # a laser tilted more than this is not mounted level


def _frame(name: str) -> str:
    """Return a frame id without the leading '/' that ROS 1 conversions keep."""
    return str(name).lstrip('/')


@dataclass(frozen=True)
class Transform:
    """A rigid transform: the child frame's origin and axes in the parent frame."""

    translation: np.ndarray      # (3,) m
    rotation: np.ndarray         # (4,) unit quaternion x, y, z, w

    def then(self, inner: Transform) -> Transform:
        """Return self * inner: the transform of inner's child in self's parent frame."""
        return Transform(self.translation + _rotate(self.rotation, inner.translation),
                         _multiply(self.rotation, inner.rotation))

    def planar(self) -> Pose2D:
        """Return x, y and the heading of the child's x axis about the parent's z axis."""
        x_axis = _rotate(self.rotation, np.array([1.0, 0.0, 0.0]))
        return Pose2D(float(self.translation[0]), float(self.translation[1]),
                      math.atan2(float(x_axis[1]), float(x_axis[0])))

    def is_level(self, tolerance_rad: float = LEVEL_TOLERANCE_RAD) -> bool:
        """Return True if the child's z axis is within tolerance of the parent's z axis."""
        z_axis = _rotate(self.rotation, np.array([0.0, 0.0, 1.0]))
        return float(z_axis[2]) >= math.cos(tolerance_rad)


IDENTITY = Transform(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))


def _multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz])


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    u, w = q[:3], q[3]
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def transform_of(stamped) -> Transform | None:
    """Return the Transform of a geometry_msgs/TransformStamped, None if not finite or not unit."""
    t, r = stamped.transform.translation, stamped.transform.rotation
    translation = np.array([t.x, t.y, t.z], dtype=float)
    rotation = np.array([r.x, r.y, r.z, r.w], dtype=float)
    norm = float(np.linalg.norm(rotation))
    if not (np.isfinite(translation).all() and np.isfinite(rotation).all()) or norm < 1e-6:
        return None
    return Transform(translation, rotation / norm)


class TfTree:
    """The newest transform of every parent -> child edge seen on /tf and /tf_static."""

    def __init__(self):
        self._edges: dict[str, tuple[str, Transform]] = {}      # child -> (parent, transform)

    def add(self, msg) -> set[str]:
        """Take a tf2_msgs/TFMessage; return the child frames it updated (bad ones skipped)."""
        updated = set()
        for stamped in msg.transforms:
            transform = transform_of(stamped)
            child, parent = _frame(stamped.child_frame_id), _frame(stamped.header.frame_id)
            if transform is None or not child or not parent or child == parent:
                continue
            self._edges[child] = (parent, transform)
            updated.add(child)
        return updated

    def chain(self, parent: str, child: str) -> list[str] | None:
        """Return the frames from child up to parent (child first), None if not connected."""
        parent, frames = _frame(parent), [_frame(child)]
        while frames[-1] != parent:
            edge = self._edges.get(frames[-1])
            if edge is None or len(frames) > MAX_CHAIN:
                return None
            frames.append(edge[0])
        return frames

    def lookup(self, parent: str, child: str) -> Transform | None:
        """Return the transform of ``child`` in ``parent`` (the composed chain), or None."""
        frames = self.chain(parent, child)
        if frames is None:
            return None
        out = IDENTITY
        for frame in reversed(frames[:-1]):           # from the parent down to the child
            out = out.then(self._edges[frame][1])
        return out

    @property
    def frames(self) -> list[str]:
        """Return every frame that appears in an edge (sorted)."""
        return sorted({*self._edges, *(parent for parent, _ in self._edges.values())})


def laser_mount(tree: TfTree, base_frame: str, laser_frame: str) -> tuple[dict, str]:
    """Return the planner's laser_x_m / laser_y_m / laser_yaw_rad from the tree, and a note.

    The dict is empty when the tree does not join the two frames, or when the scanner is not
    mounted level (tilted or upside down: its scan is then no planar fan about base_link's z,
    and the laser_* parameters cannot say so); the note says which, for the replay's summary.
    """
    if _frame(laser_frame) == _frame(base_frame):
        return {}, f'the scan is in {base_frame}'
    mount = tree.lookup(base_frame, laser_frame)
    if mount is None:
        return {}, f'no transform from {base_frame} to {laser_frame} on /tf_static or /tf'
    if not mount.is_level():
        return {}, (f'{laser_frame} is not mounted level on {base_frame} (tilted more than '
                    f'{LEVEL_TOLERANCE_RAD:g} rad, or upside down): its mount is not used')
    pose = mount.planar()
    return ({'laser_x_m': pose.x_m, 'laser_y_m': pose.y_m, 'laser_yaw_rad': pose.yaw_rad},
            f'{laser_frame} at ({pose.x_m:.3f}, {pose.y_m:.3f}) m, {pose.yaw_rad:.3f} rad on '
            f"{base_frame}, from the bag's transforms")
