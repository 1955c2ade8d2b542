"""Helpers for the bag tests: small bags from the sim recorder and from the mcap ROS 2 writer."""
from __future__ import annotations

import atexit
from functools import lru_cache
import math
from pathlib import Path
import shutil
import tempfile

import numpy as np

from nav_subgoal.storage.reader import typestore
from nav_subgoal.bag.recorder import record_sim_run
from nav_subgoal.sim.runner import laser_for_world, params_for_world
from nav_subgoal.sim.world import load_world

REPO = Path(__file__).resolve().parents[1]
WORLDS = REPO / 'config' / 'worlds'
BAGS = REPO / 'bags'
_CACHE = Path(tempfile.mkdtemp(prefix='test_bag-'))
atexit.register(shutil.rmtree, _CACHE, ignore_errors=True)


@lru_cache(maxsize=None)
def sim_bag(world: str = 'default.yaml', max_time_s: float = 12.0, beams: int | None = None,
            fov_deg: float | None = None, max_as_value: bool = False) -> Path:
    """Record (once per session) a short closed-loop run of a shipped world; return the bag."""
    w = load_world(WORLDS / world)
    out = _CACHE / f'{Path(world).stem}_{max_time_s:g}_{beams}_{fov_deg}_{max_as_value}'
    if out.exists():
        shutil.rmtree(out)
    laser = laser_for_world(w, beams=beams, fov_deg=fov_deg,
                            max_range_m=4.0 if max_as_value else None)
    record_sim_run(w, params_for_world(w), laser, out, max_time_s=max_time_s,
                   markers_rate_hz=1.0, max_as_value=max_as_value)
    return out


def tmp_dir() -> Path:
    """Return a fresh temporary directory (removed with the session's cache folder)."""
    return Path(tempfile.mkdtemp(dir=_CACHE))


def scan_dict(stamp_s: float, ranges, angle_min: float, inc: float, range_max: float,
              frame: str = 'laser') -> dict:
    """Return a sensor_msgs/LaserScan as the dict that mcap_ros2's writer takes."""
    ranges = [float(r) for r in ranges]
    sec = int(math.floor(stamp_s))
    return {'header': {'stamp': {'sec': sec, 'nanosec': int(round((stamp_s - sec) * 1e9))},
                       'frame_id': frame},
            'angle_min': angle_min, 'angle_max': angle_min + inc * (len(ranges) - 1),
            'angle_increment': inc, 'time_increment': 0.0, 'scan_time': 0.0,
            'range_min': 0.05, 'range_max': range_max, 'ranges': ranges, 'intensities': []}


def wall_ranges(beams: int, angle_min: float, inc: float, wall_x: float, range_max: float,
                max_as_inf: bool) -> np.ndarray:
    """Return ranges of a wall at x = wall_x ahead; beyond range_max inf or range_max."""
    a = angle_min + inc * np.arange(beams)
    with np.errstate(divide='ignore'):
        r = np.where(np.cos(a) > 1e-6, wall_x / np.cos(a), np.inf)
    return np.where(r < range_max, r, np.inf if max_as_inf else range_max)


def write_mcap_ros2(path: Path, scans: list[tuple[float, dict]], *,
                    extra: list[tuple[str, str, float, dict]] = ()) -> Path:
    """Write a single .mcap with mcap_ros2's own writer: LaserScans on /scan, plus extra."""
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer
    store = typestore()
    with open(path, 'wb') as f:
        writer = Writer(f, compression=CompressionType.LZ4)
        schemas = {}
        for msgtype in {'sensor_msgs/msg/LaserScan', *(e[1] for e in extra)}:
            text, _ = store.generate_msgdef(msgtype, ros_version=2)
            schemas[msgtype] = writer.register_msgdef(msgtype, text)
        items = [(t, '/scan', 'sensor_msgs/msg/LaserScan', m) for t, m in scans]
        items += [(t, topic, msgtype, m) for topic, msgtype, t, m in extra]
        for t, topic, msgtype, msg in sorted(items, key=lambda x: x[0]):
            ns = int(round(t * 1e9))
            writer.write_message(topic, schemas[msgtype], msg, log_time=ns, publish_time=ns)
        writer.finish()
    return path
