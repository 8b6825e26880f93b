"""Sweeps on Dask: a LocalCluster, and a cluster of Dask's own `dask scheduler`
and `dask worker` processes that the tests start (bound to 127.0.0.1, on a
free port) and stop."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Optional

import numpy as np
import pytest

distributed = pytest.importorskip('distributed')

from fullcar_sim.app.cli import main  # noqa: E402
from fullcar_sim.app.cluster import QUIET_WORKER, ClusterError, dask_environment, executor  # noqa: E402
from fullcar_sim.app.sweep import grid_sweep  # noqa: E402
from fullcar_sim.core.config.schema import validate  # noqa: E402
from fullcar_sim.core.explore.design import Grid  # noqa: E402

DASK = Path(sys.executable).parent / 'dask'
REPO = Path(__file__).resolve().parents[1]
BASE = validate({'profile': 'iso8608', 'duration': 2.0})
GRID = Grid(('spring_rate_front', 'damping_front'),
            (tuple(np.linspace(20000.0, 50000.0, 8)), (2000.0, 3000.0, 4000.0, 5000.0)))
SWEEP_ARGS = ['-p', 'profile:=iso8608', '-p', 'duration:=2.0', 'spring_rate_front',
              '20000.0:50000.0:8', 'damping_front', '2000.0', '3000.0', '4000.0', '5000.0']


def wait_for(condition, timeout, what):
    """Poll ``condition`` until it holds; fail naming ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f'timed out after {timeout} s waiting for {what}')
        time.sleep(0.05)


@pytest.fixture(scope='module')
def in_process_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp('in_process') / 'sweep.csv'
    grid_sweep(BASE, GRID, path, chunk=4)
    return path.read_bytes()


class Cluster:
    """`dask scheduler` and `dask worker` processes on 127.0.0.1."""

    def __init__(self, directory: Path, workers: int) -> None:
        self.file = directory / 'scheduler.json'
        env = {**os.environ, 'PYTHONPATH': str(REPO), 'NUMBA_NUM_THREADS': '1',
               'OMP_NUM_THREADS': '1', **dask_environment(QUIET_WORKER)}
        self.log = open(directory / 'dask.log', 'w')
        self.workers: dict[str, subprocess.Popen] = {}
        self.scheduler: Optional[subprocess.Popen] = None
        try:
            self._start(env, workers)
        except BaseException:
            # A start that fails half-way must not leave a scheduler behind.
            self.stop()
            raise

    def _start(self, env: dict, workers: int) -> None:
        self.scheduler = subprocess.Popen(
            [str(DASK), 'scheduler', '--host', '127.0.0.1', '--port', '0', '--no-dashboard',
             '--dashboard-address', '127.0.0.1:0', '--scheduler-file', str(self.file)],
            env=env, stdout=self.log, stderr=self.log)
        wait_for(self.file.exists, 60, 'the scheduler file')
        wait_for(lambda: 'address' in self._info(), 60, 'the scheduler address')
        self.address = self._info()['address']
        self.workers = {
            f'w{k}': subprocess.Popen(
                [str(DASK), 'worker', '--scheduler-file', str(self.file), '--nthreads', '1',
                 '--no-nanny', '--no-dashboard', '--dashboard-address', '127.0.0.1:0',
                 '--host', '127.0.0.1', '--name', f'w{k}'],
                env=env, stdout=self.log, stderr=self.log)
            for k in range(workers)}
        if workers:
            with distributed.Client(self.address, timeout=30) as client:
                client.wait_for_workers(workers, timeout=60)

    def _info(self) -> dict:
        try:
            return json.loads(self.file.read_text())
        except (OSError, ValueError):
            return {}

    def stop(self) -> None:
        # Workers first: a scheduler with workers attached waits for them.
        for group in (list(self.workers.values()), [self.scheduler] if self.scheduler else []):
            for process in group:
                if process.poll() is None:
                    process.terminate()
            for process in group:
                try:
                    process.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait()
        self.log.close()


@pytest.fixture
def cluster(tmp_path):
    running = Cluster(tmp_path, workers=2)
    yield running
    running.stop()


def test_a_local_cluster_gives_the_in_process_csv_to_the_last_bit(tmp_path, in_process_csv):
    for workers in (1, 2):
        with executor(workers=workers) as runner:
            assert runner.parallelism == workers
            grid_sweep(BASE, GRID, tmp_path / f'{workers}.csv', runner, chunk=4)
        assert (tmp_path / f'{workers}.csv').read_bytes() == in_process_csv


def test_the_command_runs_on_a_cluster_of_dasks_own_commands(tmp_path, cluster, in_process_csv):
    assert main(['sweep', *SWEEP_ARGS, '--scheduler', cluster.address,
                 '--output', str(tmp_path)]) == 0
    assert main(['sweep', *SWEEP_ARGS, '--output', str(tmp_path / 'here')]) == 0
    assert (tmp_path / 'sweep.csv').read_bytes() == (tmp_path / 'here' / 'sweep.csv').read_bytes()
    # The user's workers stay up after the sweep.
    assert all(w.poll() is None for w in cluster.workers.values())


def test_a_worker_killed_mid_sweep_changes_nothing(tmp_path, cluster, in_process_csv):
    killed = {}
    with executor(scheduler=cluster.address) as runner:
        def kill_a_busy_worker(fraction):
            if killed or fraction >= 1.0:
                return
            info = runner.client.scheduler_info()['workers']
            busy = {info[address]['name']: tasks
                    for address, tasks in runner.client.processing().items()
                    if tasks and address in info}
            if busy:
                name = sorted(busy)[0]
                cluster.workers[name].send_signal(signal.SIGKILL)
                cluster.workers[name].wait()
                killed.update(name=name, tasks=busy[name])

        grid_sweep(BASE, GRID, tmp_path / 'sweep.csv', runner, chunk=4,
                   progress=kill_a_busy_worker)
    assert killed, 'no worker was busy to be killed'
    assert killed['tasks'], 'the killed worker held no task'
    assert cluster.workers[killed['name']].returncode == -signal.SIGKILL
    assert (tmp_path / 'sweep.csv').read_bytes() == in_process_csv


def test_ctrl_c_cancels_our_tasks_and_leaves_the_users_workers_up(tmp_path, cluster):
    with executor(scheduler=cluster.address) as runner:
        def interrupt(fraction):
            raise KeyboardInterrupt

        with pytest.raises(KeyboardInterrupt):
            grid_sweep(BASE, GRID, tmp_path / 'sweep.csv', runner, chunk=2, progress=interrupt)
        # Still connected: the tasks in flight are gone from the scheduler.
        wait_for(lambda: runner.client.run_on_scheduler(lambda dask_scheduler: len(
            dask_scheduler.tasks)) == 0, 60, 'the scheduler to drop our tasks')
    assert not (tmp_path / 'sweep.csv').exists()
    with distributed.Client(cluster.address, timeout=30) as client:
        assert len(client.scheduler_info()['workers']) == 2
    assert all(w.poll() is None for w in cluster.workers.values())


def test_an_unreachable_scheduler_is_named_within_the_timeout():
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        port = probe.getsockname()[1]
    address = f'tcp://127.0.0.1:{port}'  # nothing listens there once the probe is closed
    started = time.monotonic()
    with pytest.raises(ClusterError, match=f'cannot reach the Dask scheduler at {address} '
                                           'within 2 s'):
        with executor(scheduler=address, timeout=2.0):
            pass
    assert time.monotonic() - started < 30.0


def test_a_scheduler_without_workers_is_named_instead_of_waiting(tmp_path):
    empty = Cluster(tmp_path, workers=0)
    try:
        with pytest.raises(ClusterError, match=f'scheduler at {empty.address} has no worker'):
            with executor(scheduler=empty.address, timeout=1.0):
                pass
    finally:
        empty.stop()


def test_the_command_line_says_so_and_writes_nothing(tmp_path, capsys):
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        port = probe.getsockname()[1]
    assert main(['sweep', *SWEEP_ARGS, '--scheduler', f'tcp://127.0.0.1:{port}',
                 '--connect-timeout', '1', '--output', str(tmp_path / 'out')]) == 2
    assert f'tcp://127.0.0.1:{port}' in capsys.readouterr().err
    assert not (tmp_path / 'out').exists()
