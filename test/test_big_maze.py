"""benchmarks/big_maze.py: a perfect maze larger than the bench's, as a map_server map."""
import importlib.util
from pathlib import Path
import sys

import numpy as np
import pytest

from nav_subgoal.bench.userworlds import load_user_cases
from nav_subgoal.bench.worlds import perfect_maze
from nav_subgoal.sim.world import load_world

SCRIPT = Path(__file__).resolve().parents[1] / 'benchmarks' / 'big_maze.py'


def _script():
    spec = importlib.util.spec_from_file_location('big_maze', SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_the_maze_is_perfect_one_way_between_any_two_cells():
    occ = perfect_maze(np.random.default_rng(3), 6, 1)
    free = np.argwhere(~occ)
    # a tree: as many open links between neighbouring free cells as free cells, less one
    links = int((~occ[:-1] & ~occ[1:]).sum() + (~occ[:, :-1] & ~occ[:, 1:]).sum())
    assert occ.shape == (13, 13) and occ[0].all() and occ[-1].all()
    assert links == len(free) - 1
    # and connected: a flood fill from one free cell reaches all of them
    reached, todo = {tuple(free[0])}, [tuple(free[0])]
    while todo:
        i, j = todo.pop()
        for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            if not occ[a, b] and (a, b) not in reached:
                reached.add((a, b))
                todo.append((a, b))
    assert len(reached) == len(free)


def test_the_written_map_loads_with_its_walls_and_gets_reachable_pairs(tmp_path):
    path = _script().write_maze(tmp_path, 4, 1, 5, 0.1)
    world = load_world(path)
    occ = perfect_maze(np.random.default_rng(5), 4, 1)
    assert world.grid.resolution_m == pytest.approx(0.1)
    assert world.grid.shape == (90, 90)                # 9 cells of 1 m, 10 pixels each
    # the image's first row is the maze's first row, and map_server's top row: the grid's
    # row 0 (lowest y) is the image's last row
    cells = world.grid.occupied.reshape(9, 10, 9, 10)[:, 5, :, 5]
    assert (cells == occ[::-1]).all()
    cases, _family, skipped = load_user_cases(tmp_path, pairs=2)
    assert not skipped and len(cases) == 2
    assert all(np.isfinite(case.optimum_m) and case.optimum_m > 1.0 and
               case.expected == 'reached' for case in cases)


def test_a_resolution_that_does_not_divide_a_metre_is_refused(tmp_path):
    with pytest.raises(ValueError, match='--resolution'):
        _script().write_maze(tmp_path, 4, 1, 5, 0.3)
