"""
Fast CDR decoders for the message types that offline replay reads: scans, odometry, goals.

rosbags' generic decoder costs about 0.3 ms for a 1080-beam sensor_msgs/LaserScan; these read
the little-endian CDR (XCDR1, as rmw_fastrtps writes it) with ``struct`` and numpy in a few
microseconds. They return light objects with the same field names as the messages (what
``ros.conversions`` reads), and raise ValueError on a payload that does not fit the layout;
anything else (big-endian, XCDR2) is left to rosbags (:func:`decoder` returns None).
"""
from __future__ import annotations

import struct
from types import SimpleNamespace

import numpy as np

_CDR_LE = b'\x00\x01'
_U32 = struct.Struct('<I')
_I32U32 = struct.Struct('<iI')
_F32x7 = struct.Struct('<7f')


class _Reader:
    """A cursor over a CDR payload; offsets count from after the 4-byte header."""

    __slots__ = ('data', 'pos')

    def __init__(self, data: bytes):
        if len(data) < 4 or data[:2] != _CDR_LE:
            raise ValueError('not little-endian CDR')
        self.data = memoryview(data)
        self.pos = 4

    def align(self, n: int) -> None:
        self.pos += -(self.pos - 4) % n

    def need(self, size: int) -> None:
        if self.pos + size > len(self.data):
            raise ValueError(f'payload ends at byte {len(self.data)}, {self.pos + size} needed')

    def u32(self) -> int:
        self.align(4)
        self.need(4)
        (value,) = _U32.unpack_from(self.data, self.pos)
        self.pos += 4
        return value

    def string(self) -> str:
        n = self.u32()
        self.need(n)
        raw = bytes(self.data[self.pos:self.pos + n])
        self.pos += n
        if n == 0 or raw[-1:] != b'\x00':
            raise ValueError('string without its terminating NUL')
        return raw[:-1].decode('utf-8')

    def header(self) -> SimpleNamespace:
        self.align(4)
        self.need(8)
        sec, nanosec = _I32U32.unpack_from(self.data, self.pos)
        self.pos += 8
        return SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=nanosec),
                               frame_id=self.string())

    def array(self, dtype: str, itemsize: int) -> np.ndarray:
        n = self.u32()
        if n:
            self.align(itemsize)
        self.need(n * itemsize)
        out = np.frombuffer(self.data, dtype=dtype, count=n, offset=self.pos)
        self.pos += n * itemsize
        return out

    def f64s(self, n: int) -> tuple:
        self.align(8)
        self.need(8 * n)
        values = struct.unpack_from(f'<{n}d', self.data, self.pos)
        self.pos += 8 * n
        return values

    def done(self) -> None:
        if len(self.data) - self.pos > 3:      # at most the final padding may follow
            raise ValueError(f'{len(self.data) - self.pos} bytes left over')


def laser_scan(data: bytes) -> SimpleNamespace:
    """Decode sensor_msgs/msg/LaserScan (ranges and intensities as float32 arrays)."""
    r = _Reader(data)
    header = r.header()
    r.align(4)
    r.need(28)
    fields = _F32x7.unpack_from(r.data, r.pos)
    r.pos += 28
    ranges = r.array('<f4', 4)
    intensities = r.array('<f4', 4)
    r.done()
    return SimpleNamespace(header=header, angle_min=fields[0], angle_max=fields[1],
                           angle_increment=fields[2], time_increment=fields[3],
                           scan_time=fields[4], range_min=fields[5], range_max=fields[6],
                           ranges=ranges, intensities=intensities)


def odometry(data: bytes) -> SimpleNamespace:
    """Decode nav_msgs/msg/Odometry (covariances as float64 arrays)."""
    r = _Reader(data)
    header = r.header()
    child = r.string()
    px, py, pz, qx, qy, qz, qw = r.f64s(7)
    pose_cov = np.asarray(r.f64s(36))
    lx, ly, lz, ax, ay, az = r.f64s(6)
    twist_cov = np.asarray(r.f64s(36))
    r.done()
    vec = SimpleNamespace
    pose = vec(pose=vec(position=vec(x=px, y=py, z=pz),
                        orientation=vec(x=qx, y=qy, z=qz, w=qw)), covariance=pose_cov)
    twist = vec(twist=vec(linear=vec(x=lx, y=ly, z=lz), angular=vec(x=ax, y=ay, z=az)),
                covariance=twist_cov)
    return SimpleNamespace(header=header, child_frame_id=child, pose=pose, twist=twist)


def pose_stamped(data: bytes) -> SimpleNamespace:
    """Decode geometry_msgs/msg/PoseStamped (a goal)."""
    r = _Reader(data)
    header = r.header()
    px, py, pz, qx, qy, qz, qw = r.f64s(7)
    r.done()
    vec = SimpleNamespace
    return vec(header=header, pose=vec(position=vec(x=px, y=py, z=pz),
                                       orientation=vec(x=qx, y=qy, z=qz, w=qw)))


DECODERS = {'sensor_msgs/msg/LaserScan': laser_scan, 'nav_msgs/msg/Odometry': odometry,
            'geometry_msgs/msg/PoseStamped': pose_stamped}


def decoder(msgtype: str, data: bytes):
    """Return the fast decoder for this type and payload, or None (use rosbags)."""
    if data[:2] != _CDR_LE:
        return None
    return DECODERS.get(msgtype)
