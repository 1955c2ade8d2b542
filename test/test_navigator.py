"""Algorithm 3 and Fig. 7: the navigator driven through synthetic scan sequences."""
import math

import numpy as np
import pytest
from scenes import box, cast, clearance, drive, integrate, opf_from_points, polyline

from nav_subgoal.planner.navigator import BLIND_REASON, Navigator, VERDICT_SCANS
from nav_subgoal.planner.obstacle_points import ScanError
from nav_subgoal.planner.params import ParameterError, PlannerParams
from nav_subgoal.planner.types import LaserScan, Mode, Pose2D, VelocityCommand

WALL = polyline((1.5, -1.0), (1.5, 1.2))
U_TRAP = polyline((0.0, -1.0), (2.0, -1.0), (2.0, 1.0), (0.0, 1.0))   # open toward -x
SPIRAL = polyline((0.6, -0.6), (0.6, 0.6), (-0.6, 0.6), (-0.6, -1.0), (1.0, -1.0),
                  (1.0, 1.0), (-1.0, 1.0))


def run(segments, start, goal, strategy='left', **kw):
    nav = Navigator(PlannerParams(strategy=strategy))
    nav.set_goal(*goal)
    return nav, drive(nav, segments, start, **kw)


@pytest.mark.parametrize('strategy', ['left', 'right', 'closer'])
def test_wall_across_the_goal_line_is_passed_and_the_goal_reached(strategy):
    nav, r = run(WALL, Pose2D(), (3.0, 0.0), strategy)
    assert r['final'] is Mode.GOAL_REACHED
    assert np.hypot(*(r['pose'].xy - [3.0, 0.0])) <= nav.params.goal_tolerance_m
    assert not r['contact']
    assert r['min_clearance'] > nav.params.body_radius_m
    first = next(o for o in r['outputs'] if o.subgoal_xy is not None)
    side = {'left': 1, 'right': -1, 'closer': -1}[strategy]   # the wall is shorter below
    assert np.sign(first.subgoal_xy[1]) == side
    assert first.blocking_set and first.opf is not None and first.obf is not None


def test_closer_strategy_takes_the_exit_nearer_the_goal():
    wall = polyline((1.5, -0.4), (1.5, 2.0))     # much longer on the left
    nav = Navigator(PlannerParams(strategy='closer'))
    nav.set_goal(3.0, 0.0)
    out = nav.step(cast(Pose2D(), wall), Pose2D(), 0.1)
    assert out.left_exit_xy is not None and out.right_exit_xy is not None
    d_left = np.hypot(*(out.left_exit_xy - [3.0, 0.0]))
    d_right = np.hypot(*(out.right_exit_xy - [3.0, 0.0]))
    assert d_right < d_left
    np.testing.assert_allclose(out.subgoal_xy, out.right_exit_xy)


@pytest.mark.parametrize('strategy,mode', [('left', Mode.FOLLOWING_LEFT),
                                           ('right', Mode.FOLLOWING_RIGHT)])
def test_u_trap_starts_boundary_following_records_d_min_and_escapes(strategy, mode):
    start = Pose2D(0.8, 0.0, 0.0)
    nav, r = run(U_TRAP, start, (3.5, 0.0), strategy)
    assert r['final'] is Mode.GOAL_REACHED and not r['contact']
    assert r['modes'][0] is mode       # every exit of the trap leads away from the goal
    first = r['outputs'][0]
    assert first.d_min_m == pytest.approx(np.hypot(3.5 - 0.8, 0.0))
    # it leaves boundary following only once moving toward the goal gets closer than d_min
    # (Step 4(b)): the subgoal it then takes is closer to the goal than d_min by the margin
    i = next(k for k, m in enumerate(r['modes']) if m is Mode.MOVING_TO_GOAL)
    leave = r['outputs'][i]
    assert 'approaching to look again' in leave.reason or \
        np.hypot(*(leave.subgoal_xy - [3.5, 0.0])) < first.d_min_m - nav.params.progress_margin_m
    other = Mode.FOLLOWING_RIGHT if strategy == 'left' else Mode.FOLLOWING_LEFT
    assert other not in r['mode_set']


def test_direction_is_fixed_for_the_whole_following_episode():
    _, r = run(SPIRAL, Pose2D(), (3.0, 0.0), 'left')
    assert r['final'] is Mode.GOAL_REACHED
    assert Mode.FOLLOWING_RIGHT not in r['mode_set']
    d_mins = [o.d_min_m for o in r['outputs'] if o.mode is Mode.FOLLOWING_LEFT]
    assert d_mins and all(b <= a for a, b in zip(d_mins, d_mins[1:]))   # never grows


@pytest.mark.parametrize('strategy', ['left', 'right', 'closer'])
def test_enclosed_goal_is_reported_unreachable(strategy):
    _, r = run(box(2.0, -1.0, 4.0, 1.0), Pose2D(), (3.0, 0.0), strategy)
    assert r['final'] is Mode.UNREACHABLE
    reason = r['outputs'][-1].reason
    assert not r['contact']
    # rule 4: proven by the returns seen from the places it followed the box from, or by a lap
    if 'went round the goal' in reason:
        lap_m = float(reason.split('a lap of ')[1].split(' m')[0])
        assert lap_m > 8.0           # at least the 2 m x 2 m box's perimeter: a whole lap
    else:
        assert 'places along the way wall the goal off' in reason, reason
        assert any(o.mode in (Mode.FOLLOWING_LEFT, Mode.FOLLOWING_RIGHT) for o in r['outputs'])


def test_goal_inside_an_obstacles_expanded_circle_is_unreachable_once_the_scans_agree():
    wall = polyline((2.0, -1.0), (2.0, 1.0))
    nav = Navigator(PlannerParams())
    nav.set_goal(2.05, 0.0)
    outs = [nav.step(cast(Pose2D(), wall), Pose2D(), 0.1) for _ in range(VERDICT_SCANS)]
    assert all(o.mode is not Mode.UNREACHABLE and 'looking again' in o.reason
               and o.command.is_zero for o in outs[:-1])
    assert outs[-1].mode is Mode.UNREACHABLE and 'inside' in outs[-1].reason
    assert outs[-1].command.is_zero


def test_closed_blocking_set_is_unreachable():
    ring = np.array([[(math.cos(a), math.sin(a)), (math.cos(b), math.sin(b))]
                     for a, b in zip(np.linspace(0, 2 * math.pi, 60)[:-1],
                                     np.linspace(0, 2 * math.pi, 60)[1:])]) * 0.5
    nav = Navigator(PlannerParams())
    nav.set_goal(3.0, 0.0)
    for _ in range(VERDICT_SCANS):
        out = nav.step(cast(Pose2D(), ring), Pose2D(), 0.1)
    assert out.mode is Mode.UNREACHABLE and 'closed' in out.reason


def test_reached_goal_stops_and_stays_stopped():
    nav = Navigator(PlannerParams())
    nav.set_goal(0.02, 0.0)
    out = nav.step(cast(Pose2D(), WALL), Pose2D(), 0.1)
    assert out.mode is Mode.GOAL_REACHED and out.command.is_zero
    assert nav.step(cast(Pose2D(), WALL), Pose2D(), 0.1).mode is Mode.GOAL_REACHED


def test_turns_in_place_before_driving_and_respects_limits():
    nav = Navigator(PlannerParams())
    nav.set_goal(-2.0, 0.0)                     # behind the robot
    outs = [nav.step(cast(Pose2D(), WALL), Pose2D(), 0.1) for _ in range(3)]
    assert all(o.command.linear_mps == 0.0 for o in outs)
    assert 0 < abs(outs[0].command.angular_radps) <= nav.params.max_angular_accel_radps2 * 0.1
    _, r = run(WALL, Pose2D(), (3.0, 0.0))
    v = np.array([o.command.linear_mps for o in r['outputs']])
    w = np.array([o.command.angular_radps for o in r['outputs']])
    p = PlannerParams()
    assert np.all(np.abs(v) <= p.max_linear_speed_mps + 1e-12)
    assert np.all(np.abs(w) <= p.max_angular_speed_radps + 1e-12)
    assert np.all(np.diff(np.abs(v)) <= p.max_linear_accel_mps2 * 0.1 + 1e-9)


def test_limited_field_of_view_never_drives_into_the_unseen_sector():
    nav = Navigator(PlannerParams())
    nav.set_goal(-2.0, 0.5)                     # behind a 180 degree scanner
    pose = Pose2D()
    for _ in range(40):
        out = nav.step(cast(pose, WALL, beams=361, fov_rad=math.pi), pose, 0.1)
        heading_to_subgoal = math.atan2(*(out.subgoal_xy - pose.xy)[::-1])
        if out.command.linear_mps > 0:
            off = abs((heading_to_subgoal - pose.yaw_rad + math.pi) % (2 * math.pi) - math.pi)
            assert off < math.pi / 2 - 0.2
        pose = Pose2D(pose.x_m, pose.y_m, pose.yaw_rad + out.command.angular_radps * 0.1)
    assert abs(pose.yaw_rad) > 2.0              # it turned round to look first


@pytest.mark.parametrize('fov,beams', [(math.pi, 361), (1.5 * math.pi, 541)])
def test_limited_field_of_view_reaches_the_goal_past_a_u_trap(fov, beams):
    _, r = run(U_TRAP, Pose2D(0.8, 0.0, 0.0), (3.5, 0.0), 'left', fov_rad=fov, beams=beams)
    assert r['final'] is Mode.GOAL_REACHED and not r['contact']


def test_return_closer_than_r_makes_it_back_away_never_across_a_return():
    wall = polyline((0.1, -1.0), (0.1, 1.0))   # 0.10 m ahead: inside r = 0.13
    nav = Navigator(PlannerParams())
    nav.set_goal(3.0, 0.0)
    pose = Pose2D()
    for _ in range(80):
        out = nav.step(cast(pose, wall), pose, 0.1)
        if out.mode is not Mode.CONTACT:
            break
        if out.command.linear_mps > 0:          # only ever drives away from the wall
            assert math.cos(pose.yaw_rad) < -0.9
        th = pose.yaw_rad + out.command.angular_radps * 0.1
        v = out.command.linear_mps * 0.1
        pose = Pose2D(pose.x_m + v * math.cos(th), pose.y_m + v * math.sin(th), th)
    assert out.mode is not Mode.CONTACT
    assert pose.x_m < 0.1 - nav.params.effective_radius_m + 1e-3


def test_current_segment_is_rechecked_and_replanned_when_an_obstacle_appears():
    nav = Navigator(PlannerParams())
    nav.set_goal(3.0, 0.0)
    first = nav.step(cast(Pose2D(), np.zeros((0, 2, 2))), Pose2D(), 0.1)
    np.testing.assert_allclose(first.subgoal_xy, [3.0, 0.0])
    again = nav.step(cast(Pose2D(), np.zeros((0, 2, 2))), Pose2D(), 0.1)
    assert not again.replanned
    blocked = nav.step(cast(Pose2D(), WALL), Pose2D(), 0.1)
    assert blocked.replanned and blocked.subgoal_xy[0] < 1.5


def test_params_change_at_run_time_and_invalid_values_are_refused():
    nav = Navigator(PlannerParams())
    nav.set_params(nav.params.with_changes(strategy='right'))
    assert nav.params.strategy == 'right'
    with pytest.raises(ParameterError, match='strategy'):
        nav.params.with_changes(strategy='sideways')
    with pytest.raises(ParameterError, match='body_radius_m'):
        PlannerParams(body_radius_m=-0.1)
    with pytest.raises(ParameterError, match='nonsense'):
        nav.params.with_changes(nonsense=1.0)
    for steps in (-1, 2.5, True):
        with pytest.raises(ParameterError, match='memory_search_steps'):
            PlannerParams(memory_search_steps=steps)


def test_cancel_goal_stops_and_idles():
    nav = Navigator(PlannerParams())
    nav.set_goal(3.0, 0.0)
    nav.step(cast(Pose2D(), WALL), Pose2D(), 0.1)
    nav.cancel_goal()
    out = nav.step(cast(Pose2D(), WALL), Pose2D(), 0.1)
    assert out.mode is Mode.IDLE and out.command.is_zero


def test_same_inputs_give_the_same_outputs():
    _, a = run(SPIRAL, Pose2D(), (3.0, 0.0), 'closer')
    _, b = run(SPIRAL, Pose2D(), (3.0, 0.0), 'closer')
    assert [(o.command.linear_mps, o.command.angular_radps) for o in a['outputs']] == \
        [(o.command.linear_mps, o.command.angular_radps) for o in b['outputs']]


def test_an_empty_scan_drives_straight_to_the_goal():
    nav = Navigator(PlannerParams())
    nav.set_goal(1.0, 0.0)
    empty = LaserScan(-math.pi, 2 * math.pi / 360, 0.02, 8.0, np.full(360, np.inf))
    out = nav.step(empty, Pose2D(), 0.1)
    assert out.mode is Mode.MOVING_TO_GOAL and out.command.linear_mps > 0


def test_leaves_following_only_where_moving_toward_the_goal_makes_progress():
    # Fig. 7: "Is subgoal closer to goal?" decides between moving toward the goal and
    # following: following ends where the subgoal of Step 1 is closer to the goal than d_min
    # by the margin; a robot closer than d_min whose way to the goal is still blocked keeps
    # following (with the new, smaller d_min) instead of turning back.
    _, r = run(SPIRAL, Pose2D(), (3.0, 0.0), 'right')
    assert r['final'] is Mode.GOAL_REACHED
    outs = r['outputs']
    for prev, out in zip(outs, outs[1:]):
        if prev.mode in (Mode.FOLLOWING_LEFT, Mode.FOLLOWING_RIGHT) and \
                out.mode is Mode.MOVING_TO_GOAL:
            to_goal = np.hypot(*(out.subgoal_xy - [3.0, 0.0]))
            assert to_goal < prev.d_min_m - PlannerParams().progress_margin_m
            assert to_goal < out.distance_to_goal_m
    d_mins = [o.d_min_m for o in outs if o.mode is Mode.FOLLOWING_RIGHT]
    assert all(b <= a for a, b in zip(d_mins, d_mins[1:]))   # d_min never grows


@pytest.mark.parametrize('fill', [math.nan, 0.0, -1.0, 0.01])
def test_a_scan_whose_every_reading_is_invalid_is_refused(fill):
    """REP 117: NaN, 0, negative and below-range_min readings say nothing; all of them: refused."""
    nav = Navigator(PlannerParams())
    nav.set_goal(3.0, 0.0)
    bad = LaserScan(-math.pi, 2 * math.pi / 360, 0.05, 8.0, np.full(360, fill))
    with pytest.raises(ScanError) as refusal:
        nav.step(bad, Pose2D(), 0.1)
    assert refusal.value.kind == 'all_invalid' and 'invalid' in str(refusal.value)


def test_a_scan_of_too_close_readings_never_lets_the_robot_drive():
    nav = Navigator(PlannerParams())
    nav.set_goal(3.0, 0.0)
    bad = LaserScan(-math.pi, 2 * math.pi / 360, 0.05, 8.0, np.full(360, -math.inf))
    for _ in range(5):
        out = nav.step(bad, Pose2D(), 0.1)
        assert out.command.linear_mps == 0.0
    assert out.reason


@pytest.mark.parametrize('fill', [0.0, -0.5, -1e-3, 0.03])
def test_zero_and_negative_readings_toward_the_goal_are_a_blind_sector(fill):
    """Readings below range_min toward the goal: a blind sector, not free space.

    The safety hole of issue 11: readings below range_min (0.0, negative) were dropped as
    "no point", so the way looked free. They are invalid (REP 117), like NaN: a run of them is
    a blind sector the robot does not drive into; once the way is seen, it drives.
    """
    ranges = np.full(360, np.inf)
    ranges[170:191] = fill                                  # +/- 10 degrees around +x
    ahead = LaserScan(-math.pi, 2 * math.pi / 360, 0.05, 8.0, ranges)
    nav = Navigator(PlannerParams())
    nav.set_goal(3.0, 0.0)
    outs = [nav.step(ahead, Pose2D(), 0.1) for _ in range(10)]
    assert all(o.command.linear_mps == 0.0 for o in outs)
    assert all(o.reason == BLIND_REASON for o in outs)
    assert outs[-1].opf.unknown_count == 21 and outs[-1].opf.size == 0
    clear = LaserScan(-math.pi, 2 * math.pi / 360, 0.05, 8.0, np.full(360, np.inf))
    outs = [nav.step(clear, Pose2D(), 0.1) for _ in range(10)]
    assert outs[-1].command.linear_mps > 0.0


def test_too_close_readings_are_obstacle_points_at_range_min():
    ranges = np.full(360, np.inf)
    ranges[0] = -math.inf                        # REP 117: something inside range_min
    from nav_subgoal.planner.obstacle_points import build_obstacle_point_field
    opf = build_obstacle_point_field(LaserScan(-math.pi, 2 * math.pi / 360, 0.05, 8.0, ranges),
                                     Pose2D(), PlannerParams())
    np.testing.assert_allclose(opf.points_xy, [[-0.05, 0.0]], atol=1e-12)


@pytest.mark.parametrize('pose,dt', [(Pose2D(math.nan, 0.0, 0.0), 0.1),
                                     (Pose2D(0.0, 0.0, math.inf), 0.1), (Pose2D(), math.nan)])
def test_a_non_finite_pose_or_period_is_refused_with_a_clear_error(pose, dt):
    nav = Navigator(PlannerParams())
    nav.set_goal(3.0, 0.0)
    with pytest.raises(ValueError, match='finite'):
        nav.step(cast(Pose2D(), WALL), pose, dt)


def _nan_scan(nan_beams, beams: int = 360, increment: float | None = None) -> LaserScan:
    """Return a clear 360 degree scan (no return anywhere) with NaN at ``nan_beams``."""
    ranges = np.full(beams, np.inf)
    ranges[np.asarray(nan_beams, dtype=int) % beams] = np.nan
    inc = 2 * math.pi / beams
    if increment is not None and increment < 0:   # the same beams listed clockwise
        return LaserScan(math.pi - inc, -inc, 0.05, 8.0, ranges[::-1].copy())
    return LaserScan(-math.pi, inc, 0.05, 8.0, ranges)


@pytest.mark.parametrize('increment', [1.0, -1.0])
def test_a_run_of_nan_beams_is_not_in_view_a_single_dropout_is(increment):
    from nav_subgoal.planner.obstacle_points import build_obstacle_point_field
    params = PlannerParams()
    # beam 180 looks along +x (angle 0); a run of 5 NaN beams there, and one across the wrap
    opf = build_obstacle_point_field(_nan_scan([178, 179, 180, 181, 182, 358, 359, 0, 1],
                                               increment=increment), Pose2D(), params)
    assert not opf.in_view(0.0, 0.2) and opf.blind_toward(0.0, 0.2)
    assert not opf.in_view(math.pi, 0.2)                     # the run across the wrap
    assert opf.in_view(math.pi / 2, 0.2) and opf.in_view(-math.pi / 2, 0.2)
    assert not opf.in_view(math.radians(10), 0.2)            # within the margin of the run
    assert opf.in_view(math.radians(16), 0.2)                # beyond it (2 + 11.5 degrees)
    # single dropouts, even many, are gaps between returns, not blind sectors
    sparse = build_obstacle_point_field(_nan_scan(range(0, 360, 2), increment=increment),
                                        Pose2D(), params)
    assert sparse.blind_beams is None or not sparse.blind_beams.any()
    assert sparse.in_view(0.0, 0.2)
    # a 180 degree scanner: its own sector limits and its NaN runs both count
    ranges = np.full(181, np.inf)
    ranges[150:160] = np.nan                                 # 60..69 degrees left
    half = build_obstacle_point_field(LaserScan(-math.pi / 2, math.pi / 180, 0.05, 8.0, ranges),
                                      Pose2D(), params)
    assert half.in_view(0.0, 0.2) and not half.in_view(math.radians(65), 0.2)
    assert not half.in_view(math.pi, 0.2)


def test_nan_behind_the_robot_does_not_stop_it_nan_ahead_does():
    """Most beams NaN, but not toward the goal: it drives; a NaN run toward the goal: it waits."""
    behind = _nan_scan(list(range(0, 120)) + list(range(240, 360)))   # 2/3 of the beams
    nav = Navigator(PlannerParams())
    nav.set_goal(3.0, 0.0)
    outs = [nav.step(behind, Pose2D(), 0.1) for _ in range(10)]
    assert outs[-1].command.linear_mps > 0.0 and outs[-1].mode is Mode.MOVING_TO_GOAL
    ahead = _nan_scan(range(170, 191))                                # +/- 10 degrees of +x
    nav = Navigator(PlannerParams())
    nav.set_goal(3.0, 0.0)
    outs = [nav.step(ahead, Pose2D(), 0.1) for _ in range(10)]
    assert all(o.command.linear_mps == 0.0 for o in outs)
    assert all(o.reason == BLIND_REASON for o in outs)   # the first, planning, step too
    outs = [nav.step(_nan_scan([]), Pose2D(), 0.1) for _ in range(10)]  # the way clears
    assert outs[-1].command.linear_mps > 0.0 and outs[-1].reason != BLIND_REASON


def test_range_noise_a_return_inside_r_by_less_than_the_noise_is_no_contact():
    """Eq. 2 extended: a return inside r by less than 3 sigma is no contact.

    With sigma = 1 cm, a wall 0.115 m from C (inside r = 0.13, outside r - 3 sigma = 0.10) is
    no contact; its circles pass through C, so the robot drives on but never toward it. Without
    noise the same wall is a contact (recovery). Rules 9 and 15 off: each reading has its full
    3 sigma (averaged or fitted, the wall is known better and is a contact:
    test_range_average.py, test_surface_fit.py).
    """
    wall = polyline((-1.0, 0.115), (1.0, 0.115))
    paper = Navigator(PlannerParams())
    paper.set_goal(3.0, 0.0)
    assert paper.step(cast(Pose2D(), wall), Pose2D(), 0.1).mode is Mode.CONTACT
    single = PlannerParams(range_noise_sigma_m=0.01, range_average_s=0.0, surface_fit=False)
    nav = Navigator(single)
    nav.set_goal(3.0, 0.0)
    r = drive(nav, wall, Pose2D(), max_steps=600)
    assert r['final'] is Mode.GOAL_REACHED and not r['contact']
    assert np.all(np.diff(np.abs(r['path'][:40, 1] - 0.115)) >= -1e-9)  # never toward the wall
    closer = polyline((-1.0, 0.095), (1.0, 0.095))     # inside r - 3 sigma: a contact
    nav = Navigator(single)
    nav.set_goal(3.0, 0.0)
    nav.step(cast(Pose2D(), closer), Pose2D(), 0.1)    # within the noise: seen twice (rule 22)
    assert nav.step(cast(Pose2D(), closer), Pose2D(), 0.1).mode is Mode.CONTACT


@pytest.mark.parametrize('push_at', [0, 15])
def test_contact_recovery_when_started_or_pushed_into_a_corner_never_nears_a_wall(push_at):
    """Closer than r to two walls (a corner), at the start or pushed there mid-run.

    The robot turns or backs away: during recovery its distance to the walls never shrinks
    (no motion toward, let alone across, a return); then it leaves contact and reaches the goal.
    """
    corner = polyline((0.6, -1.0), (0.6, 0.6), (-1.0, 0.6))
    goal = (-1.5, -1.5)
    nav = Navigator(PlannerParams())
    nav.set_goal(*goal)
    r = nav.params.effective_radius_m
    pushed = Pose2D(0.6 - 0.115, 0.6 - 0.12, 0.8)       # 0.115 and 0.12 m from the walls
    pose = pushed if push_at == 0 else Pose2D(-0.3, -0.3, 0.0)
    modes, least = [], []
    for k in range(800):
        if k == push_at:
            pose = pushed
        out = nav.step(cast(pose, corner), pose, 0.1)
        modes.append(out.mode)
        least.append(clearance(pose.xy, corner))
        if out.mode.is_final:
            break
        pose = integrate(pose, out.command.linear_mps, out.command.angular_radps, 0.1)
    assert modes[push_at] is Mode.CONTACT and least[push_at] < r
    contact = [k for k, m in enumerate(modes) if m is Mode.CONTACT]
    for k in contact:
        assert least[k + 1] >= least[k] - 1e-9, (k, least[k], least[k + 1])
    assert modes[-1] is Mode.GOAL_REACHED
    assert min(least) > nav.params.body_radius_m


def test_drives_while_turning_only_as_far_as_the_lanes_slack_allows():
    from nav_subgoal.planner.controller import (
        MAX_SLACK_TURN_RAD,
        SLACK_SHARE,
        TURN_GAIN,
        track_segment,
    )
    p = PlannerParams()
    moving = VelocityCommand(p.max_linear_speed_mps, 0.0)
    start, target = np.zeros(2), np.array([2.0, 0.0])
    for yaw in (0.2, 0.5, 1.0):
        pose = Pose2D(0.0, 0.0, yaw)
        in_place = track_segment(pose, start, target, p, moving, 0.1, lateral_slack_m=0.0)
        assert in_place.linear_mps == 0.0 and in_place.angular_radps < 0.0
        slack = 0.05
        cmd = track_segment(pose, start, target, p, moving, 0.1, lateral_slack_m=slack)
        excursion = yaw / TURN_GAIN + yaw ** 2 / (2 * p.max_angular_speed_radps)
        if yaw > MAX_SLACK_TURN_RAD:
            assert cmd.linear_mps == 0.0
        else:
            assert 0.0 < cmd.linear_mps <= SLACK_SHARE * slack / excursion + 1e-12
            assert cmd.linear_mps * excursion <= 0.5 * slack + 1e-12   # within half the slack
    wide = track_segment(Pose2D(0.0, 0.0, 0.2), start, target, p, moving, 0.1,
                         lateral_slack_m=1.0)
    assert wide.linear_mps == pytest.approx(p.max_linear_speed_mps)



def test_a_turn_while_driving_takes_the_fastest_speed_whose_predicted_path_is_safe():
    # Rule 7: with no slack in the lane, the robot still drives while it turns if the path
    # the same law predicts (top speed first, then half, then a quarter) is safe.
    from nav_subgoal.planner.controller import predict_path, track_segment, TURN_SPEED_SHARES
    from nav_subgoal.planner.safety import path_is_safe
    p = PlannerParams()
    v_max = p.max_linear_speed_mps
    moving = VelocityCommand(v_max, 0.0)
    start, target, pose = np.zeros(2), np.array([2.0, 0.0]), Pose2D(0.0, 0.0, 0.5)
    assert TURN_SPEED_SHARES[:2] == (1.0, 0.5)

    def turn(check):
        return track_segment(pose, start, target, p, moving, 0.1, lateral_slack_m=0.0,
                             path_is_safe=check)
    assert turn(lambda path, margin: True).linear_mps == pytest.approx(v_max)
    blocked = turn(lambda path, margin: False)
    assert blocked.linear_mps == 0.0 and blocked.angular_radps < 0.0
    # The first predicted step is the command issued now, for one control period.
    cmd = turn(lambda path, margin: True)
    path, sagitta = predict_path(pose, start, target, p, moving, 0.1, v_max)
    heading = pose.yaw_rad + 0.5 * cmd.angular_radps * 0.1
    np.testing.assert_allclose(path[1], 0.1 * cmd.linear_mps * np.array(
        [math.cos(heading), math.sin(heading)]), atol=1e-12)
    assert 0.0 < sagitta < 1e-3
    assert abs(path[-1, 1]) < 0.02 and path[-1, 0] > 1.0      # back on the lane, 3 s ahead
    # A point just inside r + u of the top-speed path's bulge (left of [C S]) but clear of
    # the half-speed path: the robot takes half speed.
    peak = path[np.argmax(path[:, 1])]
    u = 0.02
    point = opf_from_points([(peak[0], peak[1] + p.effective_radius_m + u - 0.005)], u)
    half, half_sagitta = predict_path(pose, start, target, p, moving, 0.1, 0.5 * v_max)
    assert not path_is_safe(point, p, path, sagitta)
    assert path_is_safe(point, p, half, half_sagitta)
    chosen = turn(lambda path, margin: path_is_safe(point, p, path, margin))
    assert chosen.linear_mps == pytest.approx(0.5 * v_max)



def test_rounds_the_corners_of_a_box_at_speed_where_the_arc_is_safe():
    # Rule 7 closed loop: round a box between start and goal, the robot turns at each exit
    # while it drives. With the lane's slack alone (2 cm at an exit) it slowed to 1 cm/s at
    # both corners and turned almost in place.
    walls = np.concatenate([box(1.5, -0.6, 2.5, 0.4), box(-1.0, -2.0, 5.0, 2.0)])
    p = PlannerParams(strategy='closer')
    nav = Navigator(p)
    nav.set_goal(4.0, 0.0)
    run = drive(nav, walls, Pose2D(), max_steps=400, beams=720)
    assert run['final'] is Mode.GOAL_REACHED
    assert run['min_clearance'] >= p.effective_radius_m
    speeds = np.hypot(*np.diff(run['path'], axis=0).T) / 0.1
    cruising = speeds[int(np.argmax(speeds >= 0.99 * p.max_linear_speed_mps)):-10]
    assert cruising.size > 50 and cruising.min() >= 0.5 * p.max_linear_speed_mps


def test_rule_7_a_checked_turn_while_driving_reaches_max_driving_turn_rad():
    # Beyond pi/3 the lane's slack allows no drive, but a checked path does up to
    # max_driving_turn_rad (here 1.57); above that, and whenever the check fails, the robot
    # turns in place. The default limit is the slack's own.
    from nav_subgoal.planner.controller import MAX_SLACK_TURN_RAD, predict_path, track_segment
    assert PlannerParams().max_driving_turn_rad == pytest.approx(math.pi / 3, abs=1e-4)
    p = PlannerParams(max_driving_turn_rad=1.57)
    v_max = p.max_linear_speed_mps
    moving = VelocityCommand(v_max, 0.0)
    start, target = np.zeros(2), np.array([2.0, 0.0])
    assert MAX_SLACK_TURN_RAD == pytest.approx(math.pi / 3)

    def turn(yaw, check, params=p):
        return track_segment(Pose2D(0.0, 0.0, yaw), start, target, params, moving, 0.1,
                             lateral_slack_m=1.0, path_is_safe=check)
    for yaw in (1.1, 1.3, 1.55):
        checked = []
        cmd = turn(yaw, lambda path, margin: checked.append(path) or True)
        assert cmd.linear_mps == pytest.approx(v_max) and cmd.angular_radps < 0.0
        # what was checked is the path of the law that now drives: 3 s of it, which turn
        # the robot round toward S
        path = predict_path(Pose2D(0.0, 0.0, yaw), start, target, p, moving, 0.1, v_max)[0]
        np.testing.assert_allclose(checked[0], path)
        assert np.hypot(*(path[-1] - target)) < 1.2
        assert turn(yaw, lambda path, margin: False).linear_mps == 0.0
        assert turn(yaw, None).linear_mps == 0.0               # the slack alone: in place
        # with the default limit (the slack's), the robot turns in place there
        assert turn(yaw, lambda path, margin: True, PlannerParams()).linear_mps == 0.0
    beyond = turn(1.7, lambda path, margin: True)
    assert beyond.linear_mps == 0.0 and beyond.angular_radps < 0.0
    wider = turn(1.7, lambda path, margin: True, p.with_changes(max_driving_turn_rad=2.0))
    assert wider.linear_mps > 0.0
    with pytest.raises(ParameterError, match='max_driving_turn_rad'):
        p.with_changes(max_driving_turn_rad=math.pi)


def test_rule_7_a_turn_while_driving_never_orbits_a_near_subgoal():
    # A subgoal 0.25 m away at 83 degrees lies inside the circle the robot turns on at any of
    # the checked speeds (0.27 m at top speed): driving, it would circle it for ever. It turns
    # in place instead, and gets there; 2 m away at the same bearing it drives while it turns.
    from nav_subgoal.planner.controller import ORBIT_SHARE, track_segment
    p = PlannerParams(max_driving_turn_rad=1.57)
    moving = VelocityCommand(p.max_linear_speed_mps, 0.0)
    bearing = 1.45
    ahead = np.array([math.cos(bearing), math.sin(bearing)])
    assert 0.25 * p.max_linear_speed_mps / p.max_angular_speed_radps > \
        ORBIT_SHARE * 0.25 / (2 * math.sin(bearing))           # a quarter speed would orbit
    for distance, drives in ((0.25, False), (2.0, True)):
        start, target = np.zeros(2), distance * ahead
        first = track_segment(Pose2D(), start, target, p, moving, 0.1,
                              path_is_safe=lambda path, margin: True)
        assert (first.linear_mps > 0.0) is drives and first.angular_radps > 0.0
    pose, command = Pose2D(), moving
    for _ in range(100):
        command = track_segment(pose, start := np.zeros(2), 0.25 * ahead, p, command, 0.1,
                                path_is_safe=lambda path, margin: True)
        pose = integrate(pose, command.linear_mps, command.angular_radps, 0.1)
        if math.hypot(*(pose.xy - 0.25 * ahead)) <= p.subgoal_tolerance_m:
            break
    assert math.hypot(*(pose.xy - 0.25 * ahead)) <= p.subgoal_tolerance_m


def test_rule_7_rounds_right_angled_turns_between_far_subgoals_without_stopping():
    # The controller alone, closed loop round a 1.5 m square of subgoals (a chain's nodes),
    # each taken up 0.3 m before the last is reached: the next lies 75-90 degrees off the
    # heading. With the path check passing and max_driving_turn_rad 1.57, the robot never
    # stops to turn; with the default limit, the slack's pi/3, it turns in place at every
    # corner, and takes longer.
    from nav_subgoal.planner.controller import track_segment
    corners = [np.array(xy) for xy in ((1.5, 0.0), (1.5, 1.5), (0.0, 1.5), (0.0, 0.0))]

    def lap(params):
        pose, command, start, k, in_place, steps = Pose2D(), VelocityCommand(0.0, 0.0), \
            np.zeros(2), 0, 0, 0
        while k < len(corners) and steps < 1000:
            command = track_segment(pose, start, corners[k], params, command, 0.1,
                                    brake_at_target=k == len(corners) - 1,
                                    path_is_safe=lambda path, margin: True)
            in_place += command.linear_mps == 0.0 and command.angular_radps != 0.0
            pose, steps = integrate(pose, command.linear_mps, command.angular_radps, 0.1), \
                steps + 1
            reach = 0.3 if k < len(corners) - 1 else params.subgoal_tolerance_m
            if math.hypot(*(pose.xy - corners[k])) <= reach:
                start, k = corners[k], k + 1
        return k, in_place, steps
    done, in_place, steps = lap(PlannerParams(max_driving_turn_rad=1.57))
    old_done, old_in_place, old_steps = lap(PlannerParams())
    assert done == old_done == len(corners)
    assert in_place == 0 and old_in_place >= 3
    assert steps < old_steps


def test_passes_a_subgoal_at_speed_only_when_told_the_lane_beyond_it_is_safe():
    from nav_subgoal.planner.controller import track_segment
    p = PlannerParams()
    moving = VelocityCommand(p.max_linear_speed_mps, 0.0)
    near = track_segment(Pose2D(), np.zeros(2), np.array([0.05, 0.0]), p, moving, 0.025)
    through = track_segment(Pose2D(), np.zeros(2), np.array([0.05, 0.0]), p, moving, 0.025,
                            brake_at_target=False)
    assert near.linear_mps == pytest.approx(math.sqrt(2 * p.max_linear_accel_mps2 * 0.05))
    assert through.linear_mps == pytest.approx(p.max_linear_speed_mps)
