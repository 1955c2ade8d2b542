"""The import graph of nav_subgoal: no circles, and imports go down the layers only.

Every module is parsed with ``ast`` and every import counts: at module level, deferred inside
functions, under ``if TYPE_CHECKING:``, in try/except, and ``importlib.import_module('...')``
with a constant name (cli.py's subcommands). The layers, from the bottom up, are those of
nav_subgoal/__init__.py's docstring (test_the_package_docstring_lists_the_layers keeps them in
step). The checks are tried on small synthetic graphs and packages first, so that they cannot
pass by seeing nothing.
"""
from __future__ import annotations

import ast
from pathlib import Path
import sys

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / 'nav_subgoal'

#: (layer, module prefixes, the layers it may import). Order: bottom up.
LAYERS = (
    ('planner', ('nav_subgoal.planner',), ()),
    ('sim', ('nav_subgoal.sim',), ('planner',)),
    ('storage', ('nav_subgoal.storage',), ()),
    ('ros', ('nav_subgoal.ros',), ('planner', 'sim', 'storage')),
    ('bag', ('nav_subgoal.bag',), ('planner', 'sim', 'storage', 'ros')),
    ('top', ('nav_subgoal.cli', 'nav_subgoal.demo', 'nav_subgoal.sim_cli', 'nav_subgoal.bench'),
     ('planner', 'sim', 'storage', 'ros', 'bag')),
)
#: The package itself (its __version__): importable by every layer, it imports none of them.
ROOT = 'nav_subgoal'
#: Only these layers may import rclpy or ROS message packages.
ROS_LAYERS = {'ros', 'bag', 'top'}
#: What the core may import besides the standard library.
PLANNER_THIRD_PARTY = {'numpy'}


# --------------------------------------------------------------------------- the walker


def module_name(path: Path, root: Path) -> str:
    """Return the dotted name of a .py file under root (an __init__.py: its package's)."""
    parts = list(path.relative_to(root.parent).with_suffix('').parts)
    if parts[-1] == '__init__':
        parts.pop()
    return '.'.join(parts)


def imported_names(source: str, module: str, is_package: bool) -> list[list[str]]:
    """Return every import of a module's source, anywhere in it, as candidate names.

    Each import is a list of names, most specific first: ``from a.b import c`` is
    ``['a.b.c', 'a.b']`` (c is a submodule or a name in a.b). Relative imports are resolved
    against the module's package.
    """
    package = module if is_package else module.rpartition('.')[0]
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [[alias.name] for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                anchor = package.split('.')
                anchor = anchor[:len(anchor) - (node.level - 1)]
                base = '.'.join(anchor + ([base] if base else []))
            out += [[f'{base}.{alias.name}', base] for alias in node.names]
        elif isinstance(node, ast.Call):
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, 'id', '')
            if name in ('import_module', '__import__') and node.args and \
                    isinstance(node.args[0], ast.Constant) and \
                    isinstance(node.args[0].value, str):
                out.append([node.args[0].value])
    return out


def package_graph(root: Path) -> tuple[dict[str, set[str]], dict[str, set[str]], list[str]]:
    """Return the import graph of the package at root.

    (module -> the package's modules it imports, module -> the other top-level packages it
    imports, the imports of the package's names that are no module of it).
    """
    files = {module_name(p, root): p for p in sorted(root.rglob('*.py'))}
    graph: dict[str, set[str]] = {m: set() for m in files}
    external: dict[str, set[str]] = {m: set() for m in files}
    unresolved = []
    for mod, path in files.items():
        for candidates in imported_names(path.read_text(), mod, path.name == '__init__.py'):
            top = candidates[-1].split('.')[0]
            if top != root.name:
                external[mod].add(top)
                continue
            target = next((c for c in candidates if c in files), None)
            if target is None:
                unresolved.append(f'{mod}: {candidates[0]}')
            elif target != mod:
                graph[mod].add(target)
    return graph, external, unresolved


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """Return one circle of imports as [a, b, ..., a], or None when there is none."""
    state: dict[str, int] = {}           # 1: on the current path, 2: done
    for start in sorted(graph):
        if state.get(start):
            continue
        path, stack = [start], [iter(sorted(graph[start]))]
        state[start] = 1
        while stack:
            nxt = next(stack[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                stack.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            elif not state.get(nxt):
                state[nxt] = 1
                path.append(nxt)
                stack.append(iter(sorted(graph.get(nxt, ()))))
    return None


def layer_of(module: str, layers=LAYERS) -> str | None:
    """Return the layer of a module (its longest matching prefix), None when it has none."""
    best = None
    for name, prefixes, _ in layers:
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + '.')) and \
                    (best is None or len(prefix) > len(best[1])):
                best = (name, prefix)
    return best[0] if best else None


def upward_edges(graph: dict[str, set[str]], layers=LAYERS, root: str = ROOT) -> list[str]:
    """Return the imports a module's layer may not make, as 'a (layer) -> b (layer)'."""
    allowed = {name: set(below) | {name} for name, _, below in layers}
    bad = []
    for mod, targets in sorted(graph.items()):
        for target in sorted(targets):
            if target == root:
                continue
            a, b = layer_of(mod, layers), layer_of(target, layers)
            if mod == root or a is None or b not in allowed[a]:
                bad.append(f'{mod} ({a}) -> {target} ({b})')
    return bad


# --------------------------------------------------------------------------- the checks, tried


def test_the_checks_find_a_cycle_and_an_upward_edge_in_a_small_graph():
    layers = (('low', ('p.low',), ()), ('high', ('p.high',), ('low',)))
    good = {'p': set(), 'p.low.a': {'p.low.b', 'p'}, 'p.low.b': set(), 'p.high.c': {'p.low.a'}}
    assert find_cycle(good) is None
    assert upward_edges(good, layers, 'p') == []
    circle = {**good, 'p.low.b': {'p.low.c'}, 'p.low.c': {'p.low.a'}}
    assert find_cycle(circle) == ['p.low.a', 'p.low.b', 'p.low.c', 'p.low.a']
    assert find_cycle({'x': {'x2'}, 'x2': {'x'}}) == ['x', 'x2', 'x']
    upward = {**good, 'p.low.b': {'p.high.c'}}
    assert upward_edges(upward, layers, 'p') == ['p.low.b (low) -> p.high.c (high)']
    assert find_cycle(upward) == ['p.high.c', 'p.low.a', 'p.low.b', 'p.high.c']
    assert upward_edges({'p.other': {'p.low.a'}}, layers, 'p') == \
        ['p.other (None) -> p.low.a (low)']                 # a module outside every layer
    assert upward_edges({'p': {'p.low.a'}}, layers, 'p') == ['p (None) -> p.low.a (low)']
    assert layer_of('p.lower', layers) is None and layer_of('p.low', layers) == 'low'


def test_the_walker_sees_deferred_type_checking_relative_and_dynamic_imports(tmp_path):
    pkg = tmp_path / 'toy'
    (pkg / 'low').mkdir(parents=True)
    (pkg / 'high').mkdir()
    files = {
        '__init__.py': '',
        'low/__init__.py': 'from .a import A\n',
        'low/a.py': 'A = 1\n\ndef later():\n    from toy.high import b\n    return b\n',
        'low/c.py': ('from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n'
                     '    from toy.high.b import B\n'),
        'high/__init__.py': '',
        'high/b.py': ('import importlib\nimport numpy as np\nfrom .. import low\n'
                      'from ..low import c as sibling\nimport toy.low.a\n'
                      "M = importlib.import_module('toy.low.a')\nfrom toy.low import missing\n"
                      'class B:\n    pass\n'),
    }
    for name, text in files.items():
        (pkg / name).write_text(text)
    graph, external, unresolved = package_graph(pkg)
    assert graph['toy.low'] == {'toy.low.a'}
    assert graph['toy.low.a'] == {'toy.high.b'}                      # deferred in a function
    assert graph['toy.low.c'] == {'toy.high.b'}                      # under TYPE_CHECKING
    assert graph['toy.high.b'] == {'toy.low', 'toy.low.c', 'toy.low.a'}
    assert external['toy.high.b'] == {'importlib', 'numpy'}
    assert unresolved == []           # 'missing' may be a name in toy.low: it resolves there
    assert find_cycle(graph) == ['toy.high.b', 'toy.low', 'toy.low.a', 'toy.high.b']
    layers = (('low', ('toy.low',), ()), ('high', ('toy.high',), ('low',)))
    assert upward_edges(graph, layers, 'toy') == ['toy.low.a (low) -> toy.high.b (high)',
                                                  'toy.low.c (low) -> toy.high.b (high)']
    (pkg / 'high' / 'd.py').write_text('from toy.nowhere import x\n')
    assert package_graph(pkg)[2] == ['toy.high.d: toy.nowhere.x']


# --------------------------------------------------------------------------- nav_subgoal


@pytest.fixture(scope='module')
def graph():
    modules, external, unresolved = package_graph(PACKAGE)
    assert len(modules) > 30
    return modules, external, unresolved


def test_every_module_is_in_a_layer(graph):
    modules, _, _ = graph
    missing = sorted(m for m in modules if m != ROOT and layer_of(m) is None)
    assert not missing, f'give these modules a layer in LAYERS: {missing}'
    assert {layer_of(m) for m in modules if m != ROOT} >= {'planner', 'sim', 'storage', 'ros',
                                                             'bag', 'top'}


def test_the_layer_table_is_an_order():
    seen = set()
    for name, _prefixes, below in LAYERS:
        assert set(below) <= seen, f'{name} may import {set(below) - seen}, not below it'
        seen.add(name)


def test_the_package_docstring_lists_the_layers():
    doc = ast.get_docstring(ast.parse((PACKAGE / '__init__.py').read_text()))
    positions = []
    for name, prefixes, _ in LAYERS:
        for prefix in prefixes:
            shown = prefix.removeprefix('nav_subgoal.').replace('.', '/')
            shown = [s for s in (f'``{shown}/``', f'``{shown}.py``', f'``{shown}/*``')
                     if s in doc]
            assert shown, f'nav_subgoal/__init__.py does not name {prefix} ({name})'
            positions.append((name, doc.index(shown[0])))
    order = [name for name, _ in sorted(positions, key=lambda p: p[1])]
    assert order == sorted(order, key=[n for n, _, _ in LAYERS].index), order


def test_no_import_circles(graph):
    modules, _, _ = graph
    assert find_cycle(modules) is None, ' -> '.join(find_cycle(modules))


def test_imports_go_down_the_layers_only(graph):
    modules, _, _ = graph
    assert upward_edges(modules) == []


def test_every_import_of_the_package_names_a_module_of_it(graph):
    _, _, unresolved = graph
    assert unresolved == []


def test_rclpy_and_messages_only_above_the_simulator_and_storage(graph):
    modules, external, _ = graph
    stdlib = set(sys.stdlib_module_names) | {'__future__'}
    for mod, tops in sorted(external.items()):
        ros = {t for t in tops if t in ('rclpy', 'builtin_interfaces', 'launch', 'launch_ros')
               or t.endswith(('_msgs', '_srvs', '_interfaces'))}
        if layer_of(mod) not in ROS_LAYERS:
            assert not ros, f'{mod} ({layer_of(mod)}) imports {sorted(ros)}'
        if layer_of(mod) == 'planner':
            assert tops - stdlib <= PLANNER_THIRD_PARTY, f'{mod} imports {tops - stdlib}'
