"""Replay through DDS: a bag played by nav_subgoal.ros.player drives planner_node as recorded.

Real processes on a private domain: planner_node (with the parameters recorded in the bag)
and the player (python -m nav_subgoal.ros.player); the test's probe node listens to cmd_vel.
"""
import json
import subprocess
import sys
import time

from geometry_msgs.msg import Twist
from rclpy.qos import QoSProfile
from std_msgs.msg import String

from bagutil import sim_bag
from nav_subgoal.storage.reader import open_bag, read_messages
from nav_subgoal.bag.recorder import PARAMS_KEY
from nav_subgoal.planner.params import INTEGER_FIELDS
import rosutil


def _params(bag) -> list[str]:
    with open_bag(bag) as b:
        values = json.loads(b.custom_data[PARAMS_KEY])
    return [f'{k}:={v}' if isinstance(v, str) else f'{k}:={str(v).lower()}'
            if isinstance(v, bool) else f'{k}:={int(v)}' if k in INTEGER_FIELDS
            else f'{k}:={float(v)!r}' for k, v in values.items()]


def _best_alignment(got, want, max_shift=5):
    """Return (shift, matches): got[i + shift] == want[i] for the most i."""
    best = (0, -1)
    for shift in range(-max_shift, max_shift + 1):
        n = sum(1 for i, w in enumerate(want)
                if 0 <= i + shift < len(got) and got[i + shift] == w)
        best = max(best, (shift, n), key=lambda x: x[1])
    return best


def test_played_bag_drives_planner_node_the_same_way():
    bag = sim_bag()
    recorded = [(m.linear.x, m.angular.z) for _, _, m in read_messages(bag, ['/cmd_vel'])]
    domain = rosutil.new_domain_id()
    planner = rosutil.NodeProcess.module('nav_subgoal.ros.planner_node', domain,
                                         rosutil.node_args(*_params(bag)))
    player = None
    try:
        with rosutil.probe(domain) as probe:
            cmds = probe.collect(Twist, '/cmd_vel', QoSProfile(depth=100))
            status = probe.collect(String, '/planner_node/status', QoSProfile(depth=100))
            assert probe.spin_until(lambda: probe.node.count_publishers('/cmd_vel') > 0, 20.0), \
                planner.output()
            probe.spin_for(0.5)
            player = subprocess.Popen(
                [sys.executable, '-m', 'nav_subgoal.ros.player', str(bag), '--topics',
                 '/goal_pose', '/odom', '/scan', '--rate', '2.0', '--wait-for-subscribers',
                 '15'], env=rosutil.ros_env(domain), stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT, text=True)
            end = time.monotonic() + 60.0
            while player.poll() is None and time.monotonic() < end:
                probe.spin_for(0.05)
            probe.spin_for(0.5)
            assert player.returncode == 0, player.communicate()[0]
    finally:
        if player is not None and player.poll() is None:
            player.kill()
        planner.stop()
    got = [(m.linear.x, m.angular.z) for _, m in cmds]
    moving = [c for c in got if c != (0.0, 0.0)]
    assert len(moving) >= 0.9 * sum(1 for c in recorded if c != (0.0, 0.0)), planner.output()
    shift, matches = _best_alignment(got, recorded)
    print(f'DDS replay: {matches}/{len(recorded)} commands identical (shift {shift})')
    # The same commands, bit for bit, for (nearly) every scan: DDS delivery order may cost a
    # few (a scan handled before its odometry arrives).
    assert matches >= 0.9 * len(recorded), (matches, len(recorded), got[:10], recorded[:10])
    modes = {json.loads(m.data)['mode'] for _, m in status}
    assert 'moving_to_goal' in modes


def _last_scan_s(bag) -> float:
    """Return the stamp of the bag's last /scan, s."""
    return max(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
               for _, _, m in read_messages(bag, ['/scan']))


def test_player_in_process_with_clock_offset_and_rate():
    from rosgraph_msgs.msg import Clock
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import LaserScan

    from bagutil import BAGS
    from nav_subgoal.ros.player import BagPlayer
    offset = _last_scan_s(BAGS / 'u_trap_sick180.mcap') - 10.0     # the last 10 s of the bag
    with rosutil.probe(rosutil.new_domain_id()) as probe:
        scans = probe.collect(LaserScan, '/replayed/scan', qos_profile_sensor_data)
        clock = probe.collect(Clock, '/clock', QoSProfile(depth=10))
        player = BagPlayer(probe.node, BAGS / 'u_trap_sick180.mcap', rate=4.0,
                           start_offset_s=offset, publish_clock=True, topics=['/scan'],
                           remap={'/scan': '/replayed/scan'}, wait_for_subscribers_s=5.0)
        player.start()
        assert probe.spin_until(lambda: player.done, 20.0)
        probe.spin_for(0.3)
        player.stop()
        assert player.error is None
        stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in scans]
        assert len(stamps) >= 0.8 * player.published['/scan'] > 0
        assert min(stamps) >= offset - 1e-6 and stamps == sorted(stamps)
        # 4x: about 10 s of bag in about 2.5 s of wall time.
        wall = scans[-1][0] - scans[0][0]
        assert 1.5 < wall < 4.0, wall
        ticks = [m.clock.sec + 1e-9 * m.clock.nanosec for _, m in clock]
        assert ticks and min(ticks) >= offset - 1e-6 and max(ticks) >= offset + 9.0
        assert [m.ranges[0] for _, m in scans[:1]] and len(scans[0][1].ranges) == 361


def test_topic_recorder_records_what_the_player_plays(tmp_path):
    from bagutil import BAGS
    from nav_subgoal.ros.player import BagPlayer
    from nav_subgoal.bag.recorder import TopicRecorder
    with rosutil.probe(rosutil.new_domain_id()) as probe:
        rec = TopicRecorder(probe.node, tmp_path / 'live', {'/scan': 'sensor_msgs/msg/LaserScan',
                                                            '/odom': 'nav_msgs/msg/Odometry'})
        offset = _last_scan_s(BAGS / 'default_world') - 10.0
        player = BagPlayer(probe.node, BAGS / 'default_world', rate=5.0, start_offset_s=offset,
                           topics=['/scan', '/odom'], wait_for_subscribers_s=5.0).start()
        assert probe.spin_until(lambda: player.done, 20.0)
        probe.spin_for(0.3)
        player.stop()
        assert (tmp_path / 'live').exists() is False      # nothing looks complete yet
        path = rec.close()
    recorded = read_messages(path, ['/scan'])
    played = [m for t, _, m in read_messages(BAGS / 'default_world', ['/scan'])
              if m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec >= offset]
    assert len(recorded) >= 0.8 * len(played) > 50
    stamps = {(m.header.stamp.sec, m.header.stamp.nanosec) for _, _, m in recorded}
    assert stamps <= {(m.header.stamp.sec, m.header.stamp.nanosec) for m in played}
    first = next(m for m in played if (m.header.stamp.sec, m.header.stamp.nanosec) ==
                 min(stamps))
    assert list(recorded[0][2].ranges) == list(first.ranges)
