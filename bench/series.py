"""The run-by-run table of the real-time goals over several `make bench` runs.

Issue 16 asks for three `make bench` runs in a row that meet the goals at an
independent subscriber, or for doc/benchmarks.md to show, run by run, which stage
still misses and why. This prints that table from the runs' results files::

    make bench ARGS='--output run1.json'   # and run2, run3
    .venv/bin/python -m bench.series run1.json run2.json run3.json

Each goal is judged within its own run, against the floor of the same minute.
"""

import argparse
import json
import sys
from pathlib import Path

from bench.measure import CORE_ROW
from bench.report import REALTIME_ROWS, ms_text

#: The goals of issue 16, with the units of the results files.
GAP_TO_FLOOR_MS = 1.0
LONGEST_PERIODS = 2.0
CPU_SHARE = 0.25
END_LAG_MS = 10.0


def _mark(met: bool) -> str:
    return 'met' if met else '**missed**'


def judge(row: dict) -> dict:
    """The goals of one real-time row at its independent subscriber, each with whether it is met.

    Returns ``gap_ms`` (subscriber p99 minus the floor's p99), ``longest_periods``,
    ``cpu_share`` (the busiest node's share of one core), ``lost`` and ``end_lag_ms``,
    and ``met``: a dict of the same names to booleans.
    """
    independent = row['independent']
    gap = (independent['arrival_period_error_ms']['p99']
           - independent['floor_sleep_ms']['p99'])
    busiest = max(row['cpu_share_of_one_core'].values())
    figures = {'gap_ms': gap, 'longest_periods': independent['longest_interval_periods'],
               'cpu_share': busiest, 'lost': row['lost'], 'end_lag_ms': row['end_lag_ms']}
    figures['met'] = {'gap_ms': gap <= GAP_TO_FLOOR_MS,
                      'longest_periods': figures['longest_periods'] <= LONGEST_PERIODS,
                      'cpu_share': busiest < CPU_SHARE, 'lost': row['lost'] == 0,
                      'end_lag_ms': row['end_lag_ms'] < END_LAG_MS}
    return figures


def where(row: dict, figures: dict) -> str:
    """Which stage the measurements put a missed goal at, in the results' own figures."""
    independent = row['independent']
    notes = []
    if not figures['met']['gap_ms']:
        latency = independent['latency_ms']
        notes.append(
            f"p99: due to publish start {latency['due to publish start']['p99']:.2f} ms, "
            f"publish start to arrival {latency['publish start to arrival']['p99']:.2f} ms; "
            f"the subscriber's executor waited for a core "
            f"{independent['executor_waited_ms']['p99']:.2f} ms at p99")
    if not figures['met']['longest_periods']:
        longest = independent['longest_interval']
        notes.append(
            f"longest at {longest['sim_time_s']:.2f} s: "
            f"{ms_text(longest['due to publish start ms'])} before the publish start, "
            f"{ms_text(longest['publish start to arrival ms'])} after; the floor's interval "
            f"over it {ms_text(longest['floor interval overlapping ms'])}")
    if not figures['met']['cpu_share']:
        shares = row['cpu_share_of_one_core']
        busiest = max(shares, key=shares.get)
        note = f'CPU: {busiest} {100 * shares[busiest]:.0f} %'
        if busiest == 'simulator':
            stages = row['stages_ms']
            note += ", a sample's p50: " + ', '.join(
                f"{name} {stages[name]['p50']:.2f} ms" for name in ('step', 'build', 'publish'))
        notes.append(note)
    stall = row.get('stalls') or {}
    if stall.get('count'):
        notes.append(
            f"simulator stalls {stall['count']}, the worst {stall['worst_ms']:.1f} ms "
            f"({stall['cause']}; its thread ran {stall['ran_ms']:.1f}, waited for a core "
            f"{stall['waited_ms']:.1f}, slept {stall['slept_ms']:.1f} ms)")
    return '; '.join(notes)


def table(runs: list[dict]) -> str:
    """The markdown table, one line per run and real-time set-up with an independent subscriber."""
    lines = ['| run | set-up | subscriber p99; floor p99; gap | longest interval | '
             'CPU: simulator, road_profile, analysis | lost; end lag | where it misses |',
             '|---|---|---|---|---|---|---|']
    for number, results in enumerate(runs, 1):
        # CPU shares scale with the machine's speed, which moves from day to day on a VM.
        core = results['core_speed'][CORE_ROW]['real_time_factor']
        for key, label in REALTIME_ROWS:
            row = results.get(key)
            if not row or 'independent' not in row:
                continue
            figures = judge(row)
            met = figures['met']
            independent = row['independent']
            cpu = ', '.join(f'{100 * share:.0f}'
                            for share in row['cpu_share_of_one_core'].values())
            lines.append(
                f"| {number} (core {core:.0f}x) | {label} | "
                f"{independent['arrival_period_error_ms']['p99']:.2f}; "
                f"{independent['floor_sleep_ms']['p99']:.2f}; {figures['gap_ms']:.2f} ms "
                f"{_mark(met['gap_ms'])} | {figures['longest_periods']:.2f} periods "
                f"{_mark(met['longest_periods'])} | {cpu} % {_mark(met['cpu_share'])} | "
                f"{figures['lost']} {_mark(met['lost'])}; {figures['end_lag_ms']:.1f} ms "
                f"{_mark(met['end_lag_ms'])} | {where(row, figures)} |")
    return '\n'.join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('results', type=Path, nargs='+',
                        help="results files of `make bench` runs, in the order they ran")
    args = parser.parse_args()
    print(table([json.loads(path.read_text()) for path in args.results]))
    return 0


if __name__ == '__main__':
    sys.exit(main())
