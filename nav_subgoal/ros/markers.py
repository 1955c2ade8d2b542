"""
The planner's markers as CDR bytes, fast: numpy arrays in, serialised MarkerArray out.

``conversions.markers_from_output`` builds one rclpy Point per obstacle point, which costs
tens of milliseconds per scan of 1000 beams; a bag writer does not need the message objects,
only their bytes. :func:`markers_cdr` writes the very bytes that
``rclpy.serialization.serialize_message(markers_from_output(...))`` gives (same namespaces,
ids, colours and points; a test checks them byte for byte), in well under a millisecond.
"""
from __future__ import annotations

import math
import struct
from typing import Sequence

import numpy as np

from nav_subgoal.ros.conversions import boundary_colour, lane_outline
from nav_subgoal.planner.types import NavigatorOutput, Pose2D

ADD, DELETEALL = 0, 3
CYLINDER, SPHERE, LINE_STRIP, LINE_LIST, POINTS = 3, 2, 4, 5, 8


class _Cdr:
    """A little-endian CDR (XCDR1) buffer; alignment counts from after the 4-byte header."""

    def __init__(self):
        self.buf = bytearray(b'\x00\x01\x00\x00')

    def align(self, n: int) -> None:
        pad = -(len(self.buf) - 4) % n
        if pad:
            self.buf += b'\x00' * pad

    def u32(self, value: int) -> None:
        self.align(4)
        self.buf += struct.pack('<I', value)

    def i32s(self, *values: int) -> None:
        self.align(4)
        self.buf += struct.pack(f'<{len(values)}i', *values)

    def string(self, text: str) -> None:
        data = text.encode('utf-8') + b'\x00'
        self.u32(len(data))
        self.buf += data

    def f64s(self, *values: float) -> None:
        self.align(8)
        self.buf += struct.pack(f'<{len(values)}d', *values)

    def points(self, xyz: np.ndarray) -> None:
        self.u32(len(xyz))
        if len(xyz):
            self.align(8)
            self.buf += np.ascontiguousarray(xyz, dtype='<f8').tobytes()


_TRAILERS: dict[int, bytes] = {}


def _trailer(offset: int) -> bytes:
    """Return the empty fields after ``points`` (colors ... mesh_use_embedded_materials)."""
    if offset not in _TRAILERS:
        c = _Cdr()
        c.buf += b'\x00' * offset
        start = len(c.buf)
        c.u32(0)                     # colors
        c.string('')                 # texture_resource
        c.i32s(0)
        c.u32(0)                     # texture.header.stamp
        c.string('')                 # texture.header.frame_id
        c.string('')                 # texture.format
        c.u32(0)                     # texture.data
        c.u32(0)                     # uv_coordinates
        c.string('')                 # text
        c.string('')                 # mesh_resource
        c.string('')                 # mesh_file.filename
        c.u32(0)                     # mesh_file.data
        c.buf += b'\x00'             # mesh_use_embedded_materials
        _TRAILERS[offset] = bytes(c.buf[start:])
    return _TRAILERS[offset]


def _xyz(xy: np.ndarray, z: float = 0.0) -> np.ndarray:
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    out = np.empty((len(xy), 3))
    out[:, :2] = xy
    out[:, 2] = z
    return out


class _Markers:
    """The markers of one array, each encoded as it is added."""

    def __init__(self, sec: int, nanosec: int, frame_id: str):
        self.body = _Cdr()
        frame = frame_id.encode('utf-8') + b'\x00'
        # header: stamp (4-aligned at the start of every marker) and frame_id
        self.head = _STAMP.pack(sec, nanosec) + _U32.pack(len(frame)) + frame
        self.count = 0

    def add(self, ns: str, mid: int, mtype: int, rgba, scale, *, action: int = ADD,
            position=(0.0, 0.0, 0.0), orientation=(0.0, 0.0, 0.0, 1.0),
            points: np.ndarray | None = None) -> None:
        c = self.body
        c.align(4)
        buf = c.buf
        name = ns.encode('utf-8') + b'\x00'
        buf += self.head
        buf += b'\x00' * (-(len(buf) - 4) % 4)
        buf += _U32.pack(len(name))
        buf += name
        buf += b'\x00' * (-(len(buf) - 4) % 4)
        buf += _ID_TYPE_ACTION.pack(mid, mtype, action)
        buf += b'\x00' * (-(len(buf) - 4) % 8)
        buf += _POSE_TO_LOCKED.pack(*position, *orientation, *scale, *rgba, 0, 0, 0)
        if points is None or not len(points):
            buf += b'\x00' * (-(len(buf) - 4) % 4)
            buf += b'\x00\x00\x00\x00'
        else:
            c.points(points)
        buf += _trailer((len(buf) - 4) % 4)
        self.count += 1


_RING_T = np.linspace(0.0, 2.0 * math.pi, 33)   # the robot's outline, as markers_from_output
_RING_COS, _RING_SIN = np.cos(_RING_T), np.sin(_RING_T)
_STAMP = struct.Struct('<iI')
_U32 = struct.Struct('<I')
_ID_TYPE_ACTION = struct.Struct('<3i')
# pose (7 f64), scale (3 f64), color (4 f32), lifetime (i32, u32), frame_locked (bool)
_POSE_TO_LOCKED = struct.Struct('<10d4fiIB')


def markers_cdr(output: NavigatorOutput, *, pose: Pose2D | None, radius_m: float,
                goal_xy: Sequence[float] | None, stamp_ns: int,
                frame_id: str = 'odom') -> bytes:
    """Return the CDR of markers_from_output(...) with the stamp given in nanoseconds."""
    sec, nanosec = int(stamp_ns // 1_000_000_000), int(stamp_ns % 1_000_000_000)
    arr = _Markers(sec, nanosec, frame_id)
    arr.body.u32(0)   # placeholder for the count: keeps the body's alignment as in the array
    arr.add('', 0, 0, (0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), action=DELETEALL,
            orientation=(0.0, 0.0, 0.0, 1.0))
    if pose is not None:
        ring = np.column_stack([pose.x_m + radius_m * _RING_COS, pose.y_m + radius_m * _RING_SIN])
        ring = np.vstack([ring, [pose.x_m, pose.y_m],
                          [pose.x_m + radius_m * math.cos(pose.yaw_rad),
                           pose.y_m + radius_m * math.sin(pose.yaw_rad)]])
        arr.add('robot', 0, LINE_STRIP, (1.0, 1.0, 1.0, 0.9), (0.01, 0.0, 0.0),
                points=_xyz(ring))
    if goal_xy is not None:
        arr.add('goal', 0, CYLINDER, (1.0, 0.84, 0.0, 0.8), (0.15, 0.15, 0.05),
                position=(float(goal_xy[0]), float(goal_xy[1]), 0.0))
    opf = output.opf
    pts = np.asarray(getattr(opf, 'points_xy', np.zeros((0, 2))), dtype=float).reshape(-1, 2)
    if len(pts):
        arr.add('obstacle_points', 0, POINTS, (0.7, 0.7, 0.7, 1.0), (0.02, 0.02, 0.0),
                points=_xyz(pts))
        u = np.asarray(getattr(opf, 'uncertainty_m', np.zeros(len(pts))), dtype=float)
        centre = getattr(opf, 'center_xy', None)
        centre = pts.mean(axis=0) if centre is None else np.asarray(centre, dtype=float)
        d = pts - centre
        norm = np.linalg.norm(d, axis=1, keepdims=True)
        unit = np.divide(d, norm, out=np.zeros_like(d), where=norm > 0)
        ends = np.empty((2 * len(pts), 2))
        ends[0::2] = pts - unit * u[:, None]
        ends[1::2] = pts + unit * u[:, None]
        arr.add('uncertainty', 0, LINE_LIST, (1.0, 0.55, 0.0, 0.6), (0.005, 0.0, 0.0),
                points=_xyz(ends))
    obf = output.obf
    count = int(getattr(obf, 'count', 0) or 0)
    blocking = {int(k) for k in output.blocking_set}
    for k in range(count if len(pts) else 0):
        idx = np.asarray(obf.members(k), dtype=int)
        if idx.size == 0:
            continue
        kind = LINE_STRIP if idx.size > 1 else POINTS
        arr.add('boundaries', k, kind, (*boundary_colour(k), 1.0), (0.02, 0.02, 0.0),
                points=_xyz(pts[idx], 0.01))
        if k in blocking:
            arr.add('blocking_set', k, kind, (1.0, 0.0, 0.0, 0.5), (0.06, 0.06, 0.0),
                    points=_xyz(pts[idx], 0.005))
    for mid, xy, rgb in ((0, output.left_exit_xy, (0.0, 0.9, 0.0)),
                         (1, output.right_exit_xy, (0.1, 0.3, 1.0))):
        if xy is not None:
            x, y = np.asarray(xy, dtype=float).reshape(-1)[:2]
            arr.add('exits', mid, SPHERE, (*rgb, 0.9), (0.08, 0.08, 0.08), position=(x, y, 0.0))
    if output.subgoal_xy is not None:
        s = np.asarray(output.subgoal_xy, dtype=float).reshape(-1)[:2]
        arr.add('subgoal', 0, SPHERE, (1.0, 1.0, 0.0, 1.0), (0.07, 0.07, 0.07),
                position=(s[0], s[1], 0.0))
        if output.subgoal_obstacle_xy is not None:
            o = np.asarray(output.subgoal_obstacle_xy, dtype=float).reshape(-1)[:2]
            arr.add('subgoal', 1, LINE_LIST, (1.0, 1.0, 0.0, 0.7), (0.01, 0.0, 0.0),
                    points=_xyz(np.vstack([s, o])))
    if output.segment is not None:
        outline = lane_outline(output.segment, radius_m)
        arr.add('lane', 0, LINE_STRIP, (0.0, 1.0, 1.0, 0.8), (0.01, 0.0, 0.0),
                points=_xyz(outline))
    buf = arr.body.buf
    buf[4:8] = struct.pack('<I', arr.count)
    return bytes(buf)
