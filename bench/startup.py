"""The start-up row: from ``fullcar-sim run`` to its first sample, seen from outside.

``python -m bench.startup [RUNS] [--duration S]`` starts ``fullcar-sim run
--duration S`` (1 s) RUNS times in a row (3), each time with a subscriber of
``body/odom`` already up in a thread of this process (its own rclpy context,
on this process's ``ROS_DOMAIN_ID``), and reports, in seconds from the
command's start: when it had written the nodes' parameter file (its own
start-up, just before it starts them), when each node logged ``ready``
(imported and built, about to spin), when the simulator began to publish the
first sample (its ``timing_file``), when that sample arrived at the
subscriber, and when the command ended; and the CPU time of all the
command's processes (steadier than wall times on a busy shared machine);
each run's, and their medians.  ``make bench`` runs it as its start-up row.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from types import TracebackType
from typing import Optional

import numpy as np
import rclpy
from nav_msgs.msg import Odometry

from fullcar_sim.app.launch_plan import PIPELINE
from fullcar_sim.nodes.ros_common import DATA_QOS, from_time, make_executor

ROOT = Path(__file__).resolve().parent.parent
#: What the ``fullcar-sim`` console script runs, here with this tree's package
#: (the command runs in :data:`ROOT`, first on its path).
CLI = 'import sys; from fullcar_sim.app.cli import main; sys.exit(main())'
#: The simulator's output the outside subscriber waits for.
TOPIC = 'body/odom'
#: How long (s) the subscriber may still take after the command ended.
LATE_ARRIVAL = 10.0
#: A node's ``ready`` line in its log: rclpy's wall-clock stamp (s) of it.
_READY = re.compile(r'^\[INFO\] \[(\d+\.\d+)\] \[[^\]]+\]: ready$', re.MULTILINE)


class FirstSample:
    """A subscriber of :data:`TOPIC`, spinning in a thread of its own from
    ``with`` to its end: the monotonic time (s) and the stamp (ns) of the
    first sample it receives, once :attr:`arrived` is set."""

    def __init__(self) -> None:
        self.arrived = threading.Event()
        self.time: Optional[float] = None
        self.stamp_ns: Optional[int] = None
        self._context = rclpy.Context()
        rclpy.init(context=self._context)
        self._node = rclpy.create_node('bench_first_sample', context=self._context)
        # The pipeline's own QoS: reliable, and transient local, so that a sample
        # published before the two matched still arrives, as late as it is.
        self._node.create_subscription(Odometry, TOPIC, self._receive, DATA_QOS)
        self._executor = make_executor('single_threaded', context=self._context)
        self._executor.add_node(self._node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)

    def _receive(self, message: Odometry) -> None:
        if not self.arrived.is_set():
            self.time = time.monotonic()
            self.stamp_ns = from_time(message.header.stamp)
            self.arrived.set()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self._executor.spin_once(timeout_sec=0.1)

    def __enter__(self) -> FirstSample:
        self._thread.start()
        return self

    def __exit__(self, kind: Optional[type[BaseException]], error: Optional[BaseException],
                 trace: Optional[TracebackType]) -> None:
        self._stop.set()
        self._thread.join()
        self._executor.shutdown()
        self._node.destroy_node()
        rclpy.shutdown(context=self._context)


def ready_times(log_dir: Path) -> dict[str, float]:
    """The wall-clock time (s since the epoch) each node of ``log_dir`` logged ``ready``."""
    found = {}
    for name in PIPELINE:
        stamps = _READY.findall((log_dir / f'{name}.log').read_text(errors='replace'))
        if stamps:
            found[name] = float(stamps[0])
    return found


def _children_cpu() -> float:
    """User and system CPU time (s) of this process's children that have ended,
    and of theirs that they waited for: the command and its nodes."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def start_up(duration: float = 1.0) -> dict:
    """One ``fullcar-sim run --duration`` ``duration``: seconds from its start to
    its parameter file, to each node's ``ready``, to the first sample's
    publishing, to its arrival at the outside subscriber (None if none came),
    and to the command's end; the CPU time (s) its processes used; the first
    sample's stamp (ns)."""
    with tempfile.TemporaryDirectory() as directory, FirstSample() as first:
        output = Path(directory) / 'run'
        used = _children_cpu()
        wall_start, start = time.time(), time.monotonic()
        timing = Path(directory) / 'timing.npz'
        done = subprocess.run([sys.executable, '-c', CLI, 'run', '--duration', str(duration),
                               '--output', str(output), '-p', f'timing_file:={timing}'],
                              cwd=ROOT, capture_output=True, text=True)
        end = time.monotonic()
        used = _children_cpu() - used
        if done.returncode != 0:
            raise RuntimeError(f'fullcar-sim run exited with status {done.returncode}:\n'
                               + done.stdout[-2000:] + done.stderr[-2000:])
        first.arrived.wait(LATE_ARRIVAL)
        ready = ready_times(output / 'logs')
        params_written = (output / 'params.yaml').stat().st_mtime
        with np.load(timing) as published:
            first_published = float(published['publish_start'][0])
    return {'params_written_s': params_written - wall_start,
            'first_published_s': first_published - start,
            'first_sample_s': None if first.time is None else first.time - start,
            'first_stamp_ns': first.stamp_ns, 'command_s': end - start, 'cpu_s': used,
            'ready_s': {name: stamp - wall_start for name, stamp in ready.items()}}


def startup_row(runs: int, duration: float = 1.0) -> dict:
    """``runs`` :func:`start_up` runs in a row: each run's figures, their medians, and
    how many runs no sample reached the subscriber in (once in some fifty here:
    it had not met the simulator's endpoints by the end of the run)."""
    each = [start_up(duration) for _ in range(runs)]
    arrived = [run['first_sample_s'] for run in each if run['first_sample_s'] is not None]
    return {'runs': each, 'duration_s': duration, 'runs_without_a_sample': runs - len(arrived),
            'first_sample_median_s': statistics.median(arrived) if arrived else None,
            'first_published_median_s': statistics.median(run['first_published_s']
                                                          for run in each),
            'params_written_median_s': statistics.median(run['params_written_s']
                                                         for run in each),
            'command_median_s': statistics.median(run['command_s'] for run in each),
            'cpu_median_s': statistics.median(run['cpu_s'] for run in each),
            'ready_median_s': {name: statistics.median(run['ready_s'][name] for run in each
                                                       if name in run['ready_s'])
                               for name in PIPELINE
                               if any(name in run['ready_s'] for run in each)}}


def main() -> int:
    """Run the row and print its figures as JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('runs', type=int, nargs='?', default=3)
    parser.add_argument('--duration', type=float, default=1.0)
    args = parser.parse_args()
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    print(json.dumps(startup_row(args.runs, args.duration), indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
