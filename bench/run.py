"""Benchmarks of fullcar_sim, measured side by side in one run (``make bench``).

Every row is a ratio or a count measured in this run, so the numbers compare
like with like on a noisy shared machine.  ``--quick`` runs a short version
(the smoke test uses it).  Writes ``bench/results.json`` and prints a table.
"""

from __future__ import annotations

import argparse
import json
import os
from functools import partial

# One BLAS thread in every row, as in the Dask workers: otherwise "in process,
# 1 thread" would get a second core from OpenBLAS, busy or spinning.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
import math
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Callable

import numpy as np
from outside import TABLE_HEAD, outside_runs  # bench/ is the script directory
from scipy.integrate import solve_ivp

from fullcar_sim.core.config.schema import defaults
from fullcar_sim.core.explore.batch import simulate_batch, sweep_metrics
from fullcar_sim.core.runtime.timing import period_errors_ms
from fullcar_sim.core.sim._jit import COMPILED
from fullcar_sim.core.sim.integrator import simulate
from fullcar_sim.core.sim.reference import ContinuousModel, reference_states
from fullcar_sim.core.vehicle.model import N_BASE_Q, N_HORIZONTAL, TORQUE_LAWS
from fullcar_sim.io.files import atomic_write_json

HERE = Path(__file__).resolve().parent
#: The core row of our integrator, the one the others are compared with; its
#: speed also says how fast the machine was in a run.
CORE_ROW = 'fullcar_sim (exact hold + ETD2RK, numba)'
#: The external torque controller's run: the in-wheel car, its wheel torques from
#: the example node's torque vectoring (the suspension stays passive).
TORQUE_CONTROLLER = {'motor_mass': 30.0, 'torque_control': 'external',
                     'controller_torque_law': 'torque_vectoring'}
#: The same node answering the suspension too.
BOTH_CONTROLLERS = {**TORQUE_CONTROLLER, 'suspension_control': 'external'}
CORE_CASE = {'profile': 'iso8608', 'road_class': 'C', 'speed': 20.0, 'manoeuvre': 'sine_steer',
             'physics_rate': 1000, 'publish_rate': 100}


def case(**changes):
    return {**defaults(), **CORE_CASE, **changes}


def best_time(function: Callable[[], object], repeats: int = 3) -> float:
    """Shortest wall time (s) of ``repeats`` calls, after one warm-up call."""
    return best_times({'only': function}, repeats)['only']


def best_times(functions: dict[str, Callable[[], object]], repeats: int) -> dict[str, float]:
    """Shortest wall time (s) of each of ``functions`` over ``repeats`` rounds that
    call each once in turn, after one warm-up round: a slow spell of a shared host
    then slows every one of them, not only the one it fell on, so their ratios hold."""
    times: dict[str, list[float]] = {name: [] for name in functions}
    for round_ in range(repeats + 1):
        for name, function in functions.items():
            start = time.perf_counter()
            function()
            if round_:
                times[name].append(time.perf_counter() - start)
    return {name: min(values) for name, values in times.items()}


def rk4(model: ContinuousModel, step: float) -> np.ndarray:
    """A plain per-step Python RK4: states at every road sample."""
    state = model.initial_state()
    per_sample = int(round(1.0 / (step * model.rate)))
    states = [state]
    t = 0.0
    for _ in range(model.intervals):
        for _ in range(per_sample):
            k1 = model.derivative(t, state)
            k2 = model.derivative(t + step / 2, state + step / 2 * k1)
            k3 = model.derivative(t + step / 2, state + step / 2 * k2)
            k4 = model.derivative(t + step, state + step * k3)
            state = state + step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            t += step
        states.append(state)
    return np.array(states)


def core_speed(duration: float) -> dict:
    """Project integrator vs solve_ivp RK45 vs Python RK4, at their errors."""
    params = case(duration=duration)
    model = ContinuousModel(params)
    times, reference = reference_states(params)
    stride = int(params['road_rate']) // int(params['publish_rate'])

    def error(states: np.ndarray) -> float:
        return float(np.max(np.abs(states[:, 0] - reference[:, 0])))  # heave, m

    ours_time = best_time(lambda: simulate(params))
    record = simulate(params)
    ours = record.rows[:, :2 * N_BASE_Q + N_HORIZONTAL]  # the rigid car's state
    ours_error = float(np.max(np.abs(ours[:, 0] - reference[::stride, 0])))

    def ivp() -> np.ndarray:
        solution = solve_ivp(model.derivative, (0.0, duration), model.initial_state(),
                             method='RK45', rtol=1e-6, atol=1e-9, t_eval=times)
        return solution.y.T

    ivp_time = best_time(ivp, repeats=1)
    rk4_time = best_time(lambda: rk4(model, 1e-3), repeats=1)
    fine = {**params, 'physics_rate': 2000}
    fine_time = best_time(lambda: simulate(fine))
    fine_record = simulate(fine)
    fine_error = float(np.max(np.abs(fine_record.rows[:, 0] - reference[::stride, 0])))
    rows = {
        CORE_ROW: (ours_time, ours_error),
        'fullcar_sim at 2 kHz': (fine_time, fine_error),
        'scipy solve_ivp RK45 rtol 1e-6': (ivp_time, error(ivp())),
        'plain Python RK4 at 1 kHz': (rk4_time, error(rk4(model, 1e-3))),
    }
    return {name: {'seconds': t, 'real_time_factor': duration / t,
                   'slowdown_vs_fullcar_sim': t / ours_time, 'max_heave_error_m': e}
            for name, (t, e) in rows.items()}


def batch_sweep(duration: float, sizes: list[int]) -> dict:
    """Car-seconds per wall-second of batches of N variants.

    The issue's sweep (motor mass crossed with ISO classes A-E on a straight
    run) is timed through :func:`sweep_metrics`, which returns each variant's
    metrics; the rows after it show what changes the rate: keeping every
    output (:func:`simulate_batch`), roads on which no wheel lifts off (all
    of it on the linear path), and a sine steer (all of it in the kernel).
    """
    def variants(size: int, classes: str = 'ABCDE', **changes) -> list[dict]:
        masses = np.linspace(0.0, 60.0, max(1, size // len(classes)))
        return [case(duration=duration, manoeuvre='straight', motor_mass=float(m),
                     road_class=c, **changes) for m in masses for c in classes][:size]

    def rate(function: Callable[[list], object], chosen: list[dict]) -> dict:
        function(chosen[:2])  # compiles and warms up
        elapsed = best_time(lambda: function(chosen), repeats=1)
        return {'variants': len(chosen), 'seconds': elapsed,
                'car_seconds_per_second': len(chosen) * duration / elapsed}

    results = {f'sweep_metrics, A-E, N = {n}': rate(sweep_metrics, variants(n)) for n in sizes}
    results[f'sweep_metrics, A-E, N = {sizes[-1]}']['goal'] = '>= 100000'
    middle = sizes[len(sizes) // 2]
    results[f'simulate_batch (every output), A-E, N = {middle}'] = rate(simulate_batch,
                                                                      variants(middle))
    results[f'sweep_metrics, A-B (no lift-off), N = {sizes[-1]}'] = rate(
        sweep_metrics, variants(sizes[-1], classes='AB'))
    results[f'sweep_metrics, sine steer (kernel only), A-E, N = {middle}'] = rate(
        sweep_metrics, [{**v, 'manoeuvre': 'sine_steer'} for v in variants(middle)])
    return results


def motor_mount_speed(duration: float, size: int) -> dict:
    """The car with damper-mounted motors beside the rigid one, in one run: one
    car's real-time factor (the core case) and a straight-run batch of ``size``
    road seeds (car-seconds per second)."""
    results = {}
    for mount in ('rigid', 'dynamic_damper'):
        single = case(duration=duration, motor_mass=30.0, motor_mount=mount)
        seconds = best_time(partial(simulate, single), repeats=7)
        variants = [case(duration=duration, manoeuvre='straight', motor_mass=30.0,
                         motor_mount=mount, seed=seed) for seed in range(size)]
        sweep_metrics(variants[:2])
        batch = best_time(partial(sweep_metrics, variants), repeats=1)
        results[mount] = {'real_time_factor': duration / seconds, 'variants': size,
                          'batch_car_seconds_per_second': size * duration / batch}
    return results


def control_law_speed(duration: float, size: int) -> dict:
    """Each built-in control law beside the passive car, in one run: one car's
    real-time factor (ISO C, straight, 30 kg motors) and a batch of ``size`` road
    seeds (car-seconds per second; a law runs in the kernel, the passive car on
    the road-rate recursion)."""
    laws = ('passive', 'skyhook', 'groundhook', 'active_skyhook', 'lqr')
    cases = {law: case(duration=duration, manoeuvre='straight', motor_mass=30.0,
                       suspension_control=law) for law in laws}
    singles = best_times({law: (lambda single=single: simulate(single))
                          for law, single in cases.items()}, repeats=15)
    results = {}
    for law, single in cases.items():
        variants = [{**single, 'seed': seed} for seed in range(size)]
        sweep_metrics(variants[:2])
        batch = best_time(partial(sweep_metrics, variants), repeats=1)
        results[law] = {'real_time_factor': duration / singles[law], 'variants': size,
                        'batch_car_seconds_per_second': size * duration / batch}
    return results


def handling_speed(duration: float) -> dict:
    """The free-speed manoeuvres, with the wheels' spin, slip and the driver's
    speed hold at work, beside the straight ride run (the speed imposed, the
    wheels rolling freely), in interleaved rounds: one car's real-time factor on
    ISO C, and its ratio to the straight run's."""
    base = case(duration=duration, manoeuvre='straight')
    cases = {'straight': base}
    for manoeuvre in ('step_steer', 'sine_steer', 'double_lane_change'):
        cases[manoeuvre] = {**base, 'manoeuvre': manoeuvre, 'speed_control': 'hold'}
    # Below the 40 m circle's limit (about 20 m/s), rising through its linear range.
    cases['steady_state_circle'] = {**base, 'manoeuvre': 'steady_state_circle', 'speed': 8.0,
                                    'speed_end': 14.0}
    times = best_times({name: (lambda c=c: simulate(c)) for name, c in cases.items()},
                       repeats=7)
    return {name: {'real_time_factor': duration / seconds,
                   'ratio_to_straight': times['straight'] / seconds}
            for name, seconds in times.items()}


def torque_speed(duration: float) -> dict:
    """Each per-wheel torque law on the in-wheel car's lane change (ISO C, speed
    held), in interleaved rounds: one car's real-time factor, and its ratio to
    the car without a law."""
    base = case(duration=duration, manoeuvre='double_lane_change', speed_control='hold',
                speed=15.0, motor_mass=30.0)
    times = best_times({law: (lambda c={**base, 'torque_control': law}: simulate(c))
                        for law in TORQUE_LAWS}, repeats=7)
    return {law: {'real_time_factor': duration / seconds,
                  'ratio_to_none': times['none'] / seconds}
            for law, seconds in times.items()}


def frequency_speed(duration: float) -> dict:
    """The frequency domain against the time domain, in one run (the in-wheel car
    on ISO C): the FRF of 500 frequencies and every output of one input, and the
    ISO 8608 road's RMS in the frequency domain against a ``duration`` s run."""
    from fullcar_sim.core.analysis.frequency import frequency_response, iso8608_rms, log_frequencies
    params = case(duration=duration, manoeuvre='straight', motor_mass=30.0)
    frequency = log_frequencies(count=500)
    outputs = len(frequency_response(params, 'pitch', frequency[:2]))
    frf = best_time(lambda: frequency_response(params, 'pitch', frequency))
    spectral = best_time(lambda: iso8608_rms(params))
    timed = best_time(lambda: simulate(params), repeats=1)
    return {'frf_seconds': frf, 'frequencies': int(frequency.size), 'outputs': outputs,
            'iso_rms_seconds': spectral, 'time_domain_seconds': timed,
            'time_domain_duration_s': duration, 'speed_up': timed / spectral}


_FMU_TIMING = """
import json, sys, time
from fmpy import simulate_fmu
job = json.loads(sys.argv[1])


def timed(function):
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def run():
    simulate_fmu(job['unzipped'], step_size=0.01, output_interval=0.01,
                 stop_time=job['duration'])


run()                                             # loads the FMU, compiles its kernel
fmu = min(timed(run) for _ in range(3))
from fullcar_sim.core.sim.integrator import simulate  # the FMU's own copy of the core
from fullcar_sim.core.config.schema import resolve
params = resolve([], [], job['params'])
core = min(timed(lambda: simulate(params)) for _ in range(3))
print(json.dumps({'fmu_seconds': fmu, 'simulate_seconds': core}))
"""


def fmu_speed(duration: float) -> dict:
    """The FMU's overhead, in one run: fmpy stepping it at 10 ms over ``duration`` s
    of ISO C (30 kg motors) against ``simulate()`` of the same run, both in one
    process that loaded the FMU (a pythonfmu FMU is not loaded twice in one)."""
    from fmpy import extract

    from fullcar_sim.io.fmu import export_fmu
    params = {'duration': duration, 'profile': 'iso8608', 'motor_mass': 30.0}
    with tempfile.TemporaryDirectory() as temp:
        fmu = export_fmu(case(**params), Path(temp) / 'car.fmu')
        job = {'unzipped': str(extract(str(fmu), Path(temp) / 'fmu')), 'duration': duration,
               'params': params}
        done = subprocess.run([sys.executable, '-c', _FMU_TIMING, json.dumps(job)],
                              capture_output=True, text=True, check=True, cwd=temp)
    times = json.loads(done.stdout.strip().splitlines()[-1])
    return {'duration_s': duration, 'fmu_real_time_factor': duration / times['fmu_seconds'],
            'simulate_real_time_factor': duration / times['simulate_seconds'],
            'ratio': times['simulate_seconds'] / times['fmu_seconds']}


def dask_sweep(count: int, duration: float, rounds: int = 3) -> dict:
    """A grid sweep of ``count`` variants (ISO C, straight), in car-seconds per
    second: in process with numba on 1 and 2 threads, and on a LocalCluster of
    1 and 2 single-threaded workers.  The four take turns for ``rounds`` rounds
    and each keeps its best, so that a slow minute of a shared machine does not
    fall on one of them.  A cluster is started and warmed up before it is
    timed, and closed after (its scheduler's thread would slow the in-process
    runs).  The CSVs must agree to the bit."""
    from fullcar_sim.app.cluster import InProcess, executor
    from fullcar_sim.app.sweep import grid_sweep
    from fullcar_sim.core.config.schema import validate
    from fullcar_sim.core.explore.design import Grid
    from fullcar_sim.core.sim import _jit

    grid = Grid(('spring_rate_front', 'damping_front'),
                (tuple(np.linspace(20000.0, 50000.0, 100)),
                 tuple(np.linspace(1500.0, 6000.0, max(1, count // 100)))))
    warm = Grid(grid.names, (grid.values[0][:2], grid.values[1][:2]))
    base = validate(case(duration=duration, manoeuvre='straight'))
    best: dict[str, float] = {}
    files: dict[str, bytes] = {}
    with tempfile.TemporaryDirectory() as directory:
        def timed(label: str, runner) -> None:
            grid_sweep(base, warm, Path(directory) / 'warm.csv', runner)
            path = Path(directory) / 'sweep.csv'
            start = time.perf_counter()
            grid_sweep(base, grid, path, runner)
            elapsed = time.perf_counter() - start
            best[label] = min(best.get(label, elapsed), elapsed)
            files[label] = path.read_bytes()

        for _ in range(rounds):
            for threads in (1, 2):
                _jit.set_threads(threads)
                timed(f'in process, {threads} thread{"s" if threads > 1 else ""}', InProcess())
            _jit.set_threads(os.cpu_count() or 1)
            for workers in (1, 2):
                with executor(workers=workers) as runner:
                    timed(f'LocalCluster, {workers} worker{"s" if workers > 1 else ""}', runner)
    results = {label: {'variants': grid.size, 'seconds': seconds, 'rounds': rounds,
                       'car_seconds_per_second': grid.size * duration / seconds}
               for label, seconds in best.items()}
    first = next(iter(files.values()))
    results['identical_csv'] = all(data == first for data in files.values())
    return results


def optimizer_speed(population: int, generations: int) -> dict:
    """`fullcar-sim optimize` of the in-wheel car's springs and dampers, in process:
    wall time and designs per second, on 2 roads (ISO C at 20 m/s, ISO D at 15
    m/s, 20 s each, one seed)."""
    from fullcar_sim.app.optimize import Search, parse_bounds, search
    from fullcar_sim.core.config.schema import resolve
    from fullcar_sim.io.resources import config_file

    spec = Search(base=resolve([config_file('in_wheel_motor.yaml')]),
                  bounds=parse_bounds(['spring_rate_front', '15000.0:60000.0',
                                       'damping_front', '1000.0:8000.0',
                                       'spring_rate_rear', '10000.0:40000.0',
                                       'damping_rear', '800.0:6000.0']),
                  scenarios=[{'profile': 'iso8608', 'road_class': 'C', 'speed': 20.0,
                              'duration': 20.0},
                             {'profile': 'iso8608', 'road_class': 'D', 'speed': 15.0,
                              'duration': 20.0}],
                  road_seeds=1, population=population, generations=generations)
    with tempfile.TemporaryDirectory() as directory:
        start = time.perf_counter()
        front = search(spec, Path(directory))
        elapsed = time.perf_counter() - start
    designs = population * generations
    return {'population': population, 'generations': generations, 'roads': 2,
            'seconds': elapsed, 'designs_per_second': designs / elapsed,
            'car_seconds_per_second': designs * 2 * 20.0 / elapsed, 'front': len(front)}


class CpuWatch:
    """Polls each child's CPU time, and each core's time stolen by the
    hypervisor, from /proc while a run is going on."""

    def __init__(self, children: dict) -> None:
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


def floor_wakes(seconds: float, period: float = 0.01, kind: str = 'sleep') -> np.ndarray:
    """The wake-up instants (monotonic s) of a bare loop that waits for
    deadlines ``period`` apart for ``seconds``, sleeping or spinning (``kind``)."""
    def wait_sleeping(deadline: float) -> None:
        time.sleep(max(0.0, deadline - time.monotonic()))

    def wait_spinning(deadline: float) -> None:
        while time.monotonic() < deadline:
            pass

    wait = {'sleep': wait_sleeping, 'spin': wait_spinning}[kind]
    wakes = []
    deadline = time.monotonic()
    end = deadline + seconds
    while deadline < end:
        deadline += period
        wait(deadline)
        wakes.append(time.monotonic())
    return np.array(wakes)


def machine_floor(seconds: float, period: float = 0.01,
                  kinds: tuple[str, ...] = ('sleep', 'spin')) -> dict[str, dict[str, float]]:
    """The machine's own floor under a real-time period error (ms).

    A bare loop waits for deadlines ``period`` apart, and its wake-ups are
    scored like the simulator's publishes: ``|wake-up interval - period|``,
    p50, p99 and max.  ``sleep`` waits as the simulator's timer does;
    ``spin`` polls the clock without ever yielding the core, so what it
    shows is time the process was not running at all, which no timer or
    sleep can avoid.  Each of ``kinds`` runs for its share of ``seconds``.
    """
    return {kind: period_errors_ms(floor_wakes(seconds / len(kinds), period, kind), period)
            for kind in kinds}


def pipeline_run(duration: float, rtf: float, executor: str, view: bool = False,
                 controller: str = '', independent: bool = False, subscriber_fifo: int = 0,
                 keep: Path | None = None, **changes) -> dict:
    """One pipeline run with the collector (and the visualizer, with ``view``; a
    suspension controller in lockstep, with ``controller``): timing, counts,
    period errors, CPU.

    With ``independent``, two more processes run beside it: a subscriber of
    ``body/odom`` that does not pace the run (``bench/arrivals.py``), and a
    bare sleeping loop (``bench/floor.py``), the machine's floor in the same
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
                [sys.executable, str(HERE / 'arrivals.py'), f'{directory}/arrivals.npz',
                 str(duration / max(rtf, 0.05) + 60), '--until-ns',
                 str(int(duration * 1e9)), '--fifo', str(subscriber_fifo)], cwd=HERE))
        with Pipeline(overrides, output_dir=Path(directory), view=view,
                      controller=controller or None) as pipeline:
            if independent:
                helpers.append(subprocess.Popen(
                    [sys.executable, str(HERE / 'floor.py'), f'{directory}/floor.npz',
                     str(duration / max(rtf, 0.05))], cwd=HERE))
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


def pipeline_summary(result, duration: float, rtf: float, watch: CpuWatch) -> dict:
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


def scaling_rates(duration: float) -> dict:
    """Core cost (ms of wall per simulated second) against the physics rate."""
    results = {}
    for rate in (500, 1000, 2000, 4000):
        params = case(duration=duration, physics_rate=rate, road_rate=250, publish_rate=50)
        elapsed = best_time(partial(simulate, params))
        results[str(rate)] = {'ms_per_sim_second': 1e3 * elapsed / duration}
    base = results['1000']['ms_per_sim_second']
    for row in results.values():
        row['relative_to_1kHz'] = row['ms_per_sim_second'] / base
    return results


def scaling_cars(duration: float, counts: list[int]) -> dict:
    """Pipeline wall time for several cars at once, each in its own namespace of one graph."""
    from fullcar_sim.app.runner import run_pipeline
    results = {}
    for count in counts:
        errors = []

        def one(index: int, directory: str, errors: list = errors) -> None:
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


def print_table(results: dict) -> None:
    print(f"\nfullcar_sim benchmarks ({results['machine']})\n")
    print('1. Core speed, ISO 8608 C, sine steer, 1 kHz, '
          f"{results['core_speed_duration_s']:g} s")
    print(f"   {'integrator':42s} {'x real time':>12s} {'slower than us':>15s} "
          f"{'max heave err (m)':>18s}")
    for name, row in results['core_speed'].items():
        print(f"   {name:42s} {row['real_time_factor']:12.0f} "
              f"{row['slowdown_vs_fullcar_sim']:15.1f} {row['max_heave_error_m']:18.2e}")
    print('2. Batch sweep (motor mass x road classes, straight, 20 m/s)')
    for name, row in results['batch'].items():
        print(f"   {name:58s} {row['car_seconds_per_second']:10.0f} car-s per s")
    for key, title in (('pipeline_fast', '3. Pipeline as fast as possible'),
                       ('pipeline_fast_view', '3. The same with the visualizer'),
                       ('pipeline_fast_controller', '3. The same with a controller in lockstep'),
                       ('pipeline_fast_torque', '3. The same with a torque controller instead'),
                       ('pipeline_fast_both', '3. The same with one node controlling both'),
                       *((key, f'4. Pipeline in real time, {label}')
                         for key, label in REALTIME_ROWS)):
        row = results[key]
        print(f"{title}: {row['real_time_factor']:.2f} x real time, lost {row['lost']}, "
              f"counts {row['counts']}")
        print(f"   messages/s {row['messages_per_second']}")
        print(f"   CPU share of one core {json.dumps(row['cpu_share_of_one_core'])}")
        if 'arrival_period_error_ms' in row:
            print(f"   publish period error ms (at the simulator) "
                  f"{row.get('publish_period_error_ms')}")
            print(f"   arrival period error ms (at the collector) "
                  f"{row['arrival_period_error_ms']}, end lag (at the simulator) "
                  f"{row['end_lag_ms']:.2f} ms")
    for name, floor in results['machine_floor'].items():
        print(f"   machine floor: period error of a bare 10 ms {name} loop (ms) {floor}")
    print('4. From outside (issue 26), fresh real-time runs in a row:')
    print('   ' + TABLE_HEAD.replace('\n', '\n   '))
    for row in results['outside']:
        print(f"   {row['line']}")
    for name, row in results['dask_sweep'].items():
        if isinstance(row, dict):
            print(f"8. sweep of {row['variants']}, {name}: "
                  f"{row['car_seconds_per_second']:.0f} car-s per s")
    row = results['optimizer']
    print(f"8. optimize {row['population']} x {row['generations']} on 2 roads: "
          f"{row['seconds']:.1f} s, {row['designs_per_second']:.0f} designs per s")
    for law, row in results['control_laws'].items():
        print(f"7. {law}: one car {row['real_time_factor']:.0f} x real time, "
              f"batch of {row['variants']} {row['batch_car_seconds_per_second']:.0f} car-s per s")
    for mount, row in results['motor_mount'].items():
        print(f"6. {mount} motor mount: one car {row['real_time_factor']:.0f} x real time, "
              f"batch of {row['variants']} {row['batch_car_seconds_per_second']:.0f} car-s per s")
    for name, row in results['handling'].items():
        print(f"11. {name}: one car {row['real_time_factor']:.0f} x real time, "
              f"{row['ratio_to_straight']:.2f} of straight")
    for law, row in results['torque'].items():
        print(f"13. torque_control {law}: one car {row['real_time_factor']:.0f} x real time, "
              f"{row['ratio_to_none']:.2f} of none")
    row = results['fmu']
    print(f"10. FMU at 10 ms steps: {row['fmu_real_time_factor']:.0f} x real time, "
          f"{row['ratio']:.2f} of simulate()")
    print('5. Scaling with the physics rate (core):',
          {k: round(v['relative_to_1kHz'], 2) for k, v in results['scaling_rate'].items()})
    print('   Scaling with cars (pipeline, wall s per car sim s):',
          {k: round(v['wall_seconds_per_car_sim_second'], 3)
           for k, v in results['scaling_cars'].items()})


def _spread(errors: dict) -> str:
    """``p50 / p99 / max ms`` of
    :func:`~fullcar_sim.core.runtime.timing.period_errors_ms`'s result."""
    p50, p99, worst = (errors.get(k, float('nan')) for k in ('p50', 'p99', 'max'))
    return f'{p50:.2f} / {p99:.2f} / {worst:.1f} ms'


def _ms(value: float | None) -> str:
    """A duration in ms, or ``n/a`` where there was none (NaN in a run, null in its JSON)."""
    return 'n/a' if value is None or not math.isfinite(value) else f'{value:.1f} ms'


#: The real-time runs of the bench: results key, label.
REALTIME_ROWS = (('pipeline_realtime_events', 'EventsExecutor'),
                 ('pipeline_realtime_events_latency0', 'EventsExecutor, cpu_latency_limit 0'),
                 ('pipeline_realtime_events_latency0_fifo',
                  'EventsExecutor, cpu_latency_limit 0, the subscriber under SCHED_FIFO 10'),
                 ('pipeline_realtime_single', 'default executor'))


def _independent_lines(label: str, row: dict) -> list[str]:
    """The benchmark table's rows of what the independent subscriber saw in a real-time run."""
    independent = row['independent']
    if 'SCHED_FIFO' in label and not independent['subscriber_fifo_priority']:
        label += ' (refused: no privilege; it ran as it is)'
    arrival, floor = independent['arrival_period_error_ms'], independent['floor_sleep_ms']
    longest, latency = independent['longest_interval'], independent['latency_ms']
    lines = [
        f"| 4 | real time, {label}, at an independent subscriber of `body/odom`: "
        f"arrival-interval error p50 / p99 / max; the floor of the same minute (a bare 10 ms "
        f"sleep loop) | {_spread(arrival)}; {_spread(floor)} | p99 within 1 ms of the "
        "floor's |",
        f"| 4 | the same: longest arrival interval; its sample's delay before and after "
        f"the simulator began to publish it; the floor's longest interval over it | "
        f"{independent['longest_interval_periods']:.2f} publish periods; "
        f"{_ms(longest['due to publish start ms'])} and "
        f"{_ms(longest['publish start to arrival ms'])}; "
        f"{_ms(longest['floor interval overlapping ms'])} | <= 2 periods |",
        f"| 4 | the same, latency from due to arrival, p50 / p99 / max: to the publish start "
        f"(the simulator's wake-up, step and build); from there to the arrival (publish, DDS, "
        f"the subscriber's wake-up) | {_spread(latency['due to publish start'])}; "
        f"{_spread(latency['publish start to arrival'])} | |",
        f"| 4 | the same, the subscriber's executor thread: time it waited for a core between "
        f"two samples, p50 / p99 / max | {_spread(independent['executor_waited_ms'])} | |"]
    stages = row.get('stages_ms', {})
    lines.append("| 4 | the same, where the simulator's time goes, p50 / p99 / max: "
                 + ', '.join(stages) + ' | ' + '; '.join(
                     f'{name} {_spread(values)}' for name, values in stages.items()) + ' | |')
    stall = row.get('stalls') or {}
    if stall.get('count'):
        stolen = ', '.join(f'{v:.0f}' for v in stall.get('stolen_per_core_ms', []))
        lines.append(f"| 4 | the same, steppings over 2 periods late; the worst: how late, "
                     f"why, and what the simulator's thread did meanwhile | {stall['count']}; "
                     f"{stall['worst_ms']:.1f} ms at {stall['sim_time_s']:.2f} s, "
                     f"{stall['cause']}: in {stall['window_ms']:.1f} ms, ran "
                     f"{stall['ran_ms']:.1f}, waited for a core {stall['waited_ms']:.1f}, slept "
                     f"{stall['slept_ms']:.1f} ms; stolen by the host per core {stolen} ms | 0 |")
    elif stall:
        lines.append('| 4 | the same, steppings over 2 periods late | 0 | 0 |')
    return lines


def markdown(results: dict) -> str:
    """The benchmark table (doc/benchmarks.md) of one run's results."""
    core = results['core_speed']
    ours = core[CORE_ROW]
    lines = [f"Machine: {results['machine']}. Command: `make bench` "
             "(`make bench QUICK=1` for the short version).", '',
             '| # | measurement | result | goal |', '|---|---|---|---|']
    for name, row in core.items():
        lines.append(f"| 1 | {name}: real-time factor, slowdown vs ours, max heave error | "
                     f"{row['real_time_factor']:.0f}x, {row['slowdown_vs_fullcar_sim']:.1f}x, "
                     f"{row['max_heave_error_m']:.1e} m | "
                     + ('>= 400x' if row is ours else '') + ' |')
    for name, row in results['batch'].items():
        lines.append(f"| 2 | {name}: car-seconds per second | "
                     f"{row['car_seconds_per_second']:.0f} | {row.get('goal', '')} |")
    fast = results['pipeline_fast']
    lines.append(f"| 3 | pipeline as fast as possible, 60 s: real-time factor; samples lost | "
                 f"{fast['real_time_factor']:.2f}x; {fast['lost']} of "
                 f"{fast['counts']['expected samples']} | >= 5x; 0 |")
    view = results['pipeline_fast_view']
    lines.append(f"| 3 | the same with the visualizer (30 Hz markers): real-time factor, ratio "
                 f"to without; samples lost | {view['real_time_factor']:.2f}x, "
                 f"{view['real_time_factor'] / fast['real_time_factor']:.2f}; {view['lost']} | "
                 ">= 0.90 |")
    held = results['pipeline_fast_controller']
    lines.append(f"| 3 | the same with the example suspension_controller in lockstep: "
                 f"real-time factor, ratio to without; samples lost | "
                 f"{held['real_time_factor']:.2f}x, "
                 f"{held['real_time_factor'] / fast['real_time_factor']:.2f}; {held['lost']} | "
                 ">= 0.5; 0 |")
    for key, role, goal in (('pipeline_fast_torque', 'torque controller', '>= 0.5; 0'),
                            ('pipeline_fast_both', 'suspension and torque controller', '')):
        row = results[key]
        lines.append(f"| 3 | the same with the example node as {role} (30 kg motors, torque "
                     f"vectoring) in lockstep: real-time factor, ratio to the plain pipeline; "
                     f"samples lost | {row['real_time_factor']:.2f}x, "
                     f"{row['real_time_factor'] / fast['real_time_factor']:.2f}; "
                     f"{row['lost']} | {goal} |")
    for key, label in REALTIME_ROWS:
        row = results[key]
        period = row.get('publish_period_error_ms') or {}
        cpu = ', '.join(f'{n} {100 * v:.0f} %' for n, v in row['cpu_share_of_one_core'].items())
        lines.append(f"| 4 | real time, {label}: publish period error p50 / p99 / max | "
                     f"{_spread(period)} | p99 < 2 ms |")
        lines.append(f"| 4 | real time, {label}: end lag; CPU per node (share of one core) | "
                     f"{row['end_lag_ms']:.1f} ms; {cpu} | < 10 ms; each < 25 % |")
        if row.get('cpu_latency_limit_held') is False:
            lines.append(f'| 4 | real time, {label}: the limit could not be held (no write '
                         'access to /dev/cpu_dma_latency); the run is as the machine is | | |')
        if 'independent' in row:
            lines.extend(_independent_lines(label, row))
    outside = results['outside']
    lines.append(f"| 4 | from outside: fresh 60 s real-time runs in a row, the machine as it "
                 f"is, each with an independent subscriber under SCHED_FIFO 10 and the floor "
                 f"over the whole run (bench/outside.py): runs that met all three criteria of "
                 f"issue 26 | "
                 f"{sum(row['all_met'] for row in outside)} of {len(outside)} | all |")
    for name, how in (('sleep', '`time.sleep`'), ('spin', 'busy-wait')):
        lines.append(f"| 4 | machine floor: period error of a bare 10 ms {how} loop, p50 / p99 "
                     f"/ max | {_spread(results['machine_floor'][name])} | |")
    rates = ', '.join(f"{k} Hz {v['relative_to_1kHz']:.2f}"
                      for k, v in results['scaling_rate'].items())
    lines.append(f'| 5 | core cost per sim second vs physics rate (1 kHz = 1) | {rates} | |')
    cars = ', '.join(f"{k}: {v['wall_seconds_per_car_sim_second']:.3f}"
                     for k, v in results['scaling_cars'].items())
    lines.append(f'| 5 | pipeline wall s per car sim-s, 1 to 4 cars at once | {cars} | |')
    passive = results['control_laws']['passive']['real_time_factor']
    for law, row in results['control_laws'].items():
        lines.append(f"| 7 | {law}: one car's real-time factor, ratio to passive; batch of "
                     f"{row['variants']} (ISO C, straight) | {row['real_time_factor']:.0f}x, "
                     f"{row['real_time_factor'] / passive:.2f}; "
                     f"{row['batch_car_seconds_per_second']:.0f} car-s/s | "
                     + ('' if law == 'passive' else '>= 0.75') + ' |')
    for mount, row in results['motor_mount'].items():
        lines.append(f"| 6 | 30 kg motors, {mount} mount: one car's real-time factor; "
                     f"batch of {row['variants']} (ISO C, straight) | "
                     f"{row['real_time_factor']:.0f}x; "
                     f"{row['batch_car_seconds_per_second']:.0f} car-s/s | |")
    for name, row in results['handling'].items():
        lines.append(f"| 11 | {name}: one car's real-time factor, ratio to straight (ISO C"
                     + ('' if name == 'straight' else ', speed hold') + ") | "
                     f"{row['real_time_factor']:.0f}x, {row['ratio_to_straight']:.2f} | |")
    for law, row in results['torque'].items():
        lines.append(f"| 13 | torque_control {law}: one car's real-time factor, ratio to none "
                     "(30 kg motors, ISO C, lane change, speed hold) | "
                     f"{row['real_time_factor']:.0f}x, {row['ratio_to_none']:.2f} | "
                     + ('' if law == 'none' else '>= 0.75') + ' |')
    row = results['frequency']
    lines.append(f"| 9 | FRF of {row['frequencies']} frequencies and {row['outputs']} outputs "
                 f"(one input) | {row['frf_seconds'] * 1000:.0f} ms | < 1000 ms |")
    lines.append(f"| 9 | ISO 8608 RMS in the frequency domain against a "
                 f"{row['time_domain_duration_s']:.0f} s run: wall time, speed-up | "
                 f"{row['iso_rms_seconds'] * 1000:.0f} ms, {row['speed_up']:.0f}x | |")
    sweep = results['dask_sweep']
    rate = {k: v['car_seconds_per_second'] for k, v in sweep.items() if isinstance(v, dict)}
    count = next(v['variants'] for v in sweep.values() if isinstance(v, dict))
    goals = {'in process, 2 threads': '',
             'LocalCluster, 1 worker': 'within 5 % of in process, 1 thread',
             'LocalCluster, 2 workers': '>= 1.7 x 1 worker; within 10 % of in process, '
                                        '2 threads'}
    for name, value in rate.items():
        ratios = {'in process, 2 threads': value / rate['in process, 1 thread'],
                  'LocalCluster, 1 worker': value / rate['in process, 1 thread'],
                  'LocalCluster, 2 workers': value / rate['LocalCluster, 1 worker']}
        extra = '' if name not in ratios else f', {ratios[name]:.2f} x ' + (
            '1 worker' if name == 'LocalCluster, 2 workers' else 'in process, 1 thread')
        if name == 'LocalCluster, 2 workers':
            extra += f", {value / rate['in process, 2 threads']:.2f} x in process, 2 threads"
        lines.append(f"| 8 | sweep of {count} variants (ISO C, straight), {name}: car-s per s"
                     f" | {value:.0f}{extra} | {goals.get(name, '')} |")
    lines.append(f"| 8 | the four sweeps' CSVs identical to the bit | "
                 f"{'yes' if sweep['identical_csv'] else 'NO'} | yes |")
    row = results['optimizer']
    lines.append(f"| 8 | optimize, population {row['population']} x {row['generations']} "
                 f"generations on 2 roads (in process): wall time; designs per s | "
                 f"{row['seconds']:.1f} s; {row['designs_per_second']:.0f} | |")
    row = results['fmu']
    lines.append(f"| 10 | the FMU stepped by fmpy at 10 ms, {row['duration_s']:.0f} s ISO C: "
                 f"real-time factor; ratio to simulate() of the same run | "
                 f"{row['fmu_real_time_factor']:.0f}x; {row['ratio']:.2f} | |")
    return '\n'.join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--quick', action='store_true', help='a short run (smoke test)')
    parser.add_argument('--output', type=Path, default=HERE / 'results.json')
    args = parser.parse_args()
    quick = args.quick
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    steps = [('core', lambda: core_speed(2.0 if quick else 20.0)),
             ('batch', lambda: batch_sweep(1.0 if quick else 20.0,
                                           [1, 10] if quick else [1, 100, 1000])),
             ('pipeline_fast', lambda: pipeline_run(2.0 if quick else 60.0, 0.0, 'events')),
             ('pipeline_fast_view', lambda: pipeline_run(2.0 if quick else 60.0, 0.0, 'events',
                                                         view=True)),
             ('pipeline_fast_controller', lambda: pipeline_run(
                 2.0 if quick else 60.0, 0.0, 'events', controller='suspension_controller')),
             ('pipeline_fast_torque', lambda: pipeline_run(
                 2.0 if quick else 60.0, 0.0, 'events', controller='suspension_controller',
                 **TORQUE_CONTROLLER)),
             ('pipeline_fast_both', lambda: pipeline_run(
                 2.0 if quick else 60.0, 0.0, 'events', controller='suspension_controller',
                 **BOTH_CONTROLLERS)),
             ('machine_floor', lambda: machine_floor(4.0 if quick else 60.0)),
             ('pipeline_realtime_events', lambda: pipeline_run(2.0 if quick else 60.0, 1.0,
                                                               'events', independent=True)),
             ('pipeline_realtime_events_latency0', lambda: pipeline_run(
                 2.0 if quick else 60.0, 1.0, 'events', independent=True,
                 cpu_latency_limit=0)),
             ('pipeline_realtime_events_latency0_fifo', lambda: pipeline_run(
                 2.0 if quick else 60.0, 1.0, 'events', independent=True, subscriber_fifo=10,
                 cpu_latency_limit=0)),
             ('pipeline_realtime_single', lambda: pipeline_run(2.0 if quick else 60.0, 1.0,
                                                               'single_threaded')),
             ('outside', lambda: outside_runs(1 if quick else 5, 2.0 if quick else 60.0,
                                              pipeline_run)),
             ('motor_mount', lambda: motor_mount_speed(2.0 if quick else 20.0,
                                                       8 if quick else 200)),
             ('control_laws', lambda: control_law_speed(2.0 if quick else 20.0,
                                                        8 if quick else 200)),
             ('dask_sweep', lambda: dask_sweep(400 if quick else 20000, 1.0 if quick else 2.0,
                                               1 if quick else 3)),
             ('optimizer', lambda: optimizer_speed(8 if quick else 100, 2 if quick else 50)),
             ('frequency', lambda: frequency_speed(20.0 if quick else 200.0)),
             ('fmu', lambda: fmu_speed(2.0 if quick else 20.0)),
             ('handling', lambda: handling_speed(2.0 if quick else 20.0)),
             ('torque', lambda: torque_speed(2.0 if quick else 20.0)),
             ('scaling_rate', lambda: scaling_rates(1.0 if quick else 10.0)),
             ('scaling_cars', lambda: scaling_cars(2.0 if quick else 20.0,
                                                   [1, 2] if quick else [1, 2, 3, 4]))]
    results = {'machine': f'{platform.machine()}, {os.cpu_count()} cores, '
                          f'Python {platform.python_version()}, numba '
                          f'{"on" if COMPILED else "off"}',
               'quick': quick, 'core_speed_duration_s': 2.0 if quick else 20.0}
    for name, step in steps:
        print(f'[bench] {name} ...', file=sys.stderr, flush=True)
        results['core_speed' if name == 'core' else name] = step()
    atomic_write_json(args.output, results)
    print_table(results)
    print('\n' + markdown(results))
    print(f'\nwrote {args.output}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
