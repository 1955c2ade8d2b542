"""
fake_laser_node: a simulated world, SICK-like scanner and differential-drive robot on ROS 2.

It uses the simulator's modules (nav_subgoal.sim): the world, the laser model and the robot.
The odom frame is the world frame, and odometry is exact (ground truth).

Topics (relative):

- subscribes ``cmd_vel`` (geometry_msgs/Twist, or TwistStamped when ``use_stamped_cmd_vel``);
  when no command has arrived for ``cmd_vel_timeout_s`` the robot is stopped;
- publishes ``scan`` (sensor_msgs/LaserScan, sensor-data QoS, frame ``laser_frame``, stamped
  with the node's clock, or with the simulated clock when ``publish_clock`` is true);
- publishes ``odom`` (nav_msgs/Odometry, ``odom_frame`` -> ``base_frame``);
- publishes ``~/world`` (visualization_msgs/MarkerArray, transient local: late RViz sessions get
  it): ns ``bounds``, ``obstacles`` (polygons), ``circles``, ``grid`` (occupied cells), ``start``
  and ``goal``;
- publishes ``/clock`` (rosgraph_msgs/Clock) when ``publish_clock`` is true: simulated time,
  starting at 0 and advancing with the physics steps (for nodes run with use_sim_time);
- publishes the world's goal once on ``goal_pose`` when ``publish_goal`` is true (for
  launch files: the planner drives off at once).

In mode ``replay`` it publishes a recorded bag instead (nav_subgoal.ros.player.BagPlayer, as
``ros2 bag play`` would): the recorded payloads of ``replay_topics`` (default /scan and /odom,
published under their relative names) with their recorded timing, at ``replay_rate``, looped
with ``replay_loop``, from ``replay_start_offset_s``, with /clock (bag time) when
``publish_clock``; the node exits when the bag has been played.

Parameters: ``mode`` (``sim`` or ``replay``), ``world_file`` (our world
YAML or a map_server map YAML; '' = the default world), ``seed``, the scanner settings
(``beams``, ``fov_deg``, ``max_range_m``, ``min_range_m``, ``noise_sigma_m``, ``dropout_prob``,
``mount_x_m``, ``mount_y_m``, ``mount_yaw_rad``: when not given, the world file's ``laser:``
values, else the simulator's defaults), ``robot_radius_m`` (else the world's
``robot.body_radius_m``), ``scan_rate_hz``, ``odom_rate_hz``, ``cmd_vel_timeout_s``, the frames,
``publish_clock``, ``publish_goal`` and ``publish_tf`` (/tf odom -> base_link and /tf_static
base_link -> laser, for RViz, when tf2_msgs is installed: a full ROS install has it, the PyPI
wheels do not).
"""
from __future__ import annotations

from dataclasses import fields
import sys
import time

from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import LaserScan as LaserScanMsg
from visualization_msgs.msg import MarkerArray

from nav_subgoal.ros import conversions as conv
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.ros.common import (NodeParam, declare_node_params, descriptor,
                                    run_node)
from nav_subgoal.ros.markers import world_markers
from nav_subgoal.sim.laser import LaserModel, LaserSettings
from nav_subgoal.sim.robot import DiffDriveRobot
from nav_subgoal.sim.world import default_world_path, load_world
from nav_subgoal.planner.types import Pose2D, VelocityCommand

try:  # tf2_msgs comes with a full ROS install (geometry2), not with the PyPI wheels
    from tf2_msgs.msg import TFMessage
except ImportError:  # pragma: no cover - depends on the installation
    TFMessage = None

MODES = ('sim', 'replay')

NODE_PARAMS = (
    NodeParam('mode', 'sim', "What to publish: 'sim' (simulate the world) or 'replay' (a "
              'recorded bag, see the replay_* parameters).', read_only=True),
    NodeParam('world_file', '', "World YAML or map_server map YAML; '' = the default world.",
              read_only=True),
    NodeParam('seed', 0, 'Seed of the laser noise and dropouts.', (0, 2**31 - 1),
              read_only=True),
    NodeParam('scan_rate_hz', 40.0, 'Scan rate, Hz.', (0.1, 1000.0), read_only=True),
    NodeParam('odom_rate_hz', 50.0, 'Physics and odometry rate, Hz.', (1.0, 1000.0),
              read_only=True),
    NodeParam('cmd_vel_timeout_s', 0.5, 'Stop the robot when cmd_vel is older than this, s.',
              (0.01, 60.0)),
    NodeParam('use_stamped_cmd_vel', False, 'Subscribe cmd_vel as TwistStamped, not Twist.',
              read_only=True),
    NodeParam('publish_clock', False, 'Publish simulated time on /clock and stamp with it.',
              read_only=True),
    NodeParam('publish_goal', False, "Publish the world's goal once on goal_pose.",
              read_only=True),
    NodeParam('publish_tf', True, 'Publish /tf (odom -> base_link) and /tf_static '
              '(base_link -> laser) when tf2_msgs is installed.', read_only=True),
    NodeParam('laser_frame', 'laser', 'frame_id of the scans.', read_only=True),
    NodeParam('odom_frame', 'odom', 'Frame of odometry and of the world markers.',
              read_only=True),
    NodeParam('base_frame', 'base_link', 'child_frame_id of odometry.', read_only=True),
)

#: Parameters of mode 'replay' (declared in that mode only).
REPLAY_PARAMS = (
    NodeParam('bag', '', 'rosbag2 directory or .mcap file to replay.', read_only=True),
    NodeParam('replay_rate', 1.0, 'Playback speed factor.', (0.01, 1000.0), read_only=True),
    NodeParam('replay_loop', False, 'Start again at the end.', read_only=True),
    NodeParam('replay_start_offset_s', 0.0, 'Skip this much of the bag, s.', (0.0, 1e9),
              read_only=True),
    NodeParam('replay_topics', ['/scan', '/odom'], 'Recorded topics to publish (each under '
              'its relative name: /scan -> scan).', read_only=True),
    NodeParam('replay_wait_s', 5.0, 'Wait up to this long for subscribers on every topic '
              'before the first message, s.', (0.0, 3600.0), read_only=True),
)

#: Optional scanner settings: given values override the world file's ``laser:`` section.
LASER_PARAMS = {
    'beams': (Parameter.Type.INTEGER, 'Beams per scan.'),
    'fov_deg': (Parameter.Type.DOUBLE, 'Field of view, degrees (360 = full circle).'),
    'max_range_m': (Parameter.Type.DOUBLE, 'Largest range; beyond it a beam reads +inf, m.'),
    'min_range_m': (Parameter.Type.DOUBLE, 'Smallest range; below it a beam reads -inf, m.'),
    'noise_sigma_m': (Parameter.Type.DOUBLE, 'Gaussian range noise, m.'),
    'dropout_prob': (Parameter.Type.DOUBLE, 'Probability that a beam reads NaN.'),
    'mount_x_m': (Parameter.Type.DOUBLE, 'Laser mount x in base_link, m.'),
    'mount_y_m': (Parameter.Type.DOUBLE, 'Laser mount y in base_link, m.'),
    'mount_yaw_rad': (Parameter.Type.DOUBLE, 'Laser mount yaw in base_link, rad.'),
}


class FakeLaserNode(Node):
    """Simulated robot and scanner; see the module docstring for its interface."""

    def __init__(self, **kwargs):
        super().__init__('fake_laser_node', **kwargs)
        declare_node_params(self, NODE_PARAMS)
        for name, (ptype, text) in LASER_PARAMS.items():
            self.declare_parameter(name, ptype, descriptor(name, None, text, read_only=True))
        self.declare_parameter('robot_radius_m', Parameter.Type.DOUBLE,
                               descriptor('robot_radius_m', None,
                                          "Robot disc radius, m (else the world's "
                                          'robot.body_radius_m).', read_only=True))
        self.add_on_set_parameters_callback(self.parameters_callback)
        value = self.get_parameter
        self._mode = value('mode').value
        if self._mode not in MODES:
            raise ValueError(f"mode: must be one of {', '.join(MODES)}, got {self._mode!r}")
        self._odom_frame = value('odom_frame').value
        self._base_frame = value('base_frame').value
        self._laser_frame = value('laser_frame').value
        self._cmd_timeout_s = value('cmd_vel_timeout_s').value
        self._publish_clock = value('publish_clock').value
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)

        self.finished = False          # run_node stops spinning when this turns True
        self.exit_code = 0
        self._player = None
        if self._mode == 'replay':
            self._setup_replay()
        else:
            self._setup_sim()

    # ------------------------------------------------------------------ replay mode

    def _setup_replay(self) -> None:
        """Publish a recorded bag's topics with their recorded timing, like ros2 bag play."""
        from nav_subgoal.ros.player import BagPlayer
        for spec in REPLAY_PARAMS:
            self.declare_parameter(spec.name, spec.default,
                                   descriptor(spec.name, spec.default, spec.description,
                                              spec.range, spec.read_only))
        value = self.get_parameter
        bag = value('bag').value
        if not bag:
            raise ValueError("mode 'replay' needs the parameter bag (a rosbag2 directory or "
                             'an .mcap file)')
        topics = list(value('replay_topics').value)
        # Recorded '/scan' is published as the relative 'scan', so namespaces work.
        remap = {t: t.lstrip('/') for t in topics if t != '/clock'}
        self._player = BagPlayer(self, bag, rate=value('replay_rate').value,
                                 loop=value('replay_loop').value,
                                 start_offset_s=value('replay_start_offset_s').value,
                                 publish_clock=self._publish_clock, topics=topics,
                                 wait_for_subscribers_s=value('replay_wait_s').value,
                                 remap=remap).start()
        self.create_timer(0.2, self.replay_check_callback, clock=self._steady)
        self.get_logger().info(f'fake_laser_node: replaying {bag} ({", ".join(topics)}) at '
                               f'{value("replay_rate").value:g}x'
                               f'{", looped" if value("replay_loop").value else ""}')

    def replay_check_callback(self) -> None:
        """Log the end of the playback (or its error) and let the node exit."""
        if self._player is None or not self._player.done or self.finished:
            return
        if self._player.error is not None:
            self.get_logger().error(f'replay failed: {self._player.error}')
            self.exit_code = 1
        else:
            self.get_logger().info(f'replay finished: {self._player.published}')
        self.finished = True

    # ------------------------------------------------------------------ sim mode

    def _optional(self, name: str):
        try:
            return self.get_parameter(name).value
        except ParameterUninitializedException:
            return None

    def _setup_sim(self) -> None:
        sensor_qos = qos_profile_sensor_data
        reliable = QoSProfile(depth=10)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._scan_pub = self.create_publisher(LaserScanMsg, 'scan', sensor_qos)
        self._odom_pub = self.create_publisher(Odometry, 'odom', reliable)
        self._world_pub = self.create_publisher(MarkerArray, '~/world', latched)
        self._clock_pub = (self.create_publisher(ClockMsg, '/clock', QoSProfile(depth=1))
                           if self._publish_clock else None)
        world_file = self.get_parameter('world_file').value or str(default_world_path())
        self._world = load_world(world_file)
        laser = dict(self._world.laser)
        laser.update({name: self._optional(name) for name in LASER_PARAMS
                      if self._optional(name) is not None})
        known = {f.name for f in fields(LaserSettings)}
        self._laser_settings = LaserSettings(**{k: v for k, v in laser.items() if k in known})
        self._laser = LaserModel(self._laser_settings, seed=self.get_parameter('seed').value)
        radius = self._optional('robot_radius_m')
        if radius is None:
            radius = float(self._world.robot.get('body_radius_m', PlannerParams.body_radius_m))
        self._robot = DiffDriveRobot(radius, self._world.start)
        self._command = VelocityCommand(0.0, 0.0)
        self._cmd_rx_s: float | None = None
        self._cmd_stale_logged = True
        self._sim_time_s = 0.0
        self._last_step_s = time.monotonic()
        self._contacts_logged = 0

        cmd_type = TwistStamped if self.get_parameter('use_stamped_cmd_vel').value else Twist
        self.create_subscription(cmd_type, 'cmd_vel', self.cmd_vel_callback, QoSProfile(depth=10))
        scan_period = 1.0 / self.get_parameter('scan_rate_hz').value
        self._scan_time_s = scan_period
        self.create_timer(1.0 / self.get_parameter('odom_rate_hz').value, self.physics_callback,
                          clock=self._steady)
        self.create_timer(scan_period, self.scan_callback, clock=self._steady)
        self._world_pub.publish(world_markers(self._world, self._stamp(), self._odom_frame))
        self._tf_pub = None
        if self.get_parameter('publish_tf').value:
            if TFMessage is None:
                self.get_logger().info('tf2_msgs is not installed: no /tf, /tf_static')
            else:
                latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
                static = self.create_publisher(TFMessage, '/tf_static', latched)
                static.publish(TFMessage(transforms=[conv.transform_stamped(
                    self._laser_settings.mount, self._stamp(), self._base_frame,
                    self._laser_frame)]))
                self._tf_static_pub = static
                self._tf_pub = self.create_publisher(TFMessage, '/tf', QoSProfile(depth=100))
        self._goal_pub = None
        if self.get_parameter('publish_goal').value and self._world.goal is not None:
            self._goal_pub = self.create_publisher(PoseStamped, 'goal_pose', QoSProfile(depth=1))
            self._goal_timer = self.create_timer(0.5, self.goal_timer_callback,
                                                 clock=self._steady)
        s = self._laser_settings
        self.get_logger().info(
            f'fake_laser_node: world {self._world.source or world_file}, start '
            f'{self._world.start}, goal {self._world.goal}; laser {s.beams} beams, '
            f'{s.fov_deg:g} deg, {self.get_parameter("scan_rate_hz").value:g} Hz; robot radius '
            f'{radius:g} m')

    def _stamp(self):
        if self._publish_clock:
            return conv.s_to_stamp(self._sim_time_s)
        return self.get_clock().now().to_msg()

    def cmd_vel_callback(self, msg) -> None:
        """Take a velocity command (non-finite commands are refused and stop the robot)."""
        try:
            self._command = conv.command_from_twist(msg)
        except ValueError as error:
            self.get_logger().warning(f'{error}: robot stopped', throttle_duration_sec=2.0)
            self._command = VelocityCommand(0.0, 0.0)
        self._cmd_rx_s = time.monotonic()
        self._cmd_stale_logged = False

    def physics_callback(self) -> None:
        """Advance the robot by the elapsed time and publish odometry (and /clock)."""
        now = time.monotonic()
        dt = min(max(now - self._last_step_s, 0.0), 0.2)
        self._last_step_s = now
        if self._cmd_rx_s is None or now - self._cmd_rx_s > self._cmd_timeout_s:
            if not self._cmd_stale_logged:
                self.get_logger().warning(f'cmd_vel older than {self._cmd_timeout_s:g} s: '
                                          'robot stopped')
                self._cmd_stale_logged = True
            self._command = VelocityCommand(0.0, 0.0)
        self._robot.step(self._command, dt, self._world)
        if self._robot.contacts > self._contacts_logged:
            self._contacts_logged = self._robot.contacts
            self.get_logger().warning(f'contact with an obstacle at {self._robot.pose} '
                                      f'({self._robot.contacts} so far)')
        self._sim_time_s += dt
        if self._clock_pub is not None:
            self._clock_pub.publish(ClockMsg(clock=conv.s_to_stamp(self._sim_time_s)))
        moving = VelocityCommand(0.0, 0.0) if self._robot.in_contact else self._command
        stamp = self._stamp()
        self._odom_pub.publish(conv.odometry_msg(self._robot.pose, moving, stamp,
                                                 odom_frame=self._odom_frame,
                                                 base_frame=self._base_frame))
        if self._tf_pub is not None:
            self._tf_pub.publish(TFMessage(transforms=[conv.transform_stamped(
                self._robot.pose, stamp, self._odom_frame, self._base_frame)]))

    def scan_callback(self) -> None:
        """Publish one scan from the robot's current pose."""
        stamp = self._stamp()
        scan = self._laser.scan(self._world, self._robot.pose, conv.stamp_to_s(stamp))
        self._scan_pub.publish(conv.scan_to_msg(scan, stamp, self._laser_frame,
                                                scan_time_s=self._scan_time_s))

    def goal_timer_callback(self) -> None:
        """Publish the world's goal once a goal_pose subscriber has been matched for a while."""
        if self._goal_pub.get_subscription_count() == 0:
            return
        if not getattr(self, '_goal_seen', False):
            self._goal_seen = True            # wait one more period: let discovery settle
            return
        msg = PoseStamped()
        msg.header.stamp = self._stamp()
        msg.header.frame_id = self._odom_frame
        msg.pose.position.x, msg.pose.position.y = (float(v) for v in self._world.goal)
        msg.pose.orientation.w = 1.0
        self._goal_pub.publish(msg)
        self.get_logger().info(f'goal {self._world.goal} sent on goal_pose')
        self._goal_timer.cancel()

    def parameters_callback(self, parameters) -> SetParametersResult:
        """Apply a run-time cmd_vel_timeout_s (the others are read-only; ranges are checked)."""
        for p in parameters:
            if p.name == 'cmd_vel_timeout_s':
                self._cmd_timeout_s = float(p.value)
        return SetParametersResult(successful=True)

    @property
    def pose(self) -> Pose2D:
        """Return the robot's true pose."""
        return self._robot.pose

    def shutdown(self) -> None:
        """Stop the simulated robot, or the playback."""
        self._command = VelocityCommand(0.0, 0.0)
        if self._player is not None:
            self._player.stop()


def main(args=None) -> int:
    """Run fake_laser_node until Ctrl-C or SIGTERM."""
    return run_node(FakeLaserNode, 'fake_laser_node', args)


if __name__ == '__main__':
    sys.exit(main())
