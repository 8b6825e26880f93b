"""The ``recorder`` node: writes the contract's topics into a real rosbag2 bag.

For the pip route, where there is no rosbag2.  Messages are stored as the CDR
bytes rclpy produces (``rclpy.serialization``), with the rosbags library
writing the bag (MCAP by default, as in Jazzy, metadata version 9; sqlite3 as
an option), so ``ros2 bag info`` and ``ros2 bag play`` take it unchanged.  As
``ros2 bag record`` does, it stores fully qualified topic names (resolved in
its namespace: ``/car2/body/odom``) and each topic's ``offered_qos_profiles``,
its publishers' QoS as discovered, so that ``ros2 bag play`` offers the
durability the analysis node asks for.  As ``ros2 bag record`` does, a topic
is added to the bag as soon as a publisher of it is discovered, so it is listed
even when no message of it arrived; its ``offered_qos_profiles`` in
``metadata.yaml`` hold every publisher seen by the time the bag closes (the
storage's own copy holds those known when the topic was added).

The recorder is a consumer: it acknowledges every output sample, so the
simulator never outruns it and the bag holds every sample.  On Ctrl-C or
SIGTERM the bag is closed and its ``metadata.yaml`` written last; a recorder
killed outright leaves a bag without ``metadata.yaml``, which
:func:`fullcar_sim.io.bags.read_run` refuses with a message saying so.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Optional

import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock as WallClock
from rclpy.clock import ClockType
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from ..core.config.schema import ParameterError
from ..io.bags import BAG_VERSION, PARAMS_KEY, offered_qos
from ..io.results import output_topic_names
from .consumer import ConsumerNode
from .messages import OUTPUT_TOPICS, ROAD_TOPIC
from .ros_common import LATEST_QOS, from_time, run_node

#: How often the recorder looks for new publishers (s, steady time).
DISCOVERY_PERIOD = 0.1
#: How long a complete recorder waits for a /clock that a publisher offers (s).
CLOCK_WAIT = 2.0

#: Topics recorded by default, with their types.
CONTRACT_TOPICS: dict[str, type] = {**OUTPUT_TOPICS, ROAD_TOPIC: JointState, '/clock': Clock,
                                    '/diagnostics': DiagnosticArray}


def _ros_type(kind: type) -> str:
    module = kind.__module__.split('.')[0]
    return f'{module}/msg/{kind.__name__}'


class RecorderNode(ConsumerNode):
    """Records the chosen topics, paced like every consumer."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__('recorder', track_road=True, **node_options)
        path = str(self.params['bag_path'])
        if not path:
            raise ParameterError(['bag_path is empty: name the bag directory to write, '
                                  'e.g. -p bag_path:=runs/standard'])
        self.path = Path(path)
        if self.path.exists():
            raise ParameterError([f'bag_path {str(self.path)!r} already exists; '
                                  'refusing to overwrite it: choose another path'])
        wanted = [t.strip() for t in str(self.params['topics']).split(',') if t.strip()]
        unknown = [t for t in wanted if t not in CONTRACT_TOPICS]
        if unknown:
            raise ParameterError([f'topics: {unknown} are not topics of the contract; '
                                  f'allowed: {", ".join(CONTRACT_TOPICS)}'])
        published = output_topic_names(self.config)
        self.topics = wanted or [t for t in CONTRACT_TOPICS
                                 if t not in OUTPUT_TOPICS or t in published]
        self.path.parent.mkdir(parents=True, exist_ok=True)
        storage = StoragePlugin.MCAP if self.params['storage'] == 'mcap' else \
            StoragePlugin.SQLITE3
        self.writer = Writer(self.path, version=BAG_VERSION, storage_plugin=storage)
        self.writer.open()
        self.writer.set_custom_data(PARAMS_KEY, yaml.safe_dump(dict(self.params)))
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self.connections: dict[str, Any] = {}
        self._publishers_seen: dict[str, set[bytes]] = {topic: set() for topic in self.topics}
        self.counts = {topic: 0 for topic in self.topics}
        self.closed = False
        self._steady = WallClock(clock_type=ClockType.STEADY_TIME)
        self._discovery = self.create_timer(DISCOVERY_PERIOD, self._discover,
                                            clock=self._steady)
        self._closing: Any = None
        self._complete_at = 0.0
        extra = {'/clock': LATEST_QOS, '/diagnostics': 10}
        for topic, qos in extra.items():
            if topic in self.topics:
                self.create_subscription(CONTRACT_TOPICS[topic], topic, self._writer_for(topic),
                                         qos)

    def _writer_for(self, topic: str) -> Any:
        def write(message: Any) -> None:
            stamp = message.clock if topic == '/clock' else message.header.stamp
            self._write(topic, message, from_time(stamp))
        return write

    def _discover(self) -> None:
        """Add the topics that have gained a publisher, and the QoS of new publishers."""
        for topic in self.topics:
            self._connection(topic, required=False)

    def _connection(self, topic: str, required: bool = True) -> Any:
        name = self.resolve_topic_name(topic)
        infos = [info for info in self.get_publishers_info_by_topic(name)
                 if bytes(info.endpoint_gid) not in self._publishers_seen[topic]]
        if topic not in self.connections:
            if not infos and not required:
                return None
            self.connections[topic] = self.writer.add_connection(
                name, _ros_type(CONTRACT_TOPICS[topic]), typestore=self._typestore,
                offered_qos_profiles=offered_qos(info.qos_profile for info in infos))
        elif infos:
            # metadata.yaml is written from this list when the bag closes.
            self.connections[topic].ext.offered_qos_profiles.extend(
                offered_qos(info.qos_profile for info in infos))
        self._publishers_seen[topic].update(bytes(info.endpoint_gid) for info in infos)
        return self.connections[topic]

    def _write(self, topic: str, message: Any, stamp: int) -> None:
        if self.closed:
            return
        self.writer.write(self._connection(topic), stamp, serialize_message(message))
        self.counts[topic] += 1

    def on_road(self, message: Any, stamp: int) -> None:
        """Write each road sample, when road/heights is recorded."""
        if ROAD_TOPIC in self.topics:
            self._write(ROAD_TOPIC, message, stamp)

    def on_message(self, topic: str, message: Any, stamp: int) -> None:
        """Write each output message that belongs to the recorded topics."""
        if topic in self.topics:
            self._write(topic, message, stamp)

    def on_sample(self, stamp: int) -> None:
        """After the last sample, close once the /clock offered to us is in."""
        if self.complete and self._closing is None:
            self._discover()
            self._complete_at = self._steady.now().nanoseconds * 1e-9
            self._closing = self.create_timer(0.01, self._close_when_caught_up,
                                              clock=self._steady)

    def _close_when_caught_up(self) -> None:
        # /clock is not paced by the acknowledgements: its transient-local
        # sample can still be on its way when the last output sample is in.
        waiting = ('/clock' in self.topics and not self.counts['/clock']
                   and self.count_publishers(self.resolve_topic_name('/clock')) > 0)
        waited = self._steady.now().nanoseconds * 1e-9 - self._complete_at
        if (not waiting or waited > CLOCK_WAIT) and not self.done.done():
            self.destroy_timer(self._closing)
            self.done.set_result(0)

    def finish(self) -> None:
        """Close the bag: flush the storage, then write its metadata."""
        if self.closed:
            return
        self._discover()
        self.closed = True
        self.writer.close()
        self.get_logger().info(f'bag {self.path}: ' + ', '.join(
            f'{topic} {count}' for topic, count in self.counts.items()))


def main(args: Optional[list[str]] = None) -> int:
    """Record until the run's last sample is in or the recorder is stopped."""
    return run_node(RecorderNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
