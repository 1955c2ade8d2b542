"""
Replay of a bag through DDS, like ``ros2 bag play``: recorded payloads with their recorded timing.

:class:`BagPlayer` is given an rclpy node and publishes the chosen topics of a bag from a
thread: each message at its log time (relative to the bag's start, scaled by ``rate``), as
the recorded CDR bytes, so header stamps are the recorded ones. Options: rate factor, loop,
start offset, ``/clock`` (rosgraph_msgs/Clock with the bag time, for nodes with
use_sim_time), the topics to take (and ``remap`` of their names, e.g. ``{'/scan': 'scan'}``
for a node's namespace), and waiting for subscribers before the first message.
QoS: LaserScan topics use sensor-data QoS; topics recorded as transient local are latched;
the others are reliable, depth 10.

It belongs to the ROS side (it publishes on an rclpy node) and reads the bag through
nav_subgoal.storage, below it, so fake_laser_node's replay mode needs nothing of the bag tools.

As its own process (a small player node)::

    python -m nav_subgoal.ros.player BAG [--rate R] [--loop] [--start-offset S] [--clock]
        [--topics /scan /odom /goal_pose] [--wait-for-subscribers S]
"""
from __future__ import annotations

import argparse
import importlib
from pathlib import Path
import sys
import threading
import time
from typing import Sequence

from nav_subgoal.storage.reader import BagError, LASER_SCAN, open_bag

DEFAULT_TOPICS = ('/scan', '/odom')


def message_class(msgtype: str):
    """Return the rclpy message class of 'pkg/msg/Name'; BagError-free ValueError if missing."""
    pkg, _, name = msgtype.rpartition('/')
    module = pkg.replace('/', '.')
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError):
        raise ValueError(f'message type {msgtype} is not installed') from None


def _latched(info) -> bool:
    return any(getattr(q.durability, 'name', '') == 'TRANSIENT_LOCAL' for q in info.qos)


class BagPlayer:
    """Publish a bag's topics on a node with their recorded timing (see the module doc)."""

    def __init__(self, node, bag_path: Path | str, *, rate: float = 1.0, loop: bool = False,
                 start_offset_s: float = 0.0, publish_clock: bool = False,
                 topics: Sequence[str] = DEFAULT_TOPICS, clock_rate_hz: float = 100.0,
                 wait_for_subscribers_s: float = 0.0, remap: dict[str, str] | None = None):
        from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
        if not rate > 0:
            raise ValueError(f'rate: must be > 0, got {rate!r}')
        if start_offset_s < 0:
            raise ValueError(f'start_offset_s: must be >= 0, got {start_offset_s!r}')
        self.node = node
        self.path = Path(bag_path)
        self.rate, self.loop = float(rate), bool(loop)
        self.start_offset_ns = int(start_offset_s * 1e9)
        self.clock_period_s = 1.0 / clock_rate_hz if clock_rate_hz > 0 else 0.0
        self.wait_for_subscribers_s = float(wait_for_subscribers_s)
        self._bag = open_bag(self.path)
        missing = [t for t in topics if t not in self._bag.topics]
        if missing or not topics:
            self._bag.close()
            raise BagError(self.path, f'no topic {", ".join(missing) or "given"} in the bag '
                                      f'(topics: {", ".join(sorted(self._bag.topics))})')
        self.topics = list(topics)
        self._publishers = {}
        for topic in self.topics:
            info = self._bag.topics[topic]
            if info.msgtype == LASER_SCAN:
                qos = qos_profile_sensor_data
            elif _latched(info):
                qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
            else:
                qos = QoSProfile(depth=10)
            name = (remap or {}).get(topic, topic)
            self._publishers[topic] = node.create_publisher(message_class(info.msgtype),
                                                            name, qos)
        self._clock_pub = None
        if publish_clock:
            from rosgraph_msgs.msg import Clock
            self._clock_pub = node.create_publisher(Clock, '/clock', QoSProfile(depth=1))
        self.published: dict[str, int] = dict.fromkeys(self.topics, 0)
        self.loops_done = 0
        self._stop = threading.Event()
        self._done = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None

    # -- control -------------------------------------------------------------------------
    def start(self) -> 'BagPlayer':
        """Start publishing in a background thread."""
        self._thread = threading.Thread(target=self._run, name='bag_player', daemon=True)
        self._thread.start()
        return self

    @property
    def done(self) -> bool:
        """Return True when the bag has been played (never with loop, unless stopped)."""
        return self._done.is_set()

    def wait(self, timeout_s: float | None = None) -> bool:
        """Wait until the playback ends; return True if it did."""
        return self._done.wait(timeout_s)

    def stop(self) -> None:
        """Stop publishing and close the bag."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(5.0)
        self._bag.close()

    # -- playback ------------------------------------------------------------------------
    def _publish_clock(self, bag_ns: int) -> None:
        from rosgraph_msgs.msg import Clock

        from nav_subgoal.ros.conversions import s_to_stamp
        self._clock_pub.publish(Clock(clock=s_to_stamp(bag_ns * 1e-9)))

    def _wait_until(self, wall_target: float, wall0: float, bag0_ns: int) -> bool:
        """Sleep until a wall time, publishing /clock meanwhile; False when stopped."""
        while True:
            now = time.monotonic()
            if self._clock_pub is not None:
                self._publish_clock(bag0_ns + int((now - wall0) * self.rate * 1e9))
            left = wall_target - now
            if left <= 0:
                return not self._stop.is_set()
            step = min(left, self.clock_period_s) if self._clock_pub is not None else left
            if self._stop.wait(step):
                return False

    def _wait_for_subscribers(self) -> None:
        end = time.monotonic() + self.wait_for_subscribers_s
        while time.monotonic() < end and not self._stop.is_set():
            if all(p.get_subscription_count() > 0 for p in self._publishers.values()):
                time.sleep(0.2)     # let the subscribers' side of discovery settle too
                return
            time.sleep(0.02)

    def _run(self) -> None:
        try:
            if self.wait_for_subscribers_s > 0:
                self._wait_for_subscribers()
            while not self._stop.is_set():
                bag0 = self._bag.start_ns + self.start_offset_ns
                wall0 = time.monotonic()
                for m in self._bag.messages(self.topics):
                    if m.log_time_ns < bag0:
                        continue
                    target = wall0 + (m.log_time_ns - bag0) * 1e-9 / self.rate
                    if not self._wait_until(target, wall0, bag0):
                        return
                    self._publishers[m.topic].publish(bytes(m.data))
                    self.published[m.topic] += 1
                self.loops_done += 1
                if not self.loop:
                    break
        except BaseException as error:  # noqa: BLE001 - reported through .error
            self.error = error
        finally:
            self._done.set()


def main(argv: list[str] | None = None) -> int:
    """Play a bag from a small node of its own, until it ends (or Ctrl-C with --loop)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    parser = argparse.ArgumentParser(prog='python -m nav_subgoal.ros.player',
                                     description='Publish a bag like ros2 bag play.')
    parser.add_argument('bag', type=Path)
    parser.add_argument('--rate', type=float, default=1.0)
    parser.add_argument('--loop', action='store_true')
    parser.add_argument('--start-offset', type=float, default=0.0, metavar='S')
    parser.add_argument('--clock', action='store_true', help='publish /clock (bag time)')
    parser.add_argument('--topics', nargs='+', default=list(DEFAULT_TOPICS))
    parser.add_argument('--wait-for-subscribers', type=float, default=0.0, metavar='S',
                        help='wait up to S seconds for a subscriber on every topic')
    parser.add_argument('--node-name', default='bag_player')
    args, ros_args = parser.parse_known_args(argv)
    rclpy.init(args=[sys.argv[0], *ros_args], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(args.node_name)
    player = None
    try:
        player = BagPlayer(node, args.bag, rate=args.rate, loop=args.loop,
                           start_offset_s=args.start_offset, publish_clock=args.clock,
                           topics=args.topics,
                           wait_for_subscribers_s=args.wait_for_subscribers).start()
        while not player.wait(0.1):
            pass
        if player.error is not None:
            raise player.error
        node.get_logger().info(f'played {args.bag}: {player.published}')
        time.sleep(0.2)       # let the last reliable messages go out
        return 0
    except KeyboardInterrupt:
        return 130
    except (ValueError, OSError) as error:
        print(f'bag_player: error: {error}', file=sys.stderr)
        return 2
    finally:
        if player is not None:
            player.stop()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
