"""
Recording navigation runs to rosbag2 bags (through :class:`nav_subgoal.storage.writer.BagWriter`).

Payloads are CDR from ``rclpy.serialization.serialize_message`` of the messages that
nav_subgoal.ros.conversions builds, as the nodes publish them.

- :class:`RunRecorder`: the recording of one navigation run (sim runner, demo): scan, odom,
  cmd_vel, goal_pose, the planner's status and markers, stamped with sim time.
- :class:`TopicRecorder`: ``ros2 bag record`` on an rclpy node (raw subscriptions), for the
  demo or any live run.
- :func:`record_sim_run`: a closed-loop simulator run recorded to a bag, in which the planner
  sees exactly what the bag holds (float32 ranges, ns stamps, quaternion yaw), so that
  ``nav-subgoal replay`` reproduces its cmd_vel sequence exactly.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
import json
import math
from pathlib import Path
from typing import Sequence

import numpy as np

from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.types import LaserScan, NavigatorOutput, Pose2D, VelocityCommand
from nav_subgoal.storage.reader import LASER_SCAN, ODOMETRY, POSE_STAMPED
from nav_subgoal.storage.writer import BagWriter, CloseOrAbort

TWIST = 'geometry_msgs/msg/Twist'
STRING = 'std_msgs/msg/String'
MARKER_ARRAY = 'visualization_msgs/msg/MarkerArray'

#: Topic names, as planner_node and fake_laser_node use them in the root namespace.
SCAN_TOPIC = '/scan'
ODOM_TOPIC = '/odom'
CMD_VEL_TOPIC = '/cmd_vel'
GOAL_TOPIC = '/goal_pose'
STATUS_TOPIC = '/planner_node/status'
MARKERS_TOPIC = '/planner_node/markers'
WORLD_TOPIC = '/fake_laser_node/world'

#: custom_data key holding the planner parameters of the run (JSON), read back by replay.
PARAMS_KEY = 'nav_subgoal.planner.params'

#: Offered QoS kind by topic (nav_subgoal.storage.writer.QOS_KINDS); the others are reliable.
DEFAULT_QOS = {SCAN_TOPIC: 'sensor', WORLD_TOPIC: 'latched'}


def s_to_ns(t_s: float) -> int:
    """Return a time in seconds as integer nanoseconds (>= 0), rounded as s_to_stamp does."""
    return max(0, int(round(float(t_s) * 1e9)))


def _stamp_ns(t_ns: int):
    from builtin_interfaces.msg import Time
    return Time(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))


def params_custom_data(params: PlannerParams) -> dict[str, str]:
    """Return the custom_data entry recording the planner parameters of a run."""
    return {PARAMS_KEY: json.dumps(params.as_dict(), sort_keys=True)}


def params_from_custom_data(custom: dict, base: PlannerParams | None = None) -> PlannerParams:
    """Return the planner parameters recorded in a bag's custom_data, else ``base``/defaults."""
    base = base if base is not None else PlannerParams()
    text = custom.get(PARAMS_KEY)
    if not text:
        return base
    try:
        values = json.loads(text)
        known = {k: v for k, v in values.items() if k in base.as_dict()}
        return base.with_changes(**known)
    except (ValueError, TypeError) as error:
        raise ValueError(f'custom_data {PARAMS_KEY}: {error}') from None


class RunRecorder(CloseOrAbort):
    """
    Record one navigation run: the inputs and the planner's outputs, stamped with sim time.

    Topics: /scan (sensor QoS), /odom, /cmd_vel, /goal_pose, /planner_node/status (the
    status JSON line), /planner_node/markers (at ``markers_rate_hz`` of sim time; 0 = off)
    and, when ``world`` is given, /fake_laser_node/world (latched). Times are in seconds of
    sim time; each message is logged at its own stamp. ``close()`` returns the bag's path.
    """

    def __init__(self, path: Path | str, *, params: PlannerParams | None = None,
                 world=None, markers_rate_hz: float = 2.0, laser_frame: str = 'laser',
                 odom_frame: str = 'odom', base_frame: str = 'base_link',
                 overwrite: bool = False, compression: str = 'zstd'):
        self.params = params if params is not None else PlannerParams()
        self._writer = BagWriter(path, overwrite=overwrite, compression=compression,
                                 custom_data=params_custom_data(self.params))
        for topic, msgtype in ((SCAN_TOPIC, LASER_SCAN), (ODOM_TOPIC, ODOMETRY),
                               (CMD_VEL_TOPIC, TWIST), (GOAL_TOPIC, POSE_STAMPED),
                               (STATUS_TOPIC, STRING), (MARKERS_TOPIC, MARKER_ARRAY)):
            self._writer.add_topic(topic, msgtype, qos=DEFAULT_QOS.get(topic, 'reliable'))
        self.laser_frame, self.odom_frame, self.base_frame = laser_frame, odom_frame, base_frame
        self.markers_rate_hz = float(markers_rate_hz)
        self._next_markers_ns = 0
        self._goal_xy: tuple[float, float] | None = None
        self._pose: Pose2D | None = None
        if world is not None:
            self.world(0.0, world)

    @property
    def path(self) -> Path:
        """Return the bag's destination."""
        return self._writer.path

    def scan(self, t_s: float, scan: LaserScan, *, scan_time_s: float = 0.0,
             log_time_s: float | None = None):
        """Record a scan stamped ``t_s`` (logged at ``log_time_s``, default the same).

        Return the sensor_msgs/LaserScan as the bag holds it.
        """
        from nav_subgoal.ros.conversions import scan_to_msg
        t_ns = s_to_ns(t_s)
        msg = scan_to_msg(scan, _stamp_ns(t_ns), scan.frame_id or self.laser_frame,
                          scan_time_s=scan_time_s)
        return self._as_recorded(msg, self._write_msg(
            SCAN_TOPIC, t_ns if log_time_s is None else s_to_ns(log_time_s), msg))

    def _write_msg(self, topic: str, log_time_ns: int, msg) -> bytes:
        """Serialise an rclpy message with rclpy.serialization, write it, return the bytes."""
        from rclpy.serialization import serialize_message
        data = serialize_message(msg)
        self._writer.write(topic, log_time_ns, data)
        return data

    @staticmethod
    def _as_recorded(msg, data: bytes):
        """Return the message as the bag holds it (float32 fields rounded, and so on)."""
        from rclpy.serialization import deserialize_message
        return deserialize_message(data, type(msg))

    def odom(self, t_s: float, pose: Pose2D, twist: VelocityCommand | None = None):
        """Record odometry of base_link in odom at ``t_s``; return it as the bag holds it."""
        from nav_subgoal.ros.conversions import odometry_msg
        t_ns = s_to_ns(t_s)
        msg = odometry_msg(pose, twist or VelocityCommand(), _stamp_ns(t_ns),
                           odom_frame=self.odom_frame, base_frame=self.base_frame)
        self._pose = pose
        return self._as_recorded(msg, self._write_msg(ODOM_TOPIC, t_ns, msg))

    def cmd_vel(self, t_s: float, command: VelocityCommand) -> None:
        """Record a velocity command (geometry_msgs/Twist) at ``t_s``."""
        from nav_subgoal.ros.conversions import twist_from_command
        self._write_msg(CMD_VEL_TOPIC, s_to_ns(t_s), twist_from_command(command))

    def goal(self, t_s: float, xy: Sequence[float]):
        """Record a goal (geometry_msgs/PoseStamped in odom) at ``t_s``; return it as recorded."""
        from geometry_msgs.msg import PoseStamped
        t_ns = s_to_ns(t_s)
        msg = PoseStamped()
        msg.header.stamp = _stamp_ns(t_ns)
        msg.header.frame_id = self.odom_frame
        msg.pose.position.x, msg.pose.position.y = float(xy[0]), float(xy[1])
        msg.pose.orientation.w = 1.0
        self._goal_xy = (float(xy[0]), float(xy[1]))
        return self._as_recorded(msg, self._write_msg(GOAL_TOPIC, t_ns, msg))

    def planner_output(self, t_s: float, output: NavigatorOutput, *,
                       pose: Pose2D | None = None, outcome: str | None = None,
                       reason: str | None = None) -> None:
        """Record the status line and (rate-limited) the markers of one planner step."""
        from std_msgs.msg import String

        from nav_subgoal.ros.conversions import status_text
        from nav_subgoal.ros.markers import markers_cdr, planner_markers
        t_ns = s_to_ns(t_s)
        self._write_msg(STATUS_TOPIC, t_ns, String(data=status_text(
            output, outcome=outcome, reason=reason, goal_xy=self._goal_xy, stamp_s=t_s)))
        if self.markers_rate_hz > 0.0 and t_ns >= self._next_markers_ns:
            self._next_markers_ns = t_ns + int(1e9 / self.markers_rate_hz) - 1000
            specs = planner_markers(output, pose=pose or self._pose, goal_xy=self._goal_xy,
                                    radius_m=self.params.effective_radius_m)
            self._writer.write(MARKERS_TOPIC, t_ns,
                               markers_cdr(specs, stamp_ns=t_ns, frame_id=self.odom_frame))

    def world(self, t_s: float, world) -> None:
        """Record the world's markers once, on a latched topic (as fake_laser_node does)."""
        from nav_subgoal.ros.markers import world_markers
        self._writer.add_topic(WORLD_TOPIC, MARKER_ARRAY, qos='latched')
        t_ns = s_to_ns(t_s)
        self._write_msg(WORLD_TOPIC, t_ns, world_markers(world, _stamp_ns(t_ns),
                                                         self.odom_frame))

    def close(self) -> Path:
        """Finish the bag and move it into place; return its path."""
        return self._writer.close()

    def abort(self) -> None:
        """Drop the recording."""
        self._writer.abort()


#: What ``TopicRecorder`` takes by default: a navigation run through DDS (names as planner_node
#: and fake_laser_node use them in the root namespace).
RECORD_TOPICS = {SCAN_TOPIC: LASER_SCAN, ODOM_TOPIC: ODOMETRY, CMD_VEL_TOPIC: TWIST,
                 GOAL_TOPIC: POSE_STAMPED, STATUS_TOPIC: STRING, MARKERS_TOPIC: MARKER_ARRAY,
                 WORLD_TOPIC: MARKER_ARRAY}


class TopicRecorder(CloseOrAbort):
    """
    Record topics from DDS on an rclpy node, like ``ros2 bag record``.

    Raw (serialised) subscriptions, so payloads are written as received; the log time is the
    node's clock at receipt (sim time when the node has use_sim_time). Scans are subscribed
    with sensor-data QoS, the world markers as transient local, the rest reliable. The node
    must be spun by its owner. ``close()`` finishes the bag and returns its path.
    """

    def __init__(self, node, path: Path | str, topics: dict[str, str] | None = None, *,
                 params: PlannerParams | None = None, overwrite: bool = False,
                 compression: str = 'zstd'):
        from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data

        from nav_subgoal.ros.player import message_class
        topics = dict(RECORD_TOPICS if topics is None else topics)
        custom = params_custom_data(params) if params is not None else None
        self._writer = BagWriter(path, overwrite=overwrite, compression=compression,
                                 custom_data=custom)
        self._node = node
        self._subs = []
        for topic, msgtype in topics.items():
            kind = 'sensor' if msgtype == LASER_SCAN else DEFAULT_QOS.get(topic, 'reliable')
            self._writer.add_topic(topic, msgtype, qos=kind)
            qos = {'sensor': qos_profile_sensor_data,
                   'latched': QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
                   }.get(kind, QoSProfile(depth=50))
            self._subs.append(node.create_subscription(
                message_class(msgtype), topic, self._callback(topic), qos, raw=True))

    @property
    def path(self) -> Path:
        """Return the bag's destination."""
        return self._writer.path

    @property
    def counts(self) -> dict[str, int]:
        """Return the messages written per topic so far."""
        return dict(self._writer.counts)

    def _callback(self, topic: str):
        def record(data: bytes) -> None:
            if not self._writer.closed:
                self._writer.write(topic, self._node.get_clock().now().nanoseconds, data)
        return record

    def _unsubscribe(self) -> None:
        for sub in self._subs:
            self._node.destroy_subscription(sub)
        self._subs = []

    def close(self) -> Path:
        """Stop recording, finish the bag and move it into place; return its path."""
        self._unsubscribe()
        return self._writer.close()

    def abort(self) -> None:
        """Stop recording and drop the bag."""
        self._unsubscribe()
        self._writer.abort()


@dataclass
class SimRecording:
    """What :func:`record_sim_run` did: the outcome of the run and where the bag is."""

    path: Path
    outcome: str          # reached | unreachable | collision | timeout
    reason: str
    time_s: float
    cycles: int
    contacts: int
    commands: list        # (v, w) of every cmd_vel written, in order

    def to_dict(self) -> dict:
        """Return the JSON-friendly summary."""
        return {'bag': str(self.path), 'outcome': self.outcome, 'reason': self.reason,
                'time_s': round(self.time_s, 6), 'cycles': self.cycles,
                'contacts': self.contacts}


def record_sim_run(world, params: PlannerParams, laser_settings, path: Path | str, *,
                   max_time_s: float = 120.0, seed: int | None = 0,
                   start: Pose2D | None = None, goal: Sequence[float] | None = None,
                   control_period_s: float = 0.1, markers_rate_hz: float = 2.0,
                   scan_delay_s: float = 0.001, max_as_value: bool = False,
                   overwrite: bool = False, compression: str = 'zstd') -> SimRecording:
    """
    Run the navigator closed loop in a simulated world and record the run to a bag.

    Each cycle at sim time t: odometry at t, the scan taken at t (stamped t, logged
    ``scan_delay_s`` later, as a recorder receives it), the planner's cmd_vel, status and
    markers (logged with the scan), then the robot drives the command for one period. The
    planner is fed the very messages written (through :class:`nav_subgoal.bag.offline.
    PlannerFeed`, the same code the offline replay runs), so replaying the bag reproduces
    the cmd_vel sequence bit for bit. ``max_as_value`` reports no return as range_max instead
    of +inf, as some drivers do. The laser's mount is taken into the parameters, as the
    sim runner does. Stops at the goal, when unreachable, on contact, or at ``max_time_s``.
    """
    from nav_subgoal.bag.feed import PlannerFeed
    from nav_subgoal.sim.laser import LaserModel
    from nav_subgoal.sim.robot import DiffDriveRobot
    start = start if start is not None else world.start
    goal = goal if goal is not None else world.goal
    if goal is None:
        raise ValueError(f'{world.source}: the world has no goal: give one')
    world.check_start(start, params.body_radius_m)     # WorldError (a ValueError) if inside
    params = params.with_changes(laser_x_m=laser_settings.mount_x_m,
                                 laser_y_m=laser_settings.mount_y_m,
                                 laser_yaw_rad=laser_settings.mount_yaw_rad)
    laser = LaserModel(laser_settings, seed=seed)
    robot = DiffDriveRobot(params.body_radius_m, start)
    feed = PlannerFeed(params, odom_expected=True)
    commands: list[tuple[float, float]] = []
    outcome, reason = 'timeout', f'no outcome within {max_time_s:g} s'
    command = VelocityCommand()
    n_max = int(math.ceil(max_time_s / control_period_s - 1e-9))
    cycle = 0
    t = 0.0
    with RunRecorder(path, params=params, world=world, markers_rate_hz=markers_rate_hz,
                     overwrite=overwrite, compression=compression) as rec:
        feed.goal(rec.goal(0.0, goal))
        for cycle in range(n_max + 1):
            t = cycle * control_period_s
            t_scan = t + scan_delay_s
            feed.odom(rec.odom(t, robot.pose, command))
            scan = laser.scan(world, robot.pose, stamp_s=t)
            if max_as_value:
                scan = replace(scan, ranges_m=np.where(scan.ranges_m == np.inf,
                                                       scan.range_max_m, scan.ranges_m))
            msg = rec.scan(t, scan, scan_time_s=control_period_s, log_time_s=t_scan)
            step = feed.scan(msg, s_to_ns(t_scan))
            command = step.output.command
            rec.cmd_vel(t_scan, command)
            commands.append((command.linear_mps, command.angular_radps))
            rec.planner_output(t_scan, step.output, pose=step.pose)
            if step.output.mode.is_final:
                outcome = 'reached' if step.output.mode.value == 'goal_reached' \
                    else 'unreachable'
                reason = step.output.reason
                break
            if cycle == n_max:
                break
            if robot.step(command, control_period_s, world):
                outcome = 'collision'
                reason = f'the robot touched an obstacle at {robot.pose}'
                break
    return SimRecording(Path(path), outcome, reason, t, cycle + 1, robot.contacts, commands)
