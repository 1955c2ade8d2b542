"""``nav-subgoal bench``: the quick suite end to end (table, JSON, PNG, failures), --worlds."""
from dataclasses import replace
import json
import math
from pathlib import Path

import numpy as np
from PIL import Image
import pytest
import yaml

from nav_subgoal.bench.records import RunRecord
from nav_subgoal.bench.report import COLUMNS, json_report, quantile, summarise
from nav_subgoal.bench.suite import (case_laser, case_params, NAV_VARIANTS, planner_names,
                                     run_suite, SuiteConfig, variant_params)
from nav_subgoal.bench.userworlds import load_user_cases
from nav_subgoal.bench.worlds import FAMILIES, generate_case
from nav_subgoal.cli import main
from nav_subgoal.planner.params import PlannerParams

WORLDS = Path(__file__).resolve().parents[1] / 'config' / 'worlds'


@pytest.fixture(scope='module')
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp('bench')
    import subprocess
    import sys
    proc = subprocess.run([sys.executable, '-m', 'nav_subgoal.cli', 'bench', '--quick',
                           '--jobs', '2', '--json', str(out / 'new' / 'r.json'), '--png',
                           str(out / 'new' / 'r.png'), '--failures', str(out / 'fail')],
                          capture_output=True, text=True, timeout=600)
    return out, proc


def test_quick_bench_table_has_every_column_family_and_planner(quick):
    out, proc = quick
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    header = [c.strip() for c in lines[0].strip('|').split('|')]
    assert header == list(COLUMNS)
    rows = [[c.strip() for c in line.strip('|').split('|')] for line in lines[2:]
            if line.startswith('| ') and not line.startswith('| family')]
    table = [r for r in rows if len(r) == len(COLUMNS)]
    assert {r[0] for r in table} == set(planner_names())
    assert {r[1] for r in table} == set(FAMILIES)
    assert len(table) == len(planner_names()) * len(FAMILIES)
    assert 'worlds in' in proc.stdout and 'runs   [' in proc.stderr    # wall time, progress


def test_quick_bench_json_png_and_failure_plots(quick):
    out, _ = quick
    data = json.loads((out / 'new' / 'r.json').read_text())
    assert list(data) == ['results']
    assert all(list(row) == list(COLUMNS) for row in data['results'])
    assert {(r['planner'], r['family']) for r in data['results']} == \
        {(p, f) for p in planner_names() for f in FAMILIES}
    for row in data['results']:
        assert row['runs'] == FAMILIES[row['family']].quick
        assert 0.0 <= row['success_rate'] <= 1.0
    with Image.open(out / 'new' / 'r.png') as img:
        assert img.size[0] > 600 and img.size[1] > 300
    failures = sorted((out / 'fail').glob('*.png'))
    failed = sum(round(r['runs'] * (1.0 - r['success_rate'])) for r in data['results'])
    assert len(failures) == failed > 0
    outcomes = ('timeout', 'unreachable', 'collision', 'reached')
    for path in failures:
        world, planner, outcome = path.stem.split('__')
        assert planner in planner_names() and outcome in outcomes
        assert any(world.startswith(f + '_') for f in FAMILIES)


def test_nav_subgoal_variants_are_parameter_overrides():
    assert NAV_VARIANTS == {'nav_subgoal-left': {'strategy': 'left'},
                            'nav_subgoal-right': {'strategy': 'right'},
                            'nav_subgoal-closer': {'strategy': 'closer'},
                            'nav_subgoal-memory': {'memory': True, 'strategy': 'left'}}
    assert planner_names()[:4] == list(NAV_VARIANTS)
    for overrides in NAV_VARIANTS.values():                 # each one is valid PlannerParams
        PlannerParams().with_changes(**overrides)


def test_tell_noise_gives_the_variants_the_lasers_sigma_and_nothing_else():
    fam = FAMILIES['stress_noisy']
    case = generate_case('stress_noisy', 0)
    laser = case_laser(case, fam)
    assert laser.noise_sigma_m == pytest.approx(0.02)
    base = case_params(case, fam)
    told = variant_params(base, 'nav_subgoal-memory', laser, tell_noise=True)
    assert told.range_noise_sigma_m == pytest.approx(0.02) and told.memory
    plain = variant_params(base, 'nav_subgoal-memory', laser)
    assert plain.range_noise_sigma_m == 0.0            # the paper's eq. 2 unless told
    assert told == plain.with_changes(range_noise_sigma_m=0.02)
    quiet = case_laser(generate_case('stress', 0), FAMILIES['stress'])
    assert variant_params(base, 'nav_subgoal-left', quiet,
                          tell_noise=True).range_noise_sigma_m == 0.0


def test_the_command_line_passes_tell_noise_and_the_subsets_to_the_suite():
    import argparse
    from nav_subgoal.bench.cli import add_arguments, suite_config
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    cfg = suite_config(parser.parse_args(['--tell-noise', '--families', 'stress_noisy',
                                          '--planners', 'nav_subgoal-memory', '--jobs', '1']))
    assert cfg.tell_noise and cfg.families == ['stress_noisy'] and cfg.jobs == 1
    assert cfg.planners == ['nav_subgoal-memory'] and cfg.progress and not cfg.quick
    assert not suite_config(parser.parse_args([])).tell_noise
    # "worlds" names the --worlds DIR cases: alone it draws no family, beside others only those
    assert suite_config(parser.parse_args(['--worlds', 'd', '--families', 'worlds'])) \
        .families == []
    assert suite_config(parser.parse_args(['--worlds', 'd', '--families', 'maze', 'worlds'])) \
        .families == ['maze']
    assert suite_config(parser.parse_args(['--worlds', 'd'])).families is None


def test_a_parameter_file_and_p_reach_the_variants_under_the_robot_and_the_variant(tmp_path):
    import argparse
    from nav_subgoal.bench.cli import add_arguments, suite_config
    from nav_subgoal.bench.suite import run_case
    path = tmp_path / 'params.yaml'
    path.write_text('planner_node:\n  ros__parameters:\n    body_radius_m: 0.5\n'
                    '    strategy: right\n    progress_timeout_s: 7.0\n'
                    '    side_hysteresis_m: 0.2\n')
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    cfg = suite_config(parser.parse_args(['--params-file', str(path), '-p',
                                          'side_hysteresis_m:=0.3']))
    assert cfg.nav_changes == {'body_radius_m': 0.5, 'strategy': 'right',
                               'progress_timeout_s': 7.0, 'side_hysteresis_m': 0.3}
    fam = FAMILIES['stress']
    case = generate_case('stress', 0)
    _, result = run_case(case, fam, 'nav_subgoal-left', keep_result=True,
                         nav_changes=cfg.nav_changes)
    used = result.params
    assert used.progress_timeout_s == 7.0 and used.side_hysteresis_m == 0.3
    assert used.strategy == 'left'                          # the variant's own
    assert used.body_radius_m == fam.robot()['body_radius_m']   # the family's robot
    _, baseline = run_case(case, fam, 'bug2', keep_result=True, nav_changes=cfg.nav_changes)
    assert baseline.params.progress_timeout_s == PlannerParams().progress_timeout_s
    assert suite_config(parser.parse_args([])).nav_changes == {}


def record(expected, outcome, path=10.0, optimum=5.0, contacts=0, ms=(1.0,)):
    return RunRecord(planner='p', family='f', case_id='c', expected=expected, outcome=outcome,
                     reason='', path_length_m=path, time_s=2.0 * path, optimum_m=optimum,
                     max_speed_mps=0.5, contacts=contacts, cycles=len(ms),
                     planner_ms=np.asarray(ms, dtype=np.float32))


def test_the_report_counts_and_ratios_on_known_records():
    runs = [record('reached', 'reached', 6.0), record('reached', 'reached', 7.0),
            record('reached', 'timeout'), record('reached', 'unreachable'),
            record('unreachable', 'unreachable', ms=(1.0, 3.0)),
            record('reached', 'collision', contacts=1)]
    row = summarise(runs, 'p', 'f')
    assert row['runs'] == 6 and row['success_rate'] == pytest.approx(3 / 6)
    assert (row['collisions'], row['unreachable_correct'], row['false_unreachable'],
            row['timeouts']) == (1, 1, 1, 1)
    # Reachable runs: ratios 1.2, 1.4, inf, inf, inf -> median inf; the successes' ratios lead.
    assert math.isinf(row['path_ratio_median']) and math.isinf(row['path_ratio_p90'])
    row = summarise(runs[:3], 'p', 'f')
    assert row['path_ratio_median'] == pytest.approx(1.4)
    assert row['time_ratio_median'] == pytest.approx(7.0 * 2.0 * 0.5 / 5.0)
    assert json_report([summarise(runs, 'p', 'f')])['results'][0]['path_ratio_median'] is None
    assert quantile([1.0, 2.0, 3.0], 0.5) == 2.0 and quantile([1.0, math.inf], 0.5) == math.inf


def test_worlds_dir_adds_user_worlds_labelled_like_generated_ones(tmp_path):
    for name in ('passage_wide', 'enclosed_goal', 'maze'):
        data = yaml.safe_load((WORLDS / f'{name}.yaml').read_text())
        if 'image' in data:
            data['image'] = str(WORLDS / data['image'])
        (tmp_path / f'{name}.yaml').write_text(yaml.safe_dump(data))
    (tmp_path / 'broken.yaml').write_text('bounds: [0, 0]\n')
    cases, families, skipped = load_user_cases(tmp_path)
    by = {c.kind: c for c in cases}
    assert by['passage_wide'].expected == 'reached' and math.isfinite(by['passage_wide']
                                                                      .optimum_m)
    assert by['enclosed_goal'].expected == 'unreachable'
    assert by['maze'].world.grid is not None
    assert any(line.startswith('broken.yaml') for line in skipped)
    result = run_suite(SuiteConfig(families=[], planners=['grid_replanner'], jobs=1,
                                   extra_cases=[by['enclosed_goal']], extra_families=families,
                                   progress=False))
    assert [r.family for r in result.records] == ['worlds']
    assert result.records[0].outcome == 'unreachable'


def _bare_map(folder, name, cells):
    """Write a map_server map (PGM, 0.05 m cells, origin 0) with no start or goal key."""
    rows, cols = cells.shape
    (folder / f'{name}.pgm').write_bytes(b'P5\n%d %d\n255\n' % (cols, rows) + cells.tobytes())
    (folder / f'{name}.yaml').write_text(f'image: {name}.pgm\nresolution: 0.05\n'
                                         'origin: [0.0, 0.0, 0.0]\nnegate: 0\n'
                                         'occupied_thresh: 0.65\nfree_thresh: 0.196\n')


def test_a_map_without_a_goal_gets_reachable_start_goal_pairs_in_its_known_free_space(tmp_path):
    from nav_subgoal.bench.userworlds import PAIR_MIN_SPAN, START_CLEARANCE_FACTOR
    room = np.full((80, 120), 254, dtype=np.uint8)         # 6 x 4 m, walls round, a block
    room[:2, :] = room[-2:, :] = room[:, :2] = room[:, -2:] = 0
    room[30:50, 40:50] = 0
    room[:, 80:] = 205                                     # the east third unknown (outside)
    _bare_map(tmp_path, 'room', room)
    cells = np.full((40, 40), 0, dtype=np.uint8)           # 2 x 2 m, all but a slot occupied
    cells[17:23, 2:38] = 254                               # 0.3 m wide: the body, no more
    _bare_map(tmp_path, 'slot', cells)
    cases, families, skipped = load_user_cases(tmp_path, pairs=2, seed=0)
    assert [c.kind for c in cases] == ['room_0', 'room_1']
    assert any(line.startswith('slot.yaml: no goal key, and no reachable') for line in skipped)
    fam = families['worlds']
    need = START_CLEARANCE_FACTOR * (fam.effective_radius_m + fam.margin_m)
    for case in cases:
        start, goal = np.array(case.world.start.xy), np.array(case.world.goal)
        assert case.expected == 'reached' and math.isfinite(case.optimum_m)
        assert np.hypot(*(goal - start)) >= PAIR_MIN_SPAN * math.hypot(6.0, 4.0)
        assert case.world.clearance_upto(np.stack([start, goal]), 1.0).min() >= need - 0.05
        assert start[0] < 4.0 and goal[0] < 4.0                # never in the unknown third
    again, _, _ = load_user_cases(tmp_path, pairs=2, seed=0)
    other, _, _ = load_user_cases(tmp_path, pairs=2, seed=1)
    assert [c.world.goal for c in again] == [c.world.goal for c in cases]
    assert [c.world.goal for c in other] != [c.world.goal for c in cases]
    none, _, skipped = load_user_cases(tmp_path, pairs=0)
    assert none == [] and any('no goal key (and --pairs 0)' in line for line in skipped)
    # the map is closed at its bounds, as its ground truth is; the time limit grows with the
    # optimum, and the runs take it
    from nav_subgoal.bench.suite import case_time_limit_s, run_case
    from nav_subgoal.bench.userworlds import TIME_LIMIT_FACTOR
    for case in cases:
        assert case.world.walls
        assert case_time_limit_s(case, fam) == max(
            fam.max_time_s, TIME_LIMIT_FACTOR * case.optimum_m / fam.max_speed_mps)
    longer, families, _ = load_user_cases(tmp_path, pairs=2, seed=0, max_time_s=900.0)
    assert families['worlds'].max_time_s == 900.0
    assert [case_time_limit_s(c, families['worlds']) for c in longer] == [900.0, 900.0]
    short = replace(cases[0], meta={**cases[0].meta, 'max_time_s': 0.5})
    record, _ = run_case(short, fam, 'nav_subgoal-closer')
    assert record.outcome == 'timeout' and record.time_s <= 0.5 + 1e-9


def test_bad_bench_options_exit_2(capsys):
    assert main(['bench', '--jobs', '-1']) == 2
    assert 'error' in capsys.readouterr().err
    assert main(['bench', '-p', 'memory_search_steps:=1.5']) == 2
    assert 'must be a whole number' in capsys.readouterr().err
    assert main(['bench', '--worlds', '.', '--pairs', '-1']) == 2
    assert '--pairs: must be >= 0' in capsys.readouterr().err
    assert main(['bench', '--worlds', '.', '--max-time', '0']) == 2
    assert '--max-time: must be > 0' in capsys.readouterr().err
    assert main(['bench', '--families', 'worlds']) == 2
    assert '--families worlds: needs --worlds DIR' in capsys.readouterr().err
    assert main(['bench', '-p', 'side_hysteresis_m:=-1']) == 2
    assert 'side_hysteresis_m: must be >= 0' in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(['bench', '--planners', 'nonsense'])
