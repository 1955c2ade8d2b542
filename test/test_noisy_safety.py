"""A small seeded subset of benchmarks/noisy_safety.py (issue 11, item 7): zero contacts.

The benchmark runs 540 noisy closed-loop runs over the bench's families and prints the figures;
CI runs 8 of them with sigma 3 cm and 2 % dropouts, the planner told sigma: four with 5 %
spurious short returns (the issue's worst noise, with the speckle filter on; 100 simulated
seconds each) and four without, in which it drives close to the obstacles; and the four
without told nothing (the defaults: rules 14 and 15 read the noise off the scans; 100
simulated seconds each). The assertion is the safety one: the body never touches an obstacle;
and with spurious returns, rule 23 keeps them out of the obstacle points so that most runs
still end right (before it, all four timed out, the robot mostly holding still). One more run,
corridor 5 at sigma 1 cm, is the one wrong verdict of the 540 before rule 24.
"""
import importlib.util
from pathlib import Path
import sys

BENCHMARK = Path(__file__).resolve().parents[1] / 'benchmarks' / 'noisy_safety.py'


def _benchmark():
    spec = importlib.util.spec_from_file_location('noisy_safety', BENCHMARK)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module            # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


# (family, world index): small worlds where the robot drives close to the obstacles.
WORLDS = (('stress', 1), ('traps', 0), ('corridor', 0), ('unreachable', 1))
SPURIOUS_TIME_S = 100.0   # simulated seconds of each run with spurious returns (CI's budget)
UNTOLD_TIME_S = 100.0     # and of each untold run (the others end within 50 s)


def test_a_seeded_subset_of_the_noisy_runs_has_no_contact():
    bench = _benchmark()
    # the runs with spurious returns time out (the planner mostly holds still): 100 s of them
    runs = [bench.NoisyRun(family, index, 0.03, 0, 0.02, spurious,
                           max_time_s=SPURIOUS_TIME_S if spurious else 0.0)
            for spurious in (0.05, 0.0) for family, index in WORLDS]
    outcomes = [bench.run_noisy(run) for run in runs]
    assert all(o.contacts == 0 and o.outcome != 'collision' for o in outcomes), \
        [(o.case_id, o.outcome, o.reason) for o in outcomes]
    assert all(o.min_clearance_m > 0.0 for o in outcomes)
    totals = bench.tally(outcomes)[('total', '')]
    assert totals['runs'] == 8 and totals['contacts'] == 0
    # rule 23: with spurious returns most runs end right (2 reached, 1 unreachable found)
    spurious = [o for o in outcomes if o.run.spurious > 0.0]
    assert sum(o.outcome == o.expected for o in spurious) >= 3, \
        [(o.case_id, o.outcome, o.reason) for o in spurious]
    # without spurious returns the robot drives: the runs above are not all stopped at once
    driven = [o for o in outcomes if o.run.spurious == 0.0]
    assert sum(o.outcome == 'reached' for o in driven) >= 2
    assert min(o.min_clearance_m for o in driven) < 0.25     # m of the body, at 3 sigma = 9 cm


def test_untold_the_noise_read_off_the_scans_keeps_the_same_runs_off_the_obstacles():
    # the defaults (range_noise_sigma_m 0): rules 14 and 15 average and fit with the sigma
    # read, u_i keeps eq. 2's terms; sigma 3 cm, 2 % dropouts
    bench = _benchmark()
    runs = [bench.NoisyRun(family, index, 0.03, 0, 0.02, 0.0, told=False,
                           max_time_s=UNTOLD_TIME_S) for family, index in WORLDS]
    outcomes = [bench.run_noisy(run) for run in runs]
    assert all(o.contacts == 0 and o.outcome != 'collision' and o.min_clearance_m > 0.0
               for o in outcomes), [(o.case_id, o.outcome, o.reason) for o in outcomes]
    assert sum(o.outcome == 'reached' for o in outcomes) >= 2


def test_rule_24_spurious_returns_seen_through_from_elsewhere_prove_no_wall():
    # corridor 5 (a slot 2.2 r wide into the goal's room), sigma 1 cm told, 2 % dropouts, 5 %
    # spurious returns, strategy right: the robot follows the first room's walls, too
    # uncertain to enter the slot. Spurious returns that the speckle filter let through,
    # kept in rule 4's views, lay in the slot's mouth and the proof called the goal
    # unreachable at 239 s; the other views saw through them, and now they do not count.
    bench = _benchmark()
    run = bench.NoisyRun('corridor', 5, 0.01, 1, 0.02, 0.05, max_time_s=245.0)
    assert bench.STRATEGIES[run.seed % len(bench.STRATEGIES)] == 'right'
    outcome = bench.run_noisy(run)
    assert outcome.contacts == 0
    assert outcome.outcome != 'unreachable', outcome.reason
