"""Closed-loop runs of the navigator on every shipped world: outcomes, zero contacts.

Coarse steps keep the whole file within about a minute and a half: one scan and control cycle
every 0.2 s (a 5 Hz scanner), generous simulated time limits.
"""
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from nav_subgoal.planner.boundaries import build_boundary_field
from nav_subgoal.planner.obstacle_points import build_obstacle_point_field
from nav_subgoal.sim import runner as runner_module
from nav_subgoal.sim.laser import LaserModel
from nav_subgoal.sim.runner import (
    JSON_KEYS,
    laser_for_world,
    params_for_world,
    run_closed_loop,
)
from nav_subgoal.sim.world import load_world, World, WorldError
from nav_subgoal.planner.types import Mode, NavigatorOutput, Pose2D, VelocityCommand

WORLDS = Path(__file__).resolve().parents[1] / 'config' / 'worlds'
PERIOD_S = 0.2
MAX_TIME_S = 1200.0
STRATEGIES = ('left', 'right', 'closer')
EXPECTED = {
    'default': 'reached',
    'paper_fig8': 'reached',
    'u_trap': 'reached',
    'spiral': 'reached',
    'passage_wide': 'reached',
    'passage_narrow': 'reached',
    'passage_narrow_closed': 'unreachable',
    'enclosed_goal': 'unreachable',
    'goal_in_obstacle': 'unreachable',
    'maze': 'reached',
    'rooms': 'reached',
    'clutter': 'reached',
    'clutter_map': 'reached',
    'pillar_forest': 'reached',
}
_CACHE = {}


def world(name: str):
    if name not in _CACHE:
        _CACHE[name] = load_world(WORLDS / f'{name}.yaml')
    return _CACHE[name]


def run(name: str, strategy: str, seed: int = 1, **laser):
    w = world(name)
    return run_closed_loop(w, params_for_world(w, strategy=strategy),
                           laser_for_world(w, **laser), max_time_s=MAX_TIME_S,
                           control_period_s=PERIOD_S, seed=seed)


def check(name: str, result) -> None:
    """Assert the outcome the world must have, zero contacts and a sane path."""
    w = world(name)
    expected = EXPECTED[name]
    assert result.outcome == expected, result.summary_line()
    assert result.contacts == 0, result.summary_line()
    assert result.min_clearance_m > 0.0, result.summary_line()
    traj = result.trajectory
    assert not w.disc_overlaps(traj[:, :2], 0.10).any()
    final = np.asarray(result.final_pose[:2])
    d_goal = float(np.hypot(*(final - np.asarray(w.goal))))
    tolerance = params_for_world(w).goal_tolerance_m
    if expected == 'reached':
        assert d_goal <= tolerance + 1e-9
        assert result.path_length_m >= float(np.hypot(*(np.asarray(w.goal) - w.start.xy))) - \
            tolerance
    else:
        assert d_goal > 0.3 and result.reason
    if name == 'passage_narrow' and expected == 'reached':
        # it went round through the 1 m opening (y > 4), never through the 0.24 m slot
        crossing = np.nonzero(np.diff(np.sign(traj[:, 0] - 4.0)) != 0)[0]
        assert len(crossing) and (traj[crossing, 1] > 4.0).all()
    if name == 'passage_wide':
        crossing = np.nonzero(np.diff(np.sign(traj[:, 0] - 4.0)) != 0)[0]
        assert len(crossing) and ((traj[crossing, 1] > 2.3) & (traj[crossing, 1] < 2.7)).all()


@pytest.mark.parametrize('strategy', STRATEGIES)
@pytest.mark.parametrize('name', sorted(EXPECTED))
def test_shipped_world_ideal_laser(name, strategy):
    check(name, run(name, strategy))


@pytest.mark.parametrize('strategy', STRATEGIES)
@pytest.mark.parametrize('name', sorted(EXPECTED))
def test_shipped_world_noisy_laser(name, strategy):
    check(name, run(name, strategy, noise_sigma_m=0.01, dropout_prob=0.01))


# The noisy cases that once failed at 10 Hz: corridor ping-pong (spiral left, maze right) and a
# contact recovery that re-planned from the wrong boundary (spiral closer).
@pytest.mark.parametrize('name, strategy', [('spiral', 'left'), ('maze', 'right'),
                                            ('spiral', 'closer')])
def test_noisy_laser_at_the_default_period(name, strategy):
    w = world(name)
    result = run_closed_loop(w, params_for_world(w, strategy=strategy),
                             laser_for_world(w, noise_sigma_m=0.01, dropout_prob=0.01),
                             max_time_s=MAX_TIME_S, control_period_s=0.1, seed=1)
    check(name, result)


FOV_WORLDS = sorted(set(EXPECTED) - {'spiral', 'maze', 'clutter_map', 'pillar_forest'})


@pytest.mark.parametrize('fov, beams', [(180, 361), (270, 541)])
@pytest.mark.parametrize('strategy', STRATEGIES)
@pytest.mark.parametrize('name', FOV_WORLDS)
def test_shipped_world_partial_fov(name, strategy, fov, beams):
    check(name, run(name, strategy, fov_deg=fov, beams=beams))


# ----------------------------------------------------------------------------- the runner

def test_result_keeps_what_the_plots_and_json_need():
    result = run('paper_fig8', 'left')
    summary = result.to_dict()
    assert list(summary)[:len(JSON_KEYS)] == list(JSON_KEYS)
    json.dumps(summary)
    assert summary['outcome'] == 'reached' and summary['cycles'] == result.cycles
    assert result.time_s == pytest.approx((result.cycles - 1) * PERIOD_S)
    assert result.planner_ms_p99 >= result.planner_ms_median > 0.0
    assert result.subgoals == len(result.subgoal_points) > 0
    assert result.mode_changes == len(result.modes) - 1 >= 1
    steps = np.hypot(*np.diff(result.trajectory[:, :2], axis=0).T)
    assert result.path_length_m == pytest.approx(steps.sum(), rel=0.02)
    first = result.snapshots['first']
    blocked = result.snapshots['first_blocked']
    assert first.cycle == 0 and first.pose == world('paper_fig8').start
    out = blocked.output
    assert out.opf is not None and out.obf is not None and out.blocking_set
    assert out.left_exit_xy is not None
    assert 10 <= out.obf.count <= 18          # the paper's start scan shows 14 boundaries


def test_paper_world_start_scan_has_about_14_boundaries():
    w = world('paper_fig8')
    laser = laser_for_world(w)
    params = params_for_world(w).with_changes(laser_x_m=laser.mount_x_m)
    assert params.effective_radius_m == pytest.approx(0.13)
    assert (laser.beams, laser.fov_deg, laser.max_range_m) == (400, 360.0, 10.0)
    assert laser.mount_x_m != 0.0                       # the sensor is off the centre (Sec. 8)
    opf = build_obstacle_point_field(LaserModel(laser).scan(w, w.start), w.start, params)
    obf = build_boundary_field(opf, params)
    assert 12 <= obf.count <= 16
    # one boundary spans several obstacles, one obstacle gives several boundaries
    pts = opf.points_xy
    owners = np.full(len(pts), -1)
    for i, poly in enumerate(w.polygons):
        one = World(bounds=w.bounds, polygons=[poly])
        owners[np.abs(one.clearance(pts)) < 1e-6] = i
    for j, (x, y, r) in enumerate(w.circles):
        owners[np.abs(np.hypot(pts[:, 0] - x, pts[:, 1] - y) - r) < 1e-6] = 100 + j
    assert (owners >= 0).all()
    per_boundary = [set(owners[obf.members(k)]) for k in range(obf.count)]
    assert any(len(s) > 1 for s in per_boundary)
    assert any(sum(o in s for s in per_boundary) > 1 for o in set(owners))


def test_timeout_and_bad_inputs():
    w = world('default')
    params, laser = params_for_world(w), laser_for_world(w)
    result = run_closed_loop(w, params, laser, max_time_s=1.0, control_period_s=PERIOD_S)
    assert result.outcome == 'timeout' and result.time_s == pytest.approx(1.0)
    with pytest.raises(WorldError, match='start: a robot of radius'):
        run_closed_loop(w, params, laser, start=Pose2D(3.6, 3.4, 0.0))
    with pytest.raises(WorldError, match='goal'):
        run_closed_loop(w, params, laser, goal=(50.0, 1.0))
    with pytest.raises(WorldError, match='no goal'):
        run_closed_loop(dataclasses.replace(w, goal=None), params, laser)
    with pytest.raises(ValueError, match='max_time_s'):
        run_closed_loop(w, params, laser, max_time_s=math.inf)


def test_a_contact_ends_the_run_as_a_collision(monkeypatch):
    class Blind(runner_module.Navigator):
        """A navigator that drives straight ahead whatever it sees."""

        def step(self, scan, pose, dt_s):
            return NavigatorOutput(Mode.MOVING_TO_GOAL, VelocityCommand(0.4, 0.0), 'blind')

    monkeypatch.setattr(runner_module, 'Navigator', Blind)
    w = world('passage_wide')
    result = run_closed_loop(w, params_for_world(w), laser_for_world(w), max_time_s=60.0,
                             start=Pose2D(1.5, 1.0, 0.0), control_period_s=PERIOD_S)
    assert result.outcome == 'collision' and result.contacts == 1
    assert 'touched an obstacle' in result.reason
    assert result.final_pose[0] == pytest.approx(3.9 - 0.1, abs=0.03)
    assert result.min_clearance_m >= 0.0


@pytest.mark.parametrize('name', ['default', 'u_trap', 'rooms'])
def test_a_masked_sector_of_nan_beams_still_reaches_the_goal_without_contact(name, monkeypatch):
    """A 360 degree scanner whose rear 120 degrees read NaN (a mast, a driver's mask).

    Two thirds of the beams are valid, one third NaN, in one run fixed to the sensor: the robot
    must not drive into that sector, turns to look instead, and still reaches the goal.
    """
    scan = LaserModel.scan
    masked_scans = []

    def masked(self, world_, robot_pose, stamp_s=0.0):
        out = scan(self, world_, robot_pose, stamp_s)
        angles = out.angle_min_rad + out.angle_increment_rad * np.arange(len(out.ranges_m))
        ranges = out.ranges_m.copy()
        rear = np.abs(np.angle(np.exp(1j * (angles - math.pi)))) < math.radians(60)
        ranges[rear] = np.nan
        masked_scans.append(np.count_nonzero(rear) / len(ranges))
        return dataclasses.replace(out, ranges_m=ranges)

    monkeypatch.setattr(LaserModel, 'scan', masked)
    result = run(name, 'left')
    assert masked_scans and min(masked_scans) > 0.3
    assert result.outcome == 'reached', result.reason
    assert result.contacts == 0 and result.min_clearance_m > 0.0


@pytest.mark.parametrize('name, seed', [('clutter', 1), ('default', 0)])
def test_range_noise_sigma_keeps_noise_out_of_contact_recovery(name, seed):
    """Issue 11: sigma 2 cm, 2 % dropouts, with and without range_noise_sigma_m.

    With the paper's parameters and each reading as read (rules 9, 14 and 15 off) the noise
    alone puts returns inside r (contact recovery although the disc of radius r is clear); with
    range_noise_sigma_m set to the laser's sigma and still each reading as read there is none
    (the parameter alone does it); with the defaults (the noise read off the scans, rules 14
    and 15) there is none, and told, the time to the goal stays within 1.3x of the noiseless
    run. (The symptom is the noise's: in the default world the paper run enters
    contact recovery with 4 of the seeds 0-4 since rule 16, not with seed 2, used before it.)
    """
    w = world(name)
    laser = laser_for_world(w, noise_sigma_m=0.02, dropout_prob=0.02)

    def go(params, laser_settings):
        return run_closed_loop(w, params, laser_settings, max_time_s=MAX_TIME_S,
                               control_period_s=0.1, seed=seed)
    single = params_for_world(w, strategy='right', range_average_s=0.0, surface_fit=False)
    paper = go(single, laser)
    assert any(m == Mode.CONTACT.value for _t, m in paper.modes)     # the symptom
    # the parameter alone (each reading as read) keeps the noise out of contact recovery
    told_alone = go(single.with_changes(range_noise_sigma_m=0.02), laser)
    check(name, told_alone)
    assert all(m != Mode.CONTACT.value for _t, m in told_alone.modes), told_alone.modes
    untold = go(params_for_world(w, strategy='right'), laser)
    check(name, untold)
    assert all(m != Mode.CONTACT.value for _t, m in untold.modes), untold.modes
    params = params_for_world(w, strategy='right', range_noise_sigma_m=0.02)
    noisy = go(params, laser)
    check(name, noisy)
    assert all(m != Mode.CONTACT.value for _t, m in noisy.modes), noisy.modes
    clean = go(params_for_world(w, strategy='right'), laser_for_world(w))
    assert noisy.time_s <= 1.3 * clean.time_s, (noisy.time_s, clean.time_s)


def test_averaged_readings_keep_a_noisy_forest_within_1_3_times_the_noiseless_time():
    """Issue 11 item 1 with rule 9: sigma 2 cm told, the pillar forest's gaps stay open.

    One reading's 3 sigma closes the forest's narrower gaps (2 (r + 6 cm) wide), and strategy
    right took 150 s against 37 s without noise. Averaged along each beam over a second of
    scans, the noise term is about 2 cm: the run is within 1.3x of the noiseless paper run, and
    with range_average_s 0 it is not.
    """
    w = world('pillar_forest')
    clean = run_closed_loop(w, params_for_world(w, strategy='right'), laser_for_world(w),
                            max_time_s=MAX_TIME_S, control_period_s=0.1)
    assert clean.outcome == 'reached'
    noisy_laser = laser_for_world(w, noise_sigma_m=0.02, dropout_prob=0.02)
    told = params_for_world(w, strategy='right', range_noise_sigma_m=0.02)
    limit_s = 1.3 * clean.time_s
    averaged = run_closed_loop(w, told, noisy_laser, max_time_s=limit_s, control_period_s=0.1,
                               seed=1)
    check('pillar_forest', averaged)
    assert all(m != Mode.CONTACT.value for _t, m in averaged.modes), averaged.modes
    single = run_closed_loop(w, told.with_changes(range_average_s=0.0), noisy_laser,
                             max_time_s=limit_s, control_period_s=0.1, seed=1)
    assert single.outcome == 'timeout' and single.contacts == 0, single.summary_line()


class _Recording(runner_module.Navigator):
    """The navigator, keeping each step's pose and output."""

    steps: list = []

    def step(self, scan, pose, dt_s):
        out = super().step(scan, pose, dt_s)
        _Recording.steps.append((pose, out))
        return out


def _check_recovery(w, steps, result):
    """Contact recovery moves away from the obstacle (never nearer), then the run goes on."""
    body = params_for_world(w).body_radius_m
    contact = [k for k, (_p, o) in enumerate(steps) if o.mode is Mode.CONTACT]
    assert contact, 'no contact recovery'
    for k in contact:
        before = float(w.clearance(steps[k][0].xy)[0])
        after = float(w.clearance(steps[k + 1][0].xy)[0])
        assert after >= before - 1e-9, (k, before, after)        # backs or turns away only
        assert before > body
    assert contact[-1] < len(steps) - 1 and steps[contact[-1] + 1][1].mode is not Mode.CONTACT
    assert result.outcome == 'reached' and result.contacts == 0, result.summary_line()


def test_a_robot_started_closer_than_r_to_an_obstacle_backs_away_then_reaches_the_goal(
        monkeypatch):
    w = world('default')
    monkeypatch.setattr(runner_module, 'Navigator', _Recording)
    _Recording.steps = []
    start = Pose2D(2.28, 1.0, 0.2)        # 0.12 m from the wall at x = 2.4: inside r = 0.13
    assert 0.10 < float(w.clearance(start.xy)[0]) < 0.13
    result = run_closed_loop(w, params_for_world(w), laser_for_world(w), start=start,
                             max_time_s=MAX_TIME_S, control_period_s=0.1)
    assert _Recording.steps[0][1].mode is Mode.CONTACT
    _check_recovery(w, _Recording.steps, result)


def test_a_robot_pushed_closer_than_r_mid_run_turns_or_backs_away_then_goes_on(monkeypatch):
    from nav_subgoal.sim.robot import DiffDriveRobot
    w = world('default')
    monkeypatch.setattr(runner_module, 'Navigator', _Recording)
    _Recording.steps = []
    step = DiffDriveRobot.step
    calls = []

    def pushed(self, command, dt_s, world_):
        calls.append(1)
        if len(calls) == 40:              # a push: 0.115 m from the wall, facing it
            self.pose = Pose2D(2.285, 1.6, 0.3)
            return False
        return step(self, command, dt_s, world_)
    monkeypatch.setattr(DiffDriveRobot, 'step', pushed)
    assert 0.10 < float(w.clearance(np.array([2.285, 1.6]))[0]) < 0.13
    result = run_closed_loop(w, params_for_world(w), laser_for_world(w), max_time_s=MAX_TIME_S,
                             control_period_s=0.1)
    assert _Recording.steps[39][1].mode is not Mode.CONTACT
    assert _Recording.steps[40][1].mode is Mode.CONTACT
    _check_recovery(w, _Recording.steps, result)
