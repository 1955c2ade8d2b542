"""Input and process faults of planner_node over real DDS (issue 11, items 2 to 5).

planner_node runs as its own process; the test's probe feeds it scans and odometry (the
simulator's laser model, a robot that stays where the test puts it) and breaks them on purpose.
"""
from dataclasses import dataclass
import json
import math
import os
import time
from typing import Callable

from geometry_msgs.msg import PoseStamped, Twist
import numpy as np
from test_ros_planner import (moving, planner_session, RELIABLE, send_goal, start_driving,
                               statuses, WALL)

from nav_subgoal.planner.types import Pose2D
from nav_subgoal.ros import conversions as conv
import rosutil
from rosutil import odom_speed


@dataclass
class ScanCase:
    """A broken scan, what the planner must do with it, and the words of its one warning."""

    name: str
    mangle: Callable
    refused: bool
    words: str
    drives: bool = False       # used and the way is open: the robot keeps driving


def _fill(value):
    def mangle(msg):
        msg.ranges = [value] * len(msg.ranges)
        return msg
    return mangle


def _ahead(*values):
    """Set the readings within +-10 degrees of the heading (beams 170-190 of 360), in turn."""
    def mangle(msg):
        r = list(msg.ranges)
        r[170:191] = [values[k % len(values)] for k in range(21)]
        msg.ranges = r
        return msg
    return mangle


def _set(**fields):
    def mangle(msg):
        for name, value in fields.items():
            setattr(msg, name, value)
        return msg
    return mangle


def _beams(n):
    def mangle(msg):
        msg.angle_increment = 2 * math.pi / n
        msg.angle_max = msg.angle_min + msg.angle_increment * (n - 1)
        msg.ranges = [math.inf] * n
        return msg
    return mangle


def _frame(name):
    def mangle(msg):
        msg.header.frame_id = name
        return msg
    return mangle


# Cases whose warnings are the same problem (rate-limited together) are kept apart by more
# than the rate limit; NaN, 0 and negative readings among valid ones share one note (10 s),
# the core's unit tests cover each (test_navigator.py).
SCAN_CASES = [
    ScanCase('all negative (drove forward before issue 11)', _fill(-1.0), True,
             'readings is invalid (360 below range_min'),
    ScanCase('all NaN', _fill(math.nan), True, 'readings is invalid (360 NaN)'),
    ScanCase('NaN ahead', _ahead(math.nan), False, 'readings are NaN'),
    ScanCase('zeros and negatives ahead', _ahead(0.0, -0.5, -1e-3), False, 'below range_min'),
    ScanCase('-inf ahead', _ahead(-math.inf), False, 'are -inf'),
    ScanCase('above range_max', _fill(42.0), False, 'are above range_max', drives=True),
    ScanCase('empty ranges', _set(ranges=[]), True, 'ranges is empty'),
    ScanCase('too few ranges', lambda m: _set(ranges=list(m.ranges)[:100])(m), True,
             '100 ranges but angle_min/angle_max/angle_increment give'),
    ScanCase('angle_increment zero', _set(angle_increment=0.0), True, 'angle_increment is 0'),
    ScanCase('angle_increment negative', lambda m: _set(angle_increment=-m.angle_increment)(m),
             True, 'give -358.0 beams'),
    ScanCase('angle_increment NaN', _set(angle_increment=math.nan), True,
             'angle_increment is not finite'),
    ScanCase('angle_min NaN', _set(angle_min=math.nan), True, 'angle_min is not finite'),
    ScanCase('range_max == range_min', lambda m: _set(range_max=m.range_min)(m), True,
             'need 0 <= range_min < range_max'),
    ScanCase('intensities of another length', _set(intensities=[1.0, 2.0, 3.0]), False,
             '3 intensities for 360 ranges: ignored', drives=True),
    ScanCase('100,000 beams', _beams(100_000), False, '100000 beams', drives=True),
    ScanCase('another frame', _frame('base_scan'), True,
             "frame_id 'base_scan' is not the first scan's frame 'laser'"),
    ScanCase('all zero', _fill(0.0), True, 'readings is invalid (360 below range_min'),
]


def test_every_scan_case_has_its_behaviour_and_one_warning_and_never_a_traceback():
    with planner_session() as (proc, probe, feeder):
        cmds, status = start_driving(proc, probe)
        for case in SCAN_CASES:
            before = proc.output().count(case.words)
            feeder.mangle = case.mangle
            t0 = time.monotonic()
            probe.spin_for(0.8)
            window = [m for t, m in cmds if t > t0 + 0.15]      # after the scans in flight
            s = status()
            assert window, case.name
            if case.refused:
                assert s['outcome'] == 'stopped' and case.words in s['reason'], (case.name, s)
                assert not moving([(0, m) for m in window]), case.name
            else:
                assert s['outcome'] == 'active', (case.name, s)
                forward = [m.linear.x > 1e-3 for m in window]
                assert any(forward) if case.drives else not any(forward), case.name
            # one warning that names the problem (the case lasts less than its rate limit)
            assert proc.output().count(case.words) == before + 1, (case.name, proc.output())
            feeder.mangle = None                                # good scans: it drives on
            assert probe.spin_until(lambda: status().get('outcome') == 'active' and
                                    moving(cmds[-3:]), 5.0), case.name
        assert proc.alive()
        assert 'Traceback' not in proc.output() and 'callback failed' not in proc.output()


def test_the_laser_frame_parameter_refuses_other_frames_and_drives_on_its_own():
    # laser_frame set (with a leading '/', as tf1 wrote frames): the feeder's 'laser' scans
    # are refused from the first one on; scans in that frame are planned on
    with planner_session('laser_frame:=/base_scan') as (proc, probe, feeder):
        cmds = probe.collect(Twist, 'cmd_vel', RELIABLE)
        _received, status = statuses(probe)
        assert send_goal(probe, status, 5.0, 0.0)[0], proc.output()
        words = "frame_id 'laser' is not the laser_frame 'base_scan'"
        assert probe.spin_until(lambda: words in status().get('reason', '') and
                                status().get('outcome') == 'stopped', 5.0), proc.output()
        assert not moving(cmds)
        feeder.mangle = _frame('base_scan')
        assert probe.spin_until(lambda: status().get('outcome') == 'active' and
                                moving(cmds[-3:]), 5.0), proc.output()
        assert 'scan refused, robot stopped: scan: ' + words in proc.output()   # the warning
        assert proc.alive() and 'Traceback' not in proc.output()


def _goal_pub(probe):
    return probe.node.create_publisher(PoseStamped, 'goal_pose', 10)


def test_goal_cases_nan_frame_inside_at_the_robot_replaced_and_sent_again():
    with planner_session(world=WALL) as (proc, probe, feeder):
        cmds = probe.collect(Twist, 'cmd_vel', RELIABLE)
        received, status = statuses(probe)
        pub = _goal_pub(probe)
        # NaN / inf coordinates: refused with a reason, nothing moves
        for x, y, words in ((math.nan, 0.0, '(nan, 0.0) is not finite'),
                            (1.0, math.inf, '(1.0, inf) is not finite')):
            assert rosutil.publish_until(probe, pub, rosutil.goal_msg(x, y),
                                         lambda: words in status().get('reason', ''),
                                         10.0), proc.output()
            assert status()['goal'] is None and not moving(cmds)
        # an unknown frame: refused
        assert rosutil.publish_until(probe, pub, rosutil.goal_msg(3.0, 0.0, 'map'),
                                     lambda: "frame 'map'" in status().get('reason', ''), 5.0)
        # a goal at the robot: reached at once, without moving
        assert send_goal(probe, status, 0.01, 0.0)[0]
        assert probe.spin_until(lambda: status().get('outcome') == 'reached', 5.0)
        assert not moving(cmds)
        # a goal inside the wall (x 1.0-1.2), nearer its face than r: unreachable at the first
        # scan, never moves (one deep inside a large obstacle: after following it, README)
        pub.publish(rosutil.goal_msg(1.05, 0.0))
        assert probe.spin_until(lambda: status().get('outcome') == 'unreachable', 5.0), \
            proc.output()
        assert 'inside' in status()['reason'] and not moving(cmds)
        # a goal behind the wall: a subgoal at its end; the same goal again changes nothing
        pub.publish(rosutil.goal_msg(3.0, 0.0))
        assert probe.spin_until(lambda: status().get('subgoal') not in (None, [3.0, 0.0]),
                                5.0), proc.output()
        subgoal = status()['subgoal']
        accepted = proc.output().count('goal accepted')
        for _ in range(5):                                 # as a script re-publishing at 10 Hz
            pub.publish(rosutil.goal_msg(3.0, 0.0))
            probe.spin_for(0.1)
        pub.publish(rosutil.goal_msg(3.0 + 0.02, 0.0))     # within goal_tolerance_m: the same
        probe.spin_for(0.3)
        assert status()['outcome'] == 'active' and status()['subgoal'] == subgoal
        assert status()['goal'] == [3.0, 0.0]
        assert proc.output().count('goal accepted') == accepted
        assert proc.output().count('is the one being driven to') == 1   # one warning
        # a goal refused during the run: the status says why, the run goes on
        pub.publish(rosutil.goal_msg(math.nan, 1.0))
        assert probe.spin_until(lambda: any('(nan, 1.0) is not finite' in m.data
                                            for _t, m in received), 5.0), proc.output()
        t_refused = time.monotonic()
        probe.spin_for(0.5)
        assert status()['outcome'] == 'active' and status()['goal'] == [3.0, 0.0]
        assert status()['subgoal'] == subgoal
        assert moving([c for c in cmds if c[0] > t_refused])
        # a new goal during the run replaces it
        pub.publish(rosutil.goal_msg(-3.0, 0.0))
        assert probe.spin_until(lambda: status().get('goal') == [-3.0, 0.0], 5.0)
        assert 'replaces the run in progress' in proc.output()
        assert probe.spin_until(lambda: status().get('mode') == 'moving_to_goal' and
                                status().get('distance_to_goal_m') == 3.0, 5.0)
        # after a run has ended, the same goal starts a new run
        pub.publish(rosutil.goal_msg(0.01, 0.0))
        assert probe.spin_until(lambda: status().get('outcome') == 'reached', 5.0)
        pub.publish(rosutil.goal_msg(0.01, 0.0))
        probe.spin_for(0.5)
        assert proc.output().count('goal accepted: (0.010, 0.000)') == 3
        assert proc.alive() and 'Traceback' not in proc.output()


def test_odometry_nan_stale_jump_outage_and_skew():
    from geometry_msgs.msg import TwistStamped
    # timed by the stamps of the commands (the scan each answers, or the planner's clock for
    # the watchdog's stops) against the system clock when a fault starts, not by when the
    # probe got them (why: rosutil.stop_after_motion)
    with planner_session('use_stamped_cmd_vel:=true') as (proc, probe, feeder):
        stamped = probe.collect(TwistStamped, 'cmd_vel', RELIABLE)
        _received, status = statuses(probe)

        def cmds():
            return rosutil.stamped_commands(stamped)
        assert send_goal(probe, status, 5.0, 0.0)[0], proc.output()
        assert probe.spin_until(lambda: moving(cmds()), 5.0), proc.output()

        def stops_within(seconds, words):
            t0 = time.time()                     # the stamps are system time
            assert probe.spin_until(lambda: cmds()[-1][0] > t0 and not moving(cmds()[-1:]) and
                                    words in status().get('reason', ''), 2.0), \
                (words, status(), proc.output()[-2000:])
            first = next(t for t, m in cmds() if t > t0 and not moving([(t, m)]))
            assert first - t0 <= seconds, (words, first - t0)
            probe.spin_for(0.3)
            assert not moving([c for c in cmds() if c[0] > first]), words

        def resumes():
            assert probe.spin_until(lambda: status().get('outcome') == 'active' and
                                    moving(cmds()[-2:]), 5.0), (status(), proc.output()[-2000:])

        # a NaN pose: refused, the robot stops at once; a valid pose again: it drives on
        def nan_pose(msg):
            msg.pose.pose.position.x = math.nan
            return msg
        feeder.mangle_odom = nan_pose
        stops_within(0.3, 'bad odom: odom: pose is not finite')
        feeder.mangle_odom = None
        resumes()
        # stale odometry: the watchdog stops the robot after odom_timeout_s (0.2 s)
        feeder.stop_odom()
        stops_within(0.3 + 0.2, 'odom is stale')
        # odometry back after the outage, elsewhere (a restarted driver): the run restarts
        feeder.pose = Pose2D(-1.0, 0.5, 0.0)
        feeder.start_odom()
        resumes()
        assert 'odometry resumed after' in proc.output()
        assert status()['distance_to_goal_m'] == round(math.hypot(6.0, 0.5), 3)
        # odometry behind the scan's time (stamped 1 s old): not planned on
        feeder.odom_stamp_offset_s = -1.0
        stops_within(0.3, 'odometry is behind the scan by 1.0')
        feeder.odom_stamp_offset_s = 0.0
        resumes()
        # and the other way: the scan older than odometry (odometry stamped 1 s ahead)
        feeder.odom_stamp_offset_s = 1.0
        stops_within(0.3, 'the scan is older than odometry by')
        feeder.odom_stamp_offset_s = 0.0
        resumes()
        # a jump while odometry flows: the run ends, the goal must be sent again
        feeder.pose = Pose2D(2.0, 2.0, 1.0)
        assert probe.spin_until(lambda: 'odometry jumped' in status().get('reason', ''), 2.0)
        assert status()['outcome'] == 'stopped'
        probe.spin_for(0.5)
        t_jump = time.time()
        probe.spin_for(0.5)
        assert not moving([c for c in cmds() if c[0] > t_jump])
        pub = _goal_pub(probe)
        assert rosutil.publish_until(probe, pub, rosutil.goal_msg(5.0, 0.0),
                                     lambda: status().get('outcome') == 'active', 5.0)
        resumes()
        assert proc.alive() and 'Traceback' not in proc.output()
        log = proc.output()
        assert log.count('odom refused, robot stopped') == 1       # rate-limited
        assert json.loads(json.dumps(status()))                    # still a JSON line


# ----------------------------------------------------------------------------- process faults

GOAL_XY = (1.0, 3.0)        # in the default world: 2 m from the start, round a turn


def _laser(domain, *extra):
    world_file = rosutil.WORLDS / 'default.yaml'
    return rosutil.NodeProcess.module(
        'nav_subgoal.ros.fake_laser_node', domain,
        rosutil.node_args(f'world_file:={world_file}', 'cmd_vel_timeout_s:=0.5', *extra))


def _planner(domain, *extra):
    from nav_subgoal.demo import planner_overrides
    from nav_subgoal.sim.world import load_world
    world = load_world(rosutil.WORLDS / 'default.yaml')
    return rosutil.NodeProcess.module('nav_subgoal.ros.planner_node', domain,
                                      rosutil.node_args(*planner_overrides(world), *extra))


def _reach(probe, status, pub, timeout_s=60.0):
    return rosutil.publish_until(probe, pub, rosutil.goal_msg(*GOAL_XY),
                                 lambda: status().get('outcome') == 'reached', timeout_s,
                                 period_s=1.0)


def test_laser_node_killed_and_restarted_mid_run_stops_then_resumes():
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    domain = rosutil.new_domain_id()
    # timed by the stamps (rosutil.stop_after_motion), not by when the probe got them
    laser = _laser(domain, 'use_stamped_cmd_vel:=true')
    planner = _planner(domain, 'use_stamped_cmd_vel:=true')
    try:
        with rosutil.probe(domain) as probe:
            stamped = probe.collect(TwistStamped, 'cmd_vel', RELIABLE)
            odom = probe.collect(Odometry, 'odom', 50)
            _received, status = statuses(probe)
            pub = _goal_pub(probe)
            assert rosutil.publish_until(
                probe, pub, rosutil.goal_msg(*GOAL_XY),
                lambda: moving(rosutil.stamped_commands(stamped)[-1:]), 20.0), planner.output()
            assert probe.spin_until(lambda: odom and odom_speed(odom[-1][1]) > 0.05, 10.0)
            laser.kill()                            # SIGKILL: the scanner (and the sim) die
            probe.spin_for(1.0)
            last_scan, zero = rosutil.stop_after_motion(rosutil.stamped_commands(stamped))
            assert zero - last_scan <= 0.3, zero - last_scan
            assert not moving([c for c in rosutil.stamped_commands(stamped) if c[0] > zero])
            # the status says why (it may reach the probe after the zero command: a CI run
            # under load read 'moving toward the goal' 1 s after the kill, the robot stopped)
            assert probe.spin_until(lambda: 'scan is stale' in status().get('reason', '')
                                    and status().get('outcome') == 'stopped', 5.0), status()
            laser = _laser(domain, 'use_stamped_cmd_vel:=true')   # restarted: at the start again
            assert probe.spin_until(lambda: status().get('outcome') == 'reached', 60.0), \
                (status(), planner.output()[-3000:])
            assert 'odometry resumed after' in planner.output()
            assert planner.alive() and 'Traceback' not in planner.output()
    finally:
        planner.stop()
        laser.stop()


def test_planner_killed_and_restarted_stops_then_the_new_one_reaches_a_goal_sent_again():
    from nav_msgs.msg import Odometry
    domain = rosutil.new_domain_id()
    laser, planner = _laser(domain), _planner(domain)
    try:
        with rosutil.probe(domain) as probe:
            odom = probe.collect(Odometry, 'odom', 50)
            _received, status = statuses(probe)
            pub = _goal_pub(probe)
            assert rosutil.publish_until(probe, pub, rosutil.goal_msg(*GOAL_XY),
                                         lambda: odom and odom_speed(odom[-1][1]) > 0.05, 20.0), \
                planner.output()
            planner.kill()                          # no final zero command from it
            t_kill = time.time()                    # the odometry's stamps are system time
            assert probe.spin_until(lambda: rosutil.standstill_stamps(odom, t_kill), 10.0)
            t_stop = min(rosutil.standstill_stamps(odom, t_kill))
            assert t_stop - t_kill < 0.5 + 0.3, t_stop - t_kill       # cmd_vel_timeout_s
            planner = _planner(domain)
            assert _reach(probe, status, pub), (status(), planner.output())
            p = odom[-1][1].pose.pose.position
            assert math.hypot(p.x - GOAL_XY[0], p.y - GOAL_XY[1]) <= 0.05 + 0.01
    finally:
        planner.stop()
        laser.stop()


def _rss_kb(pid: int) -> int:
    for line in open(f'/proc/{pid}/status'):
        if line.startswith('VmRSS:'):
            return int(line.split()[1])
    raise AssertionError('no VmRSS')


def _cpu_s(pid: int) -> float:
    """Return the user plus system CPU time (s) a process has used so far (proc(5))."""
    with open(f'/proc/{pid}/stat') as stat:
        fields = stat.read().rsplit(')', 1)[1].split()     # after "pid (comm)"
    utime, stime = int(fields[11]), int(fields[12])           # fields 14 and 15, in ticks
    return (utime + stime) / os.sysconf('SC_CLK_TCK')


WINDOWS_200HZ = 11      # 5 s windows after a 5 s warm-up: the minute


def test_scans_at_200_hz_for_a_minute_grow_neither_memory_nor_latency():
    from geometry_msgs.msg import TwistStamped
    domain = rosutil.new_domain_id()
    laser = _laser(domain, 'scan_rate_hz:=200.0', 'odom_rate_hz:=200.0',
                   'use_stamped_cmd_vel:=true')
    # a slow robot, so that the run lasts the minute: the planner plans on every scan
    planner = _planner(domain, 'use_stamped_cmd_vel:=true', 'max_linear_speed_mps:=0.01')
    try:
        with rosutil.probe(domain) as probe:
            received = []
            probe.node.create_subscription(
                TwistStamped, 'cmd_vel',
                lambda m: received.append((time.time(), conv.stamp_to_s(m.header.stamp))),
                RELIABLE)
            _r, status = statuses(probe)
            pub = _goal_pub(probe)
            assert rosutil.publish_until(probe, pub, rosutil.goal_msg(*GOAL_XY),
                                         lambda: status().get('outcome') == 'active', 20.0)

            def window(seconds):
                """Return scans answered per second, median latency (s), CPU s per scan."""
                start = len(received)
                t0, cpu0 = time.time(), _cpu_s(planner.proc.pid)
                probe.spin_for(seconds)
                cpu = _cpu_s(planner.proc.pid) - cpu0
                got = received[start:]
                answered = len({stamp for _t, stamp in got})    # one stamp per scan
                latency = np.array([t - stamp for t, stamp in got])
                return (answered / (time.time() - t0), float(np.median(latency)),
                        cpu / max(answered, 1))
            probe.spin_for(5.0)                                  # warm up
            rss0 = _rss_kb(planner.proc.pid)
            windows = [window(5.0) for _ in range(WINDOWS_200HZ)]
            rss1 = _rss_kb(planner.proc.pid)
            assert status()['outcome'] == 'active', (status(), planner.output()[-3000:])
            rates = [rate for rate, _lat, _cpu in windows]
            lat = [1e3 * lat for _rate, lat, _cpu in windows]
            cpu = [1e3 * cpu for _rate, _lat, cpu in windows]
            print(f'200 Hz for a minute: RSS {rss0} -> {rss1} kB; scans answered per second '
                  f'{", ".join(f"{r:.0f}" for r in rates)}; median latency ms '
                  f'{", ".join(f"{v:.2f}" for v in lat)}; planner CPU ms per scan '
                  f'{", ".join(f"{v:.2f}" for v in cpu)}')
            assert rss1 - rss0 < 5_000, (rss0, rss1)     # kB: < 0.5 kB per scan answered
            # The wall clock is shared with the other tests on two cores: a window in which
            # they take the CPU answers fewer scans, later (145 Hz in one CI run, 88 Hz when
            # run alone). So the level is loose and the trends compare the best of the first
            # three windows with the best of the last three, which a growth moves too.
            assert float(np.median(rates)) > 100.0, rates        # at least half the scans
            # the work per scan does not grow: CPU time is what contention leaves alone
            assert min(cpu[-3:]) < 1.25 * min(cpu[:3]) + 0.5, cpu
            # no queue building up: one that did would hold seconds of scans after a minute
            assert min(lat[-3:]) < 1.5 * min(lat[:3]) + 10.0, lat
            assert planner.alive() and 'Traceback' not in planner.output()
    finally:
        planner.stop()
        laser.stop()
