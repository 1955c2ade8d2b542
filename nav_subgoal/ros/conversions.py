"""
Pure conversions between ROS 2 messages and the planner core's types.

Nothing here creates a node or touches DDS. Readers are duck-typed on field names, so the
messages rosbags deserialises work as well as rclpy's. Writers import the message classes
lazily and return rclpy messages.

Frames (REP 105): poses, goals and paths are in ``odom``; the scan is in the laser frame,
mounted on ``base_link`` by the planner's ``laser_*`` parameters. Markers are in
nav_subgoal.ros.markers.
"""
from __future__ import annotations

import array
import json
import math
from typing import Iterable, Sequence

import numpy as np

from nav_subgoal.planner.obstacle_points import check_geometry, check_readings, ScanError
from nav_subgoal.planner.types import LaserScan, Mode, NavigatorOutput, Pose2D, VelocityCommand

#: Status ``outcome`` values, by navigator mode (``cancelled`` and ``stopped`` come from the node).
OUTCOME_BY_MODE = {
    Mode.IDLE: 'idle',
    Mode.MOVING_TO_GOAL: 'active',
    Mode.FOLLOWING_LEFT: 'active',
    Mode.FOLLOWING_RIGHT: 'active',
    Mode.CONTACT: 'active',
    Mode.GOAL_REACHED: 'reached',
    Mode.UNREACHABLE: 'unreachable',
}


class GoalFrameError(ValueError):
    """A goal in a frame the planner does not accept, or one it cannot transform yet."""


# --------------------------------------------------------------------------- time and angles


def stamp_to_s(stamp) -> float:
    """Return a builtin_interfaces/Time (or anything with sec/nanosec) in seconds."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def s_to_stamp(t_s: float):
    """Return builtin_interfaces/Time for a time in seconds (>= 0)."""
    from builtin_interfaces.msg import Time
    t_s = max(0.0, float(t_s))
    sec = int(math.floor(t_s))
    nanosec = int(round((t_s - sec) * 1e9))
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return Time(sec=sec, nanosec=nanosec)


def yaw_from_quaternion(q) -> float:
    """Return the yaw (rotation about z) of a geometry_msgs/Quaternion-like object."""
    x, y, z, w = float(q.x), float(q.y), float(q.z), float(q.w)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_from_yaw(yaw_rad: float):
    """Return a geometry_msgs/Quaternion rotating by yaw about z."""
    from geometry_msgs.msg import Quaternion
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw_rad), w=math.cos(0.5 * yaw_rad))


# --------------------------------------------------------------------------- inputs


#: Beams per scan above which a scan is unusually fine: it is used all the same (the core is
#: vectorised: about 16 ms a cycle at 100,000 beams on a 2-core VM), with a note, because the
#: cycle time grows with the beam count.
MANY_BEAMS = 20_000
#: Drivers differ by one beam in how they round angle_max; more than this is a broken scan.
BEAM_COUNT_SLACK = 1.5


def scan_from_msg(msg, notes: list | None = None) -> LaserScan:
    """
    Convert a sensor_msgs/LaserScan (rclpy or rosbags) to a validated core LaserScan.

    Refused, with ScanError (a ValueError whose ``kind`` names the problem, and whose message
    names the field): ranges that are not numbers (``ranges``), empty ranges (``empty``); a
    non-finite angle_min, angle_max, angle_increment, range_min or range_max (``not_finite``); an
    angle_increment of 0 (``increment_zero``); more than a full turn (``over_full_circle``);
    range_min < 0 or range_max <= range_min (``range_limits``); a range count that does not match
    angle_min/angle_max/angle_increment (``count_mismatch``; a negative increment is a reversed
    scanner and needs angle_max < angle_min); every reading invalid (``all_invalid``).

    Used, with a note ``(kind, text)`` appended to ``notes`` (the node logs each kind as a
    rate-limited warning): NaN readings (``nan``) and readings below range_min, e.g. the 0.0 or
    negative values of a failed reading (``below_min``), are REP 117 invalid: not points, and a
    run of them is a blind sector the robot does not drive into; -inf (``too_close``) is a point
    at range_min; finite readings above range_max (``above_max``) are no return within range,
    as are +inf and readings at range_max itself (no note: many drivers send range_max for "no
    return"); intensities of another length than ranges are ignored
    (``intensities``: the planner does not use them); more than MANY_BEAMS beams
    (``many_beams``) are used as they are.
    """
    try:
        ranges = np.asarray(msg.ranges, dtype=float).reshape(-1)
    except (TypeError, ValueError) as error:
        raise ScanError('ranges', f'scan: ranges are not numbers ({error})') from None
    n = ranges.size
    if n == 0:
        raise ScanError('empty', 'scan: ranges is empty')
    angle_min, angle_max = float(msg.angle_min), float(msg.angle_max)
    inc = float(msg.angle_increment)
    range_min, range_max = float(msg.range_min), float(msg.range_max)
    for name, value in (('angle_min', angle_min), ('angle_max', angle_max),
                        ('angle_increment', inc), ('range_min', range_min),
                        ('range_max', range_max)):
        if not math.isfinite(value):
            raise ScanError('not_finite', f'scan: {name} is not finite ({value!r})')
    header = getattr(msg, 'header', None)
    stamp_s = stamp_to_s(header.stamp) if header is not None else 0.0
    frame_id = str(header.frame_id) if header is not None else ''
    ranges.setflags(write=False)
    scan = LaserScan(angle_min_rad=angle_min, angle_increment_rad=inc,
                     range_min_m=range_min, range_max_m=range_max, ranges_m=ranges,
                     stamp_s=stamp_s, frame_id=frame_id)
    try:
        check_geometry(scan)
    except ScanError as error:
        raise ScanError(error.kind, f'scan: {error}') from None
    expected = (angle_max - angle_min) / inc + 1.0 if n > 1 else 1.0
    if abs(expected - n) > BEAM_COUNT_SLACK:
        raise ScanError('count_mismatch', f'scan: {n} ranges but angle_min/angle_max/'
                                          f'angle_increment give {expected:.1f} beams')
    try:
        check_readings(scan)
    except ScanError as error:
        raise ScanError(error.kind, f'scan: {error}') from None
    if notes is not None:
        notes.extend(scan_notes(scan, getattr(msg, 'intensities', None)))
    return scan


def scan_notes(scan: LaserScan, intensities=None) -> list[tuple[str, str]]:
    """Return the (kind, text) notes of a usable scan (see scan_from_msg), one per kind."""
    ranges = np.asarray(scan.ranges_m, dtype=float)
    n = ranges.size
    out = []
    finite = np.isfinite(ranges)
    if not finite.all():
        for kind, mask, text in (
                ('nan', np.isnan(ranges), 'NaN (REP 117 invalid: not points; 3 or more in a '
                                          'row are a blind sector the robot does not drive '
                                          'into)'),
                ('too_close', np.isneginf(ranges), '-inf (REP 117 too close: points at '
                                                   'range_min)')):
            count = int(np.count_nonzero(mask))
            if count:
                out.append((kind, f'scan: {count} of {n} readings are {text}'))
    below = int(np.count_nonzero(finite & (ranges < scan.range_min_m)))
    if below:
        out.append(('below_min', f'scan: {below} of {n} readings are below range_min '
                                 f'{scan.range_min_m:g} (0.0 or negative: a failed reading; '
                                 'REP 117 invalid, treated like NaN)'))
    above = int(np.count_nonzero(finite & (ranges > scan.range_max_m)))
    if above:
        out.append(('above_max', f'scan: {above} of {n} readings are above range_max '
                                 f'{scan.range_max_m:g}: no return within range (REP 117 '
                                 'sends +inf for that)'))
    if intensities is not None and len(intensities) not in (0, n):
        out.append(('intensities', f'scan: {len(intensities)} intensities for {n} ranges: '
                                   'ignored (the planner does not use them)'))
    if n > MANY_BEAMS:
        out.append(('many_beams', f'scan: {n} beams (more than {MANY_BEAMS}): used, but the '
                                  'planning cycle grows with the beam count'))
    return out


def pose_from_odometry(msg) -> Pose2D:
    """Return base_link's planar pose in odom from a nav_msgs/Odometry-like message."""
    pose = msg.pose.pose
    values = (float(pose.position.x), float(pose.position.y),
              yaw_from_quaternion(pose.orientation))
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f'odom: pose is not finite {values!r}')
    return Pose2D(*values)


def command_from_twist(msg) -> VelocityCommand:
    """Return the command of a geometry_msgs/Twist or TwistStamped (non-finite -> ValueError)."""
    twist = getattr(msg, 'twist', msg)
    v, w = float(twist.linear.x), float(twist.angular.z)
    if not (math.isfinite(v) and math.isfinite(w)):
        raise ValueError(f'cmd_vel: not finite (linear.x={v!r}, angular.z={w!r})')
    return VelocityCommand(v, w)


def goal_from_pose_stamped(msg, robot_pose: Pose2D | None, *, odom_frame: str = 'odom',
                           base_frame: str = 'base_link') -> tuple[float, float]:
    """
    Return the goal (x, y) in odom from a geometry_msgs/PoseStamped.

    A goal in ``odom_frame`` is taken as is; one in ``base_frame`` is transformed with the
    robot's pose at receipt. Any other frame, or a base_link goal before any odometry, raises
    GoalFrameError with a message meant for the log.
    """
    frame = str(msg.header.frame_id).lstrip('/')
    x, y = float(msg.pose.position.x), float(msg.pose.position.y)
    if not (math.isfinite(x) and math.isfinite(y)):
        raise GoalFrameError(f'goal refused: position ({x!r}, {y!r}) is not finite')
    if frame == odom_frame:
        return x, y
    if frame == base_frame:
        if robot_pose is None:
            raise GoalFrameError(f"goal refused: frame '{frame}' needs the robot pose, "
                                 'and no odometry has arrived yet')
        p = robot_pose.compose(Pose2D(x, y, 0.0))
        return p.x_m, p.y_m
    raise GoalFrameError(f"goal refused: frame '{msg.header.frame_id}' is neither "
                         f"'{odom_frame}' nor '{base_frame}' (no TF lookups here)")


def is_same_goal(goal_xy: Sequence[float], active_xy: Sequence[float],
                 tolerance_m: float) -> bool:
    """Return True if a goal is the active one sent again (within the goal tolerance)."""
    return math.hypot(goal_xy[0] - active_xy[0], goal_xy[1] - active_xy[1]) <= tolerance_m


# --------------------------------------------------------------------------- outputs


def twist_from_command(cmd: VelocityCommand):
    """Return geometry_msgs/Twist for a command."""
    from geometry_msgs.msg import Twist
    msg = Twist()
    msg.linear.x = float(cmd.linear_mps)
    msg.angular.z = float(cmd.angular_radps)
    return msg


def twist_stamped_from_command(cmd: VelocityCommand, stamp, frame_id: str = 'base_link'):
    """Return geometry_msgs/TwistStamped for a command (stamp: builtin_interfaces/Time)."""
    from geometry_msgs.msg import TwistStamped
    msg = TwistStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.twist = twist_from_command(cmd)
    return msg


def scan_to_msg(scan: LaserScan, stamp, frame_id: str, *, scan_time_s: float = 0.0):
    """Return sensor_msgs/LaserScan for a core LaserScan."""
    from sensor_msgs.msg import LaserScan as LaserScanMsg
    n = len(scan.ranges_m)
    msg = LaserScanMsg()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.angle_min = float(scan.angle_min_rad)
    msg.angle_max = float(scan.angle_min_rad + scan.angle_increment_rad * (n - 1))
    msg.angle_increment = float(scan.angle_increment_rad)
    msg.scan_time = float(scan_time_s)
    msg.time_increment = float(scan_time_s / n) if n and scan_time_s > 0.0 else 0.0
    msg.range_min = float(scan.range_min_m)
    msg.range_max = float(scan.range_max_m)
    msg.ranges = array.array('f', np.asarray(scan.ranges_m, dtype=np.float32).tobytes())
    return msg


def odometry_msg(pose: Pose2D, command: VelocityCommand, stamp, *, odom_frame: str = 'odom',
                 base_frame: str = 'base_link'):
    """Return nav_msgs/Odometry of base_link in odom, with the body-frame twist."""
    from nav_msgs.msg import Odometry
    msg = Odometry()
    msg.header.stamp = stamp
    msg.header.frame_id = odom_frame
    msg.child_frame_id = base_frame
    msg.pose.pose.position.x = float(pose.x_m)
    msg.pose.pose.position.y = float(pose.y_m)
    msg.pose.pose.orientation = quaternion_from_yaw(pose.yaw_rad)
    msg.twist.twist = twist_from_command(command)
    return msg


def transform_stamped(pose: Pose2D, stamp, parent_frame: str, child_frame: str):
    """Return geometry_msgs/TransformStamped placing child_frame at pose in parent_frame."""
    from geometry_msgs.msg import TransformStamped
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = parent_frame
    msg.child_frame_id = child_frame
    msg.transform.translation.x = float(pose.x_m)
    msg.transform.translation.y = float(pose.y_m)
    msg.transform.rotation = quaternion_from_yaw(pose.yaw_rad)
    return msg


def _finite_or_none(value, digits: int = 3):
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return round(value, digits) if math.isfinite(value) else None


def _xy_or_none(xy):
    if xy is None:
        return None
    xy = np.asarray(xy, dtype=float).reshape(-1)
    return [_finite_or_none(xy[0]), _finite_or_none(xy[1])]


def status_dict(output: NavigatorOutput, *, outcome: str | None = None, reason: str | None = None,
                goal_xy: Sequence[float] | None = None, stamp_s: float | None = None) -> dict:
    """Return the status fields for one navigator output (see status_text)."""
    mode = output.mode.value if isinstance(output.mode, Mode) else str(output.mode)
    return {
        'mode': mode,
        'outcome': outcome or OUTCOME_BY_MODE.get(output.mode, 'active'),
        'reason': output.reason if reason is None else reason,
        'd_min_m': _finite_or_none(output.d_min_m),
        'distance_to_goal_m': _finite_or_none(output.distance_to_goal_m),
        'goal': _xy_or_none(goal_xy),
        'subgoal': _xy_or_none(output.subgoal_xy),
        'cmd': [_finite_or_none(output.command.linear_mps),
                _finite_or_none(output.command.angular_radps)],
        'stamp': _finite_or_none(stamp_s, 3) if stamp_s is not None else None,
    }


def status_text(output: NavigatorOutput, **kwargs) -> str:
    """
    Return the status as one compact JSON line (the std_msgs/String ``~/status`` payload).

    Keys: mode, outcome (idle|active|reached|unreachable|cancelled|stopped), reason, d_min_m,
    distance_to_goal_m, goal [x, y] in odom or null, subgoal [x, y] or null, cmd [v, w], stamp.
    Non-finite numbers are written as null, so the line is strict JSON.
    """
    return json.dumps(status_dict(output, **kwargs), separators=(', ', ': '))


def path_msg(poses_xy: Iterable[Sequence[float]], stamp, frame_id: str = 'odom'):
    """Return nav_msgs/Path through the given (x, y) points, each oriented along the path."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path
    pts = [(float(p[0]), float(p[1])) for p in poses_xy]
    msg = Path()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    yaw = 0.0
    for i, (x, y) in enumerate(pts):
        if i + 1 < len(pts):
            dx, dy = pts[i + 1][0] - x, pts[i + 1][1] - y
            if dx or dy:
                yaw = math.atan2(dy, dx)
        ps = PoseStamped()
        ps.header = msg.header
        ps.pose.position.x, ps.pose.position.y = x, y
        ps.pose.orientation = quaternion_from_yaw(yaw)
        msg.poses.append(ps)
    return msg
