"""An independent subscriber for the real-time bench: times the arrivals of
``body/odom`` in a process of its own.

It does not pace the simulator (no acknowledgements): it sees what a user's
controller or logger would.  ``python -m bench.arrivals OUT.npz SECONDS
--until-ns STAMP`` listens until the sample stamped STAMP (ns) arrives, or
for SECONDS at most, and writes each sample's sim stamp (ns) and monotonic
arrival time (s), how long (s) its executor thread had waited for a core up to
then, and at the end each of its threads' time on a core and waiting for one
(``/proc``).  ``--executor single_threaded`` spins the default executor
instead of the EventsExecutor.  ``--fifo PRIORITY`` runs it, and every thread
it starts (DDS's too), under ``SCHED_FIFO``, as a real-time controller would
be set up; without the privilege it says so and runs as it is.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from nav_msgs.msg import Odometry

from fullcar_sim.core.runtime.timing import ThreadTimes
from fullcar_sim.nodes.ros_common import DATA_QOS, from_time, make_executor


def thread_times() -> dict[str, tuple[float, float]]:
    """Each thread of this process (``name tid``): (on a core, waiting for one) s."""
    times = {}
    for task in Path('/proc/self/task').iterdir():
        try:
            name = (task / 'comm').read_text().strip()
            on_core, waiting = (task / 'schedstat').read_text().split()[:2]
        except (FileNotFoundError, ValueError):
            continue
        times[f'{name} {task.name}'] = (int(on_core) * 1e-9, int(waiting) * 1e-9)
    return times


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('output')
    parser.add_argument('seconds', type=float)
    parser.add_argument('--until-ns', type=int, default=None)
    parser.add_argument('--executor', choices=('events', 'single_threaded'), default='events')
    parser.add_argument('--fifo', type=int, default=0, metavar='PRIORITY')
    args = parser.parse_args()
    fifo = 0
    if args.fifo:
        # Before rclpy starts a thread: the threads it starts inherit the policy.
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.fifo))
            fifo = args.fifo
        except OSError as error:
            print(f'arrivals: SCHED_FIFO {args.fifo} refused ({error.strerror}); running as '
                  'it is', file=sys.stderr)
    rclpy.init()
    node = rclpy.create_node('bench_arrivals')
    stamps: list[int] = []
    arrivals: list[float] = []
    waited: list[float] = []
    executor_thread = ThreadTimes()

    def on_odom(message: Odometry) -> None:
        arrivals.append(time.monotonic())
        stamps.append(from_time(message.header.stamp))
        waited.append(executor_thread.read()[1])

    node.create_subscription(Odometry, 'body/odom', on_odom, DATA_QOS)
    executor = make_executor(args.executor)
    executor.add_node(node)
    deadline = time.monotonic() + args.seconds
    while time.monotonic() < deadline and not (
            args.until_ns is not None and stamps and stamps[-1] >= args.until_ns):
        executor.spin_once(timeout_sec=0.1)
    if fifo:
        # The saving below must not take a core from the run's last samples.
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    threads = thread_times()
    np.savez(args.output, stamps_ns=np.array(stamps, dtype=np.int64), arrivals=np.array(arrivals),
             executor_waited=np.array(waited), thread_names=np.array(list(threads)),
             thread_times=np.array(list(threads.values())).reshape(-1, 2), fifo_priority=fifo)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
