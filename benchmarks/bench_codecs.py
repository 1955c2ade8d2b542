"""
CDR codecs: the libraries' (rosbags, rclpy) against the one hand-made encoder left, per message.

For every message type the bag tools and planner_node decode or encode on a path a user waits
on (offline replay, sim recording, the node's ~/markers), the best of ``--repeat`` timings of:

- decoding: rosbags' ``Typestore.deserialize_cdr`` (what nav_subgoal.storage uses) and rclpy's
  ``deserialize_message``, for a 1080-beam LaserScan, an Odometry and a PoseStamped;
- encoding from the core's values: building the message and serialising it with rosbags
  (``serialize_cdr``) or rclpy (``serialize_message``), for a Twist (cmd_vel) and a String
  (the status line); and for the planner's MarkerArray of a 1080-beam scan (u_trap, the first
  blocked cycle: obstacle points, uncertainty, boundaries, exits) against the hand-made
  encoder ``nav_subgoal.ros.markers.markers_cdr``.

Hand-made decoders for LaserScan, Odometry and PoseStamped and encoders for Twist and String
were measured with this script (commit 78cca81) and removed: rosbags decodes as fast (1.0-1.3x)
and the encoders saved 1-2 us of a replay scan's ~430 us.

    .venv/bin/python benchmarks/bench_codecs.py [--repeat 5] [--json FILE]
"""
from __future__ import annotations

import argparse
import array
import json
import math
from pathlib import Path
import sys
import timeit

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message

REPO = Path(__file__).resolve().parents[1]


def best_us(fn, repeat: int, budget_s: float = 0.2) -> float:
    """Return the best time of one call of fn, microseconds (timeit, best of repeat)."""
    number = max(1, int(budget_s / max(timeit.timeit(fn, number=1), 1e-7) / repeat))
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6


def decode_cases():
    """Return (name, msgtype, rclpy class, CDR bytes) of the messages replay decodes."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import LaserScan
    scan = LaserScan()
    scan.header.frame_id = 'laser'
    scan.angle_min, scan.angle_increment = -math.pi, 2.0 * math.pi / 1080
    scan.angle_max = scan.angle_min + 1079 * scan.angle_increment
    scan.range_min, scan.range_max = 0.05, 10.0
    ranges = np.random.default_rng(0).uniform(0.1, 10.0, 1080).astype(np.float32)
    scan.ranges = array.array('f', ranges.tobytes())
    odom = Odometry()
    odom.header.frame_id, odom.child_frame_id = 'odom', 'base_link'
    odom.pose.pose.position.x, odom.pose.pose.orientation.w = 1.5, 1.0
    goal = PoseStamped()
    goal.header.frame_id = 'odom'
    goal.pose.position.x, goal.pose.orientation.w = 3.0, 1.0
    return [('LaserScan (1080 beams)', 'sensor_msgs/msg/LaserScan', LaserScan,
             serialize_message(scan)),
            ('Odometry', 'nav_msgs/msg/Odometry', Odometry, serialize_message(odom)),
            ('PoseStamped', 'geometry_msgs/msg/PoseStamped', PoseStamped,
             serialize_message(goal))]


def marker_scene():
    """Return the navigator output and pose of u_trap's first blocked cycle at 1080 beams."""
    from nav_subgoal.sim.runner import laser_for_world, params_for_world, run_closed_loop
    from nav_subgoal.sim.world import load_world
    world = load_world(REPO / 'config' / 'worlds' / 'u_trap.yaml')
    run = run_closed_loop(world, params_for_world(world), laser_for_world(world, beams=1080),
                          max_time_s=20.0)
    snap = run.snapshots['first_blocked']
    return snap.output, snap.pose


def main(argv: list[str] | None = None) -> int:
    """Run the measurements and print one line per codec."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--repeat', type=int, default=5, help='timings of each case (best kept)')
    parser.add_argument('--json', default=None, help='also write the figures to this file')
    args = parser.parse_args(argv)
    from geometry_msgs.msg import Twist
    from std_msgs.msg import String
    from visualization_msgs.msg import MarkerArray

    from nav_subgoal.planner.types import VelocityCommand
    from nav_subgoal.storage.reader import typestore
    from nav_subgoal.ros.conversions import s_to_stamp
    from nav_subgoal.ros.markers import markers_cdr, markers_from_output, planner_markers
    store = typestore()
    rows = []
    for name, msgtype, cls, data in decode_cases():
        rows.append(('decode', name, len(data), {
            'rosbags': best_us(lambda: store.deserialize_cdr(data, msgtype), args.repeat),
            'rclpy': best_us(lambda: deserialize_message(data, cls), args.repeat),
            'hand': None}))

    cmd = VelocityCommand(0.3, -0.2)
    vector3 = store.types['geometry_msgs/msg/Vector3']
    twist_t = store.types['geometry_msgs/msg/Twist']

    def twist_rosbags():
        return store.serialize_cdr(twist_t(linear=vector3(x=cmd.linear_mps, y=0.0, z=0.0),
                                           angular=vector3(x=0.0, y=0.0, z=cmd.angular_radps)),
                                   'geometry_msgs/msg/Twist')

    def twist_rclpy():
        msg = Twist()
        msg.linear.x, msg.angular.z = cmd.linear_mps, cmd.angular_radps
        return serialize_message(msg)
    rows.append(('encode', 'Twist', len(twist_rclpy()), {
        'rosbags': best_us(twist_rosbags, args.repeat),
        'rclpy': best_us(twist_rclpy, args.repeat), 'hand': None}))
    text = json.dumps({'mode': 'moving_to_goal', 'outcome': 'active', 'reason': '',
                       'd_min_m': 0.84, 'distance_to_goal_m': 3.2, 'goal': [4.0, 0.0],
                       'subgoal': [1.2, 0.4], 'cmd': [0.4, 0.1], 'stamp': 12.3})
    string_t = store.types['std_msgs/msg/String']
    rows.append(('encode', 'String (status line)', len(serialize_message(String(data=text))), {
        'rosbags': best_us(lambda: store.serialize_cdr(string_t(data=text),
                                                       'std_msgs/msg/String'), args.repeat),
        'rclpy': best_us(lambda: serialize_message(String(data=text)), args.repeat),
        'hand': None}))

    output, pose = marker_scene()
    kwargs = dict(pose=pose, radius_m=0.13, goal_xy=(8.5, 4.0))
    data = markers_cdr(planner_markers(output, **kwargs), stamp_ns=12_300_000_000)
    as_rosbags = store.deserialize_cdr(data, 'visualization_msgs/msg/MarkerArray')
    assert deserialize_message(data, MarkerArray) is not None
    rows.append(('encode', f'MarkerArray ({len(output.opf.points_xy)} points, '
                           f'{output.obf.count} boundaries)', len(data), {
        'rosbags': best_us(lambda: store.serialize_cdr(
            as_rosbags, 'visualization_msgs/msg/MarkerArray'), args.repeat),
        'rclpy': best_us(lambda: serialize_message(markers_from_output(
            output, stamp=s_to_stamp(12.3), **kwargs)), args.repeat),
        'hand': best_us(lambda: markers_cdr(planner_markers(output, **kwargs),
                                            stamp_ns=12_300_000_000), args.repeat)}))

    print(f'{"":6} {"message":<40} {"bytes":>7} {"rosbags us":>11} {"rclpy us":>10} '
          f'{"hand us":>9} {"best library / hand":>20}')
    figures = []
    for kind, name, size, t in rows:
        lib = min(t['rosbags'], t['rclpy'])
        ratio = f'{lib / t["hand"]:.1f}x' if t['hand'] else '-'
        hand = f'{t["hand"]:9.2f}' if t['hand'] else f'{"-":>9}'
        print(f'{kind:6} {name:<40} {size:>7} {t["rosbags"]:>11.2f} {t["rclpy"]:>10.2f} '
              f'{hand} {ratio:>20}')
        figures.append({'kind': kind, 'message': name, 'bytes': size,
                        **{k: (round(v, 3) if v is not None else None) for k, v in t.items()}})
    print('MarkerArray: hand = planner_markers (the one description) + markers_cdr; rclpy = '
          'planner_markers + the rclpy message + serialize_message; rosbags = serialising a '
          'ready rosbags message only (building its Point objects costs more).')
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
