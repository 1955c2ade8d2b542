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
node's clock), when the goal is reached or unreachable, when it is cancelled, when a scan is
malformed (a throttled warning names the field) and on shutdown (Ctrl-C or SIGTERM).
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import sys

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
from nav_subgoal.planner.params import ParameterError
from nav_subgoal.ros.common import (
    NodeParam,
    run_node,
    declare_node_params,
    declare_planner_params,
    planner_field_names,
    planner_params_from_node,
)
from nav_subgoal.planner.types import NavigatorOutput, Pose2D, VelocityCommand

NODE_PARAMS = (
    NodeParam('scan_timeout_s', 0.2, 'Stop when the newest scan is older than this, s.',
              (0.01, 10.0)),
    NodeParam('odom_timeout_s', 0.2, 'Stop when the newest odometry is older than this, s.',
              (0.01, 10.0)),
    NodeParam('watchdog_rate_hz', 50.0, 'Rate of the staleness check, Hz (>= 20).',
              (20.0, 1000.0), read_only=True),
    NodeParam('odom_frame', 'odom', 'Frame of odometry, goals, markers and paths.'),
    NodeParam('base_frame', 'base_link', 'Robot body frame (goals may be given in it).'),
    NodeParam('laser_frame', '', "Expected scan frame_id; '' accepts any."),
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
)
_NODE_PARAM_NAMES = {p.name for p in NODE_PARAMS}
PATH_POSES_PUBLISHED = 500   # ~/path is thinned to about this many poses (rclpy cost)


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

    def _input_age_problem(self) -> str | None:
        """Return why the inputs are too old to drive on, or None when they are fresh."""
        if self._bad_scan is not None:
            return self._bad_scan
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
        """Keep the newest pose of base_link in odom."""
        try:
            self._pose = conv.pose_from_odometry(msg)
        except ValueError as error:
            self.get_logger().warning(f'odom ignored: {error}', throttle_duration_sec=2.0)
            return
        self._odom_rx_ns = self._now_ns()
        self._record_path(self._pose)

    def scan_callback(self, msg: LaserScanMsg) -> None:
        """Run one navigator step on a scan and publish the command, status and markers."""
        now = self._now_ns()
        try:
            scan = conv.scan_from_msg(msg)
            if self._settings.laser_frame and scan.frame_id != self._settings.laser_frame:
                raise ValueError(f"scan: frame_id '{scan.frame_id}' is not the configured "
                                 f"laser_frame '{self._settings.laser_frame}'")
        except ValueError as error:
            self.get_logger().warning(f'scan refused, robot stopped: {error}',
                                      throttle_duration_sec=2.0)
            self._bad_scan = f'bad scan: {error}'     # counts as no fresh scan
            self.stop_robot(self._bad_scan, 'stopped', force=False)
            return
        self._bad_scan = None
        dt_s = self._dt_s(scan.stamp_s, now)
        self._scan_rx_ns = now
        problem = self._input_age_problem()
        if problem is not None or self._pose is None:
            self._last_output = self._navigator.stop_output(problem or 'no odom yet')
            if self._goal_active or not self._stopped_sent:
                self.stop_robot(problem or 'no odom yet', 'stopped', force=False)
            else:
                self._publish_status()
            return
        try:
            out = self._navigator.step(scan, self._pose, dt_s)
        except ValueError as error:       # the core refuses this scan (e.g. beam geometry)
            self.get_logger().warning(f'navigator refused the scan, robot stopped: {error}',
                                      throttle_duration_sec=2.0)
            self._bad_scan = f'bad scan: {error}'
            self.stop_robot(self._bad_scan, 'stopped', force=False)
            return
        except Exception as error:  # noqa: BLE001 - a planner bug must stop the robot, not the node
            self.get_logger().error(f'planner error, robot stopped: {type(error).__name__}: '
                                    f'{error}', throttle_duration_sec=2.0)
            self._bad_scan = f'planner error: {type(error).__name__}: {error}'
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

    def _dt_s(self, stamp_s: float, now_ns: int) -> float:
        """Return the time since the previous scan: header stamps, else receipt times."""
        dt = None
        if stamp_s > 0.0 and self._last_scan_stamp_s is not None:
            dt = stamp_s - self._last_scan_stamp_s
        if (dt is None or not 0.0 < dt < 1.0) and self._scan_rx_ns is not None:
            dt = (now_ns - self._scan_rx_ns) * 1e-9
        self._last_scan_stamp_s = stamp_s if stamp_s > 0.0 else None
        if dt is None or not math.isfinite(dt) or dt <= 0.0:
            return 0.025
        return min(dt, 0.5)

    def goal_callback(self, msg: PoseStamped) -> None:
        """Accept a goal in odom or base_link; refuse any other frame with a clear log."""
        try:
            x, y = conv.goal_from_pose_stamped(msg, self._pose,
                                               odom_frame=self._settings.odom_frame,
                                               base_frame=self._settings.base_frame)
        except conv.GoalFrameError as error:
            self.get_logger().error(str(error))
            self._reason_override = str(error)
            self._publish_status(force=True)
            self._reason_override = None
            return
        self._navigator.set_goal(x, y)
        self._goal_xy, self._goal_active = (x, y), True
        self._outcome_override = self._reason_override = None
        self.get_logger().info(f'goal accepted: ({x:.3f}, {y:.3f}) in '
                               f'{self._settings.odom_frame} (given in '
                               f"'{msg.header.frame_id}')")
        self._publish_status(force=True)

    def clear_memory_callback(self, request: Trigger.Request, response: Trigger.Response):
        """Forget the remembered obstacle field (std_srvs/Trigger on ~/clear_memory)."""
        points = self._navigator.remembered_points
        self._navigator.clear_memory()
        response.success = True
        response.message = f'forgot {points} remembered points' + (
            '' if self._navigator.params.memory else ' (memory mode is off)')
        self.get_logger().info(response.message)
        return response

    def cancel_callback(self, request: Trigger.Request, response: Trigger.Response):
        """Cancel the goal (std_srvs/Trigger on ~/cancel) and stop the robot."""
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
        problem = self._input_age_problem()
        if problem is None or (not self._goal_active and self._stopped_sent):
            self._publish_status()     # keeps ~/status alive at status_rate_hz
            return
        if not self._stopped_sent or self._outcome_override != 'stopped':
            self.get_logger().warning(f'robot stopped: {problem}', throttle_duration_sec=2.0)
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
