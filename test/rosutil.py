"""
Helpers for the ROS tests: node processes on private DDS domains, and a probe node.

Each test gets its own ROS_DOMAIN_ID (by xdist worker, pid and a counter, in 1..100) and
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, for its child processes and for its own rclpy
context, so tests never hear each other or other programs on the machine.
"""
from __future__ import annotations

from contextlib import contextmanager
import itertools
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / 'config' / 'nav_subgoal.yaml'
WORLDS = REPO / 'config' / 'worlds'

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
_counter = itertools.count()


DOMAIN_IDS = 100            # the tests use ROS_DOMAIN_ID 1..100


def _xdist_worker() -> tuple[int, int]:
    """Return (this pytest-xdist worker's index, the number of workers); (0, 1) without xdist."""
    name = os.environ.get('PYTEST_XDIST_WORKER', '')            # 'gw0', 'gw1', ...
    count = int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1'))
    return (int(name[2:]) if name.startswith('gw') else 0), max(count, 1)


def new_domain_id() -> int:
    """Return a domain id in 1..100 that no other test of this run uses at the same time.

    Each pytest-xdist worker has the ids of its own residue modulo the number of workers; within
    them the pid and a counter choose (29 is prime to 100 // n for every n, so a worker's ids
    repeat only after all of them were used).
    """
    index, count = _xdist_worker()
    slots = DOMAIN_IDS // count
    return 1 + index + count * ((os.getpid() * 17 + next(_counter) * 29) % slots)


def ros_env(domain_id: int, extra: dict | None = None) -> dict:
    """Return the environment for a child process on the given domain."""
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1', RCUTILS_COLORIZED_OUTPUT='0')
    env.update(extra or {})
    return env


class NodeProcess:
    """A node started as its own process; output goes to a log file, read with .output()."""

    def __init__(self, command: list[str], domain_id: int, name: str = 'node',
                 env: dict | None = None):
        self.name = name
        self._log = tempfile.NamedTemporaryFile(prefix=f'{name}-', suffix='.log', delete=False)
        self.proc = subprocess.Popen(command, env=ros_env(domain_id, env), stdout=self._log,
                                     stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                     start_new_session=True)

    @classmethod
    def module(cls, module: str, domain_id: int, ros_args: list[str] = (), **kwargs):
        """Start the node of ``module`` through its console script, with ``--ros-args ...``.

        The script is the one ``make setup`` installed beside this interpreter
        (``.venv/bin/planner_node``, ``.venv/bin/fake_laser_node``), as a user starts it.
        """
        script = Path(sys.executable).parent / module.rsplit('.', 1)[-1]
        if not script.exists():
            raise FileNotFoundError(f'console script {script} is not installed (make setup)')
        command = [str(script)]
        if ros_args:
            command += ['--ros-args', *ros_args]
        return cls(command, domain_id, name=module.rsplit('.', 1)[-1], **kwargs)

    def output(self) -> str:
        """Return everything the process printed so far."""
        return Path(self._log.name).read_text(errors='replace')

    def alive(self) -> bool:
        """Return True while the process runs."""
        return self.proc.poll() is None

    def stop(self, sig: int = signal.SIGINT, timeout_s: float = 5.0) -> int | None:
        """Send sig, wait, then kill; return the exit code."""
        if self.proc.poll() is None:
            try:
                self.proc.send_signal(sig)
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5.0)
        self._log.close()
        return self.proc.returncode

    def kill(self) -> None:
        """Kill the process at once (SIGKILL): no clean-up of its own."""
        self.stop(signal.SIGKILL)


def node_args(*params: str, params_file: Path = CONFIG) -> list[str]:
    """Return --ros-args for a node: the shipped YAML and ``-p name:=value`` overrides."""
    args = ['--params-file', str(params_file)]
    for p in params:
        args += ['-p', p]
    return args


class Probe:
    """The test's own node on the test's domain, with helpers to wait for messages."""

    def __init__(self, node, executor):
        self.node = node
        self.executor = executor

    def spin_for(self, seconds: float) -> None:
        """Process callbacks for a while."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.01, max(0.0, end - time.monotonic())))

    def spin_until(self, predicate, timeout_s: float, step=None) -> bool:
        """Process callbacks until predicate() is true (then True) or the timeout (False)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if predicate():
                return True
            if step is not None:
                step()
            self.executor.spin_once(timeout_sec=0.01)
        return bool(predicate())

    def collect(self, msg_type, topic: str, qos=10) -> list:
        """Subscribe and return the list the messages are appended to, as (t_monotonic, msg)."""
        received: list = []
        self.node.create_subscription(msg_type, topic,
                                      lambda m: received.append((time.monotonic(), m)), qos)
        return received

    def spin_until_active(self, timeout_s: float = 20.0) -> tuple[bool, list]:
        """Collect planner_node/status until the newest says the run is active.

        Returns (whether it did within the timeout, the (t, String) messages received).
        """
        from std_msgs.msg import String
        status = self.collect(String, 'planner_node/status', 10)

        def active() -> bool:
            return bool(status) and json.loads(status[-1][1].data)['outcome'] == 'active'
        return self.spin_until(active, timeout_s), status


@contextmanager
def probe(domain_id: int, name: str = 'test_probe'):
    """Yield a Probe on the given domain; its context is shut down afterwards."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(name, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        yield Probe(node, executor)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


class SensorFeeder:
    """Publishes scans (best effort, sensor-data QoS) and odometry from the probe node.

    The scans are ray-cast by the simulator's laser model in ``world`` from ``pose``, which
    stays where the test puts it (the robot does not move): the planner keeps commanding.
    """

    def __init__(self, probe: Probe, world, pose, *, scan_hz: float = 40.0,
                 odom_hz: float = 50.0, beams: int = 360):
        from nav_msgs.msg import Odometry
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import LaserScan as LaserScanMsg

        from nav_subgoal.ros import conversions as conv
        from nav_subgoal.sim.laser import LaserModel, LaserSettings
        self.conv = conv
        self.node = probe.node
        self.world, self.pose = world, pose
        self.laser = LaserModel(LaserSettings(beams=beams), seed=0)
        self.scan_pub = self.node.create_publisher(LaserScanMsg, 'scan', qos_profile_sensor_data)
        self.odom_pub = self.node.create_publisher(Odometry, 'odom', 10)
        self.scans_sent = 0
        self.last_scan_t = None
        self.mangle = None            # optional function(msg) -> msg, for malformed scans
        self.mangle_odom = None       # optional function(msg) -> msg, for odometry faults
        self.odom_stamp_offset_s = 0.0  # odometry stamped this much off the node's clock
        self.scan_timer = self.node.create_timer(1.0 / scan_hz, self._scan)
        self.odom_timer = self.node.create_timer(1.0 / odom_hz, self._odom)

    def _scan(self) -> None:
        stamp = self.node.get_clock().now().to_msg()
        scan = self.laser.scan(self.world, self.pose, self.conv.stamp_to_s(stamp))
        msg = self.conv.scan_to_msg(scan, stamp, 'laser')
        if self.mangle is not None:
            msg = self.mangle(msg)
        self.scan_pub.publish(msg)
        self.scans_sent += 1
        self.last_scan_t = time.monotonic()

    def _odom(self) -> None:
        from nav_subgoal.planner.types import VelocityCommand
        now_s = self.node.get_clock().now().nanoseconds * 1e-9
        stamp = self.conv.s_to_stamp(now_s + self.odom_stamp_offset_s)
        msg = self.conv.odometry_msg(self.pose, VelocityCommand(), stamp)
        if self.mangle_odom is not None:
            msg = self.mangle_odom(msg)
        self.odom_pub.publish(msg)

    def stop_scans(self) -> None:
        """Stop publishing scans (odometry goes on)."""
        self.scan_timer.cancel()

    def stop_odom(self) -> None:
        """Stop publishing odometry (scans go on)."""
        self.odom_timer.cancel()

    def start_odom(self, odom_hz: float = 50.0) -> None:
        """Publish odometry again."""
        self.odom_timer = self.node.create_timer(1.0 / odom_hz, self._odom)


def odom_speed(msg) -> float:
    """Return |v| + |w| of a nav_msgs/Odometry: 0.0 when the robot stands still."""
    return abs(msg.twist.twist.linear.x) + abs(msg.twist.twist.angular.z)


def standstill_stamps(odom: list, after_s: float) -> list[float]:
    """Return the stamps (s) of the collected odometry after ``after_s`` that say standstill.

    Timed by the publisher's stamps (its system clock), not by when the probe got them: a CI
    run under load delivered odometry more than 2 s late.
    """
    from nav_subgoal.ros import conversions as conv
    stamps = [(conv.stamp_to_s(m.header.stamp), m) for _t, m in odom]
    return [s for s, m in stamps if s > after_s and odom_speed(m) == 0.0]


def moving(cmds: list) -> bool:
    """Return True if any of the (time, Twist) pairs commands motion."""
    return any(abs(m.linear.x) > 1e-3 or abs(m.angular.z) > 1e-3 for _t, m in cmds)


def stamped_commands(received: list) -> list[tuple[float, object]]:
    """Return collected TwistStamped messages as (header stamp in s, Twist) pairs."""
    from nav_subgoal.ros import conversions as conv
    return [(conv.stamp_to_s(m.header.stamp), m.twist) for _t, m in received]


def stop_after_motion(commands: list) -> tuple[float, float]:
    """Return the stamps (s) of the last moving command and of the first stop after it.

    For stamped_commands of planner_node: a command answering a scan carries that scan's
    stamp, a stop sent by the watchdog the planner's clock when it decided. So their difference
    is the planner's own delay, not the probe's (a CI run under load received a stop 0.99 s
    after the last scan).
    """
    last = max(k for k, c in enumerate(commands) if moving([c]))
    stop = next(s for s, twist in commands[last + 1:] if not moving([(s, twist)]))
    return commands[last][0], stop


SERVICE_SETTLE_S = 0.5   # s, spun after the server is seen, before the first request


def call_service(probe: Probe, srv_type, name: str, request, timeout_s: float = 5.0,
                 idempotent: bool = False):
    """Call a service from the probe and return the response (AssertionError if none).

    A client can see the server before the server's response writer has matched the client's
    reader, and the response of a request sent then is lost (ros2/rmw_fastrtps#238,
    ros2/rmw_cyclonedds#74; one CI run here: get_parameters did not answer in 5 s). So the
    probe spins SERVICE_SETTLE_S first, and a request that may be repeated (``idempotent``,
    e.g. get/set_parameters) is sent again, up to three times within ``timeout_s``.
    """
    client = probe.node.create_client(srv_type, name)
    assert probe.spin_until(client.service_is_ready, timeout_s), f'{name} not available'
    probe.spin_for(SERVICE_SETTLE_S)
    tries = 3 if idempotent else 1
    for _ in range(tries):
        future = client.call_async(request)
        if probe.spin_until(future.done, timeout_s / tries):
            return future.result()
    raise AssertionError(f'{name} did not answer')


def goal_msg(x: float, y: float, frame: str = 'odom'):
    """Return a PoseStamped goal."""
    from geometry_msgs.msg import PoseStamped
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y = float(x), float(y)
    msg.pose.orientation.w = 1.0
    return msg


def publish_until(probe: Probe, publisher, msg, predicate, timeout_s: float = 10.0,
                  period_s: float = 0.5) -> bool:
    """Publish msg every period_s (once a subscriber matched) until predicate() holds."""
    next_t = [0.0]

    def step():
        now = time.monotonic()
        if publisher.get_subscription_count() and now >= next_t[0]:
            publisher.publish(msg)
            next_t[0] = now + period_s
    return probe.spin_until(predicate, timeout_s, step=step)
