"""planner_node as its own process over real DDS, fed by the test with simulated scans.

The test's probe node publishes best-effort scans (the simulator's laser model) and odometry
of a robot that stays where the test puts it, so the planner keeps commanding.
"""
from contextlib import contextmanager
import json
import math
import signal
import time

from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from nav_subgoal.ros import conversions as conv
from nav_subgoal.sim.world import World
from nav_subgoal.planner.types import Pose2D
import rosutil
from rosutil import moving

OPEN = World(bounds=(-10.0, -10.0, 10.0, 10.0))
# A wall across the way to the goal at (3, 0): a blocking boundary with two exits.
WALL = World(bounds=(-10.0, -10.0, 10.0, 10.0),
             polygons=[[[1.0, -0.6], [1.2, -0.6], [1.2, 0.6], [1.0, 0.6]]])
RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)


@contextmanager
def planner_session(*params, world=OPEN, feed=True):
    """Start planner_node (shipped YAML + overrides), a probe and a sensor feeder."""
    domain = rosutil.new_domain_id()
    proc = rosutil.NodeProcess.module('nav_subgoal.ros.planner_node', domain,
                                      rosutil.node_args(*params))
    try:
        with rosutil.probe(domain) as probe:
            feeder = rosutil.SensorFeeder(probe, world, Pose2D()) if feed else None
            yield proc, probe, feeder
    finally:
        proc.stop()


def statuses(probe):
    received = probe.collect(String, '/planner_node/status', RELIABLE)
    return received, (lambda: json.loads(received[-1][1].data) if received else {})


def send_goal(probe, status, x, y, frame='odom', timeout_s=10.0):
    pub = probe.node.create_publisher(PoseStamped, 'goal_pose', 10)
    ok = rosutil.publish_until(probe, pub, rosutil.goal_msg(x, y, frame),
                               lambda: status().get('goal') is not None, timeout_s)
    return ok, pub


def start_driving(proc, probe, x=5.0, y=0.0):
    """Collect cmd_vel and the status, send a goal, wait until the planner commands motion."""
    cmds = probe.collect(Twist, 'cmd_vel', RELIABLE)
    _received, status = statuses(probe)
    assert send_goal(probe, status, x, y)[0], proc.output()
    assert probe.spin_until(lambda: moving(cmds), 5.0), proc.output()
    return cmds, status


def call(probe, srv_type, name, request, timeout_s=5.0, idempotent=False):
    return rosutil.call_service(probe, srv_type, name, request, timeout_s, idempotent)


def set_params(probe, **values):
    request = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg()
                                                for k, v in values.items()])
    return call(probe, SetParameters, '/planner_node/set_parameters', request,
                idempotent=True).results


def test_best_effort_scans_drive_reliable_cmd_vel_with_status_markers_and_path():
    with planner_session(world=WALL) as (proc, probe, _feeder):
        cmds = probe.collect(Twist, 'cmd_vel', RELIABLE)
        markers = probe.collect(MarkerArray, '/planner_node/markers', 10)
        paths = probe.collect(Path, '/planner_node/path', 10)
        _received, status = statuses(probe)
        ok, _pub = send_goal(probe, status, 3.0, 0.0)
        assert ok, proc.output()
        assert probe.spin_until(lambda: moving(cmds) and markers and paths, 10.0), \
            proc.output()
        # The planner's scan subscription is best effort (sensor data); cmd_vel is reliable.
        subs = probe.node.get_subscriptions_info_by_topic('/scan')
        assert [s.qos_profile.reliability for s in subs] == [ReliabilityPolicy.BEST_EFFORT]
        pubs = probe.node.get_publishers_info_by_topic('/cmd_vel')
        assert [p.qos_profile.reliability for p in pubs] == [ReliabilityPolicy.RELIABLE]
        probe.spin_until(lambda: status().get('mode', '').startswith('following'), 5.0)
        s = status()
        assert set(s) >= {'mode', 'outcome', 'reason', 'd_min_m', 'distance_to_goal_m', 'goal'}
        assert s['outcome'] == 'active' and s['goal'] == [3.0, 0.0]
        assert s['distance_to_goal_m'] == 3.0
        probe.spin_for(0.3)
        namespaces = {m.ns for m in markers[-1][1].markers if m.ns}
        assert namespaces >= {'robot', 'goal', 'obstacle_points', 'uncertainty', 'boundaries',
                              'blocking_set', 'exits', 'subgoal', 'lane'}, namespaces
        assert all(m.header.frame_id == 'odom' for m in markers[-1][1].markers)
        assert paths[-1][1].header.frame_id == 'odom' and len(paths[-1][1].poses) >= 1


def test_scans_stop_then_cmd_vel_is_zero_within_0_3_s():
    # timed by the stamps (rosutil.stop_after_motion), not by when the probe got them
    with planner_session('use_stamped_cmd_vel:=true') as (proc, probe, feeder):
        stamped = probe.collect(TwistStamped, 'cmd_vel', RELIABLE)
        _received, status = statuses(probe)
        assert send_goal(probe, status, 5.0, 0.0)[0], proc.output()
        assert probe.spin_until(lambda: moving(rosutil.stamped_commands(stamped)), 5.0), \
            proc.output()
        feeder.stop_scans()
        probe.spin_for(1.0)
        last_scan, first_zero = rosutil.stop_after_motion(rosutil.stamped_commands(stamped))
        assert first_zero - last_scan <= 0.3, first_zero - last_scan
        assert status()['outcome'] == 'stopped' and 'scan' in status()['reason']
        assert not moving([c for c in rosutil.stamped_commands(stamped) if c[0] > first_zero])


def test_parameters_at_start_and_at_run_time_and_invalid_ones_refused():
    with planner_session('max_linear_speed_mps:=0.15', 'strategy:=right') as (proc, probe, _f):
        got = call(probe, GetParameters, '/planner_node/get_parameters',
                   GetParameters.Request(names=['max_linear_speed_mps', 'strategy']),
                   idempotent=True)
        assert got.values[0].type == ParameterType.PARAMETER_DOUBLE
        assert got.values[0].double_value == 0.15 and got.values[1].string_value == 'right'
        cmds = probe.collect(Twist, 'cmd_vel', RELIABLE)
        _received, status = statuses(probe)
        assert send_goal(probe, status, 6.0, 0.0)[0], proc.output()
        assert probe.spin_until(lambda: any(m.linear.x > 0.14 for _t, m in cmds), 5.0)
        assert max(m.linear.x for _t, m in cmds) <= 0.15 + 1e-9
        # At run time: a faster robot; the planner's commands follow.
        assert set_params(probe, max_linear_speed_mps=0.35)[0].successful
        assert probe.spin_until(lambda: any(m.linear.x > 0.3 for _t, m in cmds), 5.0)
        assert max(m.linear.x for _t, m in cmds) <= 0.35 + 1e-9
        # Invalid values are refused, with the core's ParameterError message as the reason.
        result = set_params(probe, exit_clearance_m=0.5)[0]
        assert not result.successful and 'exit_clearance_m' in result.reason, result.reason
        result = set_params(probe, strategy='middle')[0]
        assert not result.successful and 'strategy' in result.reason
        result = set_params(probe, max_linear_speed_mps=-1.0)[0]      # outside the range
        assert not result.successful
        result = set_params(probe, use_stamped_cmd_vel=True)[0]       # read-only
        assert not result.successful
        got = call(probe, GetParameters, '/planner_node/get_parameters',
                   GetParameters.Request(names=['exit_clearance_m', 'max_linear_speed_mps']),
                   idempotent=True)
        assert got.values[0].double_value == 0.02 and got.values[1].double_value == 0.35
        assert proc.alive()


def test_invalid_parameter_at_start_is_one_clear_line():
    domain = rosutil.new_domain_id()
    proc = rosutil.NodeProcess.module('nav_subgoal.ros.planner_node', domain,
                                      rosutil.node_args('exit_clearance_m:=0.5'))
    try:
        proc.proc.wait(20.0)
        assert proc.proc.returncode == 2
        assert 'exit_clearance_m' in proc.output() and 'Traceback' not in proc.output()
    finally:
        proc.stop()


def test_goal_frames_unknown_refused_base_link_transformed_and_cancel():
    with planner_session() as (proc, probe, feeder):
        feeder.pose = Pose2D(1.0, 2.0, math.pi / 2)
        cmds = probe.collect(Twist, 'cmd_vel', RELIABLE)
        received, status = statuses(probe)
        pub = probe.node.create_publisher(PoseStamped, 'goal_pose', 10)
        assert rosutil.publish_until(
            probe, pub, rosutil.goal_msg(4.0, 0.0, 'map'),
            lambda: 'goal refused' in status().get('reason', ''), 10.0), proc.output()
        probe.spin_for(0.5)
        assert not moving(cmds) and status()['goal'] is None
        assert "goal refused: frame 'map'" in proc.output()
        # base_link: 2 m ahead of a robot at (1, 2) facing +y is (1, 4) in odom.
        assert send_goal(probe, status, 2.0, 0.0, frame='base_link')[0]
        assert status()['goal'] == [1.0, 4.0]
        assert probe.spin_until(lambda: moving(cmds), 5.0)
        # Cancel through the ~/cancel service: a zero command, outcome cancelled.
        t_cancel = time.monotonic()
        response = call(probe, Trigger, '/planner_node/cancel', Trigger.Request())
        assert response.success and response.message == 'goal cancelled'
        assert probe.spin_until(lambda: status().get('outcome') == 'cancelled', 2.0)
        probe.spin_for(0.5)
        after = [c for c in cmds if c[0] > t_cancel]
        first_zero = next(i for i, c in enumerate(after) if not moving([c]))
        assert not moving(after[first_zero:])


def test_malformed_scans_stop_the_robot_with_a_warning_not_a_traceback():
    with planner_session() as (proc, probe, feeder):
        cmds = probe.collect(Twist, 'cmd_vel', RELIABLE)
        _received, status = statuses(probe)
        assert send_goal(probe, status, 5.0, 0.0)[0]
        assert probe.spin_until(lambda: moving(cmds), 5.0)

        def broken(msg):
            msg.angle_increment = math.nan
            return msg
        feeder.mangle = broken
        t_bad = time.monotonic()
        assert probe.spin_until(lambda: status().get('outcome') == 'stopped', 2.0)
        probe.spin_for(0.3)
        assert not moving([c for c in cmds if c[0] > t_bad + 0.1])
        assert 'angle_increment is not finite' in status()['reason']

        def short(msg):
            msg.ranges = msg.ranges[:100]
            return msg
        feeder.mangle = short
        probe.spin_for(0.5)
        assert 'ranges but angle_min' in status()['reason']
        feeder.mangle = None          # good scans again: it drives on
        assert probe.spin_until(lambda: status().get('outcome') == 'active', 2.0)
        assert proc.alive()
        out = proc.output()
        assert 'scan refused, robot stopped' in out and 'Traceback' not in out


def test_stamped_cmd_vel_and_zero_command_on_shutdown():
    with planner_session('use_stamped_cmd_vel:=true') as (proc, probe, _feeder):
        cmds = probe.collect(TwistStamped, 'cmd_vel', RELIABLE)
        _received, status = statuses(probe)
        assert send_goal(probe, status, 5.0, 0.0)[0]
        assert probe.spin_until(lambda: any(m.twist.linear.x > 0.05 for _t, m in cmds), 5.0)
        assert cmds[-1][1].header.frame_id == 'base_link'
        proc.proc.send_signal(signal.SIGINT)
        proc.proc.wait(10.0)
        probe.spin_for(0.3)
        assert proc.proc.returncode == 0
        last = cmds[-1][1].twist
        assert (last.linear.x, last.angular.z) == (0.0, 0.0)


def test_status_outcome_names_are_documented():
    assert set(conv.OUTCOME_BY_MODE.values()) | {'cancelled', 'stopped'} == \
        {'idle', 'active', 'reached', 'unreachable', 'cancelled', 'stopped'}
