"""The bench's reports: per planner and family, as a markdown table, JSON and one PNG.

Columns (the JSON keys, in this order): planner, family, runs, success_rate (runs that ended
right: the goal reached on a reachable world, "unreachable" on an unreachable one, no
contact), collisions, unreachable_correct, false_unreachable (a reachable goal called
unreachable), timeouts, path_ratio_median and path_ratio_p90 (travelled / optimum over the
runs on reachable worlds, a failed run counting as infinite), time_ratio_median (time to
goal / (optimum / max speed), likewise), planner_ms_median and planner_ms_p99 (CPU per cycle
over every cycle of every run). In JSON an infinite or undefined ratio is null.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
import re

import numpy as np

from nav_subgoal.bench.records import RunRecord, SuiteResult
from nav_subgoal.bench.worlds import BenchCase, Family

COLUMNS = ('planner', 'family', 'runs', 'success_rate', 'collisions', 'unreachable_correct',
           'false_unreachable', 'timeouts', 'path_ratio_median', 'path_ratio_p90',
           'time_ratio_median', 'planner_ms_median', 'planner_ms_p99')


def quantile(values, q: float) -> float:
    """Return the q-quantile (linear between neighbours; inf if either neighbour is inf)."""
    v = np.sort(np.asarray(values, dtype=float))
    v = v[~np.isnan(v)]
    if not len(v):
        return math.nan
    pos = q * (len(v) - 1)
    lo, hi = int(math.floor(pos)), int(math.ceil(pos))
    if math.isinf(v[lo]) or math.isinf(v[hi]):
        return math.inf
    return float(v[lo] + (v[hi] - v[lo]) * (pos - lo))


def summarise(records: list[RunRecord], planner: str, family: str) -> dict:
    """Return one row of the report for the runs of a planner on a family."""
    runs = [r for r in records if r.planner == planner and r.family == family]
    reach = [r for r in runs if r.expected == 'reached']
    ms = np.concatenate([r.planner_ms for r in runs]) if runs else np.zeros(0)
    ms = ms if ms.size else np.full(1, math.nan)
    return {
        'planner': planner, 'family': family, 'runs': len(runs),
        'success_rate': sum(r.success for r in runs) / len(runs) if runs else math.nan,
        'collisions': sum(r.contacts > 0 or r.outcome == 'collision' for r in runs),
        'unreachable_correct': sum(r.expected == 'unreachable' and r.outcome == 'unreachable'
                                   for r in runs),
        'false_unreachable': sum(r.outcome == 'unreachable' for r in reach),
        'timeouts': sum(r.outcome == 'timeout' for r in runs),
        'path_ratio_median': quantile([r.path_ratio for r in reach], 0.5),
        'path_ratio_p90': quantile([r.path_ratio for r in reach], 0.9),
        'time_ratio_median': quantile([r.time_ratio for r in reach], 0.5),
        'planner_ms_median': float(np.median(ms)),
        'planner_ms_p99': float(np.percentile(ms, 99)),
    }


def rows(result: SuiteResult) -> list[dict]:
    """Return every (planner, family) row, planners in bench order, families in table order."""
    families = [f for f in result.families if any(c.family == f for c in result.cases)]
    return [summarise(result.records, p, f) for p in result.planners for f in families]


def _cell(key: str, value) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, float) and math.isnan(value):
        return '-'
    if isinstance(value, float) and math.isinf(value):
        return 'inf'
    if key == 'success_rate':
        return f'{100.0 * value:.0f}%'
    if key.startswith('planner_ms'):
        return f'{value:.2f}'
    if isinstance(value, float):
        return f'{value:.2f}'
    return str(value)


def markdown_table(table: list[dict]) -> str:
    """Return the rows as a markdown table with every column."""
    lines = ['| ' + ' | '.join(COLUMNS) + ' |', '|' + '---|' * len(COLUMNS)]
    for row in table:
        lines.append('| ' + ' | '.join(_cell(k, row[k]) for k in COLUMNS) + ' |')
    return '\n'.join(lines)


def families_table(result: SuiteResult) -> str:
    """Return a markdown table of the families run: worlds, verdicts, robot and laser."""
    lines = ['| family | worlds | reachable | unreachable | CPU s (all runs) | robot, laser, '
             'limits |', '|---|---|---|---|---|---|']
    for name, fam in result.families.items():
        cases = [c for c in result.cases if c.family == name]
        if not cases:
            continue
        n_reach = sum(c.expected == 'reached' for c in cases)
        cpu = sum(r.cpu_s for r in result.records if r.family == name)
        lines.append(f'| {name} | {len(cases)} | {n_reach} | {len(cases) - n_reach} | '
                     f'{cpu:.0f} | {fam.describe()} |')
    return '\n'.join(lines)


def json_report(table: list[dict]) -> dict:
    """Return {"results": [...]} with exactly the report's keys; inf and NaN become null."""
    def clean(value):
        if isinstance(value, float) and not math.isfinite(value):
            return None
        if isinstance(value, float):
            return round(value, 6)
        return value
    return {'results': [{k: clean(row[k]) for k in COLUMNS} for row in table]}


def write_json(table: list[dict], target: str) -> str:
    """Write the JSON report to a file, or return it for stdout with target '-'."""
    text = json.dumps(json_report(table), indent=2) + '\n'
    if target != '-':
        Path(target).parent.mkdir(parents=True, exist_ok=True)
        Path(target).write_text(text)
    return text


# ----------------------------------------------------------------------------- pictures

def plot_summary(table: list[dict], path: str | Path) -> Path:
    """Write one PNG: success rate (left) and median path ratio (right), planner x family."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot as plt

    path = Path(path)
    planners = list(dict.fromkeys(r['planner'] for r in table))
    families = list(dict.fromkeys(r['family'] for r in table))
    by = {(r['planner'], r['family']): r for r in table}
    x = np.arange(len(families))
    width = 0.8 / max(len(planners), 1)
    fig, axes = plt.subplots(1, 2, figsize=(max(10.0, 1.1 * len(families) * 2), 5.5))
    for k, planner in enumerate(planners):
        success = [100.0 * by[(planner, f)]['success_rate'] for f in families]
        ratio = [by[(planner, f)]['path_ratio_median'] for f in families]
        ratio = [v if v is not None and math.isfinite(v) else np.nan for v in ratio]
        offset = (k - (len(planners) - 1) / 2.0) * width
        axes[0].bar(x + offset, success, width, label=planner)
        axes[1].bar(x + offset, ratio, width, label=planner)
    axes[0].set_ylabel('success rate [%]')
    axes[0].set_ylim(0, 105)
    axes[1].set_ylabel('median path / optimum (failed = inf, not drawn)')
    axes[1].axhline(1.0, color='black', linewidth=0.8)
    for ax in axes:
        ax.set_xticks(x, families, rotation=35, ha='right', fontsize=8)
        ax.grid(axis='y', alpha=0.3)
    axes[0].legend(fontsize=7, loc='lower left')
    fig.suptitle('nav-subgoal bench: success and path length per family')
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def failure_name(case: BenchCase, record: RunRecord) -> str:
    """Return the file name of a failure plot: world, planner and outcome."""
    safe = re.sub(r'[^A-Za-z0-9_.-]+', '_', f'{case.case_id}__{record.planner}__'
                                              f'{record.outcome}')
    return safe + '.png'


def plot_failure(case: BenchCase, fam: Family, record: RunRecord, result,
                 out_dir: Path) -> Path:
    """Write the picture of a failed run: path, subgoals, optimum, last cycle's view."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot as plt
    from matplotlib.patches import Circle

    from nav_subgoal.sim.plot import draw_cycle, draw_path, draw_world

    path = Path(out_dir) / failure_name(case, record)
    snap = result.snapshots.get('last') if result is not None else None
    fig, axes = plt.subplots(1, 2, figsize=(15.0, 6.5), squeeze=False)
    ax = axes[0, 0]
    draw_world(ax, case.world)
    if len(case.truth.path_xy):
        opt = case.truth.path_xy
        ax.plot(opt[:, 0], opt[:, 1], color='tab:green', linewidth=1.0, linestyle='--',
                zorder=3, label=f'optimum {case.optimum_m:.2f} m')
    draw_path(ax, result, fam.effective_radius_m)
    ax.legend(loc='lower right', fontsize=8)
    ax.set_title(f'{case.case_id} / {record.planner}: {record.outcome}, path '
                 f'{record.path_length_m:.2f} m in {record.time_s:.0f} s\n{record.reason[:110]}',
                 fontsize=9)
    right = axes[0, 1]
    extra = snap.output.extra if snap is not None else {}
    if snap is not None and snap.output.opf is not None:
        draw_cycle(right, case.world, snap, fam.effective_radius_m,
                   goal_xy=np.asarray(result.goal), params=result.params,
                   max_range_m=result.max_range_m)
    else:
        draw_world(right, case.world, alpha=0.35)
        if snap is not None:
            right.add_patch(Circle(snap.pose.xy, fam.effective_radius_m, fill=False,
                                   color='tab:blue', linewidth=1.5, zorder=5))
        right.set_title(f'last cycle ({snap.cycle if snap else "-"}): '
                        f'{snap.output.mode.value if snap else ""}', fontsize=9)
    draw_extra = extra.get('draw')
    if callable(draw_extra):
        draw_extra(right)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
