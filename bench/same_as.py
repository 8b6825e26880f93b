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
import contextlib
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Iterator

import numpy as np

from fullcar_sim.core.config.schema import parse_override

ROOT = Path(__file__).resolve().parent.parent

#: The runs compared on each car of :data:`CARS`: one of each kind of drive.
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
_RIDE = {'profile': 'iso8608', 'duration': 4.0}
#: Runs of one car each, ``(car, overrides, how)``: the remedies (the mount, each
#: suspension law, torque vectoring) in process, and the other ways a run is
#: made: a batch (:func:`simulate_batch`, two seeds), the ROS pipeline and the
#: FMU's co-simulation.
SPECIAL: dict[str, tuple[str, dict[str, object], str]] = {
    'mount_iso8608': ('in_wheel_motor_damped.yaml', _RIDE, 'simulate'),
    **{f'{law}_iso8608': ('in_wheel_motor.yaml', {**_RIDE, 'suspension_control': law},
                          'simulate')
       for law in ('skyhook', 'groundhook', 'active_skyhook', 'lqr')},
    'torque_vectoring_step': ('in_wheel_tv.yaml', {'manoeuvre': 'step_steer', 'duration': 4.0,
                                                   'speed': 20.0}, 'simulate'),
    'batch_iso8608': ('in_wheel_motor.yaml', _RIDE, 'batch'),
    'batch_lane_change': ('fullcar.yaml', {'manoeuvre': 'double_lane_change',
                                           'duration': 6.0, 'speed': 15.0}, 'batch'),
    'pipeline_iso8608': ('in_wheel_motor_damped.yaml', {**_RIDE, 'duration': 2.0}, 'pipeline'),
    'cosim_iso8608': ('in_wheel_motor.yaml', _RIDE, 'cosim'),
}

# Imports for a worker run inside a tree under test.  They speak both layouts of
# the core: the flat modules with the parameter dict (before issue 33), and the
# subpackages with the typed RunConfig, so that this tree can be compared with
# commits of either.  ``typed`` turns validated flat values into what that
# tree's core takes, ``road_of`` its road section.
PRELUDE = '''
import os, pickle, sys, tempfile, time
import numpy as np
try:
    from fullcar_sim.core.analysis.contract import samples_from_record
    from fullcar_sim.core.analysis.handling import handling_info
    from fullcar_sim.core.analysis.metrics import compute_metrics, handling_limit, step_info
    from fullcar_sim.core.config import schema
    from fullcar_sim.core.explore.batch import simulate_batch, sweep_metrics
    from fullcar_sim.core.sim import integrator
    from fullcar_sim.core.sim.cosim import INPUT_PORTS, OUTPUT_PORTS, CoSimulation
    from fullcar_sim.core.vehicle import model
except ImportError:
    from fullcar_sim.core import integrator, model, schema
    from fullcar_sim.core.batch import simulate_batch, sweep_metrics
    from fullcar_sim.core.contract import samples_from_record
    from fullcar_sim.core.cosim import INPUT_PORTS, OUTPUT_PORTS, CoSimulation
    from fullcar_sim.core.handling import handling_info
    from fullcar_sim.core.metrics import compute_metrics, handling_limit, step_info
try:
    from fullcar_sim.core.config.run_config import RunConfig
    typed, road_of = RunConfig.from_values, lambda config: config.road
except ImportError:
    typed = road_of = lambda params: params
'''

_WORKER = PRELUDE + '''
def result(record, config):
    samples = samples_from_record(record, config)
    info = handling_info(config)
    metrics = compute_metrics(samples, step_info(road_of(config)), info)
    return ({column: record.rows[:, i] for column, i in model.COL.items()},
            {key: float(value) for key, value in metrics.items()
             if isinstance(value, (int, float, np.floating))},
            handling_limit(samples, info))

def pipeline(params):
    from fullcar_sim.app.runner import run_pipeline
    with tempfile.TemporaryDirectory() as scratch:
        metrics = run_pipeline({**params, 'real_time_factor': 0.0}, scratch, timeout=300.0)
        with np.load(os.path.join(scratch, 'samples.npz')) as data:
            values = {str(f): data['values'][:, i] for i, f in enumerate(data['fields'])}
    scalars = {k: float(v) for k, v in metrics['metrics'].items() if isinstance(v, (int, float))}
    return values, scalars, metrics.get('limit')

def cosim(config, seconds=4.0):
    run = CoSimulation(config)
    rate = int(run.road_rate)
    rows = [list(run.outputs.values())]
    for k in range(int(round(seconds * rate))):
        rows.append(list(run.step(k / rate, 1.0 / rate, np.zeros(len(INPUT_PORTS))).values()))
    rows = np.array(rows)
    return ({port.name: rows[:, i] for i, port in enumerate(OUTPUT_PORTS)}, {}, None)

root, out, runs, cars, special, extra = pickle.load(sys.stdin.buffer)
results = {}
for car in cars:
    for name, overrides in runs.items():
        params = schema.resolve([f'{root}/config/{car}'], extra={**overrides, **extra})
        config = typed(params)
        results[car, name] = result(integrator.simulate(config), config)
        print(car, name, flush=True, file=sys.stderr)
for name, (car, overrides, how) in special.items():
    params = schema.resolve([f'{root}/config/{car}'], extra={**overrides, **extra})
    if how == 'batch':
        variants = [typed({**params, 'seed': seed}) for seed in (0, 1)]
        for seed, (record, config) in enumerate(zip(simulate_batch(variants), variants)):
            results[car, f'{name}_seed{seed}'] = result(record, config)
    elif how == 'pipeline':
        results[car, name] = pipeline(params)
    elif how == 'cosim':
        results[car, name] = cosim(typed(params))
    else:
        config = typed(params)
        results[car, name] = result(integrator.simulate(config), config)
    print(car, name, flush=True, file=sys.stderr)
with open(out, 'wb') as stream:
    pickle.dump(results, stream)
'''


def run_worker(root: Path, code: str, job: object, out: Path) -> object:
    """Run ``code`` in a process that imports the package in ``root``, with ``job``
    (pickled) on its standard input; it writes its answer, pickled, to ``out``."""
    from fullcar_sim.app.runner import claim_domain
    # A pipeline run's DDS traffic stays on this machine, in a domain of its own.
    domain, lock = claim_domain()
    env = {'PYTHONPATH': str(root), 'PATH': '/usr/bin:/bin', 'HOME': str(out.parent),
           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'ROS_DOMAIN_ID': str(domain)}
    with lock:
        subprocess.run([sys.executable, '-c', code], input=pickle.dumps(job), cwd=root,
                       check=True, env=env)
    with open(out, 'rb') as stream:
        return pickle.load(stream)


@contextlib.contextmanager
def worktree(rev: str) -> Iterator[Path]:
    """A temporary git worktree of ``rev``, removed on leaving."""
    with tempfile.TemporaryDirectory() as scratch:
        tree = Path(scratch) / 'tree'
        subprocess.run(['git', '-C', str(ROOT), 'worktree', 'add', '--detach', '-q',
                        str(tree), rev], check=True)
        try:
            yield tree
        finally:
            subprocess.run(['git', '-C', str(ROOT), 'worktree', 'remove', '--force',
                            str(tree)], check=True)


def run_tree(root: Path, out: Path, extra: dict[str, object]) -> dict:
    """The results of :data:`RUNS` on :data:`CARS` with the package in ``root``."""
    job = (str(root), str(out), RUNS, CARS, SPECIAL, extra)
    return run_worker(root, _WORKER, job, out)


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
    with worktree(args.rev) as tree:
        before = run_tree(tree, tree.parent / 'before.pkl', {})
        after = run_tree(ROOT, tree.parent / 'after.pkl', extra)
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
