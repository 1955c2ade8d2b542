"""Unit tests of nav_subgoal.ros.conversions: messages <-> core types, no DDS."""
import json
import math
from types import SimpleNamespace

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from sensor_msgs.msg import LaserScan as LaserScanMsg

from nav_subgoal.planner.obstacle_points import ScanError
from nav_subgoal.ros import conversions as conv
from nav_subgoal.planner.types import LaserScan, Mode, NavigatorOutput, Pose2D, VelocityCommand


def make_scan_msg(n=360, inc=2 * math.pi / 360, rng=2.0, frame='laser'):
    msg = LaserScanMsg()
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 500_000_000
    msg.angle_min = -math.pi
    msg.angle_increment = inc
    msg.angle_max = -math.pi + inc * (n - 1)
    msg.range_min, msg.range_max = 0.05, 10.0
    msg.ranges = [rng] * n
    return msg


def test_scan_round_trip_keeps_geometry_and_rep117_values():
    core = LaserScan(-1.0, 0.01, 0.05, 8.0, np.array([1.0, math.inf, -math.inf, math.nan]),
                     stamp_s=3.25, frame_id='laser')
    msg = conv.scan_to_msg(core, conv.s_to_stamp(3.25), 'laser', scan_time_s=0.025)
    back = conv.scan_from_msg(msg)
    assert back.angle_min_rad == pytest.approx(-1.0)
    assert back.angle_increment_rad == pytest.approx(0.01)
    assert back.stamp_s == pytest.approx(3.25)
    assert back.frame_id == 'laser'
    assert back.ranges_m[0] == pytest.approx(1.0)
    assert math.isinf(back.ranges_m[1]) and back.ranges_m[1] > 0
    assert math.isinf(back.ranges_m[2]) and back.ranges_m[2] < 0
    assert math.isnan(back.ranges_m[3])
    assert msg.angle_max == pytest.approx(-1.0 + 0.03)


def test_scan_from_duck_typed_message_like_rosbags():
    msg = SimpleNamespace(
        header=SimpleNamespace(stamp=SimpleNamespace(sec=1, nanosec=0), frame_id='laser'),
        angle_min=-math.pi / 2, angle_max=math.pi / 2, angle_increment=math.pi / 180,
        range_min=0.0, range_max=30.0, ranges=np.full(181, 5.0, dtype=np.float32),
        intensities=np.zeros(0, dtype=np.float32))
    scan = conv.scan_from_msg(msg)
    assert len(scan.ranges_m) == 181 and scan.stamp_s == 1.0


@pytest.mark.parametrize('field, value, kind, words', [
    ('ranges', [], 'empty', 'empty'),
    ('angle_increment', 0.0, 'increment_zero', 'angle_increment is 0'),
    ('angle_increment', -2 * math.pi / 360, 'count_mismatch', 'give -358.0 beams'),
    ('angle_increment', math.nan, 'not_finite', 'angle_increment is not finite'),
    ('angle_min', math.inf, 'not_finite', 'angle_min is not finite'),
    ('angle_max', math.nan, 'not_finite', 'angle_max is not finite'),
    ('range_min', 20.0, 'range_limits', 'range_min < range_max'),
    ('range_min', 10.0, 'range_limits', 'range_min < range_max'),   # range_max == range_min
    ('range_min', -1.0, 'range_limits', '0 <= range_min'),
    ('range_max', math.inf, 'not_finite', 'range_max is not finite'),
    ('angle_max', 0.0, 'count_mismatch', 'give'),
    ('ranges', [2.0] * 100, 'count_mismatch', '100 ranges but'),
    ('ranges', [math.nan] * 360, 'all_invalid', 'every one of the 360 readings is invalid'),
    ('ranges', [0.0] * 360, 'all_invalid', 'invalid'),
    ('ranges', [-1.0] * 360, 'all_invalid', 'invalid'),
    ('ranges', ['a'] * 360, 'ranges', 'not numbers'),
])
def test_malformed_scan_is_refused_with_its_kind_and_a_clear_message(field, value, kind, words):
    msg = make_scan_msg()
    if field == 'ranges' and value and isinstance(value[0], str):
        msg = SimpleNamespace(**{f: getattr(msg, f) for f in msg.get_fields_and_field_types()})
    setattr(msg, field, value)
    with pytest.raises(ScanError, match=words) as refusal:
        conv.scan_from_msg(msg)
    assert refusal.value.kind == kind


def test_readings_the_planner_can_use_are_used_with_one_note_per_kind():
    msg = make_scan_msg(rng=2.0)
    ranges = np.full(360, 2.0)
    ranges[:3] = math.nan
    ranges[10:13] = 0.0
    ranges[20] = -0.5
    ranges[30] = -math.inf
    ranges[40] = math.inf
    ranges[50:53] = [10.0, 42.0, 11.0]                # at range_max (no note), above it
    msg.ranges = ranges.tolist()
    msg.intensities = [1.0, 2.0]                     # another length: ignored
    notes = []
    scan = conv.scan_from_msg(msg, notes)
    kinds = dict(notes)
    assert set(kinds) == {'nan', 'below_min', 'too_close', 'above_max', 'intensities'}
    assert '3 of 360 readings are NaN' in kinds['nan']
    assert '4 of 360 readings are below range_min' in kinds['below_min']
    assert '2 of 360 readings are above range_max' in kinds['above_max']
    assert '2 intensities for 360 ranges: ignored' in kinds['intensities']
    np.testing.assert_array_equal(scan.ranges_m, ranges)       # the readings as sent
    assert conv.scan_from_msg(make_scan_msg(), notes := []) and notes == []
    at_max = make_scan_msg(rng=2.0)                   # "no return" sent as range_max itself
    at_max.ranges = [at_max.range_max] * 180 + [2.0] * 180
    assert conv.scan_from_msg(at_max, notes := []) and notes == []


def test_reversed_scanner_with_a_negative_increment_is_accepted():
    msg = make_scan_msg()
    msg.angle_min, msg.angle_increment = math.pi, -2 * math.pi / 360
    msg.angle_max = math.pi - 2 * math.pi / 360 * 359
    scan = conv.scan_from_msg(msg)
    assert scan.angle_increment_rad < 0


def test_a_100000_beam_scan_is_used_with_a_note():
    n = 100_000
    msg = make_scan_msg(n=n, inc=2 * math.pi / n)
    notes = []
    scan = conv.scan_from_msg(msg, notes)
    assert len(scan.ranges_m) == n and [k for k, _t in notes] == ['many_beams']


def test_odometry_to_pose_and_back():
    msg = conv.odometry_msg(Pose2D(1.0, -2.0, 2.5), VelocityCommand(0.3, -0.2),
                            conv.s_to_stamp(1.0))
    assert isinstance(msg, Odometry)
    assert (msg.header.frame_id, msg.child_frame_id) == ('odom', 'base_link')
    pose = conv.pose_from_odometry(msg)
    assert (pose.x_m, pose.y_m, pose.yaw_rad) == pytest.approx((1.0, -2.0, 2.5))
    assert conv.command_from_twist(msg.twist) == VelocityCommand(0.3, -0.2)


def goal(frame, x, y):
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y = x, y
    return msg


def test_goal_frames():
    robot = Pose2D(1.0, 1.0, math.pi / 2)
    assert conv.goal_from_pose_stamped(goal('odom', 3.0, 4.0), None) == (3.0, 4.0)
    x, y = conv.goal_from_pose_stamped(goal('base_link', 2.0, 0.0), robot)
    assert (x, y) == pytest.approx((1.0, 3.0))
    with pytest.raises(conv.GoalFrameError, match="frame 'map'"):
        conv.goal_from_pose_stamped(goal('map', 1.0, 1.0), robot)
    with pytest.raises(conv.GoalFrameError, match='no odometry'):
        conv.goal_from_pose_stamped(goal('base_link', 1.0, 1.0), None)
    with pytest.raises(conv.GoalFrameError, match='not finite'):
        conv.goal_from_pose_stamped(goal('odom', math.nan, 1.0), robot)


def test_commands():
    cmd = VelocityCommand(0.25, -0.5)
    tw = conv.twist_from_command(cmd)
    assert (tw.linear.x, tw.angular.z) == (0.25, -0.5)
    ts = conv.twist_stamped_from_command(cmd, conv.s_to_stamp(2.0))
    assert ts.header.frame_id == 'base_link' and conv.command_from_twist(ts) == cmd
    tw.linear.x = math.nan
    with pytest.raises(ValueError, match='not finite'):
        conv.command_from_twist(tw)


def test_status_is_one_strict_json_line():
    out = NavigatorOutput(Mode.GOAL_REACHED, VelocityCommand(), 'goal reached',
                          d_min_m=math.nan, distance_to_goal_m=0.04)
    text = conv.status_text(out, goal_xy=(1.0, 2.0), stamp_s=5.0)
    assert '\n' not in text and 'NaN' not in text
    data = json.loads(text)
    assert data['mode'] == 'goal_reached' and data['outcome'] == 'reached'
    assert data['d_min_m'] is None and data['distance_to_goal_m'] == 0.04
    assert data['goal'] == [1.0, 2.0]
    data = json.loads(conv.status_text(out, outcome='cancelled', reason='goal cancelled'))
    assert (data['outcome'], data['reason']) == ('cancelled', 'goal cancelled')


def test_path_message():
    path = conv.path_msg([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)], conv.s_to_stamp(0.0))
    assert path.header.frame_id == 'odom' and len(path.poses) == 3
    assert conv.yaw_from_quaternion(path.poses[1].pose.orientation) == pytest.approx(math.pi / 2)


def test_transform_stamped_for_tf():
    tf = conv.transform_stamped(Pose2D(0.06, 0.0, 0.5), conv.s_to_stamp(1.0), 'base_link',
                                'laser')
    assert (tf.header.frame_id, tf.child_frame_id) == ('base_link', 'laser')
    assert tf.transform.translation.x == 0.06
    assert conv.yaw_from_quaternion(tf.transform.rotation) == pytest.approx(0.5)


def test_every_planner_parameter_is_documented_and_in_the_shipped_yaml():
    from dataclasses import fields

    import yaml

    from nav_subgoal.planner.params import PlannerParams
    from nav_subgoal.ros.planner_node import NODE_PARAMS
    from nav_subgoal.ros.common import FIELD_DOCS
    import rosutil
    names = [f.name for f in fields(PlannerParams)]
    assert sorted(FIELD_DOCS) == sorted(names)
    shipped = yaml.safe_load(rosutil.CONFIG.read_text())['planner_node']['ros__parameters']
    assert sorted(shipped) == sorted(names + [p.name for p in NODE_PARAMS])
    defaults = PlannerParams()
    for name in names:   # typed ROS parameters: a float default must be written as a float
        assert type(shipped[name]) is type(getattr(defaults, name)), name
        assert shipped[name] == getattr(defaults, name), name


def test_shipped_fake_laser_parameters_exist():
    import yaml

    from nav_subgoal.ros import fake_laser_node as fl
    import rosutil
    shipped = yaml.safe_load(rosutil.CONFIG.read_text())['fake_laser_node']['ros__parameters']
    known = {p.name for p in fl.NODE_PARAMS} | set(fl.LASER_PARAMS) | {'robot_radius_m'}
    assert set(shipped) <= known
