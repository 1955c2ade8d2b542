"""Markers: one description (MarkerSpec lists), two encodings that must agree.

``markers_cdr`` is the package's one hand-made CDR encoder. Each test holds it to the
libraries' own serializers for ``marker_array`` of the same specs: rclpy's serialization has
the same length and decodes to the very message (rclpy leaves its padding bytes
uninitialised, so it cannot be compared byte for byte), rosbags' re-serialisation of it is
the same bytes, and every field reads back (namespace, id, type, action, pose, scale, colour,
points, frame, stamp).
"""
import math
from types import SimpleNamespace

from builtin_interfaces.msg import Time
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from visualization_msgs.msg import Marker, MarkerArray

from nav_subgoal.planner.types import Mode, NavigatorOutput, Pose2D, VelocityCommand
from nav_subgoal.ros.markers import (MARKER_NAMESPACES, marker_array, markers_cdr,
                                     markers_from_output, MarkerSpec, planner_markers,
                                     WORLD_MARKER_NAMESPACES, world_marker_specs)
from nav_subgoal.sim.runner import laser_for_world, params_for_world, run_closed_loop
from nav_subgoal.sim.world import load_world
from nav_subgoal.storage.reader import typestore
import rosutil

MARKER_ARRAY = 'visualization_msgs/msg/MarkerArray'


def _stamp(stamp_ns: int) -> Time:
    return Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)


def encoded_like_rclpy(specs, stamp_ns: int = 12_345_678_901, frame: str = 'odom'):
    """Assert that markers_cdr(specs) is rclpy's serialisation; return the decoded array."""
    ours = markers_cdr(specs, stamp_ns=stamp_ns, frame_id=frame)
    reference = marker_array(specs, stamp=_stamp(stamp_ns), frame_id=frame)
    theirs = serialize_message(reference)
    assert len(ours) == len(theirs)
    store = typestore()
    assert ours == bytes(store.serialize_cdr(store.deserialize_cdr(theirs, MARKER_ARRAY),
                                             MARKER_ARRAY))
    back = deserialize_message(ours, MarkerArray)
    assert back == deserialize_message(theirs, MarkerArray)     # colours as float32 there
    return back


def assert_fields(back: MarkerArray, specs, stamp_ns: int, frame: str) -> None:
    """Every field a MarkerSpec sets, read back from the CDR; the others at their defaults."""
    assert len(back.markers) == len(specs)
    for m, spec in zip(back.markers, specs):
        assert (m.header.stamp.sec, m.header.stamp.nanosec) == divmod(stamp_ns, 1_000_000_000)
        assert m.header.frame_id == frame
        assert (m.ns, m.id, m.type, m.action) == (spec.ns, spec.id, spec.type, spec.action)
        p, q = m.pose.position, m.pose.orientation
        assert (p.x, p.y, p.z) == spec.position
        assert (q.x, q.y, q.z, q.w) == spec.orientation
        assert (m.scale.x, m.scale.y, m.scale.z) == spec.scale
        rgba = np.array([m.color.r, m.color.g, m.color.b, m.color.a], dtype=np.float32)
        assert np.array_equal(rgba, np.asarray(spec.rgba, dtype=np.float32))
        got = np.array([(pt.x, pt.y, pt.z) for pt in m.points]).reshape(-1, 3)
        assert np.array_equal(got, np.asarray(spec.points, dtype=float).reshape(-1, 3))
        assert (m.lifetime.sec, m.lifetime.nanosec, m.frame_locked) == (0, 0, False)
        assert not (m.colors or m.text or m.mesh_resource or m.texture_resource
                    or m.uv_coordinates or m.mesh_file.filename or m.mesh_use_embedded_materials)


@pytest.mark.parametrize('frame', ['', 'odom', 'map_ünï', 'a/b/c'])
@pytest.mark.parametrize('stamp_ns', [0, 1_999_999_999, (2**31 - 1) * 1_000_000_000 + 5])
def test_every_field_the_encoder_writes_round_trips(frame, stamp_ns):
    rng = np.random.default_rng(len(frame) + stamp_ns % 97)
    specs = []
    for k, (ns, n_points) in enumerate([('', 0), ('é', 1), ('ab', 2), ('abc', 3), ('abcd', 5),
                                        ('boundaries', 7), ('x' * 13, 0)]):
        specs.append(MarkerSpec(
            ns, int(rng.integers(-2**31, 2**31 - 1)), k % 12,
            tuple(float(v) for v in rng.random(4)), tuple(float(v) for v in rng.normal(size=3)),
            action=(Marker.ADD, Marker.DELETE, Marker.DELETEALL)[k % 3],
            position=tuple(float(v) for v in rng.normal(size=3)),
            orientation=tuple(float(v) for v in rng.normal(size=4)),
            points=rng.normal(size=(n_points, 3))))
    back = encoded_like_rclpy(specs, stamp_ns, frame)
    assert_fields(back, specs, stamp_ns, frame)
    assert encoded_like_rclpy([], stamp_ns, frame).markers == []


def test_planner_markers_of_real_scans_encode_as_rclpy_does():
    world = load_world(rosutil.WORLDS / 'u_trap.yaml')
    run = run_closed_loop(world, params_for_world(world), laser_for_world(world, beams=1080),
                          max_time_s=20.0)
    assert 'first_blocked' in run.snapshots
    for snap in run.snapshots.values():
        for goal in (None, (8.5, 4.0)):
            specs = planner_markers(snap.output, pose=snap.pose, radius_m=0.13, goal_xy=goal)
            assert sum(len(s.points) for s in specs) > 1080
            back = encoded_like_rclpy(specs)
            assert_fields(back, specs, 12_345_678_901, 'odom')


@pytest.mark.parametrize('name', ['u_trap.yaml', 'maze.yaml', 'clutter.yaml'])
def test_world_markers_encode_as_rclpy_does(name):
    world = load_world(rosutil.WORLDS / name)
    specs = world_marker_specs(world)
    assert {s.ns for s in specs} <= set(WORLD_MARKER_NAMESPACES)
    assert {'bounds', 'start'} <= {s.ns for s in specs}
    back = encoded_like_rclpy(specs, 3_000_000_001, 'world')
    assert_fields(back, specs, 3_000_000_001, 'world')
    start = next(m for m in back.markers if m.ns == 'start')
    yaw = 2.0 * math.atan2(start.pose.orientation.z, start.pose.orientation.w)
    assert yaw == pytest.approx(world.start.yaw_rad)


def test_planner_markers_have_the_documented_namespaces():
    pts = np.array([[1.0, 0.0], [1.0, 0.1], [1.0, 0.2], [0.0, 1.0], [0.1, 1.0]])
    opf = SimpleNamespace(points_xy=pts, uncertainty_m=np.full(5, 0.01),
                          center_xy=np.zeros(2))
    members = {0: np.array([0, 1, 2]), 1: np.array([3, 4])}
    obf = SimpleNamespace(count=2, members=lambda k: members[k])
    out = NavigatorOutput(Mode.FOLLOWING_LEFT, VelocityCommand(0.1, 0.0), opf=opf, obf=obf,
                          blocking_set=(0,), left_exit_xy=np.array([1.2, 0.4]),
                          right_exit_xy=np.array([1.2, -0.2]),
                          subgoal_xy=np.array([1.3, 0.4]),
                          subgoal_obstacle_xy=np.array([1.0, 0.2]),
                          segment=np.array([[0.0, 0.0], [1.3, 0.4]]),
                          chain_xy=np.array([[0.0, 0.0], [1.3, 0.4], [3.0, 0.0]]),
                          memory_xy=np.array([[1.0, 0.0], [2.0, 0.5], [2.0, 0.6]]))
    arr = markers_from_output(out, pose=Pose2D(), radius_m=0.13, goal_xy=(3.0, 0.0),
                              stamp=_stamp(1_000_000_000))
    assert arr.markers[0].action == Marker.DELETEALL
    by_ns = {}
    for m in arr.markers[1:]:
        assert m.header.frame_id == 'odom'
        by_ns.setdefault(m.ns, []).append(m)
    assert set(by_ns) == set(MARKER_NAMESPACES)
    assert len(by_ns['obstacle_points'][0].points) == 5
    assert [(p.x, p.y) for p in by_ns['chain'][0].points] == [(0.0, 0.0), (1.3, 0.4), (3.0, 0.0)]
    assert len(by_ns['memory'][0].points) == 3
    ends = np.array([(p.x, p.y) for p in by_ns['uncertainty'][0].points])
    assert len(ends) == 10
    assert np.allclose(np.linalg.norm(ends[1::2] - ends[0::2], axis=1), 0.02)   # 2 u_i
    assert sorted(m.id for m in by_ns['boundaries']) == [0, 1]
    colours = {(m.color.r, m.color.g, m.color.b) for m in by_ns['boundaries']}
    assert len(colours) == 2
    assert [m.id for m in by_ns['blocking_set']] == [0]
    assert sorted(m.id for m in by_ns['exits']) == [0, 1]
    assert (by_ns['exits'][0].pose.position.x, by_ns['exits'][0].pose.position.y) == (1.2, 0.4)
    lane = np.array([(p.x, p.y) for p in by_ns['lane'][0].points])
    assert len(lane) == 5 and np.allclose(lane[0], lane[-1])
    width = np.linalg.norm(lane[0] - lane[3])
    assert width == pytest.approx(2 * 0.13)                                     # 2 r wide
    robot = np.array([(p.x, p.y) for p in by_ns['robot'][0].points])
    assert np.allclose(np.hypot(*robot[:33].T), 0.13) and np.allclose(robot[-1], (0.13, 0.0))
