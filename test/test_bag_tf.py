"""Replay of bags that carry the robot's motion on /tf and the scanner's mount on /tf_static."""
import math

import numpy as np
import pytest

from bagutil import sim_bag, tmp_dir
from nav_subgoal.bag.offline import replay
from nav_subgoal.bag.tf_tree import laser_mount, TF_MESSAGE, TfTree
from nav_subgoal.storage.reader import read_messages, typestore
from nav_subgoal.storage.writer import BagWriter


def _stamped(parent, child, x, y, yaw, stamp_ns=0, *, z=0.0, roll=0.0):
    """Return a geometry_msgs/TransformStamped (rosbags type) of a planar pose, rolled by roll."""
    t = typestore().types
    cr, sr, cy, sy = math.cos(roll / 2), math.sin(roll / 2), math.cos(yaw / 2), math.sin(yaw / 2)
    return t['geometry_msgs/msg/TransformStamped'](
        header=t['std_msgs/msg/Header'](
            stamp=t['builtin_interfaces/msg/Time'](sec=stamp_ns // 10**9,
                                                  nanosec=stamp_ns % 10**9),
            frame_id=parent),
        child_frame_id=child,
        transform=t['geometry_msgs/msg/Transform'](
            translation=t['geometry_msgs/msg/Vector3'](x=x, y=y, z=z),
            # yaw about z after roll about x: q = q_z(yaw) * q_x(roll)
            rotation=t['geometry_msgs/msg/Quaternion'](x=cy * sr, y=sy * sr, z=sy * cr,
                                                       w=cy * cr)))


def _tf(*stamped):
    return typestore().types[TF_MESSAGE](transforms=list(stamped))


def test_a_chain_of_edges_composes_into_the_planar_pose():
    tree = TfTree()
    tree.add(_tf(_stamped('odom', 'base_footprint', 1.0, 2.0, 0.5)))
    tree.add(_tf(_stamped('/base_footprint', 'base_link', 0.1, 0.0, 0.0, z=0.2)))  # ROS 1 '/'
    assert tree.chain('odom', 'base_link') == ['base_link', 'base_footprint', 'odom']
    pose = tree.lookup('odom', 'base_link').planar()
    assert (pose.x_m, pose.y_m, pose.yaw_rad) == pytest.approx(
        (1.0 + 0.1 * math.cos(0.5), 2.0 + 0.1 * math.sin(0.5), 0.5))
    assert tree.lookup('odom', 'laser') is None and tree.chain('map', 'base_link') is None
    # the newest edge counts; a non-finite transform is skipped
    tree.add(_tf(_stamped('odom', 'base_footprint', 3.0, 0.0, 0.0)))
    assert tree.add(_tf(_stamped('odom', 'base_footprint', math.nan, 0.0, 0.0))) == set()
    assert tree.lookup('odom', 'base_link').planar().x_m == pytest.approx(3.1)


def test_the_laser_mount_is_read_level_and_refused_tilted_or_upside_down():
    tree = TfTree()
    tree.add(_tf(_stamped('base_link', 'laser_mount', 0.2, -0.05, 0.0, z=0.3),
                 _stamped('laser_mount', 'laser', 0.0, 0.0, math.pi / 2)))
    mount, note = laser_mount(tree, 'base_link', 'laser')
    assert mount == pytest.approx({'laser_x_m': 0.2, 'laser_y_m': -0.05,
                                   'laser_yaw_rad': math.pi / 2}) and 'transforms' in note
    tree.add(_tf(_stamped('laser_mount', 'laser', 0.0, 0.0, 0.0, roll=math.pi)))
    mount, note = laser_mount(tree, 'base_link', 'laser')
    assert mount == {} and 'not mounted level' in note
    assert laser_mount(tree, 'base_link', 'lidar')[0] == {}
    assert laser_mount(tree, 'base_link', 'base_link') == ({}, 'the scan is in base_link')


def _as_tf_bag(src, out, *, mount_x_m=0.0, keep_odom=False, odom_frame='odom'):
    """Rewrite a sim bag: each /odom as /tf odom -> base_footprint, the rest on /tf_static."""
    store = typestore()
    writer = BagWriter(out)
    writer.add_topic('/scan', 'sensor_msgs/msg/LaserScan')
    writer.add_topic('/goal_pose', 'geometry_msgs/msg/PoseStamped')
    writer.add_topic('/tf', TF_MESSAGE)
    writer.add_topic('/tf_static', TF_MESSAGE, qos='latched')
    if keep_odom:
        writer.add_topic('/odom', 'nav_msgs/msg/Odometry')
    static = _tf(_stamped('base_footprint', 'base_link', 0.0, 0.0, 0.0, z=0.1),
                 _stamped('base_link', 'laser', mount_x_m, 0.0, 0.0, z=0.2))
    writer.write('/tf_static', 0, bytes(store.serialize_cdr(static, TF_MESSAGE)))
    for topic, log_ns, data in read_messages(src, ['/scan', '/goal_pose', '/odom'],
                                             decode=False):
        if topic == '/odom':
            if keep_odom:
                writer.write('/odom', log_ns, bytes(data))
                continue
            odom = store.deserialize_cdr(bytes(data), 'nav_msgs/msg/Odometry')
            p, q = odom.pose.pose.position, odom.pose.pose.orientation
            yaw = 2.0 * math.atan2(q.z, q.w)
            msg = _tf(_stamped(odom_frame, 'base_footprint', p.x, p.y, yaw, log_ns))
            writer.write('/tf', log_ns, bytes(store.serialize_cdr(msg, TF_MESSAGE)))
        else:
            writer.write(topic, log_ns, bytes(data))
    writer.close()
    return out


def _commands(bag):
    return np.array([(m.linear.x, m.angular.z) for _, _, m in read_messages(bag, ['/cmd_vel'])])


def test_a_bag_without_odometry_moves_the_robot_by_its_tf():
    src = sim_bag()
    d = tmp_dir()
    a = replay(src, out=d / 'a')
    b = replay(_as_tf_bag(src, d / 'tf_bag'), out=d / 'b')
    assert b.odom_topic == '/tf (odom -> base_link)' and b.scans_without_odom == 0
    assert b.scans_processed == a.scans_processed and b.modes == a.modes
    # the same poses (through base_footprint, yaw rebuilt from the quaternion): the same commands
    np.testing.assert_allclose(_commands(d / 'b'), _commands(d / 'a'), atol=1e-9)
    assert {t for t, _, _ in read_messages(d / 'b', None, decode=False)} >= {'/tf', '/tf_static'}
    # without it (odom_topic None: no odometry) the robot stands at the origin, and drives
    # otherwise; an odometry topic the bag lacks falls back to /tf
    assert replay(d / 'tf_bag', odom_topic='/wheel_odom', out=None).odom_topic == b.odom_topic
    none = replay(d / 'tf_bag', odom_topic=None, out=d / 'c')
    assert none.odom_topic is None
    assert not np.allclose(_commands(d / 'c'), _commands(d / 'a'))
    # a /tf without the odom frame moves nothing, and the summary says why
    other = replay(_as_tf_bag(src, d / 'map_bag', odom_frame='map'), out=None)
    assert other.odom_topic is None and other.scans_without_odom == 0
    assert other.laser_mount.startswith('laser at (0.000, 0.000) m')
    assert '; no odom -> base_link or base_footprint chain on /tf (frames: base_footprint, ' \
        'base_link, laser, map)' in other.laser_mount


def test_the_scanners_mount_on_tf_static_reaches_the_planner_under_the_users_parameters():
    src = sim_bag()
    d = tmp_dir()
    tf_bag = _as_tf_bag(src, d / 'tf_bag', mount_x_m=0.05, keep_odom=True)
    mounted = replay(tf_bag, out=d / 'mounted')
    assert mounted.odom_topic == '/odom' and '0.050' in mounted.laser_mount
    by_hand = replay(src, param_overrides={'laser_x_m': 0.05}, out=d / 'by_hand')
    assert not np.allclose(_commands(d / 'by_hand'), _commands(src))   # the mount matters
    np.testing.assert_allclose(_commands(d / 'mounted'), _commands(d / 'by_hand'), atol=1e-12)
    assert by_hand.modes == mounted.modes
    # a -p parameter wins over the bag's mount
    replay(tf_bag, param_overrides={'laser_x_m': 0.0}, out=d / 'overridden')
    np.testing.assert_allclose(_commands(d / 'overridden'), _commands(src), atol=1e-12)
