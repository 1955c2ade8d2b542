"""Print where rule 13 hands memoryless runs to memory mode, and what memory mode costs then.

Run: ``.venv/bin/python benchmarks/repeat_handover.py [--families stress_noisy] [--tell-noise]
[--after-s 20] [--jobs N]``.

Each world of the families' full suites runs with each memoryless strategy and
``memory_on_repeat: true``, as the bench runs it. A run that rule 13 hands over is driven on for
``--after-s`` simulated seconds of memory mode and then stopped (``handed``: its outcome is not
waited for) unless it ends sooner; the others run to their end. Printed per run: the outcome,
the simulated time of the handover, and the CPU per simulated second before and after it
(process time of the whole closed loop, so the simulator's share is in both). Then the counts
and the CPU ranges.
"""
from __future__ import annotations

import argparse
import multiprocessing
import os
import time

from nav_subgoal.bench.suite import case_laser, case_params, mounted_params, variant_params
from nav_subgoal.bench.worlds import FAMILIES, generate_case
from nav_subgoal.planner.navigator import Navigator
from nav_subgoal.sim.runner import run_closed_loop

STRATEGIES = ('left', 'right', 'closer')


class _Stop(Exception):
    """Raised by the probe to end a run after its memory-mode stretch."""


class _HandoverProbe(Navigator):
    """The Navigator, timing the cycles before and after rule 13's handover."""

    def __init__(self, params, period_s: float, after_s: float):
        super().__init__(params)
        self.period_s, self.after_s = period_s, after_s
        self.cycles = 0
        self.cpu0_s = time.process_time()
        self.handover_s: float | None = None
        self.cpu_before_s = self.cpu_after_s = 0.0

    def step(self, scan, pose, dt_s):
        out = super().step(scan, pose, dt_s)
        self.cycles += 1
        now_s = self.cycles * self.period_s
        if self.handover_s is None and self.plans_over_memory:
            self.handover_s = now_s
            self.cpu_before_s = time.process_time() - self.cpu0_s
            self.cpu0_s = time.process_time()
        elif self.handover_s is not None and now_s >= self.handover_s + self.after_s:
            self.cpu_after_s = time.process_time() - self.cpu0_s
            raise _Stop()
        return out


def probe(item: tuple[str, int, str, bool, float]) -> tuple:
    """Run one world and strategy; return its row.

    The row: case, strategy, expected, outcome, handover s (None: none), CPU s per simulated s
    before the handover and after it (None: none).
    """
    family, index, strategy, tell_noise, after_s = item
    fam = FAMILIES[family]
    case = generate_case(family, index)
    laser = case_laser(case, fam)
    params = variant_params(case_params(case, fam), f'nav_subgoal-{strategy}', laser,
                            tell_noise=tell_noise).with_changes(memory_on_repeat=True)
    nav = _HandoverProbe(mounted_params(params, laser), fam.control_period_s, after_s)
    try:
        result = run_closed_loop(case.world, params, laser, max_time_s=fam.max_time_s,
                                 seed=case.noise_seed, control_period_s=fam.control_period_s,
                                 planner=nav)
    except _Stop:
        return (case.case_id, strategy, case.expected, 'handed', nav.handover_s,
                nav.cpu_before_s / nav.handover_s, nav.cpu_after_s / after_s)
    cpu_s = time.process_time() - nav.cpu0_s
    if nav.handover_s is None:
        return (case.case_id, strategy, case.expected, result.outcome, None,
                cpu_s / result.time_s, None)
    # handed over, and ended within after_s of it
    after = cpu_s / max(result.time_s - nav.handover_s, nav.period_s)
    return (case.case_id, strategy, case.expected, result.outcome, nav.handover_s,
            nav.cpu_before_s / nav.handover_s, after)


def main(argv: list[str] | None = None) -> int:
    """Probe every world and strategy of the families; print the rows and the summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--families', nargs='*', default=['stress_noisy'], choices=list(FAMILIES))
    parser.add_argument('--tell-noise', action='store_true',
                        help="range_noise_sigma_m = the laser's sigma (as bench --tell-noise)")
    parser.add_argument('--after-s', type=float, default=20.0,
                        help='simulated seconds of memory mode after a handover')
    parser.add_argument('--jobs', type=int, default=0, help='worker processes (0: every core)')
    args = parser.parse_args(argv)
    items = [(family, index, strategy, args.tell_noise, args.after_s)
             for family in args.families for index in range(FAMILIES[family].full)
             for strategy in STRATEGIES]
    jobs = args.jobs if args.jobs > 0 else (os.cpu_count() or 1)
    t0 = time.monotonic()
    with multiprocessing.get_context('fork').Pool(jobs) as pool:
        rows = sorted(pool.imap_unordered(probe, items))
    for case_id, strategy, expected, outcome, hand_s, before, after in rows:
        hand = f'at {hand_s:6.1f} s' if hand_s is not None else ' ' * 11
        cost = f'CPU {before:.3f} s/s' + (f' -> {after:.3f} s/s' if after is not None else '')
        print(f'{case_id:34} {strategy:6} {expected:11} {outcome:11} {hand} {cost}')
    handed = [r for r in rows if r[4] is not None]
    print(f'\n{len(handed)} of {len(rows)} runs handed over to memory mode'
          f' (noise told: {args.tell_noise}); wall {time.monotonic() - t0:.0f} s')
    if handed:
        before = [r[5] for r in handed]
        after = [r[6] for r in handed]
        print(f'CPU per simulated second in those runs: {min(before):.3f}-{max(before):.3f} '
              f'before the handover, {min(after):.3f}-{max(after):.3f} after')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
