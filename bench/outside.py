"""Real-time stalls as an outside subscriber sees them, run after run (issue 26).

``python -m bench.outside [RUNS] [--duration S] [--cpu-latency-limit US] [--keep DIR]``:
each run is a fresh real-time pipeline on ISO 8608 class C, an independent
subscriber of ``body/odom`` under ``SCHED_FIFO`` 10 (:mod:`bench.arrivals`) and
a bare 10 ms sleeping loop over the whole run (:mod:`bench.floor`), the
machine's floor in the same minute.  It prints one line per run, judged as the issue judges it:

- the longest interval at the subscriber, when over 2 publish periods, is no
  longer than the floor's longest stop plus 5 ms;
- the simulator's worst stall is no longer than the floor's longest stop;
- the subscriber's p99 is within 1 ms of the floor's.

Each simulator stall names where its thread was while it was late.  The
machine is left as it is unless ``--cpu-latency-limit 0`` (idle cores poll).
``make bench`` runs five of them as its "from outside" row.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Callable, Optional

from bench.pipeline import pipeline_run

PERIOD_MS = 10.0
MARGIN_MS = 5.0
P99_GAP_MS = 1.0


def judge(row: dict, period_ms: float) -> dict:
    """The three criteria of one run, with the figures they compare."""
    outside = row['independent']
    floor_max = outside['floor_sleep_ms']['max'] + period_ms    # an error is past the period
    longest = outside['longest_interval_periods'] * period_ms
    stall = row.get('stalls', {}).get('worst_ms', 0.0) if row.get('stalls', {}).get(
        'count') else 0.0
    gap = outside['arrival_period_error_ms']['p99'] - outside['floor_sleep_ms']['p99']
    return {'longest_ms': longest, 'floor_longest_ms': floor_max, 'stall_ms': stall,
            'p99_gap_ms': gap,
            'met': {'longest': longest <= 2 * period_ms or longest <= floor_max + MARGIN_MS,
                    'stall': stall <= floor_max, 'p99': gap <= P99_GAP_MS}}


def outside_runs(count: int, duration: float, cpu_latency_limit: int = -1,
                 keep: Optional[Path] = None,
                 report: Callable[[str], None] = lambda line: None) -> list[dict]:
    """``count`` fresh real-time runs judged from outside, each with its table line,
    which ``report`` gets as soon as its run is over.

    ``cpu_latency_limit`` is the simulator's parameter: -1 leaves the machine
    as it is, as issue 26 measured; 0 keeps idle cores polling.
    """
    rows = []
    for number in range(1, count + 1):
        row = pipeline_run(duration, 1.0, 'events', independent=True, subscriber_fifo=10,
                           cpu_latency_limit=cpu_latency_limit, profile='iso8608',
                           keep=None if keep is None else keep / f'run_{number}')
        outside = row['independent']
        figures = judge(row, PERIOD_MS)
        stalls = row.get('stalls', {})
        where = f"; in {stalls['where']}" if stalls.get('where') else ''
        stall_text = (f"{stalls['count']}, the worst {stalls['worst_ms']:.1f} ms at "
                      f"{stalls['sim_time_s']:.2f} s ({stalls['cause']}; ran "
                      f"{stalls['ran_ms']:.1f} ms{where})" if stalls.get('count') else '0')
        errors, floor = outside['arrival_period_error_ms'], outside['floor_sleep_ms']
        missed = [name for name, ok in figures['met'].items() if not ok]
        figures['line'] = (
            f"| {number} | {errors['p99']:.2f} / {errors['max'] + PERIOD_MS:.1f} ms | "
            f"{floor['p99']:.2f} / {figures['floor_longest_ms']:.1f} ms | "
            f"{figures['longest_ms']:.1f} ms at {outside['longest_interval']['sim_time_s']:.2f}"
            f" s | {stall_text} | {figures['p99_gap_ms']:.2f} ms | "
            f"{'missed: ' + ', '.join(missed) if missed else 'met'} |")
        figures['all_met'] = not missed
        report(figures['line'])
        rows.append(figures)
    return rows


TABLE_HEAD = ('| run | subscriber p99 / max | floor p99 / longest stop | longest interval | '
              'simulator stalls | p99 gap | verdict |\n|---|---|---|---|---|---|---|')


def main() -> int:
    """Run and print the table; exit 1 unless every run met all three."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('runs', type=int, nargs='?', default=5)
    parser.add_argument('--duration', type=float, default=60.0)
    parser.add_argument('--cpu-latency-limit', type=int, default=-1, metavar='US',
                        help="the simulator's cpu_latency_limit (default -1: the machine as "
                             "it is; 0: idle cores poll)")
    parser.add_argument('--keep', type=Path, help='keep each run\'s files in DIR/run_N')
    args = parser.parse_args()
    print(TABLE_HEAD)
    rows = outside_runs(args.runs, args.duration, args.cpu_latency_limit, args.keep,
                        lambda line: print(line, flush=True))
    passed = sum(row['all_met'] for row in rows)
    print(f'\n{passed} of {args.runs} runs met all three', file=sys.stderr)
    return 0 if passed == args.runs else 1


if __name__ == '__main__':
    sys.exit(main())
