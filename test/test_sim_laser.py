"""The SICK-like laser: beam layout, exact ranges against polygons, circles and grids, noise."""
import math

import numpy as np
import pytest

from nav_subgoal.sim.laser import (
    cast_grid,
    cast_rays,
    cast_segments,
    cast_segments_fan,
    LaserModel,
    LaserSettings,
)
from nav_subgoal.sim.laser_settings import LaserSettingsError
from nav_subgoal.sim.world import OccupancyGrid, World
from nav_subgoal.planner.types import Pose2D

BOX = [[1.0, -1.0], [2.0, -1.0], [2.0, 1.0], [1.0, 1.0]]


def open_world(**kw) -> World:
    return World(bounds=(-10, -10, 10, 10), walls=False, **kw)


def test_beam_layout_360_has_no_duplicate_beam():
    s = LaserSettings(beams=400, fov_deg=360)
    a = s.angles_rad
    assert s.angle_min_rad == pytest.approx(-math.pi)
    assert s.angle_increment_rad == pytest.approx(2 * math.pi / 400)
    assert a[-1] == pytest.approx(math.pi - 2 * math.pi / 400)   # not +pi: that is beam 0
    assert np.all(np.diff(a) > 0)                                # counter-clockwise


@pytest.mark.parametrize('fov, beams', [(180, 361), (270, 541)])
def test_beam_layout_partial_fov_spans_minus_to_plus_half(fov, beams):
    s = LaserSettings(beams=beams, fov_deg=fov)
    assert s.angles_rad[0] == pytest.approx(-math.radians(fov) / 2)
    assert s.angles_rad[-1] == pytest.approx(math.radians(fov) / 2)
    assert s.angle_increment_rad == pytest.approx(math.radians(0.5))


@pytest.mark.parametrize('kw', [dict(beams=1), dict(beams=10.5), dict(fov_deg=0),
                                dict(fov_deg=361), dict(max_range_m=0.01),
                                dict(noise_sigma_m=-1), dict(dropout_prob=1.0),
                                dict(mount_x_m=math.nan), dict(min_range_m=-0.1)])
def test_invalid_settings_are_named(kw):
    with pytest.raises(LaserSettingsError, match=next(iter(kw))):
        LaserSettings(**kw)


def test_polygon_ranges_hand_computed():
    world = open_world(polygons=[BOX])
    angles = np.array([0.0, math.atan2(0.5, 1.0), math.pi / 4, math.pi / 2, math.pi,
                       -math.atan2(1.0, 2.0)])
    got = cast_rays(world, np.zeros(2), angles, 10.0)
    # x = 1 face at y = 0 and y = 0.5; the corner (1, 1); nothing up or behind; the far corner
    # (2, -1) is reached through the x = 1 face first, at (1, -0.5).
    expected = [1.0, math.hypot(1.0, 0.5), math.sqrt(2.0), math.inf, math.inf,
                math.hypot(1.0, 0.5)]
    np.testing.assert_allclose(got, expected, rtol=1e-12)


def test_walls_and_max_range():
    world = World(bounds=(-1.0, -2.0, 3.0, 4.0), walls=True)
    got = cast_rays(world, np.zeros(2), np.array([0.0, math.pi / 2, math.pi, -math.pi / 2]),
                    3.5)
    np.testing.assert_allclose(got, [3.0, math.inf, 1.0, 2.0])   # 4.0 is beyond max range


def test_circle_ranges_hand_computed():
    world = open_world(circles=[[3.0, 0.0, 1.0]])
    theta = np.array([0.0, 0.2, -0.3, math.asin(1 / 3) + 1e-6, math.pi])
    got = cast_rays(world, np.zeros(2), theta, 10.0)
    expected = 3 * np.cos(theta[:3]) - np.sqrt(1 - 9 * np.sin(theta[:3]) ** 2)
    np.testing.assert_allclose(got[:3], expected, rtol=1e-12)
    assert np.isinf(got[3:]).all()
    inside = cast_rays(world, np.array([3.0, 0.2]), np.array([0.0, 2.0]), 10.0)
    np.testing.assert_allclose(inside, 0.0)


def test_mounting_offset_and_yaw():
    world = World(bounds=(-5, -5, 5, 3), walls=True)
    laser = LaserModel(LaserSettings(beams=4, fov_deg=360, mount_x_m=0.2, mount_y_m=0.1,
                                     mount_yaw_rad=math.pi / 2), seed=0)
    scan = laser.scan(world, Pose2D(1.0, 1.0, 0.0), stamp_s=2.5)
    # sensor at (1.2, 1.1) facing +y; beams at -180, -90, 0, +90 degrees in the sensor frame:
    # world directions -y, +x, +y, -x.
    np.testing.assert_allclose(scan.ranges_m, [6.1, 3.8, 1.9, 6.2], rtol=1e-12)
    assert scan.stamp_s == 2.5 and scan.frame_id == 'laser'
    assert scan.angle_min_rad == pytest.approx(-math.pi)
    turned = laser.scan(world, Pose2D(1.0, 1.0, -math.pi / 2))
    # robot facing -y: the sensor sits at (1.1, 0.8) and faces +x; beams -x, -y, +x, +y
    np.testing.assert_allclose(turned.ranges_m, [6.1, 5.8, 3.9, 2.2], rtol=1e-12)


def test_180_degree_scanner_sees_only_ahead():
    world = open_world(polygons=[BOX, [[-2, -1], [-1, -1], [-1, 1], [-2, 1]]])
    laser = LaserModel(LaserSettings(beams=181, fov_deg=180), seed=0)
    scan = laser.scan(world, Pose2D(0.0, 0.0, 0.0))
    hit = np.isfinite(scan.ranges_m)
    angles = scan.angles_rad
    assert hit.any() and np.all(np.abs(angles[hit]) <= math.pi / 4 + 1e-9)
    assert scan.ranges_m[90] == pytest.approx(1.0)                # straight ahead
    behind = laser.scan(world, Pose2D(0.0, 0.0, math.pi))          # now the other box
    assert behind.ranges_m[90] == pytest.approx(1.0)


def test_no_return_is_inf_and_too_close_is_minus_inf():
    world = open_world(circles=[[0.3, 0.0, 0.26]])
    laser = LaserModel(LaserSettings(beams=8, min_range_m=0.05), seed=0)
    scan = laser.scan(world, Pose2D(0.0, 0.0, 0.0))
    assert scan.ranges_m[4] == -np.inf          # beam 4 faces +x: 0.04 < min range
    assert scan.ranges_m[0] == np.inf           # facing -x: nothing
    assert scan.range_min_m == 0.05 and scan.range_max_m == 10.0


def test_noise_and_dropout_statistics_are_seeded():
    world = World(bounds=(-3, -3, 3, 3), walls=True)
    settings = LaserSettings(beams=1000, fov_deg=360, noise_sigma_m=0.05, dropout_prob=0.1)
    pose = Pose2D(0.0, 0.0, 0.0)
    truth = cast_rays(world, np.zeros(2), settings.angles_rad, settings.max_range_m)
    a = np.concatenate([LaserModel(settings, seed=seed).scan(world, pose).ranges_m
                        for seed in range(4, 14)])
    err = a - np.tile(truth, 10)
    valid = ~np.isnan(a)
    n = valid.sum()
    assert abs(err[valid].mean()) < 4 * 0.05 / math.sqrt(n)
    assert err[valid].std() == pytest.approx(0.05, rel=0.05)
    drop = 1 - n / a.size
    assert abs(drop - 0.1) < 4 * math.sqrt(0.1 * 0.9 / a.size)
    same = LaserModel(settings, seed=4).scan(world, pose).ranges_m
    np.testing.assert_array_equal(same, a[:1000])
    other = LaserModel(settings, seed=99).scan(world, pose).ranges_m
    assert not np.array_equal(np.nan_to_num(other), np.nan_to_num(same))


def test_noiseless_scan_is_exact_and_repeatable():
    world = open_world(polygons=[BOX], circles=[[-3.0, 0.5, 0.4]])
    laser = LaserModel(LaserSettings(beams=400), seed=None)
    one = laser.scan(world, Pose2D(0.1, 0.2, 0.3)).ranges_m
    two = laser.scan(world, Pose2D(0.1, 0.2, 0.3)).ranges_m
    np.testing.assert_array_equal(one, two)
    assert not np.isnan(one).any()


# ----------------------------------------------------------------------------- grids

def slab_reference(grid: OccupancyGrid, origin: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """Exact first hit: intersect every ray with every occupied cell square (slab method)."""
    o = grid.to_cells(origin)[0]
    c, s = math.cos(grid.origin.yaw_rad), math.sin(grid.origin.yaw_rad)
    d = np.stack([c * dirs[:, 0] + s * dirs[:, 1], -s * dirs[:, 0] + c * dirs[:, 1]], axis=1)
    iy, ix = np.nonzero(grid.occupied)
    with np.errstate(divide='ignore', invalid='ignore'):
        inv = 1.0 / d
        tx = np.stack([(ix - o[0]) * inv[:, 0:1], (ix + 1 - o[0]) * inv[:, 0:1]])
        ty = np.stack([(iy - o[1]) * inv[:, 1:2], (iy + 1 - o[1]) * inv[:, 1:2]])
    tmin = np.maximum(tx.min(axis=0), ty.min(axis=0))
    tmax = np.minimum(tx.max(axis=0), ty.max(axis=0))
    ok = tmax >= np.maximum(tmin, 0.0)
    return np.where(ok, np.maximum(tmin, 0.0), np.inf).min(axis=1) * grid.resolution_m


def test_grid_ranges_hand_computed():
    occ = np.zeros((100, 100), dtype=bool)
    occ[:, 60:] = True                                   # x >= 1.0 in the world
    grid = OccupancyGrid(occ, 0.1, Pose2D(-5.0, -5.0, 0.0))
    world = World(bounds=(-5, -5, 5, 5), grid=grid)
    got = cast_rays(world, np.array([0.0, 0.05]), np.array([0.0, math.pi / 4, math.pi, 0.5]),
                    10.0)
    np.testing.assert_allclose(got, [1.0, math.sqrt(2.0), math.inf, 1.0 / math.cos(0.5)],
                               rtol=1e-12)
    rotated = OccupancyGrid(occ, 0.1, Pose2D(0.0, 0.0, math.pi / 2))  # grid x along world +y
    world = World(bounds=(-10, 0, 0, 10), grid=rotated)
    got = cast_rays(world, np.array([-0.05, 1.0]), np.array([math.pi / 2, -math.pi / 2]), 10.0)
    np.testing.assert_allclose(got, [5.0, math.inf])


@pytest.mark.parametrize('seed', range(6))
def test_grid_dda_matches_exact_slab_reference(seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((60, 70)) < rng.uniform(0.005, 0.05)
    grid = OccupancyGrid(occ, rng.uniform(0.02, 0.1),
                         Pose2D(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-3, 3)))
    corners = grid.corners_xy()
    origin = corners.mean(axis=0) + rng.uniform(-0.5, 0.5, 2)
    if seed == 5:
        origin = corners.min(axis=0) - 0.5          # from outside the grid
    angles = rng.uniform(-math.pi, math.pi, 300)
    angles[:4] = [0.0, math.pi / 2, math.pi, -math.pi / 2]  # axis-aligned beams
    dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    max_range = 4.0
    got = cast_grid(grid, origin, dirs, max_range)
    got[got > max_range] = np.inf
    ref = slab_reference(grid, origin, dirs)
    ref[ref > max_range] = np.inf
    assert (np.isfinite(got) == np.isfinite(ref)).all()
    both = np.isfinite(ref)
    np.testing.assert_allclose(got[both], ref[both], atol=1e-9)


def test_grid_from_inside_an_occupied_cell_is_zero():
    occ = np.ones((3, 3), dtype=bool)
    grid = OccupancyGrid(occ, 1.0, Pose2D())
    np.testing.assert_array_equal(cast_grid(grid, np.array([1.5, 1.5]),
                                            np.array([[1.0, 0.0], [0.0, 1.0]]), 5.0), 0.0)


def test_mixed_world_takes_the_nearest_of_all_obstacle_kinds():
    occ = np.zeros((40, 40), dtype=bool)
    occ[:, 30] = True                                    # grid wall at x = 1.0 .. 1.05
    grid = OccupancyGrid(occ, 0.05, Pose2D(-0.5, -1.0, 0.0))
    world = World(bounds=(-1, -1, 1.5, 1), walls=True, grid=grid, circles=[[0.0, 0.6, 0.1]],
                  polygons=[[[-0.8, -0.2], [-0.6, -0.2], [-0.6, 0.2], [-0.8, 0.2]]])
    got = cast_rays(world, np.zeros(2), np.array([0.0, math.pi / 2, math.pi, -math.pi / 2]),
                    5.0)
    np.testing.assert_allclose(got, [1.0, 0.5, 0.6, 1.0])


@pytest.mark.parametrize('seed', range(8))
def test_fan_culling_equals_brute_force(seed):
    rng = np.random.default_rng(seed)
    polys = []
    for _ in range(int(rng.integers(1, 30))):
        c = rng.uniform(-6, 6, 2)
        a = np.sort(rng.uniform(0, 2 * math.pi, int(rng.integers(3, 7))))
        polys.append(c + rng.uniform(0.1, 1.5) * np.stack([np.cos(a), np.sin(a)], axis=1))
    world = World(bounds=(-8, -8, 8, 8), walls=bool(seed % 2), polygons=polys)
    p, q = world.segments
    for fov_deg in (360.0, 270.0, 180.0, float(rng.uniform(5, 359))):
        settings = LaserSettings(beams=int(rng.integers(3, 1100)), fov_deg=fov_deg)
        a0 = float(rng.uniform(-4, 4))
        angles = a0 + settings.angles_rad - settings.angle_min_rad
        origin = rng.uniform(-7, 7, 2)
        max_range = float(rng.choice([1.0, 4.0, 30.0]))
        dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        fan = cast_segments_fan(origin, dirs, a0, settings.angle_increment_rad, p, q, max_range)
        brute = cast_segments(origin, dirs, p, q)
        fan[fan > max_range] = np.inf
        brute[brute > max_range] = np.inf
        np.testing.assert_array_equal(fan, brute)       # the same arithmetic: bit for bit
        # cast_rays picks the fan for evenly spaced beams and agrees with it
        via = cast_rays(world, origin, angles, max_range)
        np.testing.assert_allclose(via, fan)
