"""
Offline replay: the planner core over every scan of a bag, with no DDS, as fast as it can.

The planner is fed the recorded messages in log-time order, as planner_node would receive
them (:class:`nav_subgoal.bag.feed.PlannerFeed` is the one place that turns messages into
navigator steps; the bag recorder of sim runs uses it too, so a recorded run replays bit for
bit):

- the pose of a scan is the newest odometry logged before it; a bag with no odometry topic
  moves the robot by /tf (odom -> base_link or base_footprint, :mod:`nav_subgoal.bag.tf_tree`),
  and one with neither has the robot standing still at the origin; the scanner's mount on
  /tf_static becomes the laser_* parameters, under the user's;
- the goal is ``goal`` when given, else each goal_pose message of the bag as it comes (odom
  or base_link frame, as planner_node accepts them);
- dt is the difference of header stamps, else of log times, clamped to 0.5 s (planner_node's
  rule); a gap longer than ``gap_s`` counts in ``gaps``, a zero cmd_vel is written 0.2 s after
  the last scan (planner_node's watchdog would have stopped the robot) and the navigator's
  command memory is reset to zero;
- a scan that does not convert (bad geometry, mismatched counts) or that the core refuses is
  counted in ``scans_rejected`` and answered with a zero command, never a traceback.

Scans may have any beam count and field of view, ranges at the scanner's maximum may be +inf
or the max value itself (the core treats both as no return).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
import time
from typing import Callable, Sequence

import numpy as np

from nav_subgoal.bag.feed import (ORIGIN, odom_pose_or_none, perceive, PlannerFeed,
                                  scan_or_error)
from nav_subgoal.bag.recorder import (CMD_VEL_TOPIC, MARKER_ARRAY, MARKERS_TOPIC, STATUS_TOPIC,
                                      STRING, TWIST, params_custom_data,
                                      params_from_custom_data)
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.types import json_numbers, LaserScan, Mode, Pose2D, VelocityCommand
from nav_subgoal.ros.conversions import OUTCOME_BY_MODE, status_text
from nav_subgoal.ros.markers import markers_cdr, planner_markers
from nav_subgoal.storage.reader import BagError, ODOMETRY, open_bag, POSE_STAMPED, typestore
from nav_subgoal.storage.writer import BagWriter
from nav_subgoal.bag.tf_tree import laser_mount, TF_MESSAGE, TfTree

BASE_FRAMES = ('base_link', 'base_footprint')   # the robot's frame on /tf, tried in turn
TF_LOOKAHEAD = 200        # /tf messages read before the replay for the mount and base frame
_NO_POSE = object()       # a /tf message that did not move the odom -> base chain
STOP_AFTER_S = 0.2        # planner_node's scan_timeout_s: when the watchdog stops the robot
CHUNK_SCANS = 32          # scans whose fields are built in one vectorised pass (cache-sized)


def twist_cdr(command: VelocityCommand) -> bytes:
    """Return geometry_msgs/Twist of a command (linear.x, angular.z), serialised by rosbags."""
    store = typestore()
    vector3, twist = store.types['geometry_msgs/msg/Vector3'], store.types[TWIST]
    return bytes(store.serialize_cdr(
        twist(linear=vector3(x=float(command.linear_mps), y=0.0, z=0.0),
              angular=vector3(x=0.0, y=0.0, z=float(command.angular_radps))), TWIST))


def string_cdr(text: str) -> bytes:
    """Return std_msgs/String of a text, serialised by rosbags."""
    store = typestore()
    return bytes(store.serialize_cdr(store.types[STRING](data=text), STRING))


@dataclass
class ReplaySummary:
    """The figures of one offline replay (the JSON of ``nav-subgoal replay``)."""

    bag: str
    output: str | None
    scan_topic: str
    odom_topic: str | None
    scans_processed: int = 0        # scans the planner ran on
    scans_rejected: int = 0         # scans refused (bad geometry): robot stopped for them
    scans_without_odom: int = 0     # scans before the first odometry (robot stopped)
    invalid_returns: int = 0        # NaN, -inf or below range_min, over all scans (REP 117)
    no_returns: int = 0             # +inf or at/over range_max (the scanner's "no echo")
    boundaries_per_scan_median: float = 0.0
    planner_ms_median: float = 0.0
    planner_ms_p99: float = 0.0
    planner_s_total: float = 0.0    # time spent in Navigator.step, s (the rest is bag I/O)
    modes: dict = field(default_factory=dict)        # scans per navigator mode
    mode_changes: list = field(default_factory=list)  # [t_s from bag start, mode]
    final_mode: str = ''
    outcome: str = ''
    reason: str = ''
    goal: list | None = None
    goals_refused: list = field(default_factory=list)
    gaps: int = 0
    max_gap_s: float = 0.0
    beams: list = field(default_factory=list)         # distinct beam counts
    fov_deg: list = field(default_factory=list)       # distinct fields of view
    commands: int = 0
    duration_s: float = 0.0
    wall_s: float = 0.0
    speed_x_real_time: float = 0.0
    rejections: list = field(default_factory=list)    # the first reasons, for the log
    laser_mount: str = ''           # where the scanner's mount came from, or why not (and /tf's)

    def to_dict(self) -> dict:
        """Return the summary as a JSON-ready dict (non-finite numbers as null)."""
        return json_numbers(dict(self.__dict__))

    def summary_line(self) -> str:
        """Return a one-line account of the replay."""
        return (f'{self.bag}: {self.scans_processed} scans replayed '
                f'({self.scans_rejected} rejected) over {self.duration_s:.1f} s in '
                f'{self.wall_s:.2f} s ({self.speed_x_real_time:.0f}x real time); final mode '
                f'{self.final_mode or "none"}; planner {self.planner_ms_median:.2f}/'
                f'{self.planner_ms_p99:.2f} ms (median/p99); boundaries/scan '
                f'{self.boundaries_per_scan_median:g}; odometry '
                f'{self.odom_topic or "none (the robot stands at the origin)"}'
                + (f'; laser mount: {self.laser_mount}' if self.laser_mount else '')
                + (f'; output {self.output}' if self.output else ''))


#: Where ``nav-subgoal replay`` writes when no output is given, relative to the working
#: directory: never into or beside the input, whose folder may be read-only or shared.
OUTPUT_DIR = Path('out')


def default_output_path(bag: Path | str) -> Path:
    """Return ``out/NAME_replay`` (relative: under the working directory) for bag NAME.

    ``NAME`` is the bag directory's name, or the file's stem for ``NAME.mcap``.
    """
    bag = Path(bag).absolute()
    stem = bag.stem if bag.suffix == '.mcap' else bag.name
    return OUTPUT_DIR / f'{stem}_replay'


def check_output_path(bag: Path | str, out: Path | str) -> None:
    """Raise BagError when writing ``out`` could harm the input bag.

    Refused: the input itself, a path inside the input bag, and a folder holding the input
    (``--overwrite`` would remove it with the rest).
    """
    bag, out = Path(bag).resolve(), Path(out).resolve()
    if out == bag:
        raise BagError(bag, 'the output would overwrite the input bag')
    if out.is_relative_to(bag):
        raise BagError(bag, f'the output {out} would be inside the input bag; give --out '
                            'somewhere else')
    if bag.is_relative_to(out):
        raise BagError(bag, f'the output {out} would hold the input bag; give --out '
                            'somewhere else')


def replay(bag_path: Path | str, *, scan_topic: str = '/scan', odom_topic: str | None = '/odom',
           goal_topic: str = '/goal_pose', goal: Sequence[float] | None = None,
           params: PlannerParams | None = None, param_overrides: dict | None = None,
           out: Path | str | None = None, overwrite: bool = False,
           markers_rate_hz: float = 5.0, compression: str = 'lz4', gap_s: float = 1.0,
           progress: Callable[[str], None] | None = None) -> ReplaySummary:
    """
    Run the planner over every scan of a bag; write the outputs to ``out`` when given.

    The output bag holds the scan, odometry and goal topics copied from the input and the
    planner's /cmd_vel (every scan), /planner_node/status (every scan) and
    /planner_node/markers (at ``markers_rate_hz`` of bag time; 0 = none), logged at the
    scan's log time, with lz4 chunks by default (``compression``: about 5x faster to write
    than zstd, the figure a user waits on; files ~40% larger). ``params``: default the
    parameters recorded in the bag (our bags), else PlannerParams(); ``param_overrides`` are
    applied on top. Raises BagError for a bag that cannot be read; the output is then removed.
    """
    wall0 = time.perf_counter()
    path = Path(bag_path)
    with open_bag(path) as bag:
        scan_topic = bag.scan_topic(scan_topic)
        if odom_topic and odom_topic in bag.topics and \
                bag.topics[odom_topic].msgtype not in (ODOMETRY, TF_MESSAGE):
            raise BagError(path, f"topic '{odom_topic}' is a {bag.topics[odom_topic].msgtype}, "
                                 f'not a {ODOMETRY} (or {TF_MESSAGE})')
        odom = odom_topic if odom_topic in bag.topics else None
        # the motion from /tf when the bag has no such odometry topic (odom_topic None: none)
        tf = _TfSource(bag, scan_topic, odom, motion=odom_topic is not None)
        if odom is None and tf.base_frame is not None:
            odom = tf.topic                     # the motion from /tf (odom -> base_link)
        goals = goal_topic if (goal is None and goal_topic in bag.topics and
                               bag.topics[goal_topic].msgtype == POSE_STAMPED) else None
        try:
            base = params if params is not None else params_from_custom_data(bag.custom_data)
        except ValueError as error:
            raise BagError(path, str(error)) from None
        base = base.with_changes(**tf.mount) if tf.mount else base
        params = base.with_changes(**param_overrides) if param_overrides else base
        feed = PlannerFeed(params, goal_xy=goal, odom_expected=odom is not None, gap_s=gap_s,
                           base_frame=tf.base_frame or 'base_link')
        summary = ReplaySummary(str(path), str(out) if out is not None else None, scan_topic,
                                odom if odom != tf.topic or odom is None else
                                f'{odom} ({tf.odom_frame} -> {tf.base_frame})',
                                laser_mount=tf.note)
        writer = None
        if out is not None:
            check_output_path(path, out)
            writer = BagWriter(out, overwrite=overwrite, compression=compression,
                               custom_data={**params_custom_data(params),
                                            'nav_subgoal.replayed_from': str(path)})
        try:
            topics = [t for t in (goals, odom, tf.static_topic, scan_topic) if t]
            _run(bag, feed, summary, writer, list(dict.fromkeys(topics)), markers_rate_hz,
                 progress, tf if odom == tf.topic else None)
        except BaseException:
            if writer is not None:
                writer.abort()
            raise
        if writer is not None:
            writer.close()
        summary.wall_s = time.perf_counter() - wall0
        summary.speed_x_real_time = (summary.duration_s / summary.wall_s
                                     if summary.wall_s > 0 else 0.0)
        return summary


def _is_tf(bag, topic: str | None) -> bool:
    return topic is not None and topic in bag.topics and bag.topics[topic].msgtype == TF_MESSAGE


class _TfSource:
    """A bag's /tf and /tf_static: the scanner's mount, and the robot's motion without /odom.

    The mount (base frame -> the scan's frame_id) becomes laser_x_m / laser_y_m /
    laser_yaw_rad, under the user's parameters. The motion is the chain odom -> ... -> base
    frame (base_link, else base_footprint), used when the bag has no odometry topic (or when
    the odometry topic asked for is a TFMessage topic).
    """

    def __init__(self, bag, scan_topic: str, odom_topic: str | None, *, motion: bool = True,
                 odom_frame: str = 'odom'):
        self.tree = TfTree()
        self.odom_frame = odom_frame
        self.static_topic = '/tf_static' if _is_tf(bag, '/tf_static') else None
        if _is_tf(bag, odom_topic):
            self.topic = odom_topic
        else:
            self.topic = '/tf' if motion and odom_topic is None and _is_tf(bag, '/tf') \
                else None
        dynamic = self.topic or ('/tf' if _is_tf(bag, '/tf') else None)
        ahead = [t for t in (self.static_topic, dynamic) if t]
        read = 0
        for m in bag.messages(ahead) if ahead else ():
            read += m.topic != self.static_topic
            if read > TF_LOOKAHEAD:
                break
            self.tree.add(bag.decode(m))
        self.base_frame = next((b for b in BASE_FRAMES
                                if self.tree.chain(odom_frame, b) is not None), None) \
            if self.topic else None
        self.mount: dict = {}
        self.note = ''
        if ahead:
            first = next(iter(bag.messages([scan_topic])), None)
            laser = _frame_of(bag, first)
            if laser:
                self.mount, self.note = laser_mount(self.tree, self.base_frame or BASE_FRAMES[0],
                                                    laser)
        if self.topic and self.base_frame is None:
            self.note = '; '.join(filter(None, (
                self.note, f'no {odom_frame} -> {" or ".join(BASE_FRAMES)} chain on '
                           f'{self.topic} (frames: {", ".join(self.tree.frames) or "none"})')))

    def pose(self, msg) -> Pose2D | None | object:
        """Take a /tf message; the base frame's pose in odom if it moved it, else _NO_POSE."""
        updated = self.tree.add(msg)
        if self.base_frame is None:
            return _NO_POSE
        frames = self.tree.chain(self.odom_frame, self.base_frame)
        if frames is None or not updated.intersection(frames[:-1]):
            return _NO_POSE
        pose = self.tree.lookup(self.odom_frame, self.base_frame).planar()
        return pose if all(math.isfinite(v) for v in (pose.x_m, pose.y_m, pose.yaw_rad)) \
            else None


def _frame_of(bag, message) -> str:
    """Return the header frame_id of a scan message ('' when it does not decode)."""
    if message is None:
        return ''
    try:
        return str(bag.decode(message).header.frame_id).lstrip('/')
    except BagError:         # a scan that does not decode is reported by the replay itself
        return ''


def _run(bag, feed: PlannerFeed, summary: ReplaySummary, writer: BagWriter | None,
         topics: list[str], markers_rate_hz: float, progress, tf: _TfSource | None) -> None:
    """Run the replay loop (see replay); ``tf``: the robot's motion from /tf."""
    scan_topic = summary.scan_topic
    if writer is not None:
        for topic in topics:
            info = bag.topics[topic]
            writer.add_topic(topic, info.msgtype, msgdef=info.msgdef, digest=info.digest,
                             offered_qos=info.qos)
        writer.add_topic(CMD_VEL_TOPIC if CMD_VEL_TOPIC not in topics else '/replay/cmd_vel',
                         TWIST)
        writer.add_topic(STATUS_TOPIC, STRING)
        if markers_rate_hz > 0:
            writer.add_topic(MARKERS_TOPIC, MARKER_ARRAY)
    cmd_topic = CMD_VEL_TOPIC if CMD_VEL_TOPIC not in topics else '/replay/cmd_vel'
    planner_ms: list[float] = []
    boundaries: list[int] = []
    modes: dict[str, int] = {}
    beams: set[int] = set()
    fovs: set[float] = set()
    last_mode = None
    first_ns = last_ns = None
    next_markers_ns = 0
    next_progress = time.monotonic() + 2.0
    for m, item, fields in _prepared(bag, feed, topics, scan_topic, tf):
        if first_ns is None:
            first_ns = m.log_time_ns
        last_ns = m.log_time_ns
        if writer is not None:
            writer.write(m.topic, m.log_time_ns, m.data)
        if m.topic != scan_topic:
            if m.msgtype == ODOMETRY:
                feed.odom_pose(item)
            elif m.msgtype == TF_MESSAGE:
                if item is not _NO_POSE:    # a message that moved the odom -> base chain
                    feed.odom_pose(item)
            else:
                feed.goal(item)
            continue
        step = feed.seen(feed.scan_converted(item, m.log_time_ns, fields), fields)
        out = step.output
        if step.gap_s:
            summary.gaps += 1
            summary.max_gap_s = max(summary.max_gap_s, step.gap_s)
            if writer is not None:
                writer.write(cmd_topic, m.log_time_ns - int((step.gap_s - STOP_AFTER_S) * 1e9),
                             twist_cdr(VelocityCommand()))
        if step.rejected is not None:
            summary.scans_rejected += 1
            if len(summary.rejections) < 10:
                summary.rejections.append(f'scan {m.index}: {step.rejected}')
        elif step.scan is not None and out.reason == 'no odom yet':
            summary.scans_without_odom += 1
        else:
            summary.scans_processed += 1
            if step.planner_ms:
                planner_ms.append(step.planner_ms)
            boundaries.append(step.boundaries)
        if step.scan is not None:
            n = len(step.scan.ranges_m)
            beams.add(n)
            fovs.add(round(math.degrees(abs(step.scan.angle_increment_rad) * (n - 1)), 3))
        summary.invalid_returns += step.invalid_returns
        summary.no_returns += step.no_returns
        mode = out.mode.value
        modes[mode] = modes.get(mode, 0) + 1
        if mode != last_mode:
            last_mode = mode
            if len(summary.mode_changes) < 1000:
                summary.mode_changes.append([round((m.log_time_ns - first_ns) * 1e-9, 6),
                                             mode])
        summary.commands += 1
        if writer is not None:
            writer.write(cmd_topic, m.log_time_ns, twist_cdr(out.command))
            status = status_text(out, goal_xy=feed.goal_xy,
                                 stamp_s=step.scan.stamp_s if step.scan else None)
            writer.write(STATUS_TOPIC, m.log_time_ns, string_cdr(status))
            if markers_rate_hz > 0 and m.log_time_ns >= next_markers_ns:
                next_markers_ns = m.log_time_ns + int(1e9 / markers_rate_hz) - 1000
                specs = planner_markers(out, pose=step.pose, goal_xy=feed.goal_xy,
                                        radius_m=feed.params.effective_radius_m)
                writer.write(MARKERS_TOPIC, m.log_time_ns,
                             markers_cdr(specs, stamp_ns=m.log_time_ns))
        summary.final_mode, summary.reason = mode, out.reason
        if progress is not None and time.monotonic() >= next_progress:
            next_progress += 2.0
            progress(f'{summary.scans_processed + summary.scans_rejected} scans, '
                     f't = {(m.log_time_ns - first_ns) * 1e-9:.1f} s, mode {mode}')
    if summary.scans_processed + summary.scans_rejected + summary.scans_without_odom == 0:
        raise BagError(bag.path, f"no messages on the scan topic '{scan_topic}'")
    summary.duration_s = max(0, (last_ns or 0) - (first_ns or 0)) * 1e-9
    ms = np.asarray(planner_ms) if planner_ms else np.zeros(1)
    summary.planner_ms_median = float(np.median(ms))
    summary.planner_ms_p99 = float(np.percentile(ms, 99))
    summary.planner_s_total = float(np.sum(planner_ms)) * 1e-3
    summary.boundaries_per_scan_median = float(np.median(boundaries)) if boundaries else 0.0
    summary.modes = modes
    summary.beams = sorted(beams)
    summary.fov_deg = sorted(fovs)
    summary.goals_refused = feed.goals_refused[:10]
    if feed.goal_xy is not None:
        summary.goal = [float(feed.goal_xy[0]), float(feed.goal_xy[1])]
    summary.outcome = OUTCOME_BY_MODE.get(Mode(summary.final_mode), 'active') \
        if summary.final_mode else ''


def _prepared(bag, feed: PlannerFeed, topics: list[str], scan_topic: str,
              tf: _TfSource | None = None, chunk_scans: int = CHUNK_SCANS):
    """Yield (message, decoded item, Perception or None) in log-time order.

    The item is the pose of an odometry message (None when unusable), the LaserScan of a scan
    (or the ValueError that refuses it) and the decoded message otherwise. Messages are read
    ``chunk_scans`` scans at a time, so that the OPF and OBF of a chunk's scans are built in
    one vectorised pass (:func:`perceive`), each at the pose the feed will hold when its scan
    comes: the newest usable odometry before it.
    """
    chunk: list = []
    scans = 0
    for m in bag.messages(topics):
        chunk.append(m)
        scans += m.topic == scan_topic
        if scans >= chunk_scans:
            yield from _prepare_chunk(bag, feed, chunk, scan_topic, tf)
            chunk, scans = [], 0
    yield from _prepare_chunk(bag, feed, chunk, scan_topic, tf)


def _prepare_chunk(bag, feed: PlannerFeed, chunk: list, scan_topic: str,
                   tf: _TfSource | None) -> list:
    pose = feed.pose
    items: list = []
    scans: list[LaserScan] = []
    poses: list[Pose2D | None] = []
    where: list[int] = []
    for i, m in enumerate(chunk):
        msg = bag.decode(m)
        if m.topic == scan_topic:
            item = scan_or_error(msg)
            if isinstance(item, LaserScan):
                scans.append(item)
                poses.append(pose if pose is not None else
                             (None if feed.odom_expected else ORIGIN))
                where.append(i)
        elif m.msgtype == ODOMETRY:
            item = odom_pose_or_none(msg)
            pose = item if item is not None else pose
        elif m.msgtype == TF_MESSAGE:
            item = tf.pose(msg) if tf is not None else _NO_POSE
            pose = item if item is not None and item is not _NO_POSE else pose
        else:
            item = msg
        items.append(item)
    perceptions: list = [None] * len(chunk)
    for i, fields in zip(where, perceive(scans, poses, feed.params)):
        perceptions[i] = fields
    return list(zip(chunk, items, perceptions))

