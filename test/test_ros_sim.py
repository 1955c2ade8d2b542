"""fake_laser_node with planner_node, and the demo: real processes over real DDS."""
import json
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from nav_msgs.msg import Odometry
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray
import yaml

from nav_subgoal.ros import conversions as conv
from nav_subgoal.demo import planner_overrides
from nav_subgoal.sim.world import load_world
import rosutil

DEMO_WORLDS = ('default.yaml', 'passage_wide.yaml')


def _demo(world: Path, png: Path, domain: int, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, '-m', 'nav_subgoal.cli', 'demo', '--world',
                             str(world), '--png', str(png), '--domain-id', str(domain), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=rosutil.ros_env(domain), start_new_session=True)


def _children_of(pid: int) -> list[int]:
    """Return the planner and fake-laser processes whose parent is `pid`, read from /proc.

    Not `ps`: its output is cut to $COLUMNS, which can hide the node name in a long path.
    """
    found = []
    for proc_dir in Path('/proc').iterdir():
        if not proc_dir.name.isdigit():
            continue
        try:
            stat = (proc_dir / 'stat').read_text()
            cmdline = (proc_dir / 'cmdline').read_bytes().replace(b'\0', b' ').decode()
        except OSError:   # the process ended while we looked
            continue
        ppid = int(stat.rsplit(')', 1)[1].split()[1])   # fields after "(comm)": state, ppid
        if ppid == pid and any(node in cmdline for node in ('planner_node', 'fake_laser_node')):
            found.append(int(proc_dir.name))
    return found


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    stat = Path(f'/proc/{pid}/stat')
    return not (stat.exists() and stat.read_text().split()[2] == 'Z')


def test_demo_reaches_the_goal_in_two_shipped_worlds(tmp_path):
    """The planner and the fake laser, as separate processes, drive two worlds to the goal."""
    runs = []
    for name in DEMO_WORLDS:
        extra = ('--bag', str(tmp_path / 'run_bag')) if name == DEMO_WORLDS[0] else ()
        runs.append((name, _demo(rosutil.WORLDS / name, tmp_path / f'{name}.png',
                                 rosutil.new_domain_id(), *extra)))
    children: list[int] = []
    try:
        time.sleep(3.0)
        children = [pid for _name, proc in runs for pid in _children_of(proc.pid)]
        assert len(children) == 2 * len(runs)
        for name, proc in runs:
            out, _ = proc.communicate(timeout=150)
            assert proc.returncode == 0, out
            assert 'outcome: reached' in out, out
            assert 'mode=' in out and 'distance to goal=' in out
            assert (tmp_path / f'{name}.png').stat().st_size > 10_000
        assert not [pid for pid in children if _alive(pid)]
        # --bag: a finished rosbag2 directory with the run's topics, on the simulated clock.
        info = yaml.safe_load((tmp_path / 'run_bag' / 'metadata.yaml').read_text())
        counts = {t['topic_metadata']['name']: t['message_count']
                  for t in info['rosbag2_bagfile_information']['topics_with_message_count']}
        # the demo re-sends the goal each second until the status shows it
        assert counts['/scan'] > 100 and counts['/cmd_vel'] > 100 and counts['/goal_pose'] >= 1
        assert counts['/planner_node/status'] > 10 and counts['/planner_node/markers'] > 10
        start_ns = info['rosbag2_bagfile_information']['starting_time']['nanoseconds_since_epoch']
        assert start_ns < 60e9                 # sim time, not the wall clock
    finally:
        for _name, proc in runs:
            _kill(proc, children)


def test_demo_interrupted_leaves_no_node_processes(tmp_path):
    proc = _demo(rosutil.WORLDS / 'default.yaml', tmp_path / 'x.png', rosutil.new_domain_id())
    children: list[int] = []
    try:
        deadline = time.monotonic() + 30
        while len(_children_of(proc.pid)) < 2 and time.monotonic() < deadline:
            time.sleep(0.2)
        children = _children_of(proc.pid)
        assert len(children) == 2
        time.sleep(2.0)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=20)
        assert proc.returncode == 130, out
        assert 'Traceback' not in out
        assert not [pid for pid in children if _alive(pid)]
    finally:
        _kill(proc, children)


def _kill(proc: subprocess.Popen, children: list[int]) -> None:
    """Kill a demo and its node processes (their own sessions), whatever the test did."""
    children = children + _children_of(proc.pid)
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    for pid in children:
        try:
            os.killpg(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def test_planner_killed_then_fake_laser_stops_the_robot():
    domain = rosutil.new_domain_id()
    world_file = rosutil.WORLDS / 'default.yaml'
    world = load_world(world_file)
    laser = rosutil.NodeProcess.module(
        'nav_subgoal.ros.fake_laser_node', domain,
        rosutil.node_args(f'world_file:={world_file}', 'publish_goal:=true',
                          'cmd_vel_timeout_s:=0.5'))
    planner = rosutil.NodeProcess.module('nav_subgoal.ros.planner_node', domain,
                                         rosutil.node_args(*planner_overrides(world)))
    try:
        with rosutil.probe(domain) as probe:
            odom = probe.collect(Odometry, 'odom', 50)
            assert probe.spin_until(lambda: odom and rosutil.odom_speed(odom[-1][1]) > 0.05,
                                    20.0), laser.output() + planner.output()
            planner.kill()                      # SIGKILL: no final zero from the planner
            t_kill = time.time()                # the odometry's stamps are system time
            assert probe.spin_until(lambda: rosutil.standstill_stamps(odom, t_kill), 10.0)
            t_stop = min(rosutil.standstill_stamps(odom, t_kill))
            assert t_stop - t_kill < 0.5 + 0.3, t_stop - t_kill
            p0 = odom[-1][1].pose.pose.position
            probe.spin_for(0.5)
            p1 = odom[-1][1].pose.pose.position
            assert (p0.x, p0.y) == (p1.x, p1.y)
            assert 'cmd_vel older than 0.5 s: robot stopped' in laser.output()
    finally:
        planner.stop()
        laser.stop()


def test_fake_laser_topics_qos_frames_stamps_world_markers_and_clock():
    domain = rosutil.new_domain_id()
    laser = rosutil.NodeProcess.module(
        'nav_subgoal.ros.fake_laser_node', domain,
        rosutil.node_args('beams:=1080', 'fov_deg:=270.0'))
    try:
        with rosutil.probe(domain) as probe:
            scans = probe.collect(LaserScan, 'scan', qos_profile_sensor_data)
            odom = probe.collect(Odometry, 'odom', 10)
            assert probe.spin_until(lambda: len(scans) > 5 and odom, 15.0), laser.output()
            pubs = probe.node.get_publishers_info_by_topic('/scan')
            assert [p.qos_profile.reliability for p in pubs] == [ReliabilityPolicy.BEST_EFFORT]
            msg = scans[-1][1]
            assert msg.header.frame_id == 'laser' and len(msg.ranges) == 1080
            assert msg.angle_max - msg.angle_min == \
                pytest.approx(msg.angle_increment * 1079, rel=1e-5)
            assert msg.angle_max - msg.angle_min == pytest.approx(math.radians(270.0), rel=1e-5)
            assert abs(conv.stamp_to_s(msg.header.stamp) - time.time()) < 1.0  # real stamps
            assert conv.scan_from_msg(msg).frame_id == 'laser'
            o = odom[-1][1]
            assert (o.header.frame_id, o.child_frame_id) == ('odom', 'base_link')
            # A late subscriber still gets the world (transient local).
            latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
            world = probe.collect(MarkerArray, 'fake_laser_node/world', latched)
            assert probe.spin_until(lambda: world, 5.0)
            namespaces = {m.ns for m in world[-1][1].markers}
            assert {'bounds', 'obstacles', 'circles', 'start', 'goal'} <= namespaces
    finally:
        laser.stop()
    domain = rosutil.new_domain_id()
    laser = rosutil.NodeProcess.module(
        'nav_subgoal.ros.fake_laser_node', domain,
        rosutil.node_args('publish_clock:=true',
                          f'world_file:={rosutil.WORLDS / "maze.yaml"}'))   # a map_server map
    try:
        with rosutil.probe(domain) as probe:
            clock = probe.collect(Clock, '/clock', 10)
            scans = probe.collect(LaserScan, 'scan', qos_profile_sensor_data)
            latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
            world = probe.collect(MarkerArray, 'fake_laser_node/world', latched)
            assert probe.spin_until(lambda: len(clock) > 10 and len(scans) > 3 and world,
                                    15.0), laser.output()
            grid = [m for m in world[-1][1].markers if m.ns == 'grid']
            assert grid and len(grid[0].points) > 100
            t_clock = conv.stamp_to_s(clock[-1][1].clock)
            t_scan = conv.stamp_to_s(scans[-1][1].header.stamp)
            assert 0.0 < t_clock < 60.0 and abs(t_scan - t_clock) < 0.5   # simulated time
    finally:
        laser.stop()


def test_status_line_is_json_a_user_can_read():
    domain = rosutil.new_domain_id()
    planner = rosutil.NodeProcess.module('nav_subgoal.ros.planner_node', domain,
                                         rosutil.node_args())
    try:
        with rosutil.probe(domain) as probe:
            status = probe.collect(String, 'planner_node/status', 10)
            assert probe.spin_until(lambda: status, 10.0)
            data = json.loads(status[-1][1].data)
            assert data['outcome'] == 'idle' and data['reason'] == 'no scan yet'
            assert data['goal'] is None and data['mode'] == 'idle'
    finally:
        planner.stop()


def test_use_sim_time_with_the_fake_laser_clock():
    domain = rosutil.new_domain_id()
    world_file = rosutil.WORLDS / 'default.yaml'
    laser = rosutil.NodeProcess.module(
        'nav_subgoal.ros.fake_laser_node', domain,
        rosutil.node_args(f'world_file:={world_file}', 'publish_goal:=true',
                          'publish_clock:=true', 'use_sim_time:=true'))
    planner = rosutil.NodeProcess.module(
        'nav_subgoal.ros.planner_node', domain, rosutil.node_args('use_sim_time:=true'))
    try:
        with rosutil.probe(domain) as probe:
            active, status = probe.spin_until_active(20.0)
            assert active, laser.output() + planner.output()
            stamp = json.loads(status[-1][1].data)['stamp']
            assert 0.0 < stamp < 60.0            # the planner's clock is the simulated one
    finally:
        planner.stop()
        laser.stop()


def test_fake_laser_replay_mode_drives_the_planner_then_exits():
    domain = rosutil.new_domain_id()
    bag = rosutil.REPO / 'bags' / 'default_world'
    laser = rosutil.NodeProcess.module(
        'nav_subgoal.ros.fake_laser_node', domain,
        rosutil.node_args('mode:=replay', f'bag:={bag}', 'replay_rate:=4.0',
                          "replay_topics:=['/scan', '/odom', '/goal_pose']"))
    planner = rosutil.NodeProcess.module('nav_subgoal.ros.planner_node', domain,
                                         rosutil.node_args())
    try:
        with rosutil.probe(domain) as probe:
            status = probe.collect(String, 'planner_node/status', 10)
            outcomes = set()

            def watch():
                if status:
                    outcomes.add(json.loads(status[-1][1].data)['outcome'])
                return not laser.alive()
            assert probe.spin_until(watch, 30.0), laser.output()
            assert laser.proc.returncode == 0, laser.output()
            assert 'active' in outcomes, planner.output()
            assert 'replay finished' in laser.output()
            # The scans have stopped: the planner stops the robot.
            assert probe.spin_until(
                lambda: json.loads(status[-1][1].data)['outcome'] in ('stopped', 'reached'),
                3.0)
    finally:
        planner.stop()
        laser.stop()


def test_memory_mode_reaches_the_goal_over_dds_and_publishes_the_chain():
    from std_srvs.srv import Trigger
    domain = rosutil.new_domain_id()
    world_file = rosutil.WORLDS / 'rooms.yaml'
    world = load_world(world_file)
    laser = rosutil.NodeProcess.module(
        'nav_subgoal.ros.fake_laser_node', domain,
        rosutil.node_args(f'world_file:={world_file}', 'publish_goal:=true', 'scan_rate_hz:=10.0'))
    planner = rosutil.NodeProcess.module(
        'nav_subgoal.ros.planner_node', domain,
        rosutil.node_args(*planner_overrides(world), 'memory:=true', 'scan_timeout_s:=0.5'))
    try:
        with rosutil.probe(domain) as probe:
            status = probe.collect(String, 'planner_node/status', 100)
            markers = probe.collect(MarkerArray, 'planner_node/markers', 10)

            def outcome():
                return json.loads(status[-1][1].data)['outcome'] if status else None
            assert probe.spin_until(lambda: outcome() in ('reached', 'unreachable'), 150.0), \
                planner.output()[-3000:]
            assert outcome() == 'reached', status[-1][1].data
            reasons = {json.loads(m.data)['reason'] for _, m in status}
            assert any(r.startswith('planning over memory') for r in reasons)
            namespaces = {m.ns for _, array in markers for m in array.markers}
            assert {'memory', 'chain', 'obstacle_points'} <= namespaces
            chain = next(m for _, array in markers for m in array.markers if m.ns == 'chain')
            assert len(chain.points) >= 2
            result = rosutil.call_service(probe, Trigger, 'planner_node/clear_memory',
                                          Trigger.Request())
            assert result.success and 'forgot' in result.message
            assert 'forgot 0 ' not in result.message               # it had remembered points
    finally:
        planner.stop()
        laser.stop()
