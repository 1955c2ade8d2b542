"""
RViz markers: one description, two encodings.

What is drawn is described once, as :class:`MarkerSpec` values (namespace, id, type, colour,
scale, pose, points), by :func:`planner_markers` (what one navigator step saw) and
:func:`world_marker_specs` (a simulated world). Both encodings are derived from that list:

- :func:`markers_cdr`: the serialised visualization_msgs/MarkerArray, written with numpy in
  about 0.2 ms for a 1080-beam scan; planner_node publishes these bytes and the bag tools
  write them. It is the package's one hand-made CDR encoder: rclpy takes about 7 ms (it
  converts every geometry_msgs/Point one by one) and rosbags at least 2 ms for the same array
  (benchmarks/bench_codecs.py), against the node's 25 ms scan period and the bag replay's
  ~0.45 ms a scan;
- :func:`marker_array`: the rclpy MarkerArray (fake_laser_node's latched world, and the
  reference that test_markers.py holds the encoder to, byte for byte).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
import struct
from typing import Sequence

import numpy as np
from visualization_msgs.msg import Marker

from nav_subgoal.planner.types import NavigatorOutput, Pose2D

#: Marker namespaces of planner_markers (planner_node's ``~/markers``), in drawing order.
MARKER_NAMESPACES = ('robot', 'goal', 'obstacle_points', 'uncertainty', 'boundaries',
                     'blocking_set', 'exits', 'subgoal', 'lane', 'memory', 'chain')
#: At most this many remembered points are drawn (every k-th beyond it: RViz's cost).
MAX_MEMORY_POINTS = 20_000
#: Namespaces of the world markers published by fake_laser_node on ``~/world``.
WORLD_MARKER_NAMESPACES = ('bounds', 'obstacles', 'circles', 'grid', 'start', 'goal')
MAX_GRID_CELLS = 50_000  # larger grids are drawn with every other cell (and so on)

# visualization_msgs/Marker's constants, read once (on the class, each read is a call).
ARROW, CUBE_LIST, CYLINDER, SPHERE = Marker.ARROW, Marker.CUBE_LIST, Marker.CYLINDER, \
    Marker.SPHERE
LINE_STRIP, LINE_LIST, POINTS = Marker.LINE_STRIP, Marker.LINE_LIST, Marker.POINTS
ADD, DELETEALL = Marker.ADD, Marker.DELETEALL

_PALETTE = ((0.90, 0.10, 0.29), (0.24, 0.71, 0.29), (0.26, 0.39, 0.85), (0.96, 0.51, 0.19),
            (0.57, 0.12, 0.71), (0.27, 0.94, 0.94), (0.94, 0.20, 0.90), (0.74, 0.96, 0.05),
            (0.98, 0.75, 0.83), (0.00, 0.50, 0.50), (0.60, 0.39, 0.16), (0.50, 0.00, 0.00))
_NO_POINTS = np.zeros((0, 3))
_NO_POINTS.setflags(write=False)


@dataclass(frozen=True, eq=False)
class MarkerSpec:
    """One visualization_msgs/Marker, free of rclpy: the fields both encodings write.

    ``points`` is an (N, 3) float array in the array's frame (empty for shapes placed by
    ``position``). Every other Marker field keeps its default (lifetime 0, not frame locked,
    no per-point colours, text, texture or mesh).
    """

    ns: str
    id: int
    type: int
    rgba: tuple[float, float, float, float]
    scale: tuple[float, float, float]
    action: int = ADD
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    points: np.ndarray = field(default_factory=lambda: _NO_POINTS)


def boundary_colour(k: int) -> tuple[float, float, float]:
    """Return the RGB colour of boundary k (a 12-colour cycle, distinct neighbours)."""
    return _PALETTE[int(k) % len(_PALETTE)]


def lane_outline(segment, radius_m: float) -> np.ndarray:
    """Return the closed outline (5, 2) of the lane Gamma([CS], r) around a segment (C, S)."""
    c, s = np.asarray(segment, dtype=float).reshape(2, 2)
    d = s - c
    length = float(np.hypot(*d))
    normal = np.array([-d[1], d[0]]) / length if length > 0 else np.array([0.0, 1.0])
    return np.vstack([c + radius_m * normal, s + radius_m * normal, s - radius_m * normal,
                      c - radius_m * normal, c + radius_m * normal])


def _xyz(xy, z: float = 0.0) -> np.ndarray:
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    out = np.empty((len(xy), 3))
    out[:, :2] = xy
    out[:, 2] = z
    return out


def _xy(value) -> tuple[float, float]:
    x, y = np.asarray(value, dtype=float).reshape(-1)[:2]
    return float(x), float(y)


_RING_T = np.linspace(0.0, 2.0 * math.pi, 33)   # the robot's outline: 32 sides, closed
_RING_COS, _RING_SIN = np.cos(_RING_T), np.sin(_RING_T)


def planner_markers(output: NavigatorOutput, *, pose: Pose2D | None, radius_m: float,
                    goal_xy: Sequence[float] | None) -> list[MarkerSpec]:
    """
    Return the markers drawing what one navigator step saw (planner_node's ``~/markers``).

    A DELETEALL first, then the namespaces of MARKER_NAMESPACES: ``robot`` (LINE_STRIP: the
    disc of radius r and a radius along the heading), ``goal`` (CYLINDER), ``obstacle_points``
    (POINTS, grey), ``uncertainty`` (LINE_LIST: each point's +/- u_i interval along its beam),
    ``boundaries`` (one LINE_STRIP per boundary, id = boundary index, colour
    boundary_colour(id); POINTS for a one-point boundary), ``blocking_set`` (the same, red and
    thick), ``exits`` (SPHERE: id 0 the left exit, green; id 1 the right exit, blue),
    ``subgoal`` (id 0 a SPHERE at S, id 1 a LINE_LIST to its obstacle point), ``lane``
    (LINE_STRIP: the outline of the 2 r wide lane C-S being checked) and, in memory mode,
    ``memory`` (POINTS, dark blue: the remembered obstacle field, at most MAX_MEMORY_POINTS)
    and ``chain`` (LINE_STRIP, magenta: the planned chain C, S_1 .. G).
    """
    specs = [MarkerSpec('', 0, ARROW, (0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                        action=DELETEALL)]
    if pose is not None:
        ring = np.column_stack([pose.x_m + radius_m * _RING_COS, pose.y_m + radius_m * _RING_SIN])
        ring = np.vstack([ring, [pose.x_m, pose.y_m],
                          [pose.x_m + radius_m * math.cos(pose.yaw_rad),
                           pose.y_m + radius_m * math.sin(pose.yaw_rad)]])
        specs.append(MarkerSpec('robot', 0, LINE_STRIP, (1.0, 1.0, 1.0, 0.9),
                                (0.01, 0.0, 0.0), points=_xyz(ring)))
    if goal_xy is not None:
        specs.append(MarkerSpec('goal', 0, CYLINDER, (1.0, 0.84, 0.0, 0.8),
                                (0.15, 0.15, 0.05), position=(*_xy(goal_xy), 0.0)))
    opf = output.opf
    pts = np.asarray(getattr(opf, 'points_xy', np.zeros((0, 2))), dtype=float).reshape(-1, 2)
    if len(pts):
        specs.append(MarkerSpec('obstacle_points', 0, POINTS, (0.7, 0.7, 0.7, 1.0),
                                (0.02, 0.02, 0.0), points=_xyz(pts)))
        u = np.asarray(getattr(opf, 'uncertainty_m', np.zeros(len(pts))), dtype=float)
        centre = getattr(opf, 'center_xy', None)
        centre = pts.mean(axis=0) if centre is None else np.asarray(centre, dtype=float)
        d = pts - centre
        norm = np.linalg.norm(d, axis=1, keepdims=True)
        unit = np.divide(d, norm, out=np.zeros_like(d), where=norm > 0)
        ends = np.empty((2 * len(pts), 2))
        ends[0::2] = pts - unit * u[:, None]
        ends[1::2] = pts + unit * u[:, None]
        specs.append(MarkerSpec('uncertainty', 0, LINE_LIST, (1.0, 0.55, 0.0, 0.6),
                                (0.005, 0.0, 0.0), points=_xyz(ends)))
    obf = output.obf
    count = int(getattr(obf, 'count', 0) or 0)
    blocking = {int(k) for k in output.blocking_set}
    for k in range(count if len(pts) else 0):
        idx = np.asarray(obf.members(k), dtype=int)
        if idx.size == 0:
            continue
        kind = LINE_STRIP if idx.size > 1 else POINTS
        specs.append(MarkerSpec('boundaries', k, kind, (*boundary_colour(k), 1.0),
                                (0.02, 0.02, 0.0), points=_xyz(pts[idx], 0.01)))
        if k in blocking:
            specs.append(MarkerSpec('blocking_set', k, kind, (1.0, 0.0, 0.0, 0.5),
                                    (0.06, 0.06, 0.0), points=_xyz(pts[idx], 0.005)))
    for mid, xy, rgb in ((0, output.left_exit_xy, (0.0, 0.9, 0.0)),
                         (1, output.right_exit_xy, (0.1, 0.3, 1.0))):
        if xy is not None:
            specs.append(MarkerSpec('exits', mid, SPHERE, (*rgb, 0.9), (0.08, 0.08, 0.08),
                                    position=(*_xy(xy), 0.0)))
    if output.subgoal_xy is not None:
        s = _xy(output.subgoal_xy)
        specs.append(MarkerSpec('subgoal', 0, SPHERE, (1.0, 1.0, 0.0, 1.0),
                                (0.07, 0.07, 0.07), position=(*s, 0.0)))
        if output.subgoal_obstacle_xy is not None:
            specs.append(MarkerSpec('subgoal', 1, LINE_LIST, (1.0, 1.0, 0.0, 0.7),
                                    (0.01, 0.0, 0.0),
                                    points=_xyz([s, _xy(output.subgoal_obstacle_xy)])))
    if output.segment is not None:
        specs.append(MarkerSpec('lane', 0, LINE_STRIP, (0.0, 1.0, 1.0, 0.8),
                                (0.01, 0.0, 0.0),
                                points=_xyz(lane_outline(output.segment, radius_m))))
    memory = output.memory_xy
    if memory is not None and len(memory):
        stride = max(1, math.ceil(len(memory) / MAX_MEMORY_POINTS))
        specs.append(MarkerSpec('memory', 0, POINTS, (0.2, 0.3, 0.8, 0.8), (0.02, 0.02, 0.0),
                                points=_xyz(np.asarray(memory)[::stride], -0.005)))
    if output.chain_xy is not None and len(output.chain_xy) > 1:
        specs.append(MarkerSpec('chain', 0, LINE_STRIP, (0.9, 0.1, 0.9, 0.9), (0.02, 0.0, 0.0),
                                points=_xyz(output.chain_xy, 0.02)))
    return specs


def world_marker_specs(world) -> list[MarkerSpec]:
    """
    Return the markers of a simulated world (nav_subgoal.sim.world.World).

    Namespaces (WORLD_MARKER_NAMESPACES): ``bounds`` (LINE_STRIP), ``obstacles`` (one closed
    LINE_STRIP per polygon), ``circles`` (one CYLINDER per circle), ``grid`` (CUBE_LIST of
    occupied cells, at most MAX_GRID_CELLS), ``start`` (ARROW along the start heading) and
    ``goal`` (CYLINDER).
    """
    xmin, ymin, xmax, ymax = world.bounds
    specs = [MarkerSpec('bounds', 0, LINE_STRIP, (0.5, 0.5, 0.5, 1.0), (0.02, 0.0, 0.0),
                        points=_xyz([[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax],
                                     [xmin, ymin]]))]
    for i, poly in enumerate(world.polygons):
        poly = np.asarray(poly, dtype=float).reshape(-1, 2)
        specs.append(MarkerSpec('obstacles', i, LINE_STRIP, (0.1, 0.1, 0.1, 1.0),
                                (0.03, 0.0, 0.0), points=_xyz(np.vstack([poly, poly[:1]]))))
    for i, (cx, cy, r) in enumerate(np.asarray(world.circles, dtype=float).reshape(-1, 3)):
        specs.append(MarkerSpec('circles', i, CYLINDER, (0.2, 0.2, 0.2, 1.0),
                                (2 * r, 2 * r, 0.2), position=(cx, cy, 0.1)))
    grid = getattr(world, 'grid', None)
    if grid is not None:
        rows, cols = np.nonzero(np.asarray(grid.occupied, dtype=bool))
        stride = max(1, int(math.ceil(len(rows) / MAX_GRID_CELLS)))
        rows, cols = rows[::stride], cols[::stride]
        res = float(grid.resolution_m)
        c, s = math.cos(grid.origin.yaw_rad), math.sin(grid.origin.yaw_rad)
        lx, ly = (cols + 0.5) * res, (rows + 0.5) * res
        xy = np.column_stack([grid.origin.x_m + c * lx - s * ly,
                              grid.origin.y_m + s * lx + c * ly])
        specs.append(MarkerSpec('grid', 0, CUBE_LIST, (0.0, 0.0, 0.0, 1.0),
                                (res, res, 0.1), points=_xyz(xy, 0.05)))
    start = world.start
    specs.append(MarkerSpec('start', 0, ARROW, (0.0, 0.6, 1.0, 1.0), (0.3, 0.05, 0.05),
                            position=(start.x_m, start.y_m, 0.0),
                            orientation=(0.0, 0.0, math.sin(0.5 * start.yaw_rad),
                                         math.cos(0.5 * start.yaw_rad))))
    if world.goal is not None:
        specs.append(MarkerSpec('goal', 0, CYLINDER, (1.0, 0.84, 0.0, 0.8),
                                (0.15, 0.15, 0.05), position=(*_xy(world.goal), 0.0)))
    return specs


# --------------------------------------------------------------------------- rclpy messages


def marker_array(specs: Sequence[MarkerSpec], *, stamp, frame_id: str = 'odom'):
    """Return the visualization_msgs/MarkerArray of ``specs`` (stamp: builtin_interfaces/Time).

    Every geometry_msgs/Point is an rclpy object: about 2 us each, so use markers_cdr for
    arrays of thousands of points.
    """
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import MarkerArray
    arr = MarkerArray()
    for spec in specs:
        m = Marker()
        m.header.stamp = stamp
        m.header.frame_id = frame_id
        m.ns, m.id, m.type, m.action = spec.ns, int(spec.id), int(spec.type), int(spec.action)
        m.pose.position.x, m.pose.position.y, m.pose.position.z = \
            (float(v) for v in spec.position)
        (m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
         m.pose.orientation.w) = (float(v) for v in spec.orientation)
        m.scale.x, m.scale.y, m.scale.z = (float(v) for v in spec.scale)
        m.color.r, m.color.g, m.color.b, m.color.a = (float(v) for v in spec.rgba)
        m.points = [Point(x=x, y=y, z=z)
                    for x, y, z in np.asarray(spec.points, dtype=float).reshape(-1, 3).tolist()]
        arr.markers.append(m)
    return arr


def markers_from_output(output: NavigatorOutput, *, pose: Pose2D | None, radius_m: float,
                        goal_xy: Sequence[float] | None, stamp, frame_id: str = 'odom'):
    """Return the rclpy MarkerArray of planner_markers(...) (see there for the namespaces)."""
    return marker_array(planner_markers(output, pose=pose, radius_m=radius_m, goal_xy=goal_xy),
                        stamp=stamp, frame_id=frame_id)


def world_markers(world, stamp, frame_id: str = 'odom'):
    """Return the rclpy MarkerArray of world_marker_specs(world)."""
    return marker_array(world_marker_specs(world), stamp=stamp, frame_id=frame_id)


# --------------------------------------------------------------------------- CDR, by hand

_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
_ID_TYPE_ACTION = struct.Struct('<3i')
# pose (7 f64), scale (3 f64), color (4 f32), lifetime (i32, u32), frame_locked (bool)
_POSE_TO_LOCKED = struct.Struct('<10d4fiIB')
_CDR_HEADER = b'\x00\x01\x00\x00'        # little endian, XCDR1 (as rmw_fastrtps writes it)


def _pad(buf: bytearray, n: int) -> None:
    """Align to n bytes; CDR alignment counts from after the 4-byte header."""
    buf += b'\x00' * (-(len(buf) - 4) % n)


def _u32(buf: bytearray, value: int) -> None:
    _pad(buf, 4)
    buf += _U32.pack(value)


def _string(buf: bytearray, text: str) -> None:
    data = text.encode('utf-8') + b'\x00'
    _u32(buf, len(data))
    buf += data


def _trailer_bytes(offset: int) -> bytes:
    """Return the empty fields after ``points``, starting at ``offset`` mod 4.

    Marker's colors, texture_resource, texture (a sensor_msgs/CompressedImage: header stamp
    and frame_id, format, data), uv_coordinates, text, mesh_resource, mesh_file (filename,
    data) and mesh_use_embedded_materials, all empty or false.
    """
    buf = bytearray(_CDR_HEADER + b'\x00' * offset)
    start = len(buf)
    _u32(buf, 0)                     # colors
    _string(buf, '')                 # texture_resource
    _u32(buf, 0)                     # texture.header.stamp.sec
    _u32(buf, 0)                     # texture.header.stamp.nanosec
    _string(buf, '')                 # texture.header.frame_id
    _string(buf, '')                 # texture.format
    _u32(buf, 0)                     # texture.data
    _u32(buf, 0)                     # uv_coordinates
    _string(buf, '')                 # text
    _string(buf, '')                 # mesh_resource
    _string(buf, '')                 # mesh_file.filename
    _u32(buf, 0)                     # mesh_file.data
    buf += b'\x00'                   # mesh_use_embedded_materials
    return bytes(buf[start:])


_TRAILERS = {offset: _trailer_bytes(offset) for offset in range(4)}


def markers_cdr(specs: Sequence[MarkerSpec], *, stamp_ns: int, frame_id: str = 'odom') -> bytes:
    """Return the CDR of ``marker_array(specs, ...)``, byte for byte, with the stamp in ns."""
    sec, nanosec = int(stamp_ns // 1_000_000_000), int(stamp_ns % 1_000_000_000)
    frame = frame_id.encode('utf-8') + b'\x00'
    head = _STAMP.pack(sec, nanosec) + _U32.pack(len(frame)) + frame
    buf = bytearray(_CDR_HEADER)
    buf += _U32.pack(len(specs))
    zeros = b'\x00' * 8
    for spec in specs:                   # offsets count from after the 4-byte CDR header
        buf += zeros[:-(len(buf) - 4) % 4]
        buf += head                                    # header: stamp, frame_id
        name = spec.ns.encode('utf-8') + b'\x00'
        buf += zeros[:-(len(buf) - 4) % 4]
        buf += _U32.pack(len(name))
        buf += name
        buf += zeros[:-(len(buf) - 4) % 4]
        buf += _ID_TYPE_ACTION.pack(spec.id, spec.type, spec.action)
        buf += zeros[:-(len(buf) - 4) % 8]
        buf += _POSE_TO_LOCKED.pack(*spec.position, *spec.orientation, *spec.scale, *spec.rgba,
                                    0, 0, 0)
        points = spec.points
        buf += zeros[:-(len(buf) - 4) % 4]
        buf += _U32.pack(len(points))
        if len(points):
            buf += zeros[:-(len(buf) - 4) % 8]
            buf += np.ascontiguousarray(points, dtype='<f8').tobytes()
        buf += _TRAILERS[(len(buf) - 4) % 4]
    return bytes(buf)
