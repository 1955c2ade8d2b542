"""The batched OPF and OBF of offline replay are bit for bit those of one scan at a time."""
import math

import numpy as np
import pytest

from nav_subgoal.planner.boundaries import boundary_fields_flat, build_boundary_field
from nav_subgoal.planner.obstacle_points import (build_obstacle_point_field,
                                         FROM_CENTER, obstacle_point_fields_flat, ScanError)
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.types import LaserScan, Pose2D

OPF_ARRAYS = ('points_xy', 'beam_index', 'range_m', 'distance_m', 'uncertainty_m', 'center_xy')
OPF_VALUES = ('sensor_pose', 'angle_min_rad', 'angle_max_rad', 'angular_resolution_rad',
              'full_circle', 'beam_count', 'invalid_count', 'nan_count', 'range_max_m')


def _scans(rng, count: int, beams: int, angle_min: float, increment: float):
    """Random scans of one geometry with every REP 117 value, and some empty ones."""
    ranges = rng.uniform(0.01, 12.0, (count, beams))
    special = rng.random((count, beams))
    ranges[special < 0.05] = np.nan
    ranges[(special >= 0.05) & (special < 0.1)] = np.inf
    ranges[(special >= 0.1) & (special < 0.12)] = -np.inf
    ranges[(special >= 0.12) & (special < 0.15)] = 10.0          # exactly range_max
    ranges[0] = np.inf                                           # a scan with no return
    ranges[3::4, beams // 2: beams // 2 + 5] = np.nan            # blind sectors
    ranges[5::6, :2] = np.nan                                    # ... across the wrap
    ranges[5::6, -2:] = np.nan
    if count > 2:
        ranges[2] = np.nan                                       # one with nothing valid
    # Clusters so that boundaries form, break and wrap.
    ranges[1::3, : beams // 4] = 1.5
    ranges[1::3, -(beams // 8):] = 1.5
    return [LaserScan(angle_min, increment, 0.05, 10.0, ranges[k]) for k in range(count)]


@pytest.mark.parametrize('beams, angle_min, increment', [
    (1080, -math.pi, 2 * math.pi / 1080),          # full circle: the wrap merge
    (361, -math.pi / 2, math.pi / 360),            # SICK 180
    (541, 3 * math.pi / 4, -1.5 * math.pi / 540),  # reversed 270 degree scanner
    (3, 0.0, 0.1),
])
@pytest.mark.parametrize('mount', [(0.0, 0.0, 0.0), (0.05, -0.02, 0.3)])
def test_batch_equals_one_scan_at_a_time(beams, angle_min, increment, mount):
    rng = np.random.default_rng(beams)
    params = PlannerParams(laser_x_m=mount[0], laser_y_m=mount[1], laser_yaw_rad=mount[2])
    scans = _scans(rng, 12, beams, angle_min, increment)
    poses = [Pose2D(*rng.uniform(-5, 5, 2), rng.uniform(-4, 4)) for _ in scans]
    ranges = np.stack([s.ranges_m for s in scans])
    flat = obstacle_point_fields_flat(ranges, scans[0], poses, params)
    batch = flat.fields
    batch_obf = boundary_fields_flat(flat.points_xy, flat.uncertainty_m, flat.offsets,
                                     [o.full_circle for o in batch], params)
    assert len(batch) == len(batch_obf) == len(scans)
    for scan, pose, opf, obf in zip(scans, poses, batch, batch_obf):
        one = build_obstacle_point_field(scan, pose, params)
        for name in OPF_ARRAYS:   # bit for bit, not approximately
            a, b = getattr(opf, name), getattr(one, name)
            assert a.shape == b.shape and a.dtype == b.dtype, name
            assert a.tobytes() == b.tobytes(), name
        for name in OPF_VALUES:
            assert getattr(opf, name) == getattr(one, name), name
        assert (opf.blind_beams is None) == (one.blind_beams is None)
        if one.blind_beams is not None:
            assert np.array_equal(opf.blind_beams, one.blind_beams)
        # O_i - C as eq. 1 gives it, which the lanes of Sec. 3 start from
        for a, b in zip(opf.derived(FROM_CENTER, None), one.derived(FROM_CENTER, None)):
            assert a.tobytes() == b.tobytes()
            assert np.allclose(a, b) and a.flags.c_contiguous
        assert np.allclose(np.column_stack(one.derived(FROM_CENTER, None)),
                           one.points_xy - one.center_xy, atol=1e-12)
        one_obf = build_boundary_field(one, params)
        for name in ('labels', 'starts', 'stops'):
            assert np.array_equal(getattr(obf, name), getattr(one_obf, name)), name
        assert (obf.wraps, obf.closed) == (one_obf.wraps, one_obf.closed)
    # The cases are not trivial: empty fields, boundaries and a wrap merge all occur.
    assert min(o.size for o in batch) == 0 and max(b.count for b in batch_obf) > 1
    if beams == 1080:
        assert any(b.wraps for b in batch_obf)
    assert any(o.blind_beams is not None and o.blind_beams.any() for o in batch)


def test_eq1_rotates_beam_directions_by_the_sensor_yaw():
    """Eq. 1 by hand: a return at 2 m straight ahead of a sensor mounted 0.1 m forward."""
    params = PlannerParams(laser_x_m=0.1)
    scan = LaserScan(-math.pi / 2, math.pi / 2, 0.05, 10.0, np.array([1.0, 2.0, np.inf]))
    pose = Pose2D(1.0, 2.0, math.pi / 2)   # facing +y
    for opf in (build_obstacle_point_field(scan, pose, params),
                obstacle_point_fields_flat(scan.ranges_m[None, :], scan, [pose],
                                           params).fields[0]):
        # beam 0 points to the robot's right (+x in odom), beam 1 straight ahead (+y)
        assert np.allclose(opf.points_xy, [[2.0, 2.1], [1.0, 4.1]], atol=1e-12)
        assert np.allclose(opf.distance_m, [math.hypot(1.0, 0.1), 2.1], atol=1e-12)
        assert opf.beam_index.tolist() == [0, 1]


def test_batch_refuses_mismatched_shapes():
    params = PlannerParams()
    scan = LaserScan(-1.0, 0.5, 0.05, 10.0, np.ones(5))
    with pytest.raises(ScanError, match='one pose per scan'):
        obstacle_point_fields_flat(np.ones((2, 5)), scan, [Pose2D()], params)
    with pytest.raises(ScanError, match='beams per scan'):
        obstacle_point_fields_flat(np.ones((1, 4)), scan, [Pose2D()], params)
    assert boundary_fields_flat(np.zeros((0, 2)), np.zeros(0), np.array([0]), [], params) == []
