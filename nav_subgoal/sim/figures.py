"""Make the paper's Fig. 8 and Fig. 12-13 (Sec. 8) as PNGs from the paper world, in one command.

``python -m nav_subgoal.sim.figures [OUTDIR]`` (default ``out/``) writes fig8.png (the world,
S and G) and fig12a/b/c.png, fig13a/b/c.png: strategies left, right and closer with MAX_ECHO
10 m (Fig. 12) and 1 m (Fig. 13). Each run picture also shows, on the right, the OPF, OBF,
blocking set and both exits of the first blocked cycle (Fig. 9-11).
"""
from __future__ import annotations

import argparse
from pathlib import Path
import sys

from nav_subgoal.sim.plot import plot_run, plot_world
from nav_subgoal.sim.runner import laser_for_world, params_for_world, run_closed_loop
from nav_subgoal.sim.world import default_world_path, load_world

FIGURES = {'fig12': 10.0, 'fig13': 1.0}       # MAX_ECHO = 1000 px, then 100 px (1 px = 1 cm)
PANELS = {'a': 'left', 'b': 'right', 'c': 'closer'}


def make_figures(out_dir: str | Path, world_path: str | Path | None = None, *,
                 period_s: float = 0.1, max_time_s: float = 300.0) -> list[Path]:
    """Write fig8.png and the six run pictures into out_dir; return their paths."""
    if world_path is None:
        world_path = default_world_path().with_name('paper_fig8.yaml')
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    world = load_world(world_path)
    radius = params_for_world(world).effective_radius_m
    written = [plot_world(world, out / 'fig8.png', radius_m=radius)]
    for fig, max_range in FIGURES.items():
        for panel, strategy in PANELS.items():
            params = params_for_world(world, strategy=strategy)
            laser = laser_for_world(world, max_range_m=max_range)
            result = run_closed_loop(world, params, laser, max_time_s=max_time_s,
                                     control_period_s=period_s)
            title = (f'Fig. {fig[3:]}({panel}) MAX_ECHO {max_range:g} m, {strategy}: '
                     f'{result.outcome}, path {result.path_length_m:.2f} m, '
                     f'{result.subgoals} subgoals')
            written.append(plot_run(world, result, out / f'{fig}{panel}.png', radius_m=radius,
                                    title=title))
            print(result.summary_line(), file=sys.stderr)
    return written


def main(argv: list[str] | None = None) -> int:
    """Command line: make the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('out_dir', nargs='?', default='out', help='output folder (out/)')
    parser.add_argument('--world', default=None, help='world YAML (default: paper_fig8.yaml)')
    args = parser.parse_args(argv)
    for path in make_figures(args.out_dir, args.world):
        print(path)
    return 0


if __name__ == '__main__':
    sys.exit(main())
