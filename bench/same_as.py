"""Does this tree give the results of an earlier commit?  (issue 23, part 5)

``python -m bench.same_as REV [--tolerance 1e-12] [-p name:=value ...]``
checks REV out into a temporary git worktree, runs the same set of cars and
manoeuvres there and here, each in its own process (each tree imports its
own package), and compares every output column and every scalar metric the
two have in common.  A column or metric that only this tree has is listed,
not compared.  The overrides apply to this tree's runs only: the parameters
REV did not have yet, such as motor limits put out of reach.

It exits non-zero when any difference exceeds the tolerance, relative to the
column's largest magnitude (at least 1) or to the metric's own value.
"""

from __future__ import annotations

import argparse
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from fullcar_sim.core.config.schema import parse_override

ROOT = Path(__file__).resolve().parent.parent

#: The runs compared: one of each kind of drive the model had before torques.
RUNS: dict[str, dict[str, object]] = {
    'ride_iso8608': {'profile': 'iso8608', 'duration': 5.0},
    'step_steer': {'manoeuvre': 'step_steer', 'duration': 4.0, 'speed': 20.0},
    'sine_with_dwell': {'manoeuvre': 'sine_with_dwell', 'duration': 6.0, 'speed': 22.0},
    'lane_change_held': {'manoeuvre': 'double_lane_change', 'speed_control': 'hold',
                         'duration': 8.0, 'speed': 15.0},
    'circle_ramp': {'manoeuvre': 'steady_state_circle', 'speed': 8.0, 'speed_end': 14.0,
                    'duration': 8.0},
    'circle_iso8608': {'manoeuvre': 'steady_state_circle', 'profile': 'iso8608',
                       'speed': 10.0, 'duration': 6.0},
    'front_drive_steer': {'manoeuvre': 'step_steer', 'drive_torque': 300.0,
                          'driven_axles': 'front', 'duration': 4.0},
    'braking_sine': {'manoeuvre': 'sine_steer', 'drive_torque': -400.0, 'duration': 4.0,
                     'speed': 25.0},
}
CARS = ('fullcar.yaml', 'in_wheel_motor.yaml')

# Run inside the tree under test, with only names every version has had.
_WORKER = '''
import pickle, sys
import numpy as np
from fullcar_sim.core import integrator, model, schema
from fullcar_sim.core.analysis.contract import samples_from_record
from fullcar_sim.core.analysis.handling import handling_info
from fullcar_sim.core.analysis.metrics import compute_metrics, handling_limit, step_info
root, out, runs, cars, extra = pickle.load(sys.stdin.buffer)
results = {}
for car in cars:
    for name, overrides in runs.items():
        params = schema.resolve([f'{root}/config/{car}'], extra={**overrides, **extra})
        record = integrator.simulate(params)
        samples = samples_from_record(record, params)
        info = handling_info(params)
        metrics = compute_metrics(samples, step_info(params), info)
        results[car, name] = (
            {column: record.rows[:, i] for column, i in model.COL.items()},
            {key: float(value) for key, value in metrics.items()
             if isinstance(value, (int, float, np.floating))},
            handling_limit(samples, info))
        print(car, name, flush=True, file=sys.stderr)
with open(out, 'wb') as stream:
    pickle.dump(results, stream)
'''


def run_tree(root: Path, out: Path, extra: dict[str, object]) -> dict:
    """The results of :data:`RUNS` on :data:`CARS` with the package in ``root``."""
    job = pickle.dumps((str(root), str(out), RUNS, CARS, extra))
    subprocess.run([sys.executable, '-c', _WORKER], input=job, cwd=root, check=True,
                   env={'PYTHONPATH': str(root), 'PATH': '/usr/bin:/bin'})
    with open(out, 'rb') as stream:
        return pickle.load(stream)


def differences(before: dict, after: dict) -> list[tuple[float, str]]:
    """Each run's largest relative difference in columns and metrics, with its name."""
    rows = []
    for key, (columns, metrics, limit) in before.items():
        new_columns, new_metrics, new_limit = after[key]
        worst, where = 0.0, '-'
        for name, old in columns.items():
            new = new_columns[name]
            if old.shape != new.shape or not np.array_equal(np.isnan(old), np.isnan(new)):
                worst, where = np.inf, f'{name} (shape or NaNs)'
                break
            scale = max(1.0, float(np.nanmax(np.abs(old), initial=0.0)))
            gap = float(np.nanmax(np.abs(new - old), initial=0.0)) / scale
            if gap > worst:
                worst, where = gap, name
        for name, old in metrics.items():
            new = new_metrics[name]
            if np.isnan(old) != np.isnan(new):
                worst, where = np.inf, f'{name} (NaN in one)'
            elif not np.isnan(old) and abs(new - old) / max(abs(old), 1e-300) > worst:
                worst, where = abs(new - old) / max(abs(old), 1e-300), name
        if limit != new_limit:
            worst, where = np.inf, f'limit {limit!r} -> {new_limit!r}'
        rows.append((worst, f'{key[0]} {key[1]}: {worst:.1e} ({where})'))
    return rows


def main() -> int:
    """Compare REV's results with this tree's; print one line per run."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('rev')
    parser.add_argument('--tolerance', type=float, default=1e-12)
    parser.add_argument('-p', dest='overrides', action='append', default=[],
                        metavar='NAME:=VALUE')
    args = parser.parse_args()
    extra = dict(parse_override(text) for text in args.overrides)
    with tempfile.TemporaryDirectory() as scratch:
        tree = Path(scratch) / 'tree'
        subprocess.run(['git', '-C', str(ROOT), 'worktree', 'add', '--detach', '-q',
                        str(tree), args.rev], check=True)
        try:
            before = run_tree(tree, Path(scratch) / 'before.pkl', {})
            after = run_tree(ROOT, Path(scratch) / 'after.pkl', extra)
        finally:
            subprocess.run(['git', '-C', str(ROOT), 'worktree', 'remove', '--force',
                            str(tree)], check=True)
    rows = differences(before, after)
    for _, line in rows:
        print(line)
    only_here = sorted(set(next(iter(after.values()))[1]) - set(next(iter(before.values()))[1]))
    print(f'metrics only here (not compared): {", ".join(only_here) or "none"}')
    worst = max(gap for gap, _ in rows)
    print(f'largest difference {worst:.1e}, tolerance {args.tolerance:.0e}: '
          f'{"same" if worst <= args.tolerance else "DIFFERENT"}')
    return 0 if worst <= args.tolerance else 1


if __name__ == '__main__':
    sys.exit(main())
