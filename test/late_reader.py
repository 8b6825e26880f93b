"""A reader that joins a run late, as `ros2 bag record` does: it subscribes to a
car's odometry only once the car's sim time has passed ``--after`` seconds, with
the history depth ``--depth`` (rosbag2 asks for keep-last 10 unless told
otherwise), reliable and transient-local as rosbag2 adapts to these publishers.

So that the run cannot start before the car has discovered it (a reader
found late would join after the run, whatever its ``--after``), it counts as
one of the car's ``ack_consumers`` that has already taken every sample: it
acknowledges the run's last stamp once, and never holds the car back.

It takes nothing from its queue until a line arrives on its standard input,
which the test sends once the run has ended: by then the simulator has waited
for every reader to acknowledge every sample (its final flush), so the queue
holds what a keep-last queue of that depth keeps of all it was sent, the same
on every run.  Taking samples while more still arrive would make the count
depend on timing.  Then it prints the stamps (ns) it took, one per line.

    python late_reader.py NAMESPACE --after 0.3 --depth 10 --until 1.5
"""

import argparse
import sys
import time

import rclpy
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import TimeReference


def main(argv=None):
    parser = argparse.ArgumentParser()
    parser.add_argument('namespace')
    parser.add_argument('--after', type=float, required=True)
    parser.add_argument('--depth', type=int, required=True)
    parser.add_argument('--until', type=float, required=True)
    args = parser.parse_args(argv)
    rclpy.init()
    node = rclpy.create_node(f'late_reader_clock_{args.depth}')
    reader = rclpy.create_node(f'late_reader_{args.depth}')
    latest = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
    clock = []
    node.create_subscription(Clock, f'{args.namespace}/sim/clock',
                             lambda m: clock.append(m.clock.sec + m.clock.nanosec * 1e-9), latest)
    final = int(round(args.until * 1e9))
    done = TimeReference(source=reader.get_fully_qualified_name())
    done.time_ref.sec, done.time_ref.nanosec = divmod(final, 10**9)
    done.header.stamp = done.time_ref
    node.create_publisher(TimeReference, f'{args.namespace}/sim/ack', QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL)).publish(done)
    stamps = []
    print('waiting', flush=True)
    deadline = time.monotonic() + 120.0
    while not clock or clock[-1] < args.after:
        rclpy.spin_once(node, timeout_sec=0.01)
        if time.monotonic() > deadline:
            return 'the run did not start'
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=args.depth,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    reader.create_subscription(
        Odometry, f'{args.namespace}/body/odom',
        lambda m: stamps.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec), qos)
    print('subscribed', flush=True)
    if sys.stdin.readline().strip() != 'drain':
        return 'the test did not say drain'
    deadline = time.monotonic() + 30.0
    while not stamps or stamps[-1] < final:
        rclpy.spin_once(reader, timeout_sec=0.01)
        if time.monotonic() > deadline:
            return 'the last sample did not arrive'
    print('\n'.join(str(s) for s in stamps), flush=True)
    reader.destroy_node()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
