"""``nav-subgoal sim``: JSON output, exit codes, progress on stderr, plots."""
import json
from pathlib import Path

import numpy as np
from PIL import Image
import pytest
import yaml

from nav_subgoal.cli import main
from nav_subgoal.planner.exits import LEFT, RIGHT
from nav_subgoal.sim.figures import make_figures
from nav_subgoal.sim.plot import both_pairs, plot_run, plot_world
from nav_subgoal.sim.runner import JSON_KEYS, laser_for_world, params_for_world, run_closed_loop
from nav_subgoal.sim.world import load_world

WORLDS = Path(__file__).resolve().parents[1] / 'config' / 'worlds'


def test_json_to_stdout_is_only_json(capsys):
    code = main(['sim', str(WORLDS / 'default.yaml'), '--json', '-', '--period', '0.2',
                 '--max-time', '120'])
    out, err = capsys.readouterr()
    assert code == 0
    summary = json.loads(out)                    # nothing but the JSON on stdout
    assert set(JSON_KEYS) <= set(summary)
    assert summary['outcome'] == 'reached' and summary['contacts'] == 0
    assert summary['strategy'] == 'closer' and summary['world'] == 'default'
    assert 'default [closer]: reached' in err      # the one-line summary goes to stderr here
    assert 't=  10.0 s' in err                   # progress lines


def test_options_reach_the_run(tmp_path, capsys):
    out_json = tmp_path / 'r.json'
    code = main(['sim', str(WORLDS / 'passage_wide.yaml'), '--strategy', 'right',
                 '--radius', '0.08', '--max-range', '3', '--beams', '200', '--fov', '270',
                 '--noise', '0.0', '--dropout', '0.0', '--seed', '3', '--start', '1', '1', '0',
                 '--goal', '6', '4', '--goal-tolerance', '0.1', '--max-time', '200',
                 '--period', '0.2', '--json', str(out_json), '--quiet'])
    out, err = capsys.readouterr()
    assert code == 0 and err == ''
    summary = json.loads(out_json.read_text())
    assert summary['strategy'] == 'right'
    assert summary['start'] == [1.0, 1.0, 0.0] and summary['goal'] == [6.0, 4.0]
    assert summary['outcome'] == 'reached'
    assert np.hypot(summary['final_pose'][0] - 6, summary['final_pose'][1] - 4) <= 0.1
    assert out.startswith('passage_wide [right]: reached')


def test_max_speed_reaches_the_run(capsys):
    runs = {}
    for speed in ('0.2', '0.4'):
        assert main(['sim', str(WORLDS / 'default.yaml'), '--json', '-', '--period', '0.2',
                     '--max-time', '300', '--max-speed', speed, '--quiet']) == 0
        runs[speed] = json.loads(capsys.readouterr()[0])
    assert runs['0.2']['outcome'] == runs['0.4']['outcome'] == 'reached'
    # Half the speed: the same kind of path takes clearly longer, and no faster than 0.2 m/s.
    assert runs['0.2']['time_s'] > 1.5 * runs['0.4']['time_s']
    assert runs['0.2']['path_length_m'] <= 0.2 * runs['0.2']['time_s'] + 1e-6


def test_outcome_other_than_reached_still_exits_0(capsys):
    code = main(['sim', str(WORLDS / 'passage_narrow_closed.yaml'), '--json', '-',
                 '--period', '0.2'])
    out, _ = capsys.readouterr()
    assert code == 0 and json.loads(out)['outcome'] == 'unreachable'
    code = main(['sim', str(WORLDS / 'spiral.yaml'), '--json', '-', '--max-time', '2'])
    assert code == 0 and json.loads(capsys.readouterr()[0])['outcome'] == 'timeout'


@pytest.mark.parametrize('args, message', [
    (['missing.yaml'], 'no such world file'),
    (['{w}', '--noise', '-1'], '--noise'),
    (['{w}', '--radius', '0'], '--radius'),
    (['{w}', '--max-speed', '0'], '--max-speed'),
    (['{w}', '--beams', '1'], '--beams'),
    (['{w}', '--fov', '400'], 'fov_deg'),
    (['{w}', '--dropout', '1.5'], 'dropout_prob'),
    (['{w}', '--start', '3.6', '3.4', '0'], 'start: a robot of radius'),
    (['{w}', '--goal', '99', '0'], 'goal'),
    (['{w}', '--max-time', 'nan'], '--max-time'),
])
def test_bad_input_exits_2_with_one_line(args, message, capsys):
    args = [a.format(w=WORLDS / 'default.yaml') for a in args]
    assert main(['sim', *args]) == 2
    out, err = capsys.readouterr()
    assert out == '' and err.startswith('nav-subgoal sim: error: ') and message in err
    assert len(err.strip().splitlines()) == 1


def test_a_world_without_goal_needs_one(tmp_path, capsys):
    data = yaml.safe_load((WORLDS / 'default.yaml').read_text())
    data['goal'] = None
    path = tmp_path / 'nogoal.yaml'
    path.write_text(yaml.safe_dump(data))
    assert main(['sim', str(path)]) == 2
    assert 'give one (--goal X Y)' in capsys.readouterr()[1]


def _png_size(path: Path):
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    with Image.open(path) as img:
        return img.size


def test_plot_option_writes_a_png(tmp_path, capsys):
    png = tmp_path / 'sub' / 'run.png'
    code = main(['sim', str(WORLDS / 'paper_fig8.yaml'), '--max-range', '1', '--plot', str(png),
                 '--period', '0.2', '--quiet'])
    assert code == 0 and 'wrote' in capsys.readouterr()[1]
    width, height = _png_size(png)
    assert width > 1.8 * height           # two panels: the path and the chosen cycle
    png2 = tmp_path / 'cycle.png'
    assert main(['sim', str(WORLDS / 'default.yaml'), '--plot', str(png2), '--plot-cycle', '5',
                 '--period', '0.2', '--quiet']) == 0
    assert _png_size(png2)[0] > 1.8 * _png_size(png2)[1]


def test_plots_of_grid_worlds_and_of_a_bare_world(tmp_path):
    w = load_world(WORLDS / 'maze.yaml')
    result = run_closed_loop(w, params_for_world(w, strategy='closer'), laser_for_world(w),
                             max_time_s=5.0, control_period_s=0.2)
    path = plot_run(w, result, tmp_path / 'maze.png', radius_m=0.13)
    assert path.is_file() and _png_size(path)[0] > 500
    assert plot_world(w, tmp_path / 'world.png').is_file()
    w = load_world(WORLDS / 'rooms.yaml')
    assert plot_world(w, tmp_path / 'rooms.png').is_file()


def test_the_figure_shows_both_pairs_and_agrees_with_the_navigator():
    w = load_world(WORLDS / 'paper_fig8.yaml')
    for strategy, side in (('left', LEFT), ('right', RIGHT)):
        result = run_closed_loop(w, params_for_world(w, strategy=strategy), laser_for_world(w),
                                 max_time_s=0.5)
        snap = result.snapshots['first_blocked']
        pairs = both_pairs(snap, result.params, result.goal)
        assert set(pairs) == {LEFT, RIGHT}
        chosen = snap.output.left_exit_xy if side == LEFT else snap.output.right_exit_xy
        np.testing.assert_allclose(pairs[side].subgoal_xy, chosen)
        assert pairs[side].blocking_set == snap.output.blocking_set
        assert not np.allclose(pairs[LEFT].subgoal_xy, pairs[RIGHT].subgoal_xy)


def test_the_paper_figures_in_one_command(tmp_path):
    written = make_figures(tmp_path, period_s=0.2)
    names = sorted(p.name for p in written)
    assert names == ['fig12a.png', 'fig12b.png', 'fig12c.png', 'fig13a.png', 'fig13b.png',
                     'fig13c.png', 'fig8.png']
    for path in written:
        assert _png_size(path)[0] > 500


def _params_file(tmp_path: Path, document: dict) -> str:
    path = tmp_path / 'params.yaml'
    path.write_text(yaml.safe_dump(document))
    return str(path)


def test_a_ros_parameter_file_reaches_the_run_under_the_options(tmp_path, capsys):
    # As --ros-args --params-file reads it: the wildcard section first, the node's own on top
    # of it; the node's topics and frames are not the planner's and are named as not used.
    path = _params_file(tmp_path, {
        '/**': {'ros__parameters': {'strategy': 'left', 'max_linear_speed_mps': 0.3}},
        '/robot1/planner_node': {'ros__parameters': {'strategy': 'right', 'memory': True,
                                                     'odom_frame': 'odom'}},
        'fake_laser_node': {'ros__parameters': {'beams': 5}},
    })
    default = str(WORLDS / 'default.yaml')
    assert main(['sim', default, '--params-file', path, '--json', '-', '--max-time', '3',
                 '--quiet']) == 0
    out, err = capsys.readouterr()
    summary = json.loads(out)
    assert summary['strategy'] == 'right' and summary['memory'] is True
    assert 'not used here: odom_frame' in err and 'beams' not in err
    assert 'default [right, memory]:' in err
    # The options apply over the file.
    assert main(['sim', default, '--params-file', path, '--no-memory', '--strategy', 'closer',
                 '--json', '-', '--max-time', '3', '--quiet']) == 0
    summary = json.loads(capsys.readouterr()[0])
    assert summary['strategy'] == 'closer' and summary['memory'] is False


def test_the_shipped_parameter_file_sets_every_planner_parameter(capsys):
    from nav_subgoal.planner.params import planner_changes_from_ros_parameters, PlannerParams
    config = Path(__file__).resolve().parents[1] / 'config' / 'nav_subgoal.yaml'
    changes, _ = planner_changes_from_ros_parameters(yaml.safe_load(config.read_text()))
    assert set(changes) == set(PlannerParams().as_dict())
    assert main(['sim', str(WORLDS / 'default.yaml'), '--params-file', str(config), '--json', '-',
                 '--max-time', '2', '--quiet']) == 0
    assert json.loads(capsys.readouterr()[0])['memory'] is changes['memory']


@pytest.mark.parametrize('document, message', [
    ({'planner_node': {'ros__parameters': {'strategy': 'up'}}}, 'strategy: must be one of'),
    ({'planner_node': {'ros__parameters': {'memory': 'yes'}}}, 'memory: must be true or false'),
    ({'other_node': {'ros__parameters': {'strategy': 'left'}}}, 'no section for planner_node'),
    ({'planner_node': {'strategy': 'left'}}, 'expected a ros__parameters mapping'),
    (['strategy', 'left'], 'maps node names to'),
])
def test_a_bad_parameter_file_exits_2_with_one_line(tmp_path, document, message, capsys):
    path = _params_file(tmp_path, document)
    assert main(['sim', str(WORLDS / 'default.yaml'), '--params-file', path]) == 2
    out, err = capsys.readouterr()
    assert out == '' and err.startswith('nav-subgoal sim: error: ') and message in err
    assert len(err.strip().splitlines()) == 1


def test_an_unreadable_parameter_file_exits_2_with_one_line(tmp_path, capsys):
    path = tmp_path / 'bad.yaml'
    path.write_text('planner_node:\n  ros__parameters: [\n')
    for name in (str(path), str(tmp_path / 'missing.yaml')):
        assert main(['sim', str(WORLDS / 'default.yaml'), '--params-file', name]) == 2
        err = capsys.readouterr()[1]
        assert err.startswith('nav-subgoal sim: error: --params-file: cannot read')
        assert len(err.strip().splitlines()) == 1


def test_p_assignments_reach_the_run_over_the_file(tmp_path, capsys):
    path = _params_file(tmp_path, {'planner_node': {'ros__parameters': {
        'strategy': 'left', 'memory': True}}})
    assert main(['sim', str(WORLDS / 'default.yaml'), '--params-file', path, '-p',
                 'strategy:=right', '-p', 'memory_search_steps:=50', '--json', '-',
                 '--max-time', '2', '--quiet']) == 0
    summary = json.loads(capsys.readouterr()[0])
    assert summary['strategy'] == 'right' and summary['memory'] is True
    assert main(['sim', str(WORLDS / 'default.yaml'), '-p', 'memory_search_steps:=5.5']) == 2
    assert 'memory_search_steps must be a whole number' in capsys.readouterr()[1]


def test_a_parameter_file_may_nest_the_namespace_as_ros_2_files_do():
    from nav_subgoal.planner.params import planner_changes_from_ros_parameters
    nested = {'/robot1': {'planner_node': {'ros__parameters': {'strategy': 'left',
                                                                'odom_frame': 'odom'}},
                          'fake_laser_node': {'ros__parameters': {'beams': 5}}},
              '/**': {'ros__parameters': {'strategy': 'right', 'memory': True}}}
    assert planner_changes_from_ros_parameters(nested) == (
        {'strategy': 'left', 'memory': True}, ['odom_frame'])     # the node's own over /**
    flat = {'/robot1/planner_node': {'ros__parameters': {'strategy': 'left'}}}
    assert planner_changes_from_ros_parameters(flat) == ({'strategy': 'left'}, [])
