"""World loading: our YAML, nav2 map_server maps, malformed files, clearance and the EDT."""
import math
from pathlib import Path

import numpy as np
from PIL import Image
import pytest
import yaml

from nav_subgoal.sim.world import (
    default_world_path,
    distance_transform_cells,
    load_world,
    OccupancyGrid,
    World,
    WorldError,
)
from nav_subgoal.planner.types import Pose2D

WORLDS = Path(__file__).resolve().parents[1] / 'config' / 'worlds'
SHIPPED = sorted(p for p in WORLDS.glob('*.yaml'))


def write_yaml(path: Path, data) -> Path:
    path.write_text(yaml.safe_dump(data) if not isinstance(data, str) else data)
    return path


BASE = {'bounds': [0, 0, 10, 5], 'start': [1, 1, 0], 'goal': [9, 4]}


# ----------------------------------------------------------------------------- our YAML

def test_every_shipped_world_loads_with_start_and_goal():
    assert len(SHIPPED) >= 13
    for path in SHIPPED:
        world = load_world(path)
        assert world.goal is not None, path
        assert world.source == path
        assert world.polygons or len(world.circles) or world.grid is not None, path
        assert world.clearance(world.start.xy)[0] > 0.1, path


def test_default_world_path_is_the_shipped_default():
    path = default_world_path()
    assert path.is_file() and path.name == 'default.yaml'
    assert load_world(path).name == 'default'


def test_obstacle_forms_and_exact_clearance(tmp_path):
    data = dict(BASE, obstacles=[
        {'rectangle': [2, 1, 3, 2]},
        {'rectangle': {'center': [5, 2.5], 'size': [2, 1], 'yaw': math.pi / 2}},
        {'circle': {'center': [8, 1], 'radius': 0.5}},
        {'circle': [8, 4, 0.25]},
        {'polygon': [[6, 4], [7, 4], [6.5, 4.8]]},
    ], robot={'body_radius_m': 0.12}, laser={'beams': 360, 'max_range_m': 8.0})
    world = load_world(write_yaml(tmp_path / 'w.yaml', data))
    assert len(world.polygons) == 3 and world.circles.shape == (2, 3)
    assert world.walls is True
    assert world.robot == {'body_radius_m': 0.12}
    assert world.laser == {'beams': 360, 'max_range_m': 8.0}
    pts = np.array([[1.5, 1.5],     # 0.5 left of the first box; wall 1.0 away
                    [2.5, 1.5],     # inside the box, 0.5 from each side
                    [5.0, 1.2],     # rotated box spans y 1.5..3.5, x 4.5..5.5: 0.3 below
                    [8.0, 2.0],     # 0.5 above the first circle's rim
                    [0.2, 2.5]])    # 0.2 from the left wall
    np.testing.assert_allclose(world.clearance(pts), [0.5, -0.5, 0.3, 0.5, 0.2], atol=1e-12)
    assert world.disc_overlaps(pts, 0.25).tolist() == [False, True, False, False, True]
    assert world.disc_overlaps(pts, 0.45).tolist() == [False, True, True, False, True]


def test_world_without_walls_is_open(tmp_path):
    world = load_world(write_yaml(tmp_path / 'w.yaml', dict(BASE, walls=False)))
    assert world.edge_count == 0
    assert np.isinf(world.clearance(np.array([[1.0, 1.0]])))[0]


@pytest.mark.parametrize('data, key', [
    ({'start': [1, 1, 0]}, 'bounds'),
    ({'bounds': [0, 0, 5, 5]}, 'start'),
    (dict(BASE, bounds=[0, 0, -1, 5]), 'bounds'),
    (dict(BASE, start=[1, 'a', 0]), 'start[1]'),
    (dict(BASE, goal=[1]), 'goal'),
    (dict(BASE, goal=[20, 1]), 'goal'),
    (dict(BASE, start=[20, 1, 0]), 'start'),
    (dict(BASE, obstacels=[]), 'obstacels'),
    (dict(BASE, obstacles=[{'triangle': [1, 2]}]), 'obstacles[0]'),
    (dict(BASE, obstacles=[{'polygon': [[1, 1], [2, 2]]}]), 'obstacles[0].polygon'),
    (dict(BASE, obstacles=[{'polygon': [[1, 1], [2, 2], [3, 3]]}]), 'obstacles[0].polygon'),
    (dict(BASE, obstacles=[{'circle': {'center': [5, 2], 'radius': -1}}]),
     'obstacles[0].circle'),
    (dict(BASE, obstacles=[{'rectangle': {'center': [5, 2]}}]), 'obstacles[0].rectangle'),
    (dict(BASE, obstacles=[{'circle': [1.05, 1.0, 0.3]}]), 'start'),
    (dict(BASE, laser={'beems': 10}), 'laser.beems'),
    (dict(BASE, laser={'fov_deg': 400}), 'laser'),
    (dict(BASE, robot={'body_radius_m': -0.1}), 'robot'),
    (dict(BASE, walls='yes'), 'walls'),
])
def test_malformed_world_names_file_and_key(tmp_path, data, key):
    path = write_yaml(tmp_path / 'bad.yaml', data)
    with pytest.raises(WorldError) as info:
        load_world(path)
    message = str(info.value)
    assert str(path) in message and f': {key}: ' in message, message
    assert isinstance(info.value, ValueError)


def test_unreadable_files(tmp_path):
    with pytest.raises(WorldError, match='no such world file'):
        load_world(tmp_path / 'missing.yaml')
    with pytest.raises(WorldError, match='not valid YAML'):
        load_world(write_yaml(tmp_path / 'x.yaml', 'bounds: [0, 0\nstart: ]'))
    with pytest.raises(WorldError, match='expected a mapping'):
        load_world(write_yaml(tmp_path / 'y.yaml', '- 1\n- 2\n'))


def test_start_inside_obstacle_uses_robot_radius(tmp_path):
    ok = dict(BASE, obstacles=[{'circle': [1.5, 1.0, 0.3]}])   # 0.2 from the start
    load_world(write_yaml(tmp_path / 'a.yaml', ok))
    with pytest.raises(WorldError, match=r'start: a robot of radius 0.25 m'):
        load_world(write_yaml(tmp_path / 'b.yaml', dict(ok, robot={'body_radius_m': 0.25})))


# ----------------------------------------------------------------------------- map_server

def write_map(tmp_path: Path, pixels: np.ndarray, *, image_name='map.pgm', **meta) -> Path:
    image_path = tmp_path / image_name
    image_path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(pixels).save(image_path)
    data = {'image': image_name, 'resolution': 0.1, 'origin': [0.0, 0.0, 0.0], 'negate': 0,
            'occupied_thresh': 0.65, 'free_thresh': 0.25}
    data.update(meta)
    return write_yaml(tmp_path / 'map.yaml', data)


def test_map_server_pgm_with_offset_origin(tmp_path):
    pixels = np.full((10, 20), 254, dtype=np.uint8)  # rows top to bottom
    pixels[0, 3] = 0          # top row: the highest y
    pixels[9, 15] = 0         # bottom row
    pixels[5, 5] = 205        # unknown
    # map_saver's thresholds: 205 -> occ 0.196, not < free_thresh 0.196: unknown
    path = write_map(tmp_path, pixels, origin=[1.0, 2.0, 0.0], start=[2.0, 2.5, 0.3],
                     goal=[2.5, 2.5], free_thresh=0.196)
    world = load_world(path)
    g = world.grid
    assert g.shape == (10, 20) and g.resolution_m == 0.1
    assert g.occupied.sum() == 2 and g.occupied[9, 3] and g.occupied[0, 15]
    assert g.unknown[4, 5] and not g.occupied[4, 5]          # unknown is free by default
    np.testing.assert_allclose(world.bounds, (1.0, 2.0, 3.0, 3.0))
    assert world.start == Pose2D(2.0, 2.5, 0.3) and world.goal == (2.5, 2.5)
    centre_top = np.array([[1.0 + 0.35, 2.0 + 0.95]])          # cell (col 3, row 9)
    assert world.disc_overlaps(centre_top, 0.01)[0]
    assert world.disc_overlaps(centre_top + [0.0, -0.14], 0.1)[0]   # 0.09 from the cell
    assert not world.disc_overlaps(centre_top + [0.0, -0.16], 0.1)[0]  # 0.11 from it
    assert abs(world.clearance(centre_top + [0.0, -0.6])[0] - 0.55) <= 0.1


def test_map_server_negate_yaw_and_relative_image_dir(tmp_path):
    pixels = np.zeros((4, 6), dtype=np.uint8)   # negate: black is free
    pixels[3, 0] = 255                          # bottom-left pixel occupied
    path = write_map(tmp_path, pixels, image_name='img/m.png', negate=1,
                     origin=[5.0, -1.0, math.pi / 2], start=[4.7, -0.5, 0.0])
    world = load_world(path)
    g = world.grid
    assert g.occupied.sum() == 1 and g.occupied[0, 0]
    # With yaw pi/2 the grid's x axis points along world +y: cell (0, 0) centre is at
    # origin + R(pi/2) (0.05, 0.05) = (4.95, -0.95).
    assert world.disc_overlaps(np.array([[4.95, -0.95]]), 0.01)[0]
    np.testing.assert_allclose(world.bounds, (4.6, -1.0, 5.0, -0.4), atol=1e-12)


def test_map_server_16_bit_rgb_rgba_and_modes(tmp_path):
    grey16 = np.full((3, 3), 65535, dtype=np.uint16)
    grey16[1, 1] = 0
    world = load_world(write_map(tmp_path / 'a', grey16, image_name='m16.png',
                                 robot={'body_radius_m': 0.01}, start=[0.05, 0.05, 0]))
    assert Image.open(tmp_path / 'a' / 'm16.png').mode.startswith('I')
    assert world.grid.occupied.tolist() == [[False] * 3, [False, True, False], [False] * 3]
    rgb = np.full((2, 2, 3), 255, dtype=np.uint8)
    rgb[0, 0] = (0, 0, 0)            # occupied
    rgb[0, 1] = (200, 200, 200)      # shade 0.78 -> occ 0.22: free
    rgb[1, 0] = (120, 120, 120)      # occ 0.53: unknown
    world = load_world(write_map(tmp_path / 'b', rgb, image_name='rgb.png',
                                 robot={'body_radius_m': 0.01}, start=[0.15, 0.05, 0]))
    assert world.grid.occupied.tolist() == [[False, False], [True, False]]
    assert world.grid.unknown.tolist() == [[True, False], [False, False]]
    rgba = np.zeros((2, 3, 4), dtype=np.uint8)
    rgba[0, :, 3] = (255, 0, 128)    # opaque black, transparent black, half
    rgba[1] = 255                    # bottom row: opaque white, free
    small = {'robot': {'body_radius_m': 0.01}, 'start': [4.05, 4.05, 0], 'origin': [4, 4, 0]}
    world = load_world(write_map(tmp_path / 'c', rgba, image_name='rgba.png', **small))
    # trinary averages alpha in: (0+0+0+1)/4 -> occ 0.75 occupied; alpha 0 -> occ 1.
    assert world.grid.occupied.tolist() == [[False] * 3, [True, True, True]]
    world = load_world(write_map(tmp_path / 'd', rgba, image_name='rgba.png', mode='scale',
                                 **small))
    assert world.grid.occupied.tolist() == [[False] * 3, [True, False, False]]
    assert world.grid.unknown.tolist() == [[False] * 3, [False, True, True]]
    raw = np.array([[0, 100, 255, 50], [0, 0, 0, 0]], dtype=np.uint8)
    world = load_world(write_map(tmp_path / 'e', raw, mode='raw', **small))
    assert world.grid.occupied.tolist() == [[False] * 4, [False, True, False, False]]
    assert world.grid.unknown.tolist() == [[False] * 4, [False, False, True, False]]


def test_map_server_unknown_as_obstacle_and_default_start(tmp_path):
    pixels = np.full((20, 20), 205, dtype=np.uint8)
    pixels[2:18, 2:18] = 254
    pixels[10, 15] = 0
    world = load_world(write_map(tmp_path, pixels, unknown_is_obstacle=True, free_thresh=0.196))
    assert world.grid.occupied.sum() == 400 - 16 * 16 + 1
    # no start key: the free cell farthest from every obstacle
    gy, gx = np.mgrid[0:20, 0:20]
    centres = (np.stack([gx.ravel(), gy.ravel()], axis=1) + 0.5) * 0.1
    best = world.clearance(centres).max()
    assert world.clearance(world.start.xy)[0] == pytest.approx(best)
    assert best >= 0.45
    assert world.goal is None


@pytest.mark.parametrize('meta, key', [
    ({'image': None}, 'image'),
    ({'image': 'nope.pgm'}, 'image'),
    ({'resolution': 0}, 'resolution'),
    ({'resolution': 'fine'}, 'resolution'),
    ({'origin': [0, 0, 0, 0]}, 'origin'),
    ({'negate': 2}, 'negate'),
    ({'mode': 'ternary'}, 'mode'),
    ({'free_thresh': 0.9}, 'free_thresh'),
    ({'start': [0.05, 0.05, 0]}, 'start'),
    ({'unknown_is_obstacle': 'no'}, 'unknown_is_obstacle'),
])
def test_malformed_map_names_file_and_key(tmp_path, meta, key):
    pixels = np.full((5, 5), 254, dtype=np.uint8)
    pixels[0:2, 0:2] = 0
    pixels[4, 0] = 0
    path = write_map(tmp_path, pixels, start=[0.25, 0.25, 0])
    data = yaml.safe_load(path.read_text())
    data.update(meta)
    write_yaml(path, data)
    with pytest.raises(WorldError) as info:
        load_world(path)
    assert str(path) in str(info.value) and f': {key}: ' in str(info.value), str(info.value)


def test_missing_map_key_and_corrupt_image(tmp_path):
    path = write_map(tmp_path, np.full((3, 3), 254, dtype=np.uint8))
    data = yaml.safe_load(path.read_text())
    del data['resolution']
    write_yaml(path, data)
    with pytest.raises(WorldError, match=r'resolution: missing required map_server key'):
        load_world(path)
    (tmp_path / 'map.pgm').write_bytes(b'not an image')
    data['resolution'] = 0.1
    write_yaml(path, data)
    with pytest.raises(WorldError, match=r'image: cannot read'):
        load_world(path)


def test_our_world_can_overlay_a_map(tmp_path):
    pixels = np.full((10, 10), 254, dtype=np.uint8)
    pixels[:, 7] = 0                                   # a wall at x 0.7..0.8
    write_map(tmp_path, pixels)
    world = load_world(write_yaml(tmp_path / 'w.yaml', {
        'bounds': [0, 0, 1, 1], 'walls': False, 'start': [0.2, 0.5, 0], 'goal': [0.5, 0.5],
        'map': 'map.yaml', 'obstacles': [{'circle': [0.3, 0.1, 0.05]}]}))
    assert world.grid is not None and len(world.circles) == 1
    assert world.clearance(np.array([[0.5, 0.55]]))[0] == pytest.approx(0.2, abs=0.1)


# ----------------------------------------------------------------------------- EDT

def test_distance_transform_matches_brute_force():
    rng = np.random.default_rng(3)
    occ = rng.random((37, 53)) < 0.02
    occ[5, 5] = True
    got = distance_transform_cells(occ, cap_cells=100)
    iy, ix = np.nonzero(occ)
    gy, gx = np.mgrid[0:37, 0:53]
    brute = np.hypot(gx[..., None] - ix, gy[..., None] - iy).min(axis=2)
    np.testing.assert_allclose(got, brute, atol=1e-12)
    capped = distance_transform_cells(occ, cap_cells=3)
    np.testing.assert_allclose(capped, np.minimum(brute, 3.0), atol=1e-12)
    assert np.all(distance_transform_cells(np.zeros((4, 4), bool), 7) == 7.0)


def test_grid_clearance_is_within_a_cell_of_the_truth():
    occ = np.zeros((40, 40), dtype=bool)
    occ[10:14, 20:30] = True
    grid = OccupancyGrid(occ, 0.05, Pose2D(-1.0, -1.0, 0.0))
    world = World(bounds=(-1, -1, 1, 1), grid=grid)
    box = World(bounds=(-1, -1, 1, 1),
                polygons=[[[0.0, -0.5], [0.5, -0.5], [0.5, -0.3], [0.0, -0.3]]])
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1, 1, (300, 2))
    np.testing.assert_allclose(world.clearance(pts), box.clearance(pts), atol=0.05)
    # the disc test is exact
    truth = box.clearance(pts) < 0.12
    assert (world.disc_overlaps(pts, 0.12) == truth).all()
