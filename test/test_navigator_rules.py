"""Our termination rules of Alg. 3 (README, "Readings"), each with a test that fails without it.

The failure modes of issue 10 are reproduced in the stress worlds (config/worlds/stress_*.yaml)
and in hand-built scenes; each now ends right.
"""
import math
from pathlib import Path
import re

import numpy as np
import pytest
from scenes import bend, cast, drive, opf_from_points, polyline

from nav_subgoal.bench.suite import case_laser, case_params, mounted_params, variant_params
from nav_subgoal.bench.worlds import FAMILIES, generate_case
from nav_subgoal.planner.episode import (FollowingEpisode, FULL_TURN_RAD, MAX_PATH_PLACES,
                                         ProgressWatch, RunPath, VisitedPlaces)
from nav_subgoal.planner.exits import LEFT
from nav_subgoal.planner.navigator import Navigator, VERDICT_SCANS
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.types import Mode, Pose2D
from nav_subgoal.sim.laser import LaserModel
from nav_subgoal.sim.runner import laser_for_world, params_for_world, run_closed_loop
from nav_subgoal.sim.world import load_world

WORLDS = Path(__file__).resolve().parents[1] / 'config' / 'worlds'
STRATEGIES = ('left', 'right', 'closer')


def circle(center, radius, n=48):
    a = np.linspace(0.0, 2 * math.pi, n + 1)
    return polyline(*zip(center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)))


def run_world(name, strategy, period_s=0.2, max_time_s=400.0, **laser):
    w = load_world(WORLDS / f'{name}.yaml')
    return run_closed_loop(w, params_for_world(w, strategy=strategy),
                           laser_for_world(w, **laser), max_time_s=max_time_s,
                           control_period_s=period_s, seed=1)


# -- the lap: a full turn round the goal, back where following began ---------------------------

def walk(episode, points):
    for xy in points:
        episode.advance(np.asarray(xy, dtype=float))


# The verdicts of following (rule 4): a lap, or the returns seen from the places followed
# from walling the goal off, whichever comes first.
PROVEN = re.compile(r'went round the goal|seen from \d+ places along the way wall the goal off')


def test_a_lap_is_a_full_turn_round_the_goal_that_comes_back_to_the_start():
    goal = np.zeros(2)
    a = np.linspace(0.0, 2 * math.pi, 200)
    ring = np.column_stack((np.cos(a), np.sin(a)))
    episode = FollowingEpisode(LEFT, 1.0, ring[0], goal)
    walk(episode, ring[:150])                                   # three quarters round
    assert not episode.lap_complete(ring[149], 0.3)
    walk(episode, ring[150:])
    assert episode.lap_complete(ring[-1], 0.3)
    assert episode.winding_rad == pytest.approx(FULL_TURN_RAD, abs=1e-6)
    assert episode.arc_m == pytest.approx(2 * math.pi, rel=1e-3)
    assert '1.00 turns' in episode.evidence()


def test_shuttling_along_a_wall_or_circling_beside_the_goal_is_no_lap():
    goal = np.array([0.0, 2.0])
    shuttle = [(x, 0.0) for x in np.concatenate([np.linspace(-1, 1, 50), np.linspace(1, -1, 50)]
                                                * 3)]
    episode = FollowingEpisode(LEFT, 2.0, shuttle[0], goal)
    walk(episode, shuttle)
    assert episode.arc_m > 10.0 and abs(episode.winding_rad) < 1.0
    assert not episode.lap_complete(np.array(shuttle[-1]), 0.3)  # back at the start, no turn
    a = np.linspace(0.0, 4 * math.pi, 400)                       # twice round a pillar beside G
    loop = np.column_stack((3 + 0.5 * np.cos(a), 2 + 0.5 * np.sin(a)))
    episode = FollowingEpisode(LEFT, 2.5, loop[0], goal)
    walk(episode, loop)
    assert not episode.lap_complete(loop[-1], 0.3)


def test_winding_round_the_goal_without_coming_back_is_no_lap():
    goal = np.zeros(2)                   # out of a spiral that holds the goal: 1.6 turns
    a = np.linspace(0.0, 3.2 * math.pi, 300)
    spiral = np.column_stack(((1 + 0.2 * a) * np.cos(a), (1 + 0.2 * a) * np.sin(a)))
    episode = FollowingEpisode(LEFT, 1.0, spiral[0], goal)
    walk(episode, spiral)
    assert abs(episode.winding_rad) > FULL_TURN_RAD
    assert not episode.lap_complete(spiral[-1], 0.3)


def test_rule_12_a_loop_round_a_point_that_does_not_go_round_the_goal_is_an_island():
    goal = np.array([0.0, 2.0])
    a = np.linspace(0.0, 2.5 * math.pi, 250)                   # 1.25 turns round a pillar
    pillar = np.array([3.0, 2.0])
    loop = np.column_stack((3 + 0.5 * np.cos(a), 2 + 0.5 * np.sin(a)))
    episode = FollowingEpisode(LEFT, 2.5, loop[0], goal, place_spacing_m=0.03)
    walk(episode, loop[:150])                                   # three quarters round
    assert episode.island_loop(loop[149], pillar, 0.3) is None
    walk(episode, loop[150:])
    island = episode.island_loop(loop[-1], pillar, 0.3)
    assert island is not None and island.turns == pytest.approx(1.0, abs=0.1)
    assert island.length_m == pytest.approx(math.pi, rel=0.1)  # the last full turn only
    assert island.nearest_m == pytest.approx(2.5, abs=0.01)    # where it came nearest G
    # a ring round the goal (a lap's loop) and a shuttle along a wall are no island
    ring = np.column_stack((np.cos(a), 2 + np.sin(a)))
    episode = FollowingEpisode(LEFT, 1.0, ring[0], goal, place_spacing_m=0.03)
    walk(episode, ring)
    assert episode.island_loop(ring[-1], np.array([1.2, 2.0]), 0.3) is None
    shuttle = [(x, 0.0) for x in np.concatenate([np.linspace(-1, 1, 50), np.linspace(1, -1, 50)]
                                                * 3)]
    episode = FollowingEpisode(LEFT, 2.0, shuttle[0], goal, place_spacing_m=0.03)
    walk(episode, shuttle)
    assert episode.island_loop(np.array(shuttle[-1]), np.array([0.0, 0.3]), 0.3) is None
    # a long episode keeps a bounded record of its path, and still finds the loop at its end
    straight = np.column_stack((np.linspace(-20.0, 2.5, 9000), np.full(9000, 1.0)))
    episode = FollowingEpisode(LEFT, 2.5, straight[0], goal, place_spacing_m=0.001)
    walk(episode, straight)
    walk(episode, loop)
    assert len(episode.path.xy) <= MAX_PATH_PLACES and episode.path.spacing_m > 0.001
    island = episode.island_loop(loop[-1], pillar, 0.3)
    assert island is not None and island.turns == pytest.approx(1.0, abs=0.1)


class RecordingNavigator(Navigator):
    """The Navigator, keeping the status reason of every cycle."""

    def __init__(self, params):
        super().__init__(params)
        self.reasons = []

    def step(self, scan, pose, dt_s):
        out = super().step(scan, pose, dt_s)
        self.reasons.append(out.reason)
        return out


def test_rule_12_an_island_the_follower_circles_is_left_where_it_comes_nearest_the_goal():
    # config/worlds/pillar_forest.yaml with `left` and the noise told: following west along the
    # top wall, the follower takes up the pillar at (1.26, 7.45), 0.44 m from the wall, and
    # circled it (through the gap) until the time limit. Rule 12 ends that episode after one
    # loop, on the pillar's east side, and the run goes on toward the goal. (Rule 15 off: the
    # noise term is rule 9's, as when the failure was found; fitted, the margins are smaller
    # and the follower does not take up that pillar.)
    w = load_world(WORLDS / 'pillar_forest.yaml')
    params = params_for_world(w, strategy='left').with_changes(range_noise_sigma_m=0.02,
                                                               surface_fit=False)
    planner = RecordingNavigator(params)
    result = run_closed_loop(w, params, laser_for_world(w), max_time_s=300.0,
                             control_period_s=0.1, seed=0, planner=planner)
    assert result.outcome == 'reached' and result.contacts == 0, result.summary_line()
    assert any('not round the goal' in reason for reason in planner.reasons)


# -- rule 13: a memoryless path that repeats itself plans over memory from there ---------------

def leg(track, y0, y1, d_m=5.0, x_m=0.0, state=0, step_m=0.01):
    """Feed a straight leg along x = x_m from y0 to y1; return its end."""
    ys = np.arange(y0, y1, step_m if y1 > y0 else -step_m)
    for y in ys:
        track.add(np.array([x_m, y]), d_m, state)
    return np.array([x_m, ys[-1]])


REPEAT = dict(radius_m=0.13, min_back_m=4 * math.pi * 0.13, heading_tolerance_rad=math.pi / 4,
              margin_m=0.05)


def test_rule_13_a_path_twice_back_at_a_place_going_the_same_way_no_closer_is_a_repeat():
    track = RunPath(0.03)
    end = leg(track, 0.0, 4.0)                          # up the wall once: nothing behind
    assert track.repeat(end, **REPEAT) is None
    end = leg(track, 4.0, 0.0)                          # and down: the places, the other way
    assert track.repeat(end, **REPEAT) is None
    end = leg(track, 0.0, 2.0, x_m=0.05)                # up again, 5 cm aside: once again
    assert track.repeat(end, **REPEAT) is None
    leg(track, 2.0, 4.0), leg(track, 4.0, 0.0)
    end = leg(track, 0.0, 2.0, x_m=-0.05)               # and a third time: a repeat
    seen = track.repeat(end, **REPEAT)
    assert seen is not None and seen.back_m == pytest.approx(16.1, abs=0.2)
    assert seen.place_xy[1] == pytest.approx(1.95, abs=0.1)

    def three_times_up(track, **last):
        for _ in range(2):
            leg(track, 0.0, 4.0), leg(track, 4.0, 0.0)
        return track.repeat(leg(track, 0.0, 2.0, **last), **REPEAT)

    assert three_times_up(RunPath(0.03), x_m=0.3) is None        # 0.3 m aside
    assert three_times_up(RunPath(0.03), d_m=4.9) is None        # 10 cm closer to the goal
    assert three_times_up(RunPath(0.03), state=1) is None        # after a closer look
    across = RunPath(0.03)                              # through (0, 2) going east each time
    for _ in range(3):
        leg(across, 0.0, 4.0), leg(across, 4.0, 0.0)
    for x in np.arange(-1.0, 0.05, 0.01):
        across.add(np.array([x, 2.0]), 5.0)
    assert across.repeat(np.array([0.04, 2.0]), **REPEAT) is None
    small = RunPath(0.03)                               # round a loop shorter than 4 pi r
    for a in np.linspace(0.0, 2.0 * math.pi, 200):
        small.add(0.2 * np.array([math.cos(a), math.sin(a)]), 5.0)
    assert small.repeat(0.2 * np.array([1.0, 0.0]), **REPEAT) is None


def run_recording(family, index, strategy, max_time_s=None, **changes):
    """Run a bench case with its reasons recorded; return (result, reasons, navigator)."""
    fam = FAMILIES[family]
    case = generate_case(family, index)
    params = case_params(case, fam).with_changes(strategy=strategy, **changes)
    planner = RecordingNavigator(params)
    result = run_closed_loop(case.world, params, case_laser(case, fam),
                             max_time_s=max_time_s or fam.max_time_s, seed=case.noise_seed,
                             control_period_s=fam.control_period_s, planner=planner)
    return result, planner.reasons, planner


def test_rule_13_a_memoryless_run_that_repeats_itself_plans_over_memory():
    # Bench corridor 10 with `right` shuttled along the west wall of the start's room until the
    # time limit: the room's walls wrap round C, the wall behind the robot, seen at a grazing
    # angle, splits into fragments, and B's extreme exit lies back along the wall; the slot's
    # far end looked closed by far returns, and rule 4 refused the closer look (the robot had
    # been at the slot's mouth). The second pass up the wall hands the run to memory mode,
    # which goes through the slot.
    result, reasons, planner = run_recording('corridor', 10, 'right', memory_on_repeat=True)
    assert result.outcome == 'reached' and result.contacts == 0, result.summary_line()
    assert planner._repeat is not None and planner._repeat.back_m >= 4 * math.pi * 0.13
    assert any('planning over memory from here' in reason for reason in reasons)


def test_rule_13_a_run_planned_over_memory_from_a_repeat_keeps_the_memoryless_verdicts():
    # Bench unreachable 11 ("narrow") with `left`: the same shuttle, then memory mode, whose
    # wall of remembered r-discs would close the room. That wall is no verdict in such a run
    # (with range noise it closed passages the robot fits through): it follows Alg. 3 instead.
    result, reasons, planner = run_recording('unreachable', 11, 'left', max_time_s=120.0,
                                             memory_on_repeat=True)
    assert planner._repeat is not None and result.contacts == 0
    assert result.outcome == 'timeout', result.summary_line()
    assert any('is no verdict' in reason for reason in reasons)


def test_rule_13_is_off_by_default_so_a_repeating_run_stays_memoryless():
    # Rule 13's memory mode costs 0.10-0.35 s of CPU per simulated second under range noise
    # (benchmarks/repeat_handover.py), so it is asked for, not given: corridor 10 with `right`,
    # handed over at 81.5 s with the rule on, is still memoryless at 90 s with the defaults.
    assert PlannerParams().memory_on_repeat is False
    result, reasons, planner = run_recording('corridor', 10, 'right', max_time_s=90.0)
    assert result.outcome == 'timeout' and result.contacts == 0, result.summary_line()
    assert planner._repeat is None and not planner.plans_over_memory
    assert not any('planning over memory' in reason for reason in reasons)


# -- progress and stalls ---------------------------------------------------------------------

def test_progress_counts_only_a_decrease_by_the_margin():
    watch = ProgressWatch(margin_m=0.05, stall_s=5.0)
    watch.restart(np.zeros(2), 2.0, 0.0, 0.0)
    for k in range(1, 50):                          # 0.2 mm closer per cycle: 1 cm in all
        watch.update(np.array([0.01 * k, 0.0]), 2.0 - 0.0002 * k, 0.1 * k, 0.0)
    assert watch.no_progress_for_s(4.9) == pytest.approx(4.9)
    watch.update(np.array([0.6, 0.0]), 1.9, 5.0, 0.0)
    assert watch.no_progress_for_s(5.0) == 0.0


def test_a_stall_is_no_motion_and_no_change_of_d_or_a_full_turn_in_place():
    watch = ProgressWatch(margin_m=0.05, stall_s=3.0)
    watch.restart(np.zeros(2), 2.0, 0.0, 0.0)
    for k in range(1, 30):
        watch.update(np.array([0.001 * k, 0.0]), 2.0, 0.1 * k, 0.0)
    assert watch.stalled(2.9) is None
    watch.update(np.array([0.03, 0.0]), 2.0, 3.2, 0.0)
    assert 'neither' in watch.stalled(3.2)
    watch.restart(np.zeros(2), 2.0, 0.0, 0.0)
    for k in range(1, 50):                          # turning at 1.5 rad/s on the spot
        watch.update(np.zeros(2), 2.0, 0.1 * k, math.remainder(0.15 * k, 2 * math.pi))
    assert 'turns in place' in watch.stalled(4.9)
    watch.update(np.array([0.2, 0.0]), 1.8, 5.0, 0.0)
    assert watch.stalled(5.0) is None                # it moved: the watch starts again


def test_circling_a_small_loop_without_getting_closer_is_a_stall():
    # Rule 6: the distance travelled grows, but the place does not (bench forest 13, left: a
    # 0.3 m loop at a dead-end wedge between a pillar and the wall, for 100 s).
    def loop(watch, d_of_k, first, last):
        for k in range(first, last):
            a = 0.4 * k                               # 0.4 m/s round a circle of 0.1 m
            watch.update(np.array([0.1 * math.cos(a), 0.1 * math.sin(a)]), d_of_k(k), 0.1 * k,
                         math.remainder(a + math.pi / 2, 2 * math.pi))

    def swing(k):                                     # d(C, G) swings by more than the margin
        return 2.0 + 0.04 * math.sin(0.4 * k)
    watch = ProgressWatch(margin_m=0.05, stall_s=3.0, confined_m=0.5)
    watch.restart(np.array([0.1, 0.0]), 2.0, 0.0, 0.0)
    loop(watch, swing, 1, 30)
    assert watch.stalled(2.9) is None
    loop(watch, swing, 30, 32)
    assert 'within 0.50 m of one place for 3.1 s' in watch.stalled(3.1)
    # the same loop while d(C, G) keeps dropping (3 cm a cycle) is no stall
    watch.restart(np.array([0.1, 0.0]), 2.0, 0.0, 0.0)
    loop(watch, lambda k: 2.0 - 0.03 * k, 1, 40)
    assert watch.stalled(3.9) is None
    # nor is a path that leaves the place
    watch.restart(np.zeros(2), 2.0, 0.0, 0.0)
    for k in range(1, 40):
        watch.update(np.array([0.04 * k, 0.0]), 2.0, 0.1 * k, 0.0)
    assert watch.stalled(3.9) is None


def test_a_robot_that_cannot_move_is_a_stall_and_something_defined_happens():
    wall = polyline((1.5, -1.0), (1.5, 1.2))
    nav = Navigator(PlannerParams(stall_timeout_s=1.0))
    nav.set_goal(3.0, 0.0)
    pose = Pose2D()                                  # held in place: commands never move it
    reasons = [nav.step(cast(pose, wall), pose, 0.1).reason for _ in range(15)]
    assert any('stalled' in r and 'following the boundary' in r for r in reasons)
    assert nav.mode in (Mode.FOLLOWING_LEFT, Mode.FOLLOWING_RIGHT)


def test_in_memory_mode_a_stall_re_plans_the_chain_then_hands_over_to_alg_3():
    # Re-planning the chain from where it stalled may give the same chain (clutter:4 turned in
    # place by it for 130 s); a second stall at the same place hands over to Alg. 3's rule.
    wall = polyline((1.5, -1.0), (1.5, 1.2))
    nav = Navigator(PlannerParams(memory=True, stall_timeout_s=1.0))
    nav.set_goal(3.0, 0.0)
    pose = Pose2D()                                  # held in place: commands never move it
    outputs = [nav.step(cast(pose, wall), pose, 0.1) for _ in range(30)]
    reasons = [o.reason for o in outputs]
    first = next(k for k, r in enumerate(reasons) if 'stalled' in r)
    assert 're-planning the chain' in reasons[first]
    again = next(k for k, r in enumerate(reasons) if 'stalled again' in r)
    assert again > first and 'Alg. 3' in reasons[again]
    assert outputs[again].mode in (Mode.FOLLOWING_LEFT, Mode.FOLLOWING_RIGHT)
    assert outputs[again].chain_xy is None
    # the hand-over is bounded (stall_timeout_s): then memory mode plans a chain again
    later = [nav.step(cast(pose, wall), pose, 0.1) for _ in range(12)]
    assert later[0].chain_xy is None and later[-1].chain_xy is not None


# -- rule 1: moving toward the goal needs real progress ---------------------------------------

@pytest.mark.parametrize('strategy', STRATEGIES)
def test_goal_at_the_centre_of_a_solid_disc_is_unreachable_by_a_proof_not_a_timeout(strategy):
    nav = Navigator(PlannerParams(strategy=strategy))
    nav.set_goal(2.0, 0.0)
    r = drive(nav, circle((2.0, 0.0), 0.5), Pose2D(), max_steps=1500)
    assert r['final'] is Mode.UNREACHABLE and not r['contact']
    assert PROVEN.search(r['outputs'][-1].reason), r['outputs'][-1].reason
    assert Mode.FOLLOWING_LEFT in r['mode_set'] or Mode.FOLLOWING_RIGHT in r['mode_set']


# -- rule 2: the closer side holds ----------------------------------------------------------

def test_the_closer_side_does_not_flip_on_a_centimetre_of_difference():
    nav = Navigator(PlannerParams(strategy='closer'))
    nav.set_goal(3.0, 0.0)
    sides = []
    for k in range(20):      # the wall's ends change by 1 cm from one scan to the next
        a, b = (1.00, 1.01) if k % 2 else (1.01, 1.00)
        out = nav.step(cast(Pose2D(), polyline((1.5, -a), (1.5, b))), Pose2D(), 0.1)
        sides.append(np.sign(out.subgoal_xy[1]))
    assert len(set(sides)) == 1
    far = nav.step(cast(Pose2D(), polyline((1.5, -0.4), (1.5, 1.5))), Pose2D(), 0.1)
    assert np.sign(far.subgoal_xy[1]) == -1          # a clear difference does switch sides


def test_the_closer_strategy_enters_an_open_cup_that_holds_the_goal():
    result = run_world('stress_cup', 'closer')
    assert result.outcome == 'reached' and result.contacts == 0, result.summary_line()


# -- rule 3: the direction is fixed, reversals bounded -----------------------------------------

@pytest.mark.parametrize('max_reversals', [0, 1])
def test_reversals_of_the_following_direction_are_bounded_per_run(max_reversals):
    w = load_world(WORLDS / 'stress_spiral.yaml')
    params = params_for_world(w, strategy='left', max_reversals=max_reversals)
    result = run_closed_loop(w, params, laser_for_world(w, noise_sigma_m=0.02, dropout_prob=0.02),
                             max_time_s=150.0, control_period_s=0.2, seed=3,
                             keep_cycles=tuple(range(750)))
    reasons = [s.output.reason for s in result.snapshots.values()]
    reversals = {r.split('(')[-1] for r in reasons if 'following the other way' in r}
    assert len(reversals) <= max_reversals


# -- rule 4: unreachable means proven -------------------------------------------------------

BEAMS = 400
DELTA = 2 * math.pi / BEAMS


def ring_with_gap(radius_m, half_beams):
    """Return a circular room round the origin, open toward +x between beams +-half_beams.

    The beams at +-half_beams * delta just hit the room's wall, so the scan sees the opening
    exactly as wide as it is (2 R sin(half_beams delta)).
    """
    half = half_beams * DELTA - 1e-6
    a = np.linspace(half, 2 * math.pi - half, 1440)
    return polyline(*zip(radius_m * np.cos(a), radius_m * np.sin(a)))


def test_a_gap_closed_only_by_far_uncertainty_is_approached_not_called_closed():
    # a gap of 2.17 r 3 m away: u_i = r_i delta = 4.7 cm joins its sides into one closed ring
    r = PlannerParams().effective_radius_m
    room = ring_with_gap(3.0, 3)
    assert 2.1 * r < 2 * 3.0 * math.sin(3 * DELTA) < 2 * (r + 3.0 * DELTA)
    nav = Navigator(PlannerParams())
    nav.set_goal(6.0, 0.0)
    out = nav.step(cast(Pose2D(), room, beams=BEAMS), Pose2D(), 0.1)
    assert out.mode is not Mode.UNREACHABLE
    assert 'closed only by the uncertainty' in out.reason and 'approaching' in out.reason
    assert 0.5 < out.subgoal_xy[0] < 3.0 - r and abs(out.subgoal_xy[1]) < 0.05
    assert out.command.linear_mps > 0.0
    r_run = drive(nav, room, Pose2D(), beams=BEAMS, max_steps=600)
    assert r_run['final'] is Mode.GOAL_REACHED and not r_run['contact']


def test_a_gap_too_narrow_even_with_u_zero_is_a_proven_verdict():
    r = PlannerParams().effective_radius_m
    nav = Navigator(PlannerParams())
    nav.set_goal(6.0, 0.0)
    room = ring_with_gap(3.0, 2)                       # 2 R sin(2 delta) = 1.45 r
    assert 2 * 3.0 * math.sin(2 * DELTA) < 1.5 * r
    for _ in range(VERDICT_SCANS):
        out = nav.step(cast(Pose2D(), room, beams=BEAMS), Pose2D(), 0.1)
    assert out.mode is Mode.UNREACHABLE and 'even with every u_i = 0' in out.reason


def test_a_set_closed_only_round_its_own_corner_is_no_verdict():
    """Rule 4: Step 5 closes a set whose exits lie round a corner of the set itself.

    The bench's maze:3 (strategy left once said "unreachable" here): the robot at the bend
    of a dead end, whose 1.2 m mouth the lanes to the exits of the one boundary cannot see.
    The scan's r-discs do not wall the goal off, so there is no verdict; the robot looks
    again. A ring round the robot with a gap narrower than the body stays a verdict (above).
    """
    fam = FAMILIES['maze']
    case = generate_case('maze', 3)
    params = case_params(case, fam).with_changes(strategy='left')
    laser = LaserModel(case_laser(case, fam), seed=0)
    pose = Pose2D(6.1882, 14.8346, -2.1478)
    nav = Navigator(params)
    nav.set_goal(*case.world.goal)
    for k in range(2 * VERDICT_SCANS):
        out = nav.step(laser.scan(case.world, pose, stamp_s=0.1 * k), pose, 0.1)
        assert out.mode is not Mode.UNREACHABLE, out.reason
    assert 'do not wall the goal off' in out.reason
    assert out.command.linear_mps == 0.0 and out.command.angular_radps > 0.0   # looks round


def test_a_wall_seen_whole_only_from_several_places_is_a_proven_verdict():
    """Rule 4 from several places: a wall whose only gap is narrower than the body.

    The bench's unreachable:5. From beside the wall each scan sees the wall's far end at
    a grazing angle, too sparse for eq. 4, so no one scan is closed; following shuttles along
    the wall, which is no lap. The returns kept from the places it stood wall the goal off.
    """
    fam = FAMILIES['unreachable']
    case = generate_case('unreachable', 5)
    assert case.world.name.endswith('_narrow')
    params = case_params(case, fam).with_changes(strategy='left')
    laser = case_laser(case, fam)
    result = run_closed_loop(case.world, params, laser, max_time_s=fam.max_time_s,
                             seed=case.noise_seed, control_period_s=fam.control_period_s)
    assert result.outcome == 'unreachable' and result.contacts == 0, result.summary_line()
    assert 'seen from' in result.reason and 'places along the way wall the goal off' in \
        result.reason


def narrow_gap_told(index, max_time_s, **changes):
    fam = FAMILIES['stress_noisy']
    case = generate_case('stress_noisy', index)
    assert case.world.name.endswith('_narrow_gap')
    laser = case_laser(case, fam)
    params = case_params(case, fam).with_changes(range_noise_sigma_m=laser.noise_sigma_m,
                                                 **changes)
    return run_closed_loop(case.world, params, laser, max_time_s=max_time_s,
                           seed=case.noise_seed, control_period_s=fam.control_period_s)


@pytest.mark.parametrize('index', [10, 21])
def test_told_the_noise_a_proof_uses_each_returns_own_margin(index):
    # sigma 2 cm told, 2 % dropouts: a wall whose gap is 1.5 body radii. A proof with the
    # discs shrunk by one reading's 3 sigma (6 cm of r = 0.13 m) leaves the gap open, so
    # following shuttled along the wall for the 300 s; the returns averaged over many scans
    # (rule 9: 3 sigma / sqrt(n)) close it with discs of r less their own margin. Without
    # the averaging every return has one reading's margin, and no proof comes.
    result = narrow_gap_told(index, 80.0)
    assert result.outcome == 'unreachable' and result.contacts == 0, result.summary_line()
    assert 'wall the goal off' in result.reason or 'closed, even with every u_i = 0' in \
        result.reason
    assert narrow_gap_told(index, 80.0, range_average_s=0.0).outcome == 'timeout'


def test_over_memory_told_the_noise_a_proof_uses_each_remembered_points_own_margin():
    # The same wall over memory: the remembered points keep the margin of the averaged reading
    # their place came from (ObstacleMemory.noise_margin_m). With one reading's 3 sigma for
    # every remembered point the walls proof came only after 31 s and 5.6 m of driving.
    result = narrow_gap_told(21, 10.0, memory=True)
    assert result.outcome == 'unreachable' and result.contacts == 0, result.summary_line()
    assert 'over everything seen' in result.reason and 'wall it off' in result.reason
    assert result.time_s < 5.0


def test_a_proof_shrinks_each_disc_by_its_returns_own_margin():
    # A square room round G whose west wall, facing C, has a gap of 0.165 m (< 2 r = 0.26 m).
    # Discs of r less one reading's 3 sigma (6 cm) leave the gap open; returns averaged to a
    # margin of 1 cm close it, even if some returns far from the gap keep 6 cm; but not if
    # the gap's own edges do.
    params = PlannerParams(range_noise_sigma_m=0.02)
    nav = Navigator(params)
    nav.set_goal(2.0, 0.0)
    t = np.arange(-1.0, 1.0, 0.01)
    south, north = np.arange(-1.0, -0.075, 0.01), np.arange(0.085, 1.0, 0.01)
    west = np.concatenate((south, north))
    wall = np.vstack((np.column_stack((np.ones_like(west), west)),
                      np.column_stack((np.full_like(t, 3.0), t)),
                      np.column_stack((t + 2.0, np.full_like(t, -1.0))),
                      np.column_stack((t + 2.0, np.full_like(t, 1.0)))))
    c = np.array([0.0, 0.0])
    raw = np.full(wall.shape[0], params.range_noise_margin_m)
    assert not nav._walled_off_by(wall, c, noise_margin_m=raw)
    assert not nav._walled_off_by(wall, c)     # no margins given: one reading's, for all
    averaged = np.full(wall.shape[0], 0.01)
    assert nav._walled_off_by(wall, c, noise_margin_m=averaged)
    far = np.abs(wall[:, 1]) > 0.5
    assert nav._walled_off_by(wall, c, noise_margin_m=np.where(far, raw, averaged))
    edges = np.zeros(wall.shape[0], dtype=bool)
    edges[[south.size - 1, south.size]] = True       # the gap's two edge returns
    assert not nav._walled_off_by(wall, c, noise_margin_m=np.where(edges, raw, averaged))


@pytest.mark.parametrize('name', ['stress_corridor', 'stress_slot'])
@pytest.mark.parametrize('strategy', STRATEGIES)
def test_a_passage_2_2_r_wide_seen_from_3_m_is_the_way_not_a_verdict(name, strategy):
    result = run_world(name, strategy)
    assert result.outcome == 'reached' and result.contacts == 0, result.summary_line()


def run_case(family, index, strategy):
    fam = FAMILIES[family]
    case = generate_case(family, index)
    params = case_params(case, fam).with_changes(strategy=strategy)
    return run_closed_loop(case.world, params, case_laser(case, fam), max_time_s=fam.max_time_s,
                           seed=case.noise_seed, control_period_s=fam.control_period_s)


@pytest.mark.parametrize('strategy,seed', [('right', 104), ('closer', 100)])
def test_rule_4c_a_lap_round_the_goal_is_no_verdict_without_a_wall_of_returns(strategy, seed):
    # The noisy spiral (bench stress_noisy 5) with other noise seeds: the follower passed the
    # mouth of the way in, went once round the goal outside the inner turns, and the lap test
    # called the reachable goal unreachable (7 of 30 runs over seeds 100-109; these two at
    # 190 s and 241 s). The returns seen do not wall the goal off, so the lap is no proof:
    # following goes the other way, and the robot gets in.
    fam = FAMILIES['stress_noisy']
    case = generate_case('stress_noisy', 5)
    laser = case_laser(case, fam)
    params = mounted_params(variant_params(case_params(case, fam), f'nav_subgoal-{strategy}',
                                           laser), laser)
    nav = RecordingNavigator(params)
    result = run_closed_loop(case.world, params, laser, max_time_s=fam.max_time_s, seed=seed,
                             control_period_s=fam.control_period_s, planner=nav)
    assert result.outcome == 'reached' and result.contacts == 0, result.summary_line()
    assert any('do not wall the goal off' in reason for reason in nav.reasons)


def test_a_2_2_r_corridor_is_entered_by_an_exit_midway_across_its_mouth():
    # Our narrow-gap exit: the exit of the mouth's corner lay epsilon outside its circle, and so
    # 0.2 mm inside the far wall's circles (the corridor leaves 2.6 cm over 2 r, less its walls'
    # u_i): every Step 3 and 8 found the other wall in the way, and following went back and
    # forth at the mouth until the time limit. The exit now lies midway across the free band.
    result = run_case('corridor', 8, 'left')
    assert result.outcome == 'reached' and result.contacts == 0, result.summary_line()


@pytest.mark.parametrize('index', [3, 5, 9, 11])
def test_following_looks_closer_along_a_2_2_r_corridor_its_far_returns_close(index):
    # Rule 4 while following: inside the mouth, the corridor's far end looks closed by the far
    # returns' u_i = r_i delta, so Step 10 joins the far wall to B and following right turned
    # back out (timeouts). With u = 0, Step 3 goes along the corridor: the robot drives along
    # it as far as is safe and looks again.
    result = run_case('corridor', index, 'right')
    assert result.outcome == 'reached' and result.contacts == 0, result.summary_line()



def test_a_way_is_approached_again_only_from_nearer_than_the_robot_has_been_to_it():
    # Rule 4's bound on looking closer: the places the robot has been count as looks. Before,
    # only the places a look was asked from counted, so the robot could follow back out of a
    # deep U and approach the same way again, for ever, or turn back along a spiral's corridor
    # to look at a wall it had just passed.
    p = PlannerParams()
    key = np.array([5.0, 0.0])
    nav = Navigator(p)
    assert nav._closer_look(key, 2.4, 1.0)              # the first look: approach to 1 m
    nav._visited.add(np.array([4.0, 0.0]))              # the approach got there
    assert not nav._closer_look(key + 0.05, 2.5, 1.02)  # from 2.5 m again: no second approach
    assert nav._closer_look(key, 1.0, 0.5)              # a nearer look is still granted
    interrupted = Navigator(p)
    assert interrupted._closer_look(key, 2.4, 1.0)
    interrupted._visited.add(np.array([3.4, 0.0]))      # stopped 1.6 m away
    assert interrupted._closer_look(key, 2.5, 1.02)     # so it may be approached again
    passed = Navigator(p)
    passed._visited.add(np.array([5.0, -0.2]))          # it went by 0.2 m from the way
    assert not passed._closer_look(key, 2.0, 0.5)       # before it ever looked at it


def test_the_places_visited_are_thinned_to_the_progress_margin():
    places = VisitedPlaces(0.05)
    assert places.nearest_m(np.zeros(2)) == math.inf
    for x in np.arange(0.0, 2.0, 0.01):                 # 1 cm steps along x
        places.add(np.array([x, 0.0]))
    kept = places._xy[:places._count, 0]
    assert np.all(np.diff(kept) >= 0.05 - 1e-9) and np.all(np.diff(kept) <= 0.06 + 1e-9)
    assert places.nearest_m(np.array([1.0, 0.3])) == pytest.approx(0.3, abs=0.005)
    assert places.nearest_m(np.array([3.0, 0.0])) == pytest.approx(3.0 - kept[-1])
    bounded = VisitedPlaces(0.05, max_places=8)         # a long run: the record stays bounded
    for x in np.arange(0.0, 10.0, 0.05):
        bounded.add(np.array([x, 0.0]))
    assert bounded._count <= 8 and bounded.spacing_m > 0.05
    for x in np.arange(0.0, 10.0, 0.05):                # every place passed is still near one
        assert bounded.nearest_m(np.array([x, 0.0])) <= bounded.spacing_m + 1e-9


@pytest.mark.parametrize('strategy', STRATEGIES)
def test_a_deep_u_is_not_approached_again_after_following_back_out(strategy):
    # Bench stress 2 (a deep U across the way): inside the U the way past its end looks
    # closed only by far returns' u_i. The robot approached it, followed back to the U's
    # mouth, and, without the record above, approached it again until the time limit.
    result = run_case('stress', 2, strategy)
    assert result.outcome == 'reached' and result.contacts == 0, result.summary_line()


# -- rule 5 and the other stress worlds, all strategies ---------------------------------------

@pytest.mark.parametrize('name,expected', [('stress_disc', 'unreachable'),
                                           ('stress_cup', 'reached'),
                                           ('stress_deep_u', 'reached'),
                                           ('stress_spiral', 'reached'),
                                           ('stress_forest', 'reached')])
@pytest.mark.parametrize('strategy', STRATEGIES)
def test_stress_worlds_end_right(name, expected, strategy):
    result = run_world(name, strategy)
    assert result.outcome == expected and result.contacts == 0, result.summary_line()
    if expected == 'unreachable':
        assert PROVEN.search(result.reason), result.reason


@pytest.mark.parametrize('family,index', [('stress', 5), ('traps', 2)])
@pytest.mark.parametrize('strategy', STRATEGIES)
def test_following_goes_into_the_pocket_at_the_centre_of_a_spiral(family, index, strategy):
    # Rule 5: at the mouth of the last pocket the followed boundary's extreme exits lie out of
    # the pocket, across its mouth; the robot used to wind back out, round the goal, and call it
    # unreachable by the lap test. Now it goes round the tip of the mouth toward the goal.
    assert 'spiral' in generate_case(family, index).case_id
    result = run_case(family, index, strategy)
    assert result.outcome == 'reached' and result.contacts == 0, result.summary_line()


def test_following_ends_for_a_way_to_the_goal_only_with_the_exit_margin_to_spare():
    # Rule 5's leave: [CG] ends following when it clears every r + u_i by epsilon, as exits do;
    # a lane that grazes a point (slack below epsilon) is unsafe again on the next scan.
    nav = Navigator(PlannerParams())
    nav.set_goal(1.0, 0.0)
    p = nav.params
    r, eps = p.effective_radius_m, p.exit_margin_m
    for slack, clear in ((0.5 * eps, False), (1.5 * eps, True), (0.0, False)):
        opf = opf_from_points([(0.5, r + slack), (0.5, -1.0)], 0.0)
        assert nav._clear_by_margin(opf, opf.center_xy) is clear, slack
    # a goal nearer than epsilon to a point: its own nearness is all the slack asked for
    opf = opf_from_points([(1.05, r + 0.5 * eps)], 0.0)
    assert nav._clear_by_margin(opf, opf.center_xy)


def test_the_shipped_spiral_is_entered_by_following_left_at_the_bench_rate():
    # At 10 Hz (the bench's rate) following left reached the last pocket's mouth, where [CG]
    # grazed the tip of its wall: following and moving toward the goal took turns every cycle
    # for the last 120 s. With the leave margin and the way into the pocket it is reached.
    result = run_world('stress_spiral', 'left', period_s=0.1, max_time_s=300.0)
    assert result.outcome == 'reached' and result.contacts == 0, result.summary_line()


def test_a_verdict_needs_scans_that_agree_a_phantom_return_is_no_proof():
    # a ring of returns round the robot on one scan (phantoms), open space on the next
    a = np.linspace(0.0, 2 * math.pi, 200)
    ring = polyline(*zip(0.6 * np.cos(a), 0.6 * np.sin(a)))
    nav = Navigator(PlannerParams())
    nav.set_goal(3.0, 0.0)
    for k in range(3 * VERDICT_SCANS):
        phantom = k % 2 == 0
        out = nav.step(cast(Pose2D(), ring if phantom else np.zeros((0, 2, 2))), Pose2D(), 0.1)
        assert out.mode is not Mode.UNREACHABLE
        if phantom:
            assert 'looking again (1 of' in out.reason and out.command.is_zero


# Rule 16: at a corridor's bend the goal is round the corner the robot stands at (scenes.bend:
# the bench's maze 4, scaled by 0.6). Alg. 1 / 2's subgoals are the boundaries' extreme
# exits, down the corridor the robot came along: without the rule `left` follows the boundary
# away from the goal here (in the bench's maze 4 every strategy did); `right` and `closer`
# show that the corner's way is no worse where Alg. 2 finds one too.
BEND = bend()


@pytest.mark.parametrize('strategy', ['left', 'right', 'closer'])
def test_rule_16_the_goal_round_the_corner_of_a_bend_is_reached_without_following(strategy):
    nav = Navigator(PlannerParams(strategy=strategy))
    nav.set_goal(0.3, 0.9)
    run = drive(nav, BEND, Pose2D(0.07, -0.14, 0.0), max_steps=400)
    assert run['final'] is Mode.GOAL_REACHED and not run['contact']
    assert run['mode_set'] == {Mode.MOVING_TO_GOAL, Mode.GOAL_REACHED}
    length = float(np.sum(np.hypot(*np.diff(run['path'], axis=0).T)))
    assert length < 1.3             # the corner's way is 1.08 m; following first is > 3 m


@pytest.mark.parametrize('changes', [{'strategy': 'left'}, {'strategy': 'right'},
                                     {'strategy': 'closer'}, {'memory': True}])
def test_rule_19_a_goal_near_a_wall_seen_from_afar_is_approached_not_called_inside(changes):
    # 2 cm outside r of a wall, 5 m away: eq. 2's u_i from there (r_i delta, 9 cm) put the
    # goal inside the wall's expanded circles, and every mode called it unreachable within
    # 10 scans. Only the returns themselves (u_i = 0) prove a goal inside (rule 19); the
    # robot drives nearer, where u_i is small, and reaches it.
    p = PlannerParams(**changes)
    wall = polyline((-1.0, 0.0), (7.0, 0.0))
    nav = Navigator(p)
    nav.set_goal(5.0, p.effective_radius_m + 0.02)
    r = drive(nav, wall, Pose2D(0.0, 0.6, 0.0), max_steps=600)
    assert r['final'] is Mode.GOAL_REACHED and not r['contact'], r['outputs'][-1].reason
    # a goal on the wall's face (within r less the goal tolerance of a return) is inside
    nav = Navigator(p)
    nav.set_goal(5.0, p.effective_radius_m - p.goal_tolerance_m - 0.02)
    r = drive(nav, wall, Pose2D(0.0, 0.6, 0.0), max_steps=600)
    assert r['final'] is Mode.UNREACHABLE and 'inside' in r['outputs'][-1].reason


def test_rule_19_told_the_noise_a_return_proves_a_goal_inside_less_its_margin():
    # 6 cm from a wall seen 1 m off: |O G| + goal tolerance = 0.11 m < r = 0.13 m, inside;
    # told sigma = 1 cm, a return may lie 3 cm short of the wall: 0.11 > r - 3 sigma, no proof
    from nav_subgoal.planner.obstacle_memory import ObstacleMemory
    from nav_subgoal.planner.obstacle_points import build_obstacle_point_field
    from nav_subgoal.planner.subgoal_graph import _Lanes
    wall = polyline((-1.0, 0.0), (7.0, 0.0))
    pose = Pose2D(5.0, 1.0, 0.0)
    goal = np.array([5.0, 0.06])
    for sigma, inside in ((0.0, True), (0.01, False)):
        p = PlannerParams(range_noise_sigma_m=sigma)
        scan = cast(pose, wall)
        opf = build_obstacle_point_field(scan, pose, p)
        nav = Navigator(p)
        nav.set_goal(*goal)
        assert nav._goal_inside(opf, float(np.hypot(*(goal - pose.xy)))) is inside, sigma
        memory = ObstacleMemory(p)
        memory.update(scan, opf, p)
        lanes = _Lanes(memory, pose.xy, p, None, False)
        assert lanes.covers(goal, p.goal_tolerance_m) is inside, sigma


# Rule 22: sigma 1 cm told, each reading with its full 3 sigma (rules 9 and 15 off). The contact
# radius is max(r - 3 sigma, body) = 0.10 m; a return between 0.07 and 0.10 m may be noise.
NOISY_SINGLE = PlannerParams(range_noise_sigma_m=0.01, range_average_s=0.0, surface_fit=False)


def _wall_at(y_m: float):
    return polyline((-1.0, y_m), (1.0, y_m))


def test_rule_22_a_contact_within_the_noise_stops_for_one_scan_then_recovers_if_seen_again():
    from nav_subgoal.planner.navigator import CONTACT_LOOK_REASON
    nav = Navigator(NOISY_SINGLE)
    nav.set_goal(3.0, 0.0)
    held = nav.step(cast(Pose2D(), _wall_at(0.095)), Pose2D(), 0.1)
    assert held.mode is Mode.MOVING_TO_GOAL and held.reason == CONTACT_LOOK_REASON
    assert held.command.linear_mps == 0.0 and held.command.angular_radps == 0.0
    again = nav.step(cast(Pose2D(), _wall_at(0.095)), Pose2D(), 0.1)
    assert again.mode is Mode.CONTACT
    # seen again on the other side (another place): still the second scan in a row, recovery
    nav = Navigator(NOISY_SINGLE)
    nav.set_goal(3.0, 0.0)
    assert nav.step(cast(Pose2D(), _wall_at(0.095)), Pose2D(), 0.1).mode is not Mode.CONTACT
    assert nav.step(cast(Pose2D(), _wall_at(-0.095)), Pose2D(), 0.1).mode is Mode.CONTACT


def test_rule_22_a_single_short_reading_is_no_contact_recovery_and_the_robot_drives_on():
    # the wall is at 0.115 m (between the contact radius and r); one scan reads it 2 cm short
    nav = Navigator(NOISY_SINGLE)
    nav.set_goal(3.0, 0.0)
    assert nav.step(cast(Pose2D(), _wall_at(0.095)), Pose2D(), 0.1).mode is not Mode.CONTACT
    r = drive(nav, _wall_at(0.115), Pose2D(), max_steps=600)
    assert r['final'] is Mode.GOAL_REACHED and not r['contact']
    assert all(out.mode is not Mode.CONTACT for out in r['outputs'])


@pytest.mark.parametrize('sigma_m, y_m', [(0.01, 0.065), (0.0, 0.125)])
def test_rule_22_deeper_than_the_noise_or_without_noise_a_contact_recovers_at_once(sigma_m, y_m):
    # 0.065 m: more than 3 sigma inside the contact radius; without noise, r = 0.13 m itself
    nav = Navigator(NOISY_SINGLE.with_changes(range_noise_sigma_m=sigma_m))
    nav.set_goal(3.0, 0.0)
    assert nav.step(cast(Pose2D(), _wall_at(y_m)), Pose2D(), 0.1).mode is Mode.CONTACT
