"""
Regenerate the example bags of bags/ from closed-loop runs of the shipped worlds.

    .venv/bin/python bags/make_bags.py

- ``default_world/``: a rosbag2 directory; the default world (config/worlds/default.yaml)
  with its own scanner (360 degrees), 10 Hz, run to the goal.
- ``u_trap_sick180.mcap``: a single .mcap file; the U trap (config/worlds/u_trap.yaml) seen by
  a 180-degree SICK-like scanner (361 beams from -90 degrees, 4 m), no return reported as
  the max range value rather than +inf, 10 Hz, at most 40 s.

Both hold /scan, /odom, /cmd_vel, /goal_pose, /planner_node/status, /planner_node/markers
(2 Hz) and /fake_laser_node/world, stamped with sim time from 0.
"""
from pathlib import Path
import shutil
import tempfile

from nav_subgoal.bag.recorder import record_sim_run
from nav_subgoal.sim.runner import laser_for_world, params_for_world
from nav_subgoal.sim.world import load_world

HERE = Path(__file__).resolve().parent
WORLDS = HERE.parent / 'config' / 'worlds'


def make_default(out: Path) -> None:
    """Record the default world's run as a bag directory."""
    world = load_world(WORLDS / 'default.yaml')
    rec = record_sim_run(world, params_for_world(world), laser_for_world(world), out,
                         max_time_s=60.0, overwrite=True)
    print(f'{out.name}: {rec.outcome} after {rec.time_s:.1f} s, {rec.cycles} scans')


def make_sick180(out: Path) -> None:
    """Record the U trap with a 180-degree scanner, as one .mcap file."""
    world = load_world(WORLDS / 'u_trap.yaml')
    laser = laser_for_world(world, beams=361, fov_deg=180.0, max_range_m=4.0)
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / out.stem
        rec = record_sim_run(world, params_for_world(world), laser, bag, max_time_s=40.0,
                             max_as_value=True)
        shutil.copyfile(bag / f'{out.stem}_0.mcap', out)
    print(f'{out.name}: {rec.outcome} after {rec.time_s:.1f} s, {rec.cycles} scans')


if __name__ == '__main__':
    make_default(HERE / 'default_world')
    make_sick180(HERE / 'u_trap_sick180.mcap')
