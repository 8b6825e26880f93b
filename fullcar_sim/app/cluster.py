"""Where the chunks of a sweep or a search run: in this process, or on Dask.

:func:`executor` opens one of three, by the command line's ``--workers`` and
``--scheduler``:

- neither: :class:`InProcess`, with no Dask needed at run time;
- ``--workers N``: a ``dask.distributed.LocalCluster`` of N single-threaded
  worker processes on this machine, bound to 127.0.0.1 and stopped on exit;
- ``--scheduler tcp://HOST:PORT``: an existing cluster started with Dask's own
  ``dask scheduler`` and ``dask worker``.  Its workers stay up on exit; our
  tasks are cancelled.

Each executor's :meth:`map` yields the results in the order of the tasks,
with a bounded number of tasks in flight, so a sweep of any size holds only
a few chunks at a time.  Dask reschedules the task of a worker that dies.
"""

from __future__ import annotations

import contextlib
from collections import deque
from typing import Any, Callable, Iterable, Iterator, Mapping, Optional, Protocol, Sequence

#: Seconds to wait for a scheduler before giving up with its address.
CONNECT_TIMEOUT = 10.0
#: Environment of a LocalCluster's workers: one thread each, for numba and BLAS.
ONE_THREAD = {'NUMBA_NUM_THREADS': '1', 'OMP_NUM_THREADS': '1', 'OPENBLAS_NUM_THREADS': '1',
              'MKL_NUM_THREADS': '1'}


#: Dask settings for workers that run long compute tasks.  Every wake-up of a
#: worker's event loop takes the GIL from the task: at Dask's defaults (a tick
#: every 20 ms, the memory monitor every 100 ms, the statistical profiler every
#: 10 ms) the task needed 18-30 % more CPU time than the same call in a plain
#: process; at these it needs the same.  Workers started with `dask worker`
#: get them from the environment (doc/optimize.md).
QUIET_WORKER = {'distributed.admin.tick.interval': '1s',
                'distributed.worker.memory.monitor-interval': '1s',
                'distributed.admin.system-monitor.interval': '2s',
                'distributed.worker.profile.enabled': False}


def dask_environment(settings: Mapping[str, Any]) -> dict[str, str]:
    """Dask ``settings`` as the environment variables that a process started by
    hand (``dask worker``) reads them from: ``a.b-c`` is ``DASK_A__B_C``."""
    return {'DASK_' + key.upper().replace('.', '__').replace('-', '_'): str(value)
            for key, value in settings.items()}


class ClusterError(RuntimeError):
    """A Dask cluster could not be started or reached; the message says which."""


class Executor(Protocol):
    """Runs ``function(*task)`` for each task and yields the results in order."""

    #: How many tasks run at once (the workers' threads; 1 in process).
    parallelism: int

    def map(self, function: Callable[..., Any], tasks: Iterable[Sequence[Any]]) -> Iterator[Any]:
        """Each task's result, in the order of ``tasks``."""


class InProcess:
    """Runs every task here, one after the other."""

    parallelism = 1

    def map(self, function: Callable[..., Any], tasks: Iterable[Sequence[Any]]) -> Iterator[Any]:
        """Each task's result, in the order of ``tasks``."""
        for task in tasks:
            yield function(*task)


class DaskExecutor:
    """Runs the tasks on a ``dask.distributed.Client``'s workers."""

    def __init__(self, client: Any) -> None:
        self.client = client
        threads = sum(client.nthreads().values())
        self.parallelism = max(1, threads)

    def map(self, function: Callable[..., Any], tasks: Iterable[Sequence[Any]]) -> Iterator[Any]:
        """Each task's result, in the order of ``tasks``.

        Two tasks per worker thread are in flight, so that a worker never waits
        for the next one; results that finish early wait for those before them.
        On any exception (Ctrl-C included) the tasks still in flight are
        cancelled.
        """
        in_flight: deque = deque()
        limit = 2 * self.parallelism
        try:
            for task in tasks:
                # pure=False: equal tasks of two sweeps are still two tasks.
                in_flight.append(self.client.submit(function, *task, pure=False))
                if len(in_flight) >= limit:
                    yield in_flight.popleft().result()
            while in_flight:
                yield in_flight.popleft().result()
        finally:
            if in_flight:
                self.client.cancel(list(in_flight))


def _connect(address: str, timeout: float) -> Any:
    from distributed import Client
    try:
        client = Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as error:
        raise ClusterError(f'cannot reach the Dask scheduler at {address} within {timeout:g} s '
                           f'({type(error).__name__}); start one with `dask scheduler` and '
                           'check the address and port') from None
    # Without a worker the tasks would wait for ever.
    try:
        client.wait_for_workers(1, timeout=timeout)
    except (OSError, TimeoutError):
        client.close()
        raise ClusterError(f'the Dask scheduler at {address} has no worker after {timeout:g} s; '
                           f'start some with `dask worker {address}`') from None
    return client


@contextlib.contextmanager
def executor(workers: Optional[int] = None, scheduler: Optional[str] = None,
             timeout: float = CONNECT_TIMEOUT) -> Iterator[Executor]:
    """The executor that ``--workers`` / ``--scheduler`` ask for (see the module)."""
    if workers is not None and scheduler is not None:
        raise ClusterError('give --workers or --scheduler, not both')
    if workers is None and scheduler is None:
        yield InProcess()
        return
    if workers is not None and not 1 <= workers <= 1024:
        raise ClusterError(f'--workers {workers}: allowed 1 .. 1024 worker processes')
    try:
        import dask
        import distributed
    except ImportError:
        raise ClusterError('--workers and --scheduler need dask.distributed: '
                           'pip install "distributed"') from None
    if scheduler is not None:
        client = _connect(scheduler, timeout)
        try:
            yield DaskExecutor(client)
        finally:
            client.close()
        return
    # The workers inherit one thread each before numba is imported in them.
    with dask.config.set(QUIET_WORKER):
        cluster = distributed.LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, host='127.0.0.1',
            scheduler_port=0, dashboard_address=None, env=ONE_THREAD,
            # No dashboard, but the scheduler's health endpoint still listens:
            # on a free port, not on 8787.
            scheduler_kwargs={'dashboard_address': '127.0.0.1:0'})
    try:
        client = distributed.Client(cluster, set_as_default=False)
        try:
            yield DaskExecutor(client)
        finally:
            client.close()
    finally:
        cluster.close()

