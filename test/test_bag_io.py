"""Bags we write are rosbag2 bags that rosbags reads and rclpy decodes; bad bags fail clearly."""
import json
import math
import os
from pathlib import Path
import shutil
import subprocess
import sys

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader
import yaml

from bagutil import BAGS, scan_dict, sim_bag, tmp_dir, wall_ranges, write_mcap_ros2
from nav_subgoal.bag.recorder import RunRecorder
from nav_subgoal.ros.player import message_class
from nav_subgoal.storage.reader import BagError, open_bag
from nav_subgoal.storage.writer import BagWriter
from nav_subgoal.planner.types import LaserScan, Mode, NavigatorOutput, Pose2D, VelocityCommand

TOPICS = {'/scan': 'sensor_msgs/msg/LaserScan', '/odom': 'nav_msgs/msg/Odometry',
          '/cmd_vel': 'geometry_msgs/msg/Twist', '/goal_pose': 'geometry_msgs/msg/PoseStamped',
          '/planner_node/status': 'std_msgs/msg/String',
          '/planner_node/markers': 'visualization_msgs/msg/MarkerArray'}


def test_recorded_bag_is_rosbag2_with_jazzy_definitions_and_rclpy_payloads():
    bag = sim_bag()
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['storage_identifier'] == 'mcap' and meta['version'] == 9
    assert meta['ros_distro'] == 'jazzy'
    assert meta['relative_file_paths'] == [f'{bag.name}_0.mcap']
    assert (bag / f'{bag.name}_0.mcap').exists()
    qos = {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles']
           for t in meta['topics_with_message_count']}
    assert qos['/scan'][0]['reliability'] == 'best_effort'
    assert qos['/odom'][0]['reliability'] == 'reliable'
    with Reader(bag) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for topic, msgtype in TOPICS.items():
            assert types[topic] == msgtype
        defs = {c.topic: c.msgdef.data for c in reader.connections}
        assert 'float32[] ranges' in defs['/scan'] and 'MSG: std_msgs/Header' in defs['/scan']
        assert all(c.digest.startswith('RIHS01_') for c in reader.connections)
        seen = dict.fromkeys(TOPICS, 0)
        for conn, t, data in reader.messages():
            if conn.topic not in TOPICS:
                continue
            msg = deserialize_message(bytes(data), message_class(conn.msgtype))
            seen[conn.topic] += 1
            if conn.topic == '/scan':
                assert msg.header.frame_id == 'laser' and len(msg.ranges) == 400
                assert abs((msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
                           - (t * 1e-9 - 0.001)) < 1e-6   # logged 1 ms after its stamp
            elif conn.topic == '/planner_node/status':
                assert json.loads(msg.data)['mode'] in {m.value for m in Mode}
            elif conn.topic == '/planner_node/markers':
                assert msg.markers[0].action == 3     # DELETEALL first
    assert all(seen.values()), seen


def test_recorded_bag_is_read_by_the_mcap_tools_with_its_embedded_definitions():
    """The .mcap alone: ros2 profile, ros2msg schemas, cdr channels with QoS and type hash."""
    from mcap.reader import make_reader, NonSeekingReader
    from mcap_ros2.decoder import DecoderFactory
    bag = sim_bag()
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    hashes = {t['topic_metadata']['name']: t['topic_metadata']['type_description_hash']
              for t in meta['topics_with_message_count']}
    path = bag / meta['relative_file_paths'][0]
    with open(path, 'rb') as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        channels = {c.topic: c for c in summary.channels.values()}
        for topic, msgtype in TOPICS.items():
            channel = channels[topic]
            schema = summary.schemas[channel.schema_id]
            assert (schema.name, schema.encoding, channel.message_encoding) == \
                (msgtype, 'ros2msg', 'cdr')
            assert channel.metadata['topic_type_hash'] == hashes[topic]
            assert summary.statistics.channel_message_counts[channel.id] == counts[topic]
        scan_qos = yaml.safe_load(channels['/scan'].metadata['offered_qos_profiles'])
        assert scan_qos[0]['reliability'] == 'best_effort' and scan_qos[0]['depth'] == 5
        assert summary.statistics.message_count == meta['message_count']
        assert all(c.compression == 'zstd' for c in summary.chunk_indexes)
        first = {}
        for _schema, channel, _message, ros_msg in reader.iter_decoded_messages():
            first.setdefault(channel.topic, ros_msg)
        assert len(first['/scan'].ranges) == 400 and first['/scan'].header.frame_id == 'laser'
        assert first['/planner_node/markers'].markers[0].action == 3
        records = [m for m in reader.iter_metadata() if m.name == 'rosbag2']
    inside = yaml.safe_load(records[0].metadata['serialized_metadata'])
    assert inside['custom_data'] == meta['custom_data']
    with open(path, 'rb') as f:         # the whole file, record by record, CRCs checked
        assert sum(1 for _ in NonSeekingReader(f, validate_crcs=True).iter_messages()) == \
            meta['message_count']


def test_copied_topic_keeps_a_definition_the_jazzy_store_does_not_know(tmp_path):
    definition = 'int32 count\nstring label\n'
    with BagWriter(tmp_path / 'custom') as w:
        w.add_topic('/thing', 'my_pkg/msg/Thing', msgdef=definition)
        w.write('/thing', 5, b'\x00\x01\x00\x00' + (7).to_bytes(4, 'little')
                + (3).to_bytes(4, 'little') + b'ab\x00')
        w.add_topic('/cmd_vel', 'geometry_msgs/msg/Twist', msgdef=None)
        with pytest.raises(ValueError, match='not a Jazzy message type'):
            w.add_topic('/other', 'my_pkg/msg/Other')
        with pytest.raises(ValueError, match='not a geometry_msgs/msg/String'):
            w.add_topic('/cmd_vel', 'geometry_msgs/msg/String')
    with open_bag(tmp_path / 'custom') as bag:
        assert bag.topics['/thing'].msgdef == definition
        assert bag.topics['/cmd_vel'].digest.startswith('RIHS01_')
        msg = bag.decode(next(bag.messages(['/thing'])))
    assert (msg.count, msg.label) == (7, 'ab')


def test_run_recorder_api_round_trips_through_rclpy(tmp_path):
    scan = LaserScan(-math.pi / 2, math.pi / 360, 0.05, 8.0,
                     np.r_[np.full(180, 2.5), np.full(181, np.inf)], stamp_s=1.5)
    out = NavigatorOutput(Mode.MOVING_TO_GOAL, VelocityCommand(0.2, -0.1), 'testing')
    with RunRecorder(tmp_path / 'run', markers_rate_hz=10.0) as rec:
        rec.goal(1.0, (3.0, 4.0))
        rec.odom(1.5, Pose2D(1.0, 2.0, 0.5), VelocityCommand(0.2, -0.1))
        msg = rec.scan(1.5, scan)
        rec.cmd_vel(1.5, out.command)
        rec.planner_output(1.5, out)
    assert msg.ranges[0] == np.float32(2.5) and math.isinf(msg.ranges[-1])
    with open_bag(tmp_path / 'run') as bag:
        got = {m.topic: bag.decode(m) for m in bag.messages()}
    assert got['/odom'].pose.pose.position.y == 2.0
    assert got['/cmd_vel'].linear.x == 0.2 and got['/cmd_vel'].angular.z == -0.1
    assert json.loads(got['/planner_node/status'].data)['goal'] == [3.0, 4.0]
    assert got['/scan'].header.stamp.sec == 1 and got['/scan'].header.stamp.nanosec == 5e8
    assert not list(tmp_path.glob('.*partial*'))


def test_writer_leaves_nothing_behind_on_error_and_refuses_to_overwrite(tmp_path):
    dest = tmp_path / 'out'
    with pytest.raises(RuntimeError):
        with BagWriter(dest) as w:
            w.add_topic('/cmd_vel', 'geometry_msgs/msg/Twist')
            w.write('/cmd_vel', 1, b'\x00\x01\x00\x00' + bytes(48))
            assert any(p.name.startswith('.out.partial') for p in tmp_path.iterdir())
            raise RuntimeError('interrupted')
    assert list(tmp_path.iterdir()) == []
    dest.mkdir()
    with pytest.raises(BagError, match='exists already'):
        BagWriter(dest)


def test_single_mcap_from_the_mcap_ros2_writer_is_read(tmp_path):
    inc = math.pi / 360
    scans = [(0.1 * k, scan_dict(0.1 * k, wall_ranges(361, -math.pi / 2, inc, 2.0, 4.0, False),
                                 -math.pi / 2, inc, 4.0)) for k in range(5)]
    path = write_mcap_ros2(tmp_path / 'other.mcap', scans)
    with open_bag(path) as bag:
        assert bag.topics['/scan'].count == 5
        assert bag.scan_topic() == '/scan'
        msgs = [bag.decode(m) for m in bag.messages()]
    assert len(msgs[0].ranges) == 361 and msgs[0].ranges[0] == np.float32(4.0)


def test_single_mcap_of_ours_keeps_its_metadata():
    bag = sim_bag()
    single = tmp_dir() / 'single.mcap'
    shutil.copyfile(bag / f'{bag.name}_0.mcap', single)
    with open_bag(single) as b:
        assert b.ros_distro == 'jazzy'
        assert 'nav_subgoal.planner.params' in b.custom_data
        assert b.custom_data == open_bag(bag).custom_data


def test_shipped_bags_open():
    for name in ('default_world', 'u_trap_sick180.mcap'):
        with open_bag(BAGS / name) as bag:
            assert bag.scan_topic() == '/scan'
            assert bag.topics['/scan'].count > 100
            assert '/scan' in bag.describe()
    total = sum(f.stat().st_size for f in BAGS.rglob('*') if f.is_file())
    assert total < 5e6


# --------------------------------------------------------------------------- bad bags


def _cli(*args, cwd=None):
    env = dict(os.environ, PYTHONWARNINGS='ignore')
    return subprocess.run([sys.executable, '-m', 'nav_subgoal.cli', 'replay', *map(str, args)],
                          capture_output=True, text=True, env=env, timeout=60, cwd=cwd)


def _check_bad(path: Path, *fragments: str, out: Path):
    result = _cli(path, '--out', out)
    assert result.returncode != 0
    assert 'Traceback' not in result.stderr
    line = result.stderr.strip()
    assert len(line.splitlines()) == 1, line
    assert str(path) in line, line
    for fragment in fragments:
        assert fragment in line, line
    assert not out.exists()
    assert not [p for p in out.parent.iterdir() if 'partial' in p.name]


def _bad_copy(name: str) -> Path:
    d = tmp_dir()
    src = sim_bag()
    dst = d / name
    shutil.copyfile(src / f'{src.name}_0.mcap', dst)
    return dst


def test_missing_bag():
    d = tmp_dir()
    _check_bad(d / 'nope', 'no such file or directory', out=d / 'out')


def test_truncated_bag():
    path = _bad_copy('truncated.mcap')
    data = path.read_bytes()
    path.write_bytes(data[:len(data) // 2])
    _check_bad(path, 'truncated', out=path.parent / 'out')


def test_truncated_bag_directory():
    d = tmp_dir()
    shutil.copytree(sim_bag(), d / 'bag')
    mcap = next((d / 'bag').glob('*.mcap'))
    mcap.write_bytes(mcap.read_bytes()[:5000])
    _check_bad(d / 'bag', 'truncated', out=d / 'out')


@pytest.mark.parametrize('where', ['start', 'index'])
def test_corrupt_bag(where):
    path = _bad_copy(f'corrupt_{where}.mcap')
    data = bytearray(path.read_bytes())
    at = 0 if where == 'start' else len(data) - 300
    data[at:at + 100] = bytes(range(7, 107))
    path.write_bytes(bytes(data))
    _check_bad(path, 'corrupt', out=path.parent / 'out')


def test_empty_file():
    d = tmp_dir()
    (d / 'empty.mcap').write_bytes(b'')
    _check_bad(d / 'empty.mcap', 'empty', out=d / 'out')


def test_not_a_bag():
    d = tmp_dir()
    (d / 'notes.txt').write_text('hello')
    _check_bad(d / 'notes.txt', 'not a bag', out=d / 'out')
    (d / 'dir').mkdir()
    _check_bad(d / 'dir', 'no metadata.yaml', out=d / 'out')


def test_bag_without_laserscan_topic():
    d = tmp_dir()
    path = write_mcap_ros2(d / 'noscan.mcap', [], extra=[
        ('/chatter', 'std_msgs/msg/String', 0.1 * k, {'data': f'hello {k}'}) for k in range(3)])
    _check_bad(path, 'no sensor_msgs/msg/LaserScan topic', '/chatter', out=d / 'out')


def test_undecodable_scan_messages():
    d = tmp_dir()
    with BagWriter(d / 'garbage') as w:
        w.add_topic('/scan', 'sensor_msgs/msg/LaserScan', qos='sensor')
        for k in range(3):
            w.write('/scan', k * 100_000_000, b'\x00\x01\x00\x00' + b'\xff' * 11)
    _check_bad(d / 'garbage', "on '/scan'", 'does not decode', out=d / 'out')


def test_corrupt_chunk_part_way_leaves_no_output():
    from mcap.reader import make_reader
    d = tmp_dir()
    shutil.copytree(BAGS / 'default_world', d / 'bag')
    mcap = next((d / 'bag').glob('*.mcap'))
    with open(mcap, 'rb') as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert len(chunks) >= 2
    data = bytearray(mcap.read_bytes())
    second = chunks[1].chunk_start_offset
    at = second + 9 + 8 + 8 + 8 + 4 + 4 + 4 + 8 + 20       # inside its compressed records
    data[at:at + 64] = b'\xa5' * 64
    mcap.write_bytes(bytes(data))
    _check_bad(d / 'bag', 'corrupt bag: reading failed after', out=d / 'out')
