"""
planner_node: the subgoal planner (nav_subgoal.planner.navigator.Navigator) on ROS 2 topics.

Topics (relative, so ``__ns`` and remappings work):

- subscribes ``scan`` (sensor_msgs/LaserScan, sensor-data QoS: best effort, depth 5), in the
  laser frame, which is mounted on base_link by the ``laser_x_m``/``laser_y_m``/
  ``laser_yaw_rad`` parameters;
- subscribes ``odom`` (nav_msgs/Odometry, reliable, depth 10): pose of base_link in odom;
- subscribes ``goal_pose`` (geometry_msgs/PoseStamped, reliable, depth 10, as RViz's 2D Goal
  Pose tool sends it), in ``odom_frame`` or ``base_frame``; a base_frame goal is transformed
  into odom with the pose at receipt; any other frame is refused with an error log and a
  status whose reason starts with ``goal refused``;
- publishes ``cmd_vel`` (geometry_msgs/Twist, or TwistStamped when ``use_stamped_cmd_vel``,
  stamped with the header stamp of the scan it answers, frame ``base_frame``; stops sent by
  the watchdog, the cancel service and shutdown carry the current time), one per scan while
  a goal is active, and a zero command whenever the robot is to stop;
- publishes ``~/markers`` (visualization_msgs/MarkerArray, in odom, at ``markers_rate_hz``
  while subscribed): see nav_subgoal.ros.markers.planner_markers for the namespaces;
- publishes ``~/path`` (nav_msgs/Path, in odom): the travelled path, then the active subgoal
  (the end of the lane being checked) when there is one;
- publishes ``~/status`` (std_msgs/String): one compact JSON line, e.g.
  ``{"mode": "moving_to_goal", "outcome": "active", "reason": "", "d_min_m": 0.84,
  "distance_to_goal_m": 3.2, "goal": [4.0, 0.0], ...}``; ``outcome`` is one of idle, active,
  reached, unreachable, cancelled, stopped. Sent on every change of mode, outcome or reason,
  and at ``status_rate_hz``. ``ros2 topic echo /planner_node/status`` shows it as one line;
- service ``~/cancel`` (std_srvs/Trigger): cancels the goal and stops the robot;
- service ``~/clear_memory`` (std_srvs/Trigger): forgets the remembered obstacle field (memory
  mode); the chain is re-planned from the next scan.

Stops: a zero command is sent when the scan or odom is older than ``scan_timeout_s`` /
``odom_timeout_s`` (checked by a ``watchdog_rate_hz`` timer; age = time since receipt on the
node's clock), when the goal is reached or unreachable, when it is cancelled, when a scan or
odometry message is refused (see below), and on shutdown (Ctrl-C or SIGTERM). No exception
leaves a callback: an unexpected one is logged as an error and stops the robot.

Input faults, each with one warning per kind of problem at most every few seconds:

- scans: see nav_subgoal.ros.conversions.scan_from_msg for what is refused (robot stopped,
  status outcome ``stopped``, reason ``bad scan: ...``) and what is used with a warning (NaN,
  0.0 and negative readings are invalid: runs of them are blind sectors; readings at or above
  range_max are no return; mismatched intensities are ignored; very fine scans are used). A
  scan whose frame_id is not ``laser_frame`` is refused; with ``laser_frame`` '' the frame of
  the first scan is taken as the laser frame, and a scan in another frame (a second scanner
  on the topic, a wrong remap) is refused;
- goals: a non-finite position or an unknown frame is refused (status reason ``goal refused:
  ...``, the run in progress goes on); a new goal replaces the run in progress; the goal of the
  run in progress sent again (within ``goal_tolerance_m``, as RViz users and scripts that
  re-publish do) is acknowledged and changes nothing (no restart of d_min or boundary
  following); after a run has ended, the same goal starts a new run. A goal inside an obstacle
  is accepted and found unreachable by the planner; a goal at the robot is reached at once;
- odometry: a non-finite pose is refused and stops the robot until a valid one arrives; a
  jump (farther than max speed times the time between two messages allows, plus
  ODOM_JUMP_SLACK_M / ODOM_JUMP_SLACK_RAD) ends the run (outcome ``stopped``: the goal's place
  in odom is no longer known; send it again), whereas a new pose after an odometry outage
  longer than ``odom_timeout_s`` (a restarted driver or simulator) restarts the run toward the
  same goal from there; stale odometry stops the robot (watchdog); a scan whose stamp is more
  than ``scan_odom_skew_s`` from the newest odometry's stamp (odometry behind the scan's time,
  or a scan far older than the pose) is not planned on: the robot stops, reason names both
  stamps.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import re
import sys
import time

from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import LaserScan as LaserScanMsg
from std_msgs.msg import String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from nav_subgoal.ros import conversions as conv
from nav_subgoal.ros.markers import markers_cdr, planner_markers
from nav_subgoal.planner.navigator import Navigator
from nav_subgoal.planner.obstacle_points import ScanError
from nav_subgoal.planner.params import ParameterError
from nav_subgoal.ros.common import (
    NodeParam,
    run_node,
    declare_node_params,
    declare_planner_params,
    planner_field_names,
    planner_params_from_node,
)
from nav_subgoal.planner.types import NavigatorOutput, Pose2D, VelocityCommand, wrap_angle

NODE_PARAMS = (
    NodeParam('scan_timeout_s', 0.2, 'Stop when the newest scan is older than this, s.',
              (0.01, 10.0)),
    NodeParam('odom_timeout_s', 0.2, 'Stop when the newest odometry is older than this, s.',
              (0.01, 10.0)),
    NodeParam('watchdog_rate_hz', 50.0, 'Rate of the staleness check, Hz (>= 20).',
              (20.0, 1000.0), read_only=True),
    NodeParam('odom_frame', 'odom', 'Frame of odometry, goals, markers and paths.'),
    NodeParam('base_frame', 'base_link', 'Robot body frame (goals may be given in it).'),
    NodeParam('laser_frame', '', "Expected scan frame_id; '' = the first scan's frame."),
    NodeParam('use_stamped_cmd_vel', False, 'Publish cmd_vel as TwistStamped, not Twist.',
              read_only=True),
    NodeParam('markers_rate_hz', 5.0, 'Rate of ~/markers and ~/path when subscribed, Hz '
              '(0 = off).', (0.0, 100.0)),
    NodeParam('status_rate_hz', 5.0, 'Rate of ~/status when nothing changes, Hz.',
              (0.1, 100.0)),
    NodeParam('path_spacing_m', 0.05, 'Spacing of the recorded travelled path, m.',
              (0.0, 10.0)),
    NodeParam('path_max_poses', 2000, 'Longest travelled path kept (oldest dropped).',
              (2, 1000000)),
    NodeParam('scan_odom_skew_s', 0.2, "Largest difference between a scan's stamp and the "
              "newest odometry's stamp; beyond it the robot stops, s (0 = not checked).",
              (0.0, 3600.0)),
)
_NODE_PARAM_NAMES = {p.name for p in NODE_PARAMS}
PATH_POSES_PUBLISHED = 500   # ~/path is thinned to about this many poses (rclpy cost)
# Time between two scans handed to the navigator (its acceleration limits and braking use it):
FIRST_SCAN_PERIOD_S = 0.025  # s, for the first scan (no previous one): a 40 Hz scanner's period
MAX_SCAN_PERIOD_S = 0.5      # s, cap after a gap: the speed may not ramp up more than 0.5 s allows
STAMP_PERIOD_LIMIT_S = 1.0   # s, header stamps further apart than this (or not increasing, as
                             # after a clock reset) are not trusted: receipt times are used
REFUSAL_WARN_PERIOD_S = 2.0  # s, one warning per kind of refused input at most this often
NOTE_WARN_PERIOD_S = 10.0    # s, one warning per kind of used-but-odd input at most this often
ODOM_JUMP_SLACK_M = 0.05     # m, odometry may move this much more than max speed allows ...
ODOM_JUMP_SLACK_RAD = 0.1    # rad, ... and turn this much more, before it counts as a jump


@dataclass
class _Settings:
    """The node's own parameter values (not the planner's)."""

    scan_timeout_s: float
    odom_timeout_s: float
    watchdog_rate_hz: float
    odom_frame: str
    base_frame: str
    laser_frame: str
    use_stamped_cmd_vel: bool
    markers_rate_hz: float
    status_rate_hz: float
    path_spacing_m: float
    path_max_poses: int
    scan_odom_skew_s: float


class PlannerNode(Node):
    """The subgoal planner node; see the module docstring for its interface."""

    def __init__(self, **kwargs):
        super().__init__('planner_node', **kwargs)
        declare_planner_params(self)
        declare_node_params(self, NODE_PARAMS)
        self._settings = _Settings(**{p.name: self.get_parameter(p.name).value
                                      for p in NODE_PARAMS})
        self._navigator = Navigator(planner_params_from_node(self))
        self.add_on_set_parameters_callback(self.parameters_callback)

        self._pose: Pose2D | None = None
        self._odom_stamp_s: float | None = None       # header stamp of the newest odometry
        self._bad_odom: str | None = None             # why the newest odometry was refused
        self._scan_frame: str | None = None           # the laser frame (set or first seen)
        self._warned_s: dict[str, float] = {}         # last warning per kind (monotonic)
        self._odom_rx_ns: int | None = None
        self._scan_rx_ns: int | None = None
        self._bad_scan: str | None = None             # why the newest scan was refused
        self._last_scan_stamp_s: float | None = None
        self._goal_xy: tuple[float, float] | None = None
        self._goal_active = False
        self._outcome_override: str | None = None   # 'cancelled' / 'stopped'
        self._reason_override: str | None = None
        self._last_output: NavigatorOutput = self._navigator.stop_output('no scan yet')
        self._last_status: tuple | None = None
        self._last_status_ns = 0
        self._last_markers_ns = 0
        self._stopped_sent = True                     # a zero went out (or nothing moved yet)
        self._path: list[tuple[float, float]] = []

        reliable = QoSProfile(depth=10)
        cmd_type = TwistStamped if self._settings.use_stamped_cmd_vel else Twist
        self._cmd_pub = self.create_publisher(cmd_type, 'cmd_vel', reliable)
        self._markers_pub = self.create_publisher(MarkerArray, '~/markers', reliable)
        self._path_pub = self.create_publisher(Path, '~/path', reliable)
        self._status_pub = self.create_publisher(String, '~/status', reliable)
        self.create_subscription(LaserScanMsg, 'scan', self.scan_callback,
                                 qos_profile_sensor_data)
        self.create_subscription(Odometry, 'odom', self.odom_callback, reliable)
        self.create_subscription(PoseStamped, 'goal_pose', self.goal_callback, reliable)
        self.create_service(Trigger, '~/cancel', self.cancel_callback)
        self.create_service(Trigger, '~/clear_memory', self.clear_memory_callback)
        self.create_timer(1.0 / self._settings.watchdog_rate_hz, self.watchdog_callback)
        self.get_logger().info(
            f'planner_node ready: scan, odom, goal_pose in; cmd_vel '
            f'({cmd_type.__name__}) out; r = {self._navigator.params.effective_radius_m:.3f} m, '
            f'strategy {self._navigator.params.strategy}')

    # ------------------------------------------------------------------ helpers

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _publish_command(self, cmd: VelocityCommand, stamp=None) -> None:
        """Publish cmd_vel; a TwistStamped carries the stamp of the scan it answers."""
        if self._settings.use_stamped_cmd_vel:
            msg = conv.twist_stamped_from_command(
                cmd, stamp if stamp is not None else self.get_clock().now().to_msg(),
                self._settings.base_frame)
        else:
            msg = conv.twist_from_command(cmd)
        self._cmd_pub.publish(msg)
        self._stopped_sent = cmd.is_zero

    def stop_robot(self, reason: str, outcome: str | None = None, force: bool = True) -> None:
        """Send a zero command and publish the reason in the status."""
        self._publish_command(VelocityCommand(0.0, 0.0))
        if outcome is not None:
            self._outcome_override, self._reason_override = outcome, reason
        self._publish_status(force=force)

    def _warn(self, kind: str, text: str, period_s: float, error: bool = False) -> None:
        """Log a warning (or error) for one kind of problem at most once per period_s."""
        now = time.monotonic()                     # steady: a sim clock may jump back
        if now - self._warned_s.get(kind, -math.inf) < period_s:
            return
        self._warned_s[kind] = now
        (self.get_logger().error if error else self.get_logger().warning)(text)

    def _callback_failed(self, name: str, error: Exception) -> None:
        """Log an unexpected exception of a callback (rate-limited) and stop the robot."""
        self._warn('error.' + name, f'{name} callback failed, robot stopped: '
                   f'{type(error).__name__}: {error}', REFUSAL_WARN_PERIOD_S, error=True)
        try:
            self._last_output = self._navigator.stop_output(f'{name} error')
            self.stop_robot(f'internal error in the {name} callback: '
                            f'{type(error).__name__}: {error}', 'stopped', force=False)
        except Exception:  # noqa: BLE001 - the context may be going down
            pass

    def _input_age_problem(self) -> str | None:
        """Return why the inputs are too old to drive on, or None when they are fresh."""
        if self._bad_scan is not None:
            return self._bad_scan
        if self._bad_odom is not None:
            return self._bad_odom
        now = self._now_ns()
        for name, rx, timeout in (('scan', self._scan_rx_ns, self._settings.scan_timeout_s),
                                  ('odom', self._odom_rx_ns, self._settings.odom_timeout_s)):
            if rx is None:
                return f'no {name} received yet'
            age = (now - rx) * 1e-9
            if age > timeout:
                return f'{name} is stale (older than {timeout:.2f} s)'
        return None

    def _publish_status(self, force: bool = False) -> None:
        out = self._last_output
        outcome, reason = self._outcome_override, self._reason_override
        key = (out.mode, outcome or conv.OUTCOME_BY_MODE.get(out.mode),
               out.reason if reason is None else reason)
        now = self._now_ns()
        period_ns = 1e9 / self._settings.status_rate_hz
        if not force and key == self._last_status and now - self._last_status_ns < period_ns:
            return
        self._last_status, self._last_status_ns = key, now
        self._status_pub.publish(String(data=conv.status_text(
            out, outcome=outcome, reason=reason, goal_xy=self._goal_xy, stamp_s=now * 1e-9)))

    def _record_path(self, pose: Pose2D) -> None:
        if self._path and math.hypot(pose.x_m - self._path[-1][0],
                                     pose.y_m - self._path[-1][1]) < self._settings.path_spacing_m:
            return
        self._path.append((pose.x_m, pose.y_m))
        overflow = len(self._path) - self._settings.path_max_poses
        if overflow > 0:
            del self._path[:overflow]

    def _publish_markers(self, out: NavigatorOutput, force: bool = False) -> None:
        rate = self._settings.markers_rate_hz
        now = self._now_ns()
        if rate <= 0.0 or (not force and now - self._last_markers_ns < 1e9 / rate):
            return
        self._last_markers_ns = now
        stamp = self.get_clock().now().to_msg()
        frame = self._settings.odom_frame
        if self._markers_pub.get_subscription_count():
            # The serialised MarkerArray, written with numpy in about 0.2 ms for 1080 beams
            # (an rclpy MarkerArray takes ~7 ms, converting the Points one by one).
            specs = planner_markers(out, pose=self._pose, goal_xy=self._goal_xy,
                                    radius_m=self._navigator.params.effective_radius_m)
            self._markers_pub.publish(markers_cdr(specs, stamp_ns=now, frame_id=frame))
        if self._path_pub.get_subscription_count():
            stride = max(1, math.ceil(len(self._path) / PATH_POSES_PUBLISHED))
            points = self._path[::stride] + ([self._path[-1]] if stride > 1 else [])
            if self._goal_active and out.subgoal_xy is not None:
                points.append(tuple(float(v) for v in out.subgoal_xy[:2]))
            self._path_pub.publish(conv.path_msg(points, stamp, frame))

    # ------------------------------------------------------------------ callbacks

    def odom_callback(self, msg: Odometry) -> None:
        """Keep the newest pose of base_link in odom (see the module docstring for faults)."""
        try:
            self._odom(msg)
        except Exception as error:  # noqa: BLE001 - nothing may escape a callback
            self._callback_failed('odom', error)

    def _odom(self, msg: Odometry) -> None:
        now = self._now_ns()
        try:
            pose = conv.pose_from_odometry(msg)
        except ValueError as error:
            self._warn('odom.refused', f'odom refused, robot stopped: {error}',
                       REFUSAL_WARN_PERIOD_S)
            self._bad_odom = f'bad odom: {error}'
            self._last_output = self._navigator.stop_output(self._bad_odom)
            if self._goal_active or not self._stopped_sent:
                self.stop_robot(self._bad_odom, 'stopped', force=False)
            return
        self._bad_odom = None
        stamp_s = conv.stamp_to_s(msg.header.stamp)
        previous, previous_rx = self._pose, self._odom_rx_ns
        if previous is not None and previous_rx is not None:
            gap_s = (now - previous_rx) * 1e-9
            if gap_s > self._settings.odom_timeout_s:
                self._odom_resumed(pose, gap_s)
            else:
                self._check_odom_jump(previous, pose, stamp_s, gap_s)
        self._pose, self._odom_rx_ns, self._odom_stamp_s = pose, now, stamp_s
        self._record_path(pose)

    def _check_odom_jump(self, previous: Pose2D, pose: Pose2D, stamp_s: float,
                         rx_gap_s: float) -> None:
        """End the run when odometry jumps farther than the robot can move (docstring)."""
        dt = rx_gap_s
        if self._odom_stamp_s and stamp_s and 0.0 < stamp_s - self._odom_stamp_s:
            dt = stamp_s - self._odom_stamp_s
        p = self._navigator.params
        moved = math.hypot(pose.x_m - previous.x_m, pose.y_m - previous.y_m)
        turned = abs(wrap_angle(pose.yaw_rad - previous.yaw_rad))
        if moved <= p.max_linear_speed_mps * dt + ODOM_JUMP_SLACK_M and \
                turned <= p.max_angular_speed_radps * dt + ODOM_JUMP_SLACK_RAD:
            return
        reason = (f'odometry jumped by {moved:.2f} m and {turned:.2f} rad in {dt:.3f} s: the '
                  "goal's place in odom is no longer known; send the goal again")
        self._warn('odom.jump', f'robot stopped: {reason}', REFUSAL_WARN_PERIOD_S)
        self._restart_navigator()
        if self._goal_active:
            self._goal_active = False
            self._last_output = self._navigator.stop_output(reason)
            self.stop_robot(reason, 'stopped')

    def _odom_resumed(self, pose: Pose2D, gap_s: float) -> None:
        """Odometry is back after an outage: restart the run toward the same goal from here."""
        self.get_logger().info(f'odometry resumed after {gap_s:.1f} s at ({pose.x_m:.2f}, '
                               f'{pose.y_m:.2f})' + (': the run restarts toward the same goal'
                                                     if self._goal_active else ''))
        self._restart_navigator()
        if self._goal_active and self._goal_xy is not None:
            self._navigator.set_goal(*self._goal_xy)

    def _restart_navigator(self) -> None:
        """Forget the run and everything remembered in odom (a fresh Navigator, same params)."""
        self._navigator = Navigator(self._navigator.params)

    def scan_callback(self, msg: LaserScanMsg) -> None:
        """Run one navigator step on a scan and publish the command, status and markers."""
        try:
            self._scan(msg)
        except Exception as error:  # noqa: BLE001 - nothing may escape a callback
            self._callback_failed('scan', error)

    def _refuse_scan(self, kind: str, text: str) -> None:
        # one warning per problem (its text without the numbers) at most every few seconds
        key = 'scan.' + kind + re.sub(r'\d+(\.\d+)?', '#', text)
        self._warn(key, f'scan refused, robot stopped: {text}', REFUSAL_WARN_PERIOD_S)
        self._bad_scan = f'bad scan: {text}'     # counts as no fresh scan
        self._last_output = self._navigator.stop_output(self._bad_scan)
        self.stop_robot(self._bad_scan, 'stopped', force=False)

    def _check_frame(self, frame_id: str) -> None:
        """Refuse a scan that is not in the laser frame (set, or the first scan's)."""
        frame = frame_id.lstrip('/')
        expected = self._settings.laser_frame.lstrip('/') or self._scan_frame
        if expected is None:
            self._scan_frame = frame
            self.get_logger().info(f"laser frame: '{frame}' (the first scan's; set laser_frame "
                                   'to fix it)')
            return
        if frame != expected:
            which = 'laser_frame' if self._settings.laser_frame else "first scan's frame"
            raise ScanError('frame', f"scan: frame_id '{frame_id}' is not the {which} "
                                     f"'{expected}'")

    def _scan(self, msg: LaserScanMsg) -> None:
        now = self._now_ns()
        notes: list[tuple[str, str]] = []
        try:
            scan = conv.scan_from_msg(msg, notes)
            self._check_frame(scan.frame_id)
        except ValueError as error:
            self._refuse_scan(getattr(error, 'kind', 'invalid'), str(error))
            return
        for kind, text in notes:
            self._warn('scan.' + kind, f'{text} (scan used)', NOTE_WARN_PERIOD_S)
        self._bad_scan = None
        dt_s = self._dt_s(scan.stamp_s, now)
        self._scan_rx_ns = now
        problem = self._input_age_problem() or self._skew_problem(scan.stamp_s)
        if problem is not None or self._pose is None:
            self._last_output = self._navigator.stop_output(problem or 'no odom yet')
            if self._goal_active or not self._stopped_sent:
                self.stop_robot(problem or 'no odom yet', 'stopped', force=False)
            else:
                self._publish_status()
            return
        try:
            out = self._navigator.step(scan, self._pose, dt_s)
        except ScanError as error:         # the core refuses this scan
            self._refuse_scan(error.kind, str(error))
            return
        except Exception as error:  # noqa: BLE001 - a planner bug must stop the robot, not the node
            self._warn('planner.error', f'planner error, robot stopped: '
                       f'{type(error).__name__}: {error}', REFUSAL_WARN_PERIOD_S)
            self._bad_scan = f'planner error: {type(error).__name__}: {error}'
            self._last_output = self._navigator.stop_output(self._bad_scan)
            self.stop_robot(self._bad_scan, 'stopped', force=False)
            return
        self._last_output = out
        if self._outcome_override == 'stopped':
            self._outcome_override = self._reason_override = None
        if self._goal_active:
            if out.mode.is_final:
                self._goal_active = False
                self._publish_command(VelocityCommand(0.0, 0.0), msg.header.stamp)
                self.get_logger().info(
                    f'goal {conv.OUTCOME_BY_MODE[out.mode]}: {out.reason or out.mode.value}')
            else:
                self._publish_command(out.command, msg.header.stamp)
        elif not self._stopped_sent:
            self._publish_command(VelocityCommand(0.0, 0.0))
        self._publish_status()
        self._publish_markers(out)

    def _skew_problem(self, scan_stamp_s: float) -> str | None:
        """Return why the scan and the newest odometry are too far apart in time, or None."""
        limit = self._settings.scan_odom_skew_s
        odom_s = self._odom_stamp_s
        if limit <= 0.0 or not scan_stamp_s or not odom_s:
            return None                       # unstamped messages: nothing to compare
        skew = scan_stamp_s - odom_s
        if abs(skew) <= limit:
            return None
        which = 'odometry is behind the scan' if skew > 0 else 'the scan is older than odometry'
        text = (f'{which} by {abs(skew):.3f} s (scan stamp {scan_stamp_s:.3f}, odometry '
                f'{odom_s:.3f}; scan_odom_skew_s {limit:g}): not planning on it')
        self._warn('scan.skew', f'robot stopped: {text}', REFUSAL_WARN_PERIOD_S)
        return text

    def _dt_s(self, stamp_s: float, now_ns: int) -> float:
        """Return the time since the previous scan: header stamps, else receipt times."""
        dt = None
        if stamp_s > 0.0 and self._last_scan_stamp_s is not None:
            dt = stamp_s - self._last_scan_stamp_s
        if (dt is None or not 0.0 < dt < STAMP_PERIOD_LIMIT_S) and self._scan_rx_ns is not None:
            dt = (now_ns - self._scan_rx_ns) * 1e-9
        self._last_scan_stamp_s = stamp_s if stamp_s > 0.0 else None
        if dt is None or not math.isfinite(dt) or dt <= 0.0:
            return FIRST_SCAN_PERIOD_S
        return min(dt, MAX_SCAN_PERIOD_S)

    def goal_callback(self, msg: PoseStamped) -> None:
        """Take a goal in odom or base_link (see the module docstring for refusals)."""
        try:
            self._goal(msg)
        except Exception as error:  # noqa: BLE001 - nothing may escape a callback
            self._callback_failed('goal_pose', error)

    def _goal(self, msg: PoseStamped) -> None:
        try:
            x, y = conv.goal_from_pose_stamped(msg, self._pose,
                                               odom_frame=self._settings.odom_frame,
                                               base_frame=self._settings.base_frame)
        except conv.GoalFrameError as error:
            self._warn('goal.refused.' + str(error)[:40], str(error), REFUSAL_WARN_PERIOD_S)
            self._reason_override = str(error)
            self._publish_status(force=True)
            self._reason_override = None
            return
        if self._goal_active and self._goal_xy is not None and conv.is_same_goal(
                (x, y), self._goal_xy, self._navigator.params.goal_tolerance_m):
            self._warn('goal.same', f'goal ({x:.3f}, {y:.3f}) is the one being driven to: '
                       'the run goes on', NOTE_WARN_PERIOD_S)
            return
        replaced = self._goal_active
        self._navigator.set_goal(x, y)
        self._goal_xy, self._goal_active = (x, y), True
        self._outcome_override = self._reason_override = None
        self.get_logger().info(f'goal accepted: ({x:.3f}, {y:.3f}) in '
                               f'{self._settings.odom_frame} (given in '
                               f"'{msg.header.frame_id}')"
                               + ('; it replaces the run in progress' if replaced else ''))
        self._publish_status(force=True)

    def clear_memory_callback(self, request: Trigger.Request, response: Trigger.Response):
        """Forget the remembered obstacle field (std_srvs/Trigger on ~/clear_memory)."""
        points = self._navigator.remembered_points
        self._navigator.clear_memory()
        response.success = True
        response.message = f'forgot {points} remembered points' + (
            '' if self._navigator.plans_over_memory else ' (memory mode is off)')
        self.get_logger().info(response.message)
        return response

    def cancel_callback(self, request: Trigger.Request, response: Trigger.Response):
        """Cancel the goal (std_srvs/Trigger on ~/cancel) and stop the robot."""
        try:
            return self._cancel(response)
        except Exception as error:  # noqa: BLE001 - nothing may escape a callback
            self._callback_failed('cancel', error)
            response.success, response.message = False, f'{type(error).__name__}: {error}'
            return response

    def _cancel(self, response: Trigger.Response):
        had_goal = self._goal_active
        self._navigator.cancel_goal()
        self._goal_active = False
        self._last_output = self._navigator.stop_output('goal cancelled')
        self.stop_robot('goal cancelled', 'cancelled')
        response.success = True
        response.message = 'goal cancelled' if had_goal else 'no active goal; robot stopped'
        self.get_logger().info(response.message)
        return response

    def watchdog_callback(self) -> None:
        """Stop the robot when scan or odom goes stale (runs at watchdog_rate_hz)."""
        try:
            self._watchdog()
        except Exception as error:  # noqa: BLE001 - nothing may escape a callback
            self._callback_failed('watchdog', error)

    def _watchdog(self) -> None:
        problem = self._input_age_problem()
        if problem is None or (not self._goal_active and self._stopped_sent):
            self._publish_status()     # keeps ~/status alive at status_rate_hz
            return
        if not self._stopped_sent or self._outcome_override != 'stopped':
            self._warn('watchdog', f'robot stopped: {problem}', REFUSAL_WARN_PERIOD_S)
        # the navigator ramps up from standstill again (its acceleration limits)
        self._last_output = self._navigator.stop_output(problem)
        self.stop_robot(problem, 'stopped', force=False)

    def parameters_callback(self, parameters) -> SetParametersResult:
        """Validate run-time parameter changes; refuse with the ParameterError's message."""
        planner_names = set(planner_field_names())
        changes = {p.name: p.value for p in parameters if p.name in planner_names}
        try:
            new_params = (self._navigator.params.with_changes(**changes)
                          if changes else None)
        except ParameterError as error:
            return SetParametersResult(successful=False, reason=str(error))
        node_changes = {p.name: p.value for p in parameters if p.name in _NODE_PARAM_NAMES}
        for name in ('odom_frame', 'base_frame'):
            if name in node_changes and not str(node_changes[name]).strip('/'):
                return SetParametersResult(successful=False, reason=f'{name}: must not be empty')
        if new_params is not None:
            self._navigator.set_params(new_params)
            self.get_logger().info('planner parameters changed: ' + ', '.join(
                f'{k}={v!r}' for k, v in changes.items()))
        for name, value in node_changes.items():
            setattr(self._settings, name, value)
        return SetParametersResult(successful=True)

    def shutdown(self) -> None:
        """Send a zero command, wait briefly for it to be acknowledged."""
        try:
            self._publish_command(VelocityCommand(0.0, 0.0))
            self._cmd_pub.wait_for_all_acked(Duration(seconds=0.3))
        except Exception as error:  # noqa: BLE001 - the context may already be gone
            print(f'planner_node: could not send the final stop: {error}', file=sys.stderr)


def main(args=None) -> int:
    """Run planner_node until Ctrl-C or SIGTERM; the robot is stopped on the way out."""
    return run_node(PlannerNode, 'planner_node', args)


if __name__ == '__main__':
    sys.exit(main())
