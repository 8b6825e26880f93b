"""A small stand-in for `ros2 bag play`, for the replay tests (rosbag2 is not
installable here): every message of a bag, in recorded order and at the recorded
timing, each topic offered with the QoS stored in the bag.

    python bag_player.py BAG [--until SECONDS] [--wait-for TOPIC ...]

``--until`` stops the replay that many seconds (of recorded time) after its start,
as a user who stops `ros2 bag play` early would.  ``--wait-for`` holds the start
until TOPIC has a reader: a short replay could otherwise end before discovery
has matched the reader that the user started first.
"""

import argparse
import importlib
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader

#: The history the player keeps per topic: that of config/record_qos.yaml, which
#: `ros2 bag play --qos-profile-overrides-path` takes (rosbag2's own default is 10).
DEPTH = 1100


def get_message(msgtype):
    """The rclpy class of a type name such as ``sensor_msgs/msg/JointState``."""
    package, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def qos_of(profiles):
    """The QoS to offer: reliable and transient-local when every recorded publisher
    offered that, as `ros2 bag play` adapts its offer to the recorded ones."""
    def every(field, value):
        return bool(profiles) and all(getattr(p, field).name == value for p in profiles)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=DEPTH,
        reliability=(ReliabilityPolicy.RELIABLE if every('reliability', 'RELIABLE')
                     else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if every('durability', 'TRANSIENT_LOCAL')
                    else DurabilityPolicy.VOLATILE))


def main(argv=None):
    parser = argparse.ArgumentParser()
    parser.add_argument('bag')
    parser.add_argument('--until', type=float)
    parser.add_argument('--wait-for', action='append', default=[])
    args = parser.parse_args(argv)
    rclpy.init()
    node = rclpy.create_node('bag_player')
    try:
        with Reader(args.bag) as reader:
            publishers = {}
            for connection in reader.connections:
                kind = get_message(connection.msgtype)
                publishers[connection.id] = (kind, node.create_publisher(
                    kind, connection.topic, qos_of(connection.ext.offered_qos_profiles)))
            deadline = time.monotonic() + 30.0
            while any(node.count_subscribers(t) == 0 for t in args.wait_for):
                if time.monotonic() > deadline:
                    raise SystemExit(f'no reader of {args.wait_for} within 30 s')
                rclpy.spin_once(node, timeout_sec=0.05)
            start_wall = time.monotonic()
            start_bag = None
            for connection, stamp, raw in reader.messages():
                start_bag = stamp if start_bag is None else start_bag
                offset = (stamp - start_bag) * 1e-9
                if args.until is not None and offset > args.until:
                    break
                delay = start_wall + offset - time.monotonic()
                if delay > 0.0:
                    time.sleep(delay)   # the recorded timing, not a synchronisation
                kind, publisher = publishers[connection.id]
                publisher.publish(deserialize_message(raw, kind))
        # Stay until every reliable reader has acknowledged everything.
        unacknowledged = [p.topic_name for _, p in publishers.values()
                          if not p.wait_for_all_acked(Duration(seconds=30))]
        if unacknowledged:
            return f'not acknowledged within 30 s: {unacknowledged}'
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
