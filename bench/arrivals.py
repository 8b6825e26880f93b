"""An independent subscriber for the real-time bench: times the arrivals of
``body/odom`` in a process of its own.

It does not pace the simulator (no acknowledgements): it sees what a user's
controller or logger would.  ``python bench/arrivals.py OUT.npz SECONDS
--until-ns STAMP`` listens until the sample stamped STAMP (ns) arrives, or
for SECONDS at most, and writes each sample's sim stamp (ns) and monotonic
arrival time (s).  ``--executor single_threaded`` spins the default executor
instead of the EventsExecutor.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import rclpy
from nav_msgs.msg import Odometry

from fullcar_sim.nodes.ros_common import DATA_QOS, from_time, make_executor


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('output')
    parser.add_argument('seconds', type=float)
    parser.add_argument('--until-ns', type=int, default=None)
    parser.add_argument('--executor', choices=('events', 'single_threaded'), default='events')
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node('bench_arrivals')
    stamps: list[int] = []
    arrivals: list[float] = []

    def on_odom(message: Odometry) -> None:
        arrivals.append(time.monotonic())
        stamps.append(from_time(message.header.stamp))

    node.create_subscription(Odometry, 'body/odom', on_odom, DATA_QOS)
    executor = make_executor(args.executor)
    executor.add_node(node)
    deadline = time.monotonic() + args.seconds
    while time.monotonic() < deadline and not (
            args.until_ns is not None and stamps and stamps[-1] >= args.until_ns):
        executor.spin_once(timeout_sec=0.1)
    np.savez(args.output, stamps_ns=np.array(stamps, dtype=np.int64), arrivals=np.array(arrivals))
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
