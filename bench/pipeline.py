"""The pipeline rows of the benchmarks: the three ROS nodes (and a visualizer or
a controller) run as processes, timed from their samples and logs, with each
node's CPU watched from /proc (:class:`CpuWatch`) and, in real time, an
independent subscriber and the machine's floor beside them.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from bench.measure import CORE_CASE
from fullcar_sim.core.config.schema import Value, defaults
from fullcar_sim.core.runtime.timing import period_errors_ms

if TYPE_CHECKING:
    from fullcar_sim.app.testing import RunResult

HERE = Path(__file__).resolve().parent
#: The repository's root: the bench's helper processes run there, as
#: ``python -m bench.<name>``.
ROOT = HERE.parent
#: The external torque controller's run: the in-wheel car, its wheel torques from
#: the example node's torque vectoring (the suspension stays passive).
TORQUE_CONTROLLER = {'motor_mass': 30.0, 'torque_control': 'external',
                     'controller_torque_law': 'torque_vectoring'}
#: The same node answering the suspension too.
BOTH_CONTROLLERS = {**TORQUE_CONTROLLER, 'suspension_control': 'external'}


class CpuWatch:
    """Polls each child's CPU time, and each core's time stolen by the
    hypervisor, from /proc while a run is going on."""

    def __init__(self, children: dict[str, subprocess.Popen]) -> None:
        self.children = children
        self.series: list[tuple[float, dict[str, float]]] = []
        self.steal: list[tuple[float, np.ndarray]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._poll, daemon=True)
        self._thread.start()

    def _poll(self) -> None:
        ticks = os.sysconf('SC_CLK_TCK')
        while not self._stop.wait(0.2):
            cpu = {}
            for name, process in self.children.items():
                try:
                    fields = Path(f'/proc/{process.pid}/stat').read_text().rsplit(')', 1)[1]
                    utime, stime = (int(v) for v in fields.split()[11:13])
                    cpu[name] = (utime + stime) / ticks
                except (FileNotFoundError, ProcessLookupError, ValueError):
                    pass   # the process ended between the listing and the read
            now = time.monotonic()
            self.series.append((now, cpu))
            # /proc/stat: 'cpuN user nice system idle iowait irq softirq steal ...'
            cores = [line.split() for line in Path('/proc/stat').read_text().splitlines()
                     if line.startswith('cpu') and line[3].isdigit()]
            self.steal.append((now, np.array([int(f[8]) for f in cores]) / ticks))

    def stop(self) -> None:
        """Stop polling."""
        self._stop.set()
        self._thread.join()

    def stolen(self, start: float, end: float) -> list[float]:
        """Each core's time (s) stolen by the hypervisor between the polls
        around two monotonic instants (the kernel counts it in 10 ms ticks)."""
        before = [v for t, v in self.steal if t <= start] or [self.steal[0][1]]
        after = [v for t, v in self.steal if t >= end] or [self.steal[-1][1]]
        return [float(v) for v in after[0] - before[-1]]

    def share(self, start: float, end: float) -> dict[str, float]:
        """Each child's CPU share of one core between two monotonic instants.

        Only the run's steady part is measured: the seconds spent importing
        and starting up are a one-off cost, not a node's load.
        """
        inside = [(t, cpu) for t, cpu in self.series if start <= t <= end]
        if len(inside) < 2:
            return {}
        (t0, first), (t1, last) = inside[0], inside[-1]
        return {name: (last[name] - first[name]) / (t1 - t0)
                for name in last if name in first}


def pipeline_run(duration: float, rtf: float, executor: str, view: bool = False,
                 controller: str = '', independent: bool = False, subscriber_fifo: int = 0,
                 keep: Path | None = None, **changes: Value) -> dict:
    """One pipeline run with the collector (and the visualizer, with ``view``; a
    suspension controller in lockstep, with ``controller``): timing, counts,
    period errors, CPU.

    With ``independent``, two more processes run beside it: a subscriber of
    ``body/odom`` that does not pace the run (:mod:`bench.arrivals`), and a
    bare sleeping loop (:mod:`bench.floor`), the machine's floor in the same
    minute; the subscriber runs under ``SCHED_FIFO`` at ``subscriber_fifo`` if
    that is not 0.  ``changes`` are more parameter overrides.  ``keep`` is a
    directory to copy the run's files (logs, timing, arrivals, floor) into.
    """
    from fullcar_sim.app.runner import PipelineError
    from fullcar_sim.app.testing import Pipeline
    overrides = {**CORE_CASE, 'duration': duration, 'real_time_factor': rtf,
                 'executor': executor, **changes}
    with tempfile.TemporaryDirectory() as directory:
        if independent:
            overrides['timing_file'] = f'{directory}/timing.npz'
        helpers = []
        if independent:
            # The subscriber first: it must see the run's start to time it all.
            helpers.append(subprocess.Popen(
                [sys.executable, '-m', 'bench.arrivals', f'{directory}/arrivals.npz',
                 str(duration / max(rtf, 0.05) + 60), '--until-ns',
                 str(int(duration * 1e9)), '--fifo', str(subscriber_fifo)], cwd=ROOT))
        with Pipeline(overrides, output_dir=Path(directory), view=view,
                      controller=controller or None) as pipeline:
            if independent:
                helpers.append(subprocess.Popen(
                    [sys.executable, '-m', 'bench.floor', f'{directory}/floor.npz',
                     str(duration / max(rtf, 0.05))], cwd=ROOT))
            watch = CpuWatch(pipeline.children)
            try:
                result = pipeline.wait(timeout=duration / max(rtf, 0.05) + 300)
            except PipelineError:
                # The logs say which node did not finish, and why: keep them.
                kept = HERE / 'failed_run'
                shutil.rmtree(kept, ignore_errors=True)
                shutil.copytree(directory, kept)
                print(f'[bench] the failed run is kept in {kept}', file=sys.stderr)
                raise
            finally:
                watch.stop()
        for helper in helpers:
            helper.wait(timeout=120)
        summary = pipeline_summary(result, duration, rtf, watch)
        if independent:
            summary['independent'] = independent_summary(Path(directory), rtf)
            stall = summary.get('stalls', {})
            if stall.get('count'):
                zero = float(np.load(f'{directory}/timing.npz')['sim_zero'])
                due = zero + stall['sim_time_s'] / rtf
                stall['stolen_per_core_ms'] = [
                    v * 1e3 for v in watch.stolen(due, due + stall['worst_ms'] * 1e-3)]
        if keep is not None:
            shutil.rmtree(keep, ignore_errors=True)
            shutil.copytree(directory, keep)
        return summary


def independent_summary(directory: Path, rtf: float) -> dict:
    """What the independent subscriber saw, beside the floor of the same minute.

    - the arrival-interval error (ms) and the longest interval (publish periods);
    - each sample's latency from when it fell due to its arrival (ms), split at
      the instant the simulator began to publish it (its ``timing_file``):
      before is the simulator's wake-up, step and build; after is the
      publishing, DDS delivery and the subscriber's own wake-up;
    - for the longest interval: its sample's sim time and latency split, and
      the longest interval of the floor process that overlaps it (a stall of
      the whole machine shows in both).
    """
    data = np.load(directory / 'arrivals.npz')
    warm = max(1, data['arrivals'].size // 10)
    arrivals, stamps = data['arrivals'][warm:], data['stamps_ns'][warm:]
    intended = np.diff(stamps) * 1e-9 / rtf
    floor = np.load(directory / 'floor.npz')['wakes']
    timing = np.load(directory / 'timing.npz')
    start = dict(zip(timing['stamps_ns'].tolist(), timing['publish_start'], strict=True))
    begun = np.array([start.get(int(stamp), np.nan) for stamp in stamps])
    due = float(timing['sim_zero']) + stamps * 1e-9 / rtf
    parts = {'due to arrival': arrivals - due, 'due to publish start': begun - due,
             'publish start to arrival': arrivals - begun}
    # How long the subscriber's executor thread waited for a core before each
    # sample: a reader behind the others on 2 cores shows it here.
    executor_waited = np.diff(data['executor_waited'][warm:]) * 1e3
    per_sample = data['arrivals'].size
    threads = {str(name): {'on a core ms per sample': float(on_core) * 1e3 / per_sample,
                           'waiting for a core ms per sample': float(waiting) * 1e3 / per_sample}
               for name, (on_core, waiting) in zip(data['thread_names'], data['thread_times'],
                                                   strict=True)
               if on_core > 0.01}
    longest = int(np.argmax(np.diff(arrivals) / intended))
    before, after = arrivals[longest], arrivals[longest + 1]
    overlapping = np.diff(floor)[(floor[1:] > before) & (floor[:-1] < after)]
    return {'arrival_period_error_ms': period_errors_ms(arrivals, intended),
            'longest_interval_periods': float((after - before) / intended[longest]),
            'samples': int(data['arrivals'].size),
            'floor_sleep_ms': period_errors_ms(floor, 0.01),
            'latency_ms': {name: {'p50': float(np.nanpercentile(v, 50)) * 1e3,
                                  'p99': float(np.nanpercentile(v, 99)) * 1e3,
                                  'max': float(np.nanmax(v)) * 1e3}
                           for name, v in parts.items()},
            'executor_waited_ms': {'p50': float(np.percentile(executor_waited, 50)),
                                   'p99': float(np.percentile(executor_waited, 99)),
                                   'max': float(executor_waited.max())},
            'subscriber_threads': threads,
            'subscriber_fifo_priority': int(data['fifo_priority']),
            'longest_interval': {
                'sim_time_s': float(stamps[longest + 1]) * 1e-9,
                **{f'{name} ms': float(v[longest + 1]) * 1e3 for name, v in parts.items()},
                'floor interval overlapping ms': float(overlapping.max()) * 1e3
                if overlapping.size else float('nan')}}


def pipeline_summary(result: RunResult, duration: float, rtf: float, watch: CpuWatch) -> dict:
    """Timing, counts and period errors of one pipeline run."""
    expected = int(round(duration * 100)) + 1
    # Timing skips the first 10 % of the samples: discovery and start-up.
    warm = max(1, result.columns['time'].size // 10)
    arrival = result.columns['arrival'][warm:]
    sim_time = result.columns['time'][warm:]
    wall = arrival[-1] - arrival[0]
    received = int(result.columns['time'].size)
    counts = {'output samples': received, 'expected samples': expected,
              'road samples': int(result.road_stamps_ns.size),
              'expected road samples': int(round(duration * 200)) + 1}
    summary = {'wall_seconds': wall, 'real_time_factor': (sim_time[-1] - sim_time[0]) / wall,
               'messages_per_second': {'road/heights': 2.0 * (sim_time.size - 1) / wall,
                                       'each output topic': (sim_time.size - 1) / wall},
               'counts': counts, 'lost': expected - received,
               'cpu_share_of_one_core': watch.share(arrival[0], arrival[-1]),
               'stolen_share_per_core': [
                   v / (arrival[-1] - arrival[0]) for v in watch.stolen(arrival[0], arrival[-1])]}
    if rtf > 0:
        summary['arrival_period_error_ms'] = period_errors_ms(arrival, np.diff(sim_time) / rtf)
        log = (result.output_dir / 'logs' / 'simulator.log').read_text()
        found = re.findall(r'publish period error ms: p50 ([\d.]+) p99 ([\d.]+) max ([\d.]+)',
                           log)
        if found:
            p50, p99, worst = (float(v) for v in found[-1])
            summary['publish_period_error_ms'] = {'p50': p50, 'p99': p99, 'max': worst}
        summary['stages_ms'] = {
            stage: {'p50': float(p50), 'p99': float(p99), 'max': float(worst)}
            for stage, p50, p99, worst in re.findall(
                r'stage (\w+) ms: count \d+ p50 ([\d.]+) p99 ([\d.]+) max ([\d.]+)', log)}
        stalls = re.findall(r'stalls \(.*\): (\d+)(?:: the worst ([\d.]+) ms late at sim time '
                            r'([\d.]+) s \((.*?); in the ([\d.]+) ms from its last stepping '
                            r'before then, the thread ran ([\d.]+) ms, waited ([\d.]+) ms for a '
                            r'core and slept ([-\d.]+) ms)?', log)
        if stalls:
            count, worst, at, cause, window, ran, waited, slept = stalls[-1]
            where = re.findall(r'stalls \(.*; while late it was in (.*)\)$', log, re.MULTILINE)
            summary['stalls'] = {'count': int(count), 'cause': cause,
                                 'where': where[-1] if where else '', **{
                key: float(value or 'nan') for key, value in (
                    ('worst_ms', worst), ('sim_time_s', at), ('window_ms', window),
                    ('ran_ms', ran),
                    ('waited_ms', waited), ('slept_ms', slept))}}
        if 'cpu_latency_limit=' in log or 'holding the CPU wake-up latency limit' in log:
            summary['cpu_latency_limit_held'] = 'holding the CPU wake-up latency limit' in log
        lag = re.findall(r'end lag ms: ([-\d.]+)', log)
        summary['end_lag_ms'] = float(lag[-1]) if lag else float('nan')
    return summary


def scaling_cars(duration: float, counts: list[int]) -> dict:
    """Pipeline wall time for several cars at once, each in its own namespace of one graph."""
    from fullcar_sim.app.runner import run_pipeline
    results = {}
    for count in counts:
        errors = []

        def one(index: int, directory: str, errors: list[str] = errors) -> None:
            try:
                run_pipeline({**defaults(), **CORE_CASE, 'duration': duration,
                              'real_time_factor': 0.0}, Path(directory) / f'car{index}',
                             namespace=f'/car{index}')
            except Exception as error:  # reported in the row, the others still count
                errors.append(repr(error))

        with tempfile.TemporaryDirectory() as directory:
            threads = [threading.Thread(target=one, args=(i, directory)) for i in range(count)]
            start = time.monotonic()
            for thread in threads:
                thread.start()
            for thread in threads:
                thread.join()
            wall = time.monotonic() - start
        results[str(count)] = {'wall_seconds': wall,
                               'wall_seconds_per_car_sim_second': wall / (count * duration),
                               'errors': errors}
    return results
