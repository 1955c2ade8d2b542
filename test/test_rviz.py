"""config/nav_subgoal.rviz shows what the nodes publish, and its goal tool talks to the planner.

The file is parsed as YAML (as rviz2 reads it). Then planner_node and fake_laser_node run as
processes over DDS, and the test's probe subscribes to every display's topic with the
display's own QoS (reliability, durability, history, depth): each one must be published by
one of the two nodes, with the display's message type, and a message must arrive. The
"2D Goal Pose" tool's topic must be one planner_node subscribes, and a goal published there
with the tool's QoS, in the fixed frame, must be accepted.
"""
import importlib
import json
import math

from geometry_msgs.msg import PoseStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
import yaml

import rosutil

RVIZ = rosutil.REPO / 'config' / 'nav_subgoal.rviz'
NODES = ('planner_node', 'fake_laser_node')
#: The message type each rviz display class shows (displays without a topic map to None).
DISPLAY_TYPES = {
    'rviz_default_plugins/Grid': None,
    'rviz_default_plugins/TF': None,
    'rviz_default_plugins/LaserScan': 'sensor_msgs/msg/LaserScan',
    'rviz_default_plugins/MarkerArray': 'visualization_msgs/msg/MarkerArray',
    'rviz_default_plugins/Marker': 'visualization_msgs/msg/Marker',
    'rviz_default_plugins/Path': 'nav_msgs/msg/Path',
    'rviz_default_plugins/Odometry': 'nav_msgs/msg/Odometry',
    'rviz_default_plugins/PoseArray': 'geometry_msgs/msg/PoseArray',
}
_RELIABILITY = {'Reliable': ReliabilityPolicy.RELIABLE,
                'Best Effort': ReliabilityPolicy.BEST_EFFORT,
                'System Default': ReliabilityPolicy.SYSTEM_DEFAULT}
_DURABILITY = {'Volatile': DurabilityPolicy.VOLATILE,
               'Transient Local': DurabilityPolicy.TRANSIENT_LOCAL,
               'System Default': DurabilityPolicy.SYSTEM_DEFAULT}
_HISTORY = {'Keep Last': HistoryPolicy.KEEP_LAST, 'Keep All': HistoryPolicy.KEEP_ALL,
            'System Default': HistoryPolicy.SYSTEM_DEFAULT}


def load_config() -> dict:
    return yaml.safe_load(RVIZ.read_text())


def displays(items) -> list[dict]:
    """Return every display, groups opened."""
    out = []
    for d in items or ():
        out.append(d)
        out += displays(d.get('Displays'))
    return out


def topic_of(item: dict) -> tuple[str, QoSProfile] | None:
    """Return a display's or tool's (topic, QoS profile), None when it has no topic."""
    topic = item.get('Topic')
    if topic is None:
        return None
    return topic['Value'], QoSProfile(
        history=_HISTORY[topic.get('History Policy', 'Keep Last')],
        depth=int(topic.get('Depth', 5)),
        reliability=_RELIABILITY[topic.get('Reliability Policy', 'Reliable')],
        durability=_DURABILITY[topic.get('Durability Policy', 'Volatile')])


def message_class(msgtype: str):
    pkg, _, name = msgtype.rpartition('/')
    return getattr(importlib.import_module(pkg.replace('/', '.')), name)


def test_the_config_shows_scan_markers_path_robot_in_odom_with_the_goal_tool():
    config = load_config()
    manager = config['Visualization Manager']
    assert manager['Global Options']['Fixed Frame'] == 'odom'
    from nav_subgoal.ros import fake_laser_node, planner_node
    for module in (planner_node, fake_laser_node):     # the frame the nodes publish in
        assert {p.name: p.default for p in module.NODE_PARAMS}['odom_frame'] == 'odom'
    shown = {}
    for d in displays(manager['Displays']):
        assert d['Class'] in DISPLAY_TYPES, f'{d["Class"]}: add its message type to the test'
        assert (DISPLAY_TYPES[d['Class']] is None) == (topic_of(d) is None), d['Name']
        if topic_of(d) is not None and d.get('Enabled', True):
            shown[topic_of(d)[0]] = (DISPLAY_TYPES[d['Class']], topic_of(d)[1])
    assert shown['/scan'][0] == 'sensor_msgs/msg/LaserScan'
    assert shown['/scan'][1].reliability == ReliabilityPolicy.BEST_EFFORT   # sensor data QoS
    assert shown['/planner_node/markers'][0] == 'visualization_msgs/msg/MarkerArray'
    assert shown['/planner_node/path'][0] == 'nav_msgs/msg/Path'
    assert shown['/odom'][0] == 'nav_msgs/msg/Odometry'                     # the robot
    goals = [t for t in manager['Tools'] if t['Class'] == 'rviz_default_plugins/SetGoal']
    assert len(goals) == 1 and topic_of(goals[0])[0] == '/goal_pose'


def test_every_display_is_fed_by_the_nodes_and_the_goal_tool_reaches_the_planner():
    manager = load_config()['Visualization Manager']
    shown = {topic_of(d)[0]: (DISPLAY_TYPES[d['Class']], topic_of(d)[1])
             for d in displays(manager['Displays']) if topic_of(d) is not None}
    tool = next(t for t in manager['Tools'] if t['Class'] == 'rviz_default_plugins/SetGoal')
    goal_topic, goal_qos = topic_of(tool)
    domain = rosutil.new_domain_id()
    laser = rosutil.NodeProcess.module('nav_subgoal.ros.fake_laser_node', domain,
                                       rosutil.node_args())
    planner = rosutil.NodeProcess.module('nav_subgoal.ros.planner_node', domain,
                                         rosutil.node_args())
    try:
        with rosutil.probe(domain) as probe:
            received = {topic: probe.collect(message_class(msgtype), topic, qos)
                        for topic, (msgtype, qos) in shown.items()}
            status = probe.collect(String, '/planner_node/status', 10)

            def fed() -> bool:
                return all(received.values()) and bool(status)
            assert probe.spin_until(fed, 30.0), (
                {t: len(m) for t, m in received.items()}, laser.output(), planner.output())

            def publishers(topic: str) -> list:
                return [i for i in probe.node.get_publishers_info_by_topic(topic)
                        if i.node_name in NODES]

            def named() -> bool:           # the graph's node names arrive apart from the data
                return all(publishers(topic) for topic in shown)
            probe.spin_until(named, 10.0)
            for topic, (msgtype, qos) in shown.items():
                infos = publishers(topic)
                assert infos, f'{topic}: no publisher in {NODES}'
                assert {i.topic_type for i in infos} == {msgtype}, topic
                for info in infos:         # the QoS the display requests is offered
                    offered = info.qos_profile
                    if qos.reliability == ReliabilityPolicy.RELIABLE:
                        assert offered.reliability == ReliabilityPolicy.RELIABLE, topic
                    if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL:
                        assert offered.durability == DurabilityPolicy.TRANSIENT_LOCAL, topic
            markers = received['/planner_node/markers'][-1][1]
            assert {m.header.frame_id for m in markers.markers} == {'odom'}
            assert 'robot' in {m.ns for m in markers.markers}

            subs = [i for i in probe.node.get_subscriptions_info_by_topic(goal_topic)
                    if i.node_name == 'planner_node']
            assert [i.topic_type for i in subs] == ['geometry_msgs/msg/PoseStamped']
            if subs[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE:
                assert goal_qos.reliability == ReliabilityPolicy.RELIABLE
            goal = PoseStamped()                # as the tool sends it: in the fixed frame
            goal.header.frame_id = manager['Global Options']['Fixed Frame']
            goal.pose.position.x, goal.pose.position.y = 1.25, -0.5
            goal.pose.orientation.z, goal.pose.orientation.w = math.sin(0.3), math.cos(0.3)
            publisher = probe.node.create_publisher(PoseStamped, goal_topic, goal_qos)

            def accepted() -> bool:
                return any(json.loads(m.data)['goal'] == [1.25, -0.5] for _, m in status)
            assert rosutil.publish_until(probe, publisher, goal, accepted, 15.0), \
                planner.output()
    finally:
        planner.stop()
        laser.stop()
