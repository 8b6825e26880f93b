"""How a real-time loop kept its time: period errors, stage durations, the
thread's time on a core, and the stalls the simulator logs.  No ROS, no scipy.

The simulator node and the benchmarks import only this, not the ride
metrics, so that a node's start-up does not pay for scipy.signal.
"""

from __future__ import annotations

import math
import os
import time
from collections import deque
from typing import NamedTuple, Optional, Union

import numpy as np


def period_errors_ms(instants: np.ndarray, nominal: Union[float, np.ndarray]
                     ) -> dict[str, float]:
    """p50, p99 and max (ms) of ``|interval - nominal|`` over successive ``instants`` (s).

    ``nominal`` is one period (s), or the intended interval before each instant
    after the first.  This scores a real-time publisher's timing.
    """
    errors = np.abs(np.diff(np.asarray(instants, dtype=float)) - nominal) * 1e3
    return {'p50': float(np.percentile(errors, 50)), 'p99': float(np.percentile(errors, 99)),
            'max': float(errors.max())}


class StageTimes:
    """Durations (s) of the named stages of a real-time loop, the last ``window``
    of each, and the garbage collector's pauses once :meth:`watch_gc` is called.

    A node's period jitter is the sum of its stages' (a late wake-up, a long
    step, a collection): their percentiles say which one to fix.
    """

    def __init__(self, window: int = 60_000) -> None:
        self.window = window
        self.samples: dict[str, deque] = {}
        self._gc_start: Optional[float] = None

    def add(self, **durations: float) -> None:
        """Record one duration (s) of each named stage."""
        for name, seconds in durations.items():
            self.samples.setdefault(name, deque(maxlen=self.window)).append(seconds)

    def watch_gc(self) -> None:
        """Record each garbage collection as the stage ``gc``, from now on."""
        import gc

        def on_collection(phase: str, info: dict) -> None:
            if phase == 'start':
                self._gc_start = time.perf_counter()
            elif self._gc_start is not None:
                self.add(gc=time.perf_counter() - self._gc_start)
                self._gc_start = None
        gc.callbacks.append(on_collection)

    def summary_ms(self) -> dict[str, dict[str, float]]:
        """Count, p50, p99 and max (ms) of each stage."""
        return {name: {'count': len(values),
                       **{k: float(v) * 1e3 for k, v in
                          (('p50', np.percentile(values, 50)), ('p99', np.percentile(values, 99)),
                           ('max', np.max(values)))}}
                for name, values in self.samples.items() if values}


class ThreadTimes:
    """The calling thread's time on a core and time ready but waiting for one
    (s) so far, from Linux's ``/proc/thread-self/schedstat``.

    Their growth over a stall says where it went: a thread that ran was busy
    (a long callback); one that waited had no free core (other processes);
    the rest it slept, so it was woken late (the timer, or a vCPU the
    hypervisor took).  The file is opened by the first :meth:`read`, in the
    thread it then describes, and read without reopening (under 1 us).
    """

    PATH = '/proc/thread-self/schedstat'

    def __init__(self) -> None:
        self._fd: Optional[int] = None
        self._missing = False

    def read(self) -> tuple[float, float]:
        """(on a core, waiting for a core) in s; NaNs where the kernel has no such file."""
        if self._fd is None and not self._missing:
            try:
                self._fd = os.open(self.PATH, os.O_RDONLY)
            except OSError:
                self._missing = True
        if self._fd is None:
            return math.nan, math.nan
        on_core, waiting = os.pread(self._fd, 128, 0).split()[:2]
        return int(on_core) * 1e-9, int(waiting) * 1e-9

    def close(self) -> None:
        """Close the file (reading again reopens it in the calling thread)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


#: A stepping that starts more than this many publish periods after it fell
#: due in real time is a stall, logged as a warning.
LATE_PERIODS = 2.0
#: What each lateness stage of :class:`StageTimes` stands for, in the log.
STALL_CAUSES = {'wake': 'the timer or the executor woke it late',
                'held_road': 'the road sample was late',
                'held_acks': 'a consumer acknowledged late',
                'held_controller': 'the controller answered late'}


class Stall(NamedTuple):
    """A real-time stepping that started late, and where the simulator's thread
    spent the time (s) from its last stepping before the sample fell due."""

    late: float
    sim_time: float
    cause: str
    ran: float
    waited: float
    slept: float
    #: The thread's stacks while it was late
    #: (:class:`~fullcar_sim.core.runtime.sampler.StallSampler`), most frequent first,
    #: with their sample counts.
    stacks: tuple[tuple[str, int], ...] = ()

    def text(self) -> str:
        """The stall in a log line."""
        window = self.ran + self.waited + self.slept
        where = '' if not self.stacks else '; while late it was in ' + '; '.join(
            f'{stack} ({count}x)' for stack, count in self.stacks[:2])
        return (f'{self.late * 1e3:.1f} ms late at sim time {self.sim_time:.3f} s '
                f'({STALL_CAUSES[self.cause]}; in the {window * 1e3:.1f} ms from its last '
                f'stepping before then, the thread ran {self.ran * 1e3:.1f} ms, waited '
                f'{self.waited * 1e3:.1f} ms for a core and slept {self.slept * 1e3:.1f} ms'
                f'{where})')
