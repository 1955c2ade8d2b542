"""Offline replay: determinism, bags of other writers and scanners, gaps, rejected scans, CLI."""
import json
import math
from pathlib import Path
import shutil
import subprocess
import sys

import pytest
from rclpy.serialization import deserialize_message

from bagutil import BAGS, scan_dict, sim_bag, tmp_dir, wall_ranges, write_mcap_ros2
from nav_subgoal.storage.reader import open_bag, read_messages
from nav_subgoal.bag.offline import replay, string_cdr, twist_cdr
from nav_subgoal.bag.recorder import s_to_ns
from nav_subgoal.sim.runner import laser_for_world, params_for_world, run_closed_loop
from nav_subgoal.sim.world import load_world
from nav_subgoal.planner.types import VelocityCommand

KEYS = ('scans_processed', 'scans_rejected', 'invalid_returns', 'boundaries_per_scan_median',
        'planner_ms_median', 'planner_ms_p99', 'modes')


def commands(bag, topic='/cmd_vel'):
    return [(m.linear.x, m.angular.z) for _, _, m in read_messages(bag, [topic])]


def _fresh_sick180_mcap():
    """Record the U trap with a 180-degree scanner (max value for no return), as one .mcap."""
    bag = sim_bag('u_trap.yaml', 15.0, 361, 180.0, max_as_value=True)
    single = tmp_dir() / 'u_trap_sick180.mcap'
    shutil.copyfile(bag / f'{bag.name}_0.mcap', single)
    return single


@pytest.mark.parametrize('bag', ['default_dir', 'sick180_mcap'])
def test_replay_reproduces_the_recorded_cmd_vel_exactly(bag):
    src = sim_bag() if bag == 'default_dir' else _fresh_sick180_mcap()
    out = tmp_dir() / 'replayed'
    summary = replay(src, out=out)
    recorded, replayed = commands(src), commands(out)
    assert len(recorded) > 100
    assert replayed == recorded            # bit for bit, every scan
    assert summary.scans_processed == len(recorded) and summary.scans_rejected == 0
    assert any(v > 0 for v, _ in recorded)
    if bag == 'sick180_mcap':
        assert summary.fov_deg == [180.0] and summary.no_returns > 0
    # The outputs sit beside the copied inputs.
    topics = {t for t, _, _ in read_messages(out, None, decode=False)}
    assert {'/scan', '/odom', '/goal_pose', '/cmd_vel', '/planner_node/status',
            '/planner_node/markers'} <= topics


@pytest.mark.parametrize('name', ['default_world', 'u_trap_sick180.mcap'])
def test_shipped_bags_replay_to_the_goal(name):
    """The example bags replay cleanly.

    Re-record them with bags/make_bags.py when the planner changes: their cmd_vel is then no
    longer the current planner's, bit for bit.
    """
    summary = replay(BAGS / name)
    scans = sum(1 for _ in read_messages(BAGS / name, ['/scan'], decode=False))
    assert scans > 100                                    # a whole run, not a few scans
    assert summary.scans_rejected == 0 and summary.scans_processed == scans
    assert summary.final_mode == 'goal_reached'
    assert abs(summary.commands - len(commands(BAGS / name))) <= 5


def test_sim_recording_agrees_with_the_sim_runner():
    """The recorded run is the runner's run, up to float32 ranges: same outcome, close path."""
    world = load_world(BAGS.parent / 'config' / 'worlds' / 'default.yaml')
    run = run_closed_loop(world, params_for_world(world), laser_for_world(world),
                          max_time_s=60.0)
    summary = replay(BAGS / 'default_world')
    assert run.outcome == 'reached' and summary.final_mode == 'goal_reached'
    assert abs(run.cycles - summary.scans_processed) <= 3


def _mcap_scans(path, n, *, beams=361, fov_deg=180.0, wall_x=2.0, range_max=4.0,
                max_as_inf=True, times=None, odom=False):
    fov = math.radians(fov_deg)
    inc = fov / (beams - 1)
    times = times if times is not None else [0.1 * k for k in range(n)]
    scans = [(t, scan_dict(t, wall_ranges(beams, -fov / 2, inc, wall_x, range_max, max_as_inf),
                           -fov / 2, inc, range_max)) for t in times]
    return write_mcap_ros2(path, scans)


@pytest.mark.parametrize('max_as_inf', [True, False])
def test_sick_180_degree_scans_from_minus_90_with_max_range_readings(max_as_inf):
    d = tmp_dir()
    bag = _mcap_scans(d / 'sick.mcap', 20, max_as_inf=max_as_inf)
    s = replay(bag, goal=(3.0, 0.0), out=d / 'out')
    assert s.scans_processed == 20 and s.scans_rejected == 0
    assert s.beams == [361] and s.fov_deg == [180.0]
    assert s.odom_topic is None                       # standing still at the origin
    assert s.no_returns > 0 and s.invalid_returns == 0
    assert s.boundaries_per_scan_median == 1.0        # the wall, one boundary
    assert set(s.modes) <= {'moving_to_goal', 'following_boundary_left'}
    cmds = commands(d / 'out')
    assert len(cmds) == 20 and all(math.isfinite(v) and math.isfinite(w) for v, w in cmds)


def test_inf_and_max_value_readings_give_the_same_commands():
    d = tmp_dir()
    a = _mcap_scans(d / 'inf.mcap', 15, max_as_inf=True)
    b = _mcap_scans(d / 'max.mcap', 15, max_as_inf=False)
    replay(a, goal=(3.0, 1.0), out=d / 'a')
    replay(b, goal=(3.0, 1.0), out=d / 'b')
    assert commands(d / 'a') == commands(d / 'b')


def test_gap_of_many_seconds_between_scans():
    d = tmp_dir()
    times = [0.1 * k for k in range(10)] + [30.0 + 0.1 * k for k in range(10)]
    bag = _mcap_scans(d / 'gap.mcap', 0, beams=720, fov_deg=360.0, wall_x=3.0,
                      range_max=10.0, times=times)
    s = replay(bag, goal=(5.0, 0.5), out=d / 'out')
    assert s.scans_processed == 20 and s.scans_rejected == 0
    assert s.gaps == 1 and s.max_gap_s == pytest.approx(29.1, abs=1e-6)
    assert s.duration_s == pytest.approx(30.9, abs=1e-6)
    # A zero command is written when planner_node's watchdog would have stopped the robot.
    stamped = [(t, m.linear.x, m.angular.z)
               for _, t, m in read_messages(d / 'out', ['/cmd_vel'])]
    assert (s_to_ns(0.9 + 0.2), 0.0, 0.0) in stamped


def test_a_bad_scan_is_rejected_and_the_robot_stopped():
    d = tmp_dir()
    inc = math.radians(0.5)
    good = wall_ranges(361, -math.pi / 2, inc, 2.0, 4.0, True)
    scans = [(0.1 * k, scan_dict(0.1 * k, good, -math.pi / 2, inc, 4.0)) for k in range(6)]
    broken = scan_dict(0.6, good[:100], -math.pi / 2, inc, 4.0)
    broken['angle_max'] = math.pi / 2                     # 100 ranges for 361 beams
    nan_limits = scan_dict(0.7, good, -math.pi / 2, inc, 4.0)
    nan_limits['range_max'] = float('nan')
    scans += [(0.6, broken), (0.7, nan_limits)]
    scans += [(0.1 * k, scan_dict(0.1 * k, good, -math.pi / 2, inc, 4.0)) for k in range(8, 12)]
    bag = write_mcap_ros2(d / 'bad_scans.mcap', scans)
    s = replay(bag, goal=(1.0, 1.5), out=d / 'out')
    assert s.scans_rejected == 2 and s.scans_processed == 10
    assert len(s.rejections) == 2 and 'bad scan' in s.rejections[0]
    cmds = commands(d / 'out')
    assert cmds[6] == (0.0, 0.0) and cmds[7] == (0.0, 0.0)
    assert len(cmds) == 12


def test_cli_json_to_stdout_only(tmp_path):
    out = tmp_path / 'o'
    result = subprocess.run(
        [sys.executable, '-m', 'nav_subgoal.cli', 'replay', str(BAGS / 'u_trap_sick180.mcap'),
         '--out', str(out), '--json', '-'], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    for key in KEYS:
        assert key in summary
    assert summary['scans_processed'] > 100 and summary['final_mode'] == 'goal_reached'
    assert (out / 'metadata.yaml').exists()
    assert _chunk_compressions(out) == {'lz4'}          # the default: fastest to write
    first = commands(out)
    again = subprocess.run(
        [sys.executable, '-m', 'nav_subgoal.cli', 'replay', str(BAGS / 'u_trap_sick180.mcap'),
         '--out', str(out)], capture_output=True, text=True, timeout=120)
    assert again.returncode == 2 and 'exists already' in again.stderr
    zstd = subprocess.run(
        [sys.executable, '-m', 'nav_subgoal.cli', 'replay', str(BAGS / 'u_trap_sick180.mcap'),
         '--out', str(out), '--overwrite', '--compression', 'zstd', '--markers-rate', '0'],
        capture_output=True, text=True, timeout=120)
    assert zstd.returncode == 0, zstd.stderr
    assert _chunk_compressions(out) == {'zstd'}
    assert commands(out) == first
    info = subprocess.run([sys.executable, '-m', 'nav_subgoal.cli', 'replay',
                           str(BAGS / 'default_world'), '--info'],
                          capture_output=True, text=True, timeout=60)
    assert info.returncode == 0 and 'sensor_msgs/msg/LaserScan' in info.stdout


def _chunk_compressions(bag) -> set:
    from mcap.reader import make_reader
    with open(next(bag.glob('*.mcap')), 'rb') as f:
        return {c.compression for c in make_reader(f).get_summary().chunk_indexes}


def _listing(folder: Path) -> dict:
    return {str(p.relative_to(folder)): (p.stat().st_mtime_ns, p.stat().st_size)
            for p in sorted(folder.rglob('*'))}


def _replay_cli(*args, cwd):
    return subprocess.run([sys.executable, '-m', 'nav_subgoal.cli', 'replay', *map(str, args)],
                          capture_output=True, text=True, timeout=120, cwd=cwd)


def test_replay_without_out_writes_under_out_in_the_working_directory(tmp_path):
    """Never into or beside the input: its folder may be read-only (or shared)."""
    data, work = tmp_path / 'data', tmp_path / 'work'
    shutil.copytree(BAGS / 'default_world', data / 'run1')
    shutil.copyfile(BAGS / 'u_trap_sick180.mcap', data / 'sick.mcap')
    work.mkdir()
    for p in [*data.rglob('*'), data]:
        p.chmod(0o555 if p.is_dir() else 0o444)
    before = _listing(data)
    try:
        first = _replay_cli(data / 'run1', '--markers-rate', '0', cwd=work)
        second = _replay_cli(data / 'sick.mcap', '--markers-rate', '0', cwd=work)
        again = _replay_cli(data / 'run1', cwd=work)
    finally:
        for p in [data, *data.rglob('*')]:
            p.chmod(0o755 if p.is_dir() else 0o644)
    assert first.returncode == 0, first.stderr
    assert second.returncode == 0, second.stderr
    assert _listing(data) == before                  # nothing written into or beside it
    assert sorted(p.name for p in (work / 'out').iterdir()) == ['run1_replay', 'sick_replay']
    assert 'output out/run1_replay' in first.stdout
    with open_bag(work / 'out' / 'run1_replay') as bag:
        assert bag.custom_data['nav_subgoal.replayed_from'] == str(data / 'run1')
    assert commands(work / 'out' / 'sick_replay')
    assert again.returncode == 2 and 'exists already' in again.stderr


def test_replay_refuses_outputs_that_could_harm_the_input(tmp_path):
    bag = tmp_path / 'run1'
    shutil.copytree(BAGS / 'default_world', bag)
    before = _listing(tmp_path)
    inside = _replay_cli('.', cwd=bag)                    # out/ would be inside the bag
    holder = _replay_cli(bag, '--out', tmp_path, '--overwrite', cwd=tmp_path)
    same = _replay_cli(bag, '--out', bag, '--overwrite', cwd=tmp_path)
    for result, words in ((inside, 'inside the input bag'), (holder, 'hold the input bag'),
                          (same, 'overwrite the input bag')):
        assert result.returncode == 2 and words in result.stderr, result.stderr
        assert len(result.stderr.strip().splitlines()) == 1
    assert _listing(tmp_path) == before
    beside = _replay_cli(bag, '--out', tmp_path / 'run1_replayed', cwd=tmp_path)  # asked for
    assert beside.returncode == 0 and (tmp_path / 'run1_replayed' / 'metadata.yaml').exists()


def test_goal_option_and_parameters(tmp_path):
    s = replay(BAGS / 'default_world', goal=(1.0, 1.0), param_overrides={'strategy': 'right'})
    assert s.goal == [1.0, 1.0]
    with pytest.raises(ValueError, match='strategy'):
        replay(BAGS / 'default_world', param_overrides={'strategy': 'sideways'})


def test_replay_payloads_decode_in_rclpy():
    from geometry_msgs.msg import Twist
    from std_msgs.msg import String
    twist = deserialize_message(twist_cdr(VelocityCommand(0.25, -1.0 / 3.0)), Twist)
    assert (twist.linear.x, twist.angular.z) == (0.25, -1.0 / 3.0)
    assert (twist.linear.y, twist.linear.z, twist.angular.x, twist.angular.y) == (0, 0, 0, 0)
    assert deserialize_message(string_cdr('{"mode": "é"}'), String).data == '{"mode": "é"}'


def test_scan_topic_choice(tmp_path):
    inc = math.radians(1.0)
    scan = scan_dict(0.0, wall_ranges(181, -math.pi / 2, inc, 2.0, 4.0, True), -math.pi / 2,
                     inc, 4.0)
    one = write_mcap_ros2(tmp_path / 'front.mcap', [], extra=[
        ('/front/scan', 'sensor_msgs/msg/LaserScan', 0.1 * k, scan) for k in range(3)])
    assert replay(one).scan_topic == '/front/scan'          # the only LaserScan topic
    two = write_mcap_ros2(tmp_path / 'two.mcap', [(0.0, scan)], extra=[
        ('/rear/scan', 'sensor_msgs/msg/LaserScan', 0.1 * k, scan) for k in range(3)])
    assert replay(two).scan_topic == '/scan'
    assert replay(two, scan_topic='/rear/scan').scans_processed == 3
    three = write_mcap_ros2(tmp_path / 'three.mcap', [], extra=[
        (t, 'sensor_msgs/msg/LaserScan', 0.0, scan) for t in ('/a/scan', '/b/scan')])
    with pytest.raises(ValueError, match='several LaserScan topics'):
        replay(three)
    chatter = write_mcap_ros2(tmp_path / 'str.mcap', [(0.0, scan)], extra=[
        ('/chatter', 'std_msgs/msg/String', 0.0, {'data': 'x'})])
    with pytest.raises(ValueError, match='not a sensor_msgs/msg/LaserScan'):
        replay(chatter, scan_topic='/chatter')


def test_sim_cli_bag_replays_to_the_same_cmd_vel(tmp_path):
    """``nav-subgoal sim WORLD --bag DIR``, then ``nav-subgoal replay DIR``: the same cmd_vel."""
    bag, out = tmp_path / 'run', tmp_path / 'replayed'
    sim = subprocess.run([sys.executable, '-m', 'nav_subgoal.cli', 'sim',
                          str(BAGS.parent / 'config' / 'worlds' / 'u_trap.yaml'), '--quiet',
                          '--max-time', '8', '--bag', str(bag)],
                         capture_output=True, text=True, timeout=120)
    assert sim.returncode == 0, sim.stderr
    assert (bag / 'metadata.yaml').exists()
    rep = subprocess.run([sys.executable, '-m', 'nav_subgoal.cli', 'replay', str(bag), '--out',
                          str(out)], capture_output=True, text=True, timeout=120)
    assert rep.returncode == 0, rep.stderr
    recorded = commands(bag)
    assert len(recorded) > 50 and any(v > 0 for v, _ in recorded)
    assert commands(out) == recorded


def test_a_sqlite3_rosbag2_directory_replays_like_the_same_scans_in_mcap():
    """Humble-era `ros2 bag record` writes .db3 by default: such a directory is accepted too."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    d = tmp_dir()
    mcap_bag = _mcap_scans(d / 'scans.mcap', 15)
    store = get_typestore(Stores.ROS2_HUMBLE)
    msgtype = 'sensor_msgs/msg/LaserScan'
    with Writer(d / 'scans_db3', version=8, storage_plugin=StoragePlugin.SQLITE3) as writer:
        conn = writer.add_connection('/scan', msgtype, typestore=store)
        for _topic, log_ns, data in read_messages(mcap_bag, ['/scan'], decode=False):
            msg = store.deserialize_cdr(bytes(data), msgtype)
            writer.write(conn, log_ns, store.serialize_cdr(msg, msgtype))
    assert list((d / 'scans_db3').glob('*.db3'))
    a = replay(mcap_bag, goal=(3.0, 1.0), out=d / 'a')
    b = replay(d / 'scans_db3', goal=(3.0, 1.0), out=d / 'b')
    assert a.scans_processed == b.scans_processed == 15 and b.scans_rejected == 0
    assert commands(d / 'a') == commands(d / 'b')
    assert a.modes == b.modes and a.boundaries_per_scan_median == b.boundaries_per_scan_median


def test_cli_parameters_from_a_file_and_p_reach_the_replay(tmp_path, capsys):
    # --params-file (planner_node's section) over the bag's recorded parameters, -p over the
    # file; a whole-number parameter takes a whole number (-p memory_search_steps:=300 was
    # refused as 300.0 before).
    from nav_subgoal.bag.recorder import params_from_custom_data
    from nav_subgoal.cli import main
    path = tmp_path / 'params.yaml'
    path.write_text('planner_node:\n  ros__parameters:\n    strategy: right\n'
                    '    memory_search_steps: 200\n    odom_frame: odom\n')
    out = tmp_path / 'o'
    assert main(['replay', str(BAGS / 'default_world'), '--out', str(out), '--params-file',
                 str(path), '-p', 'memory_search_steps:=300', '-p', 'side_hysteresis_m:=0.1',
                 '--markers-rate', '0']) == 0
    assert 'not used here: odom_frame' in capsys.readouterr()[1]
    with open_bag(out) as bag:
        params = params_from_custom_data(bag.custom_data)
    assert params.strategy == 'right' and params.memory_search_steps == 300
    assert params.side_hysteresis_m == 0.1
    for bad, message in ((['-p', 'memory_search_steps:=2.5'], 'must be a whole number'),
                         (['-p', 'nope:=1'], 'expected NAME:=VALUE'),
                         (['-p', 'memory:=yes'], 'must be true or false'),
                         (['--params-file', str(tmp_path / 'none.yaml')], 'cannot read')):
        assert main(['replay', str(BAGS / 'default_world'), '--no-out', *bad]) == 2
        err = capsys.readouterr()[1]
        assert err.startswith('nav-subgoal replay: error: ') and message in err, err
