"""ament_python correctness: colcon build, the ament index, and the installed executables.

pip ignores setup.cfg's install_scripts, so only a colcon build shows that ``ros2 run
nav_subgoal planner_node`` will find lib/nav_subgoal/planner_node. The package is built from
a copy of the tracked files (never the repo's .venv), found through ament_index_python as
``ros2 run`` finds it, and its installed executables are started from there and talk.
"""
import ast
import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

import rosutil

REPO = rosutil.REPO
COLCON = Path(sys.executable).parent / 'colcon'


@pytest.fixture(scope='module')
def installed(tmp_path_factory):
    """Build the package with colcon into a temporary workspace; return its install prefix."""
    ws = tmp_path_factory.mktemp('colcon_ws')
    src = ws / 'src' / 'nav_subgoal'
    tracked = subprocess.run(['git', 'ls-files', '-z'], cwd=REPO, check=True,
                             capture_output=True).stdout.decode().split('\0')
    for name in filter(None, tracked):
        if (REPO / name).is_file():
            (src / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / name, src / name)
    env = dict(os.environ, PATH=f'{COLCON.parent}{os.pathsep}{os.environ.get("PATH", "")}')
    result = subprocess.run(
        [str(COLCON), '--log-base', str(ws / 'log'), 'build', '--base-paths', str(ws / 'src'),
         '--build-base', str(ws / 'build'), '--install-base', str(ws / 'install')],
        cwd=ws, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    return ws / 'install' / 'nav_subgoal'


def test_ament_index_finds_the_package_and_its_files(installed, monkeypatch):
    from ament_index_python.packages import (get_package_prefix,
                                             get_package_share_directory)
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(installed))
    assert Path(get_package_prefix('nav_subgoal')) == installed
    share = Path(get_package_share_directory('nav_subgoal'))
    for name in ('package.xml', 'config/nav_subgoal.yaml', 'config/nav_subgoal.rviz',
                 'config/worlds/default.yaml', 'config/worlds/paper_fig8.yaml',
                 'launch/sim.launch.py'):
        assert (share / name).is_file(), name
    tracked = subprocess.run(['git', 'ls-files', 'config', 'bags', 'launch'], cwd=REPO,
                             check=True, capture_output=True, text=True).stdout.split()
    assert tracked
    for name in tracked:                      # every shipped data file is installed
        assert (share / name).is_file(), name
    for exe in ('planner_node', 'fake_laser_node'):
        path = installed / 'lib' / 'nav_subgoal' / exe      # where ros2 run looks
        assert path.is_file() and os.access(path, os.X_OK), path
        assert path.read_text().startswith('#!'), path


def test_installed_executables_talk(installed, tmp_path):
    site = next((installed / 'lib').glob('python3*/site-packages'))
    env = {'AMENT_PREFIX_PATH': str(installed), 'PYTHONPATH': str(site)}
    share = installed / 'share' / 'nav_subgoal'
    probe_code = 'import nav_subgoal, sys; sys.stdout.write(nav_subgoal.__file__)'
    where = subprocess.run([sys.executable, '-c', probe_code], env=dict(os.environ, **env),
                           cwd=tmp_path, capture_output=True, text=True).stdout
    assert where.startswith(str(site)), where     # the installed copy, not the source tree
    domain = rosutil.new_domain_id()
    params = ['--ros-args', '--params-file', str(share / 'config' / 'nav_subgoal.yaml')]
    laser = rosutil.NodeProcess([str(installed / 'lib/nav_subgoal/fake_laser_node'), *params,
                                 '-p', 'publish_goal:=true'], domain, 'fake_laser', env=env)
    planner = rosutil.NodeProcess([str(installed / 'lib/nav_subgoal/planner_node'), *params],
                                  domain, 'planner', env=env)
    try:
        with rosutil.probe(domain) as probe:
            driving, _status = probe.spin_until_active(20.0)
            assert driving, laser.output() + planner.output()
            assert str(share / 'config' / 'worlds' / 'default.yaml') in laser.output()
    finally:
        planner.stop()
        laser.stop()


def _keywords(call: ast.Call) -> dict:
    return {kw.arg: kw.value for kw in call.keywords}


def test_launch_file_compiles_and_names_installed_executables():
    source = (REPO / 'launch' / 'sim.launch.py').read_text()
    tree = ast.parse(compile(source, 'sim.launch.py', 'exec', ast.PyCF_ONLY_AST))
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call)]
    nodes = {_keywords(c)['executable'].value: _keywords(c) for c in calls
             if getattr(c.func, 'id', '') == 'Node'}
    setup = (REPO / 'setup.py').read_text()
    scripts = {line.split('=')[0].strip().strip("'") for line in setup.splitlines()
               if ':main' in line}
    ours = {exe for exe, kw in nodes.items() if kw['package'].value == 'nav_subgoal'}
    assert ours == {'planner_node', 'fake_laser_node'}
    assert ours <= scripts
    assert 'generate_launch_description' in source
    # rviz2 only with rviz:=true (default false), with the installed config/nav_subgoal.rviz.
    assert set(nodes) == ours | {'rviz2'} and nodes['rviz2']['package'].value == 'rviz2'
    arguments = {c.args[0].value: ast.unparse(_keywords(c)['default_value']) for c in calls
                 if getattr(c.func, 'id', '') == 'DeclareLaunchArgument'}
    assert arguments['rviz'] == "'false'"
    # both nodes read the params_file argument, the installed config/nav_subgoal.yaml by default
    assert arguments['params_file'] == 'default_params'
    for exe in ours:
        assert ast.unparse(nodes[exe]['parameters'].elts[0]) == 'params_file'
    assigned = {n.targets[0].id: n.value for n in ast.walk(tree) if isinstance(n, ast.Assign)
                and isinstance(n.targets[0], ast.Name)}
    assert ast.unparse(assigned['params_file']) == "LaunchConfiguration('params_file')"
    assert [a.value for a in assigned['default_params'].args[1:]] == ['config', 'nav_subgoal.yaml']
    condition = nodes['rviz2']['condition']
    assert condition.func.id == 'IfCondition'
    assert ast.unparse(condition.args[0]) == "LaunchConfiguration('rviz')"
    assert [ast.unparse(a) for a in nodes['rviz2']['arguments'].elts] == ["'-d'", 'rviz_config']
    config = next(n.value for n in ast.walk(tree) if isinstance(n, ast.Assign)
                  and getattr(n.targets[0], 'id', '') == 'rviz_config')
    assert [a.value for a in config.args[1:]] == ['config', 'nav_subgoal.rviz']
    assert (REPO / 'config' / 'nav_subgoal.rviz').is_file()


def test_package_xml_lists_every_ros_import():
    xml = (REPO / 'package.xml').read_text()
    imported = set()
    for path in (REPO / 'nav_subgoal').rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                imported.add(node.module.split('.')[0])
            elif isinstance(node, ast.Import):
                imported.update(a.name.split('.')[0] for a in node.names)
    ros = {m for m in imported if m.endswith(('_msgs', '_srvs', '_interfaces'))
           or m in ('rclpy', 'ament_index_python')}
    missing = sorted(m for m in ros if f'<exec_depend>{m}</exec_depend>' not in xml)
    assert not missing, missing
