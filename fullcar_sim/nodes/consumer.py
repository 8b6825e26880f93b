"""A node that consumes every output sample and paces the simulator.

It assembles the output messages of each stamp into one sample (values
in the order of :data:`~fullcar_sim.io.results.SAMPLE_FIELDS`) and acknowledges
it on ``sim/ack``, the credit without which the simulator does not run more
than ``ack_window`` samples ahead.  The analysis node and the test collector
of :mod:`fullcar_sim.app.testing` are consumers.
"""

from __future__ import annotations

from typing import Any, Optional

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import JointState, TimeReference

from ..core.config.run_config import RunConfig
from ..core.config.schema import ParameterError
from ..io.results import SAMPLE_FIELDS, output_topic_names, sample_values
from .messages import ACK_TOPIC, OUTPUT_TOPICS, ROAD_TOPIC
from .ros_common import (
    ACK_QOS,
    DATA_QOS,
    declare_schema,
    from_time,
    parameter_guard,
    to_time,
    with_sim_time,
)

#: Most samples a consumer keeps (10^6: 2.8 h at 100 Hz, 144 MB).
MAX_SAMPLES = 1_000_000


class ConsumerNode(Node):
    """Collects complete output samples in order and acknowledges each one."""

    def __init__(self, name: str, track_road: bool = False, **node_options: Any) -> None:
        super().__init__(name, **with_sim_time(node_options))
        self.done = Future()
        self.params = declare_schema(self)
        self.config = RunConfig.from_values(self.params)
        self.expected = int(round(float(self.params['duration'])
                                  * int(self.params['publish_rate']))) + 1
        self.final_ns = int(round(float(self.params['duration']) * 1e9))
        # Acknowledging every fifth of the window keeps the credit flowing at a
        # fraction of the messages; the last sample is always acknowledged.
        self.ack_step_ns = (max(1, int(self.params['ack_window']) // 5) * 1_000_000_000
                            // int(self.params['publish_rate']))
        if self.expected > MAX_SAMPLES:
            raise ParameterError([f'duration={self.params["duration"]!r} at publish_rate='
                                  f'{self.params["publish_rate"]} makes {self.expected} samples; '
                                  f'a consumer keeps at most {MAX_SAMPLES}'])
        self.pending: dict[int, dict[str, Any]] = {}
        # Storage for the whole run is claimed (and written) up front, so the
        # node's memory stays flat however long the run lasts.
        self._stamps = np.full(self.expected, -1, dtype=np.int64)
        self._values = np.full((self.expected, len(SAMPLE_FIELDS)), np.nan)
        self.count = 0
        self._acked = 0
        # A consumer that keeps the road samples too holds its credit back
        # until they have arrived: otherwise a slow consumer could fall more
        # than a history behind on road/heights while keeping up on outputs.
        self._road_stamp: Optional[int] = -1 if track_road else None
        self.ack = self.create_publisher(TimeReference, ACK_TOPIC, ACK_QOS)
        self.output_topics = output_topic_names(self.config)
        self._data = [self.create_subscription(OUTPUT_TOPICS[topic], topic,
                                               self._receiver(topic), DATA_QOS)
                      for topic in self.output_topics]
        if track_road:
            self._data.append(self.create_subscription(JointState, ROAD_TOPIC, self._on_road,
                                                       DATA_QOS))
        parameter_guard(self)
        # Announce ourselves (the ack of nothing) only once spinning, so the
        # simulator never counts a consumer that is still starting up.
        self._announce = self.create_timer(0.01, self._announce_once,
                                           clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _announce_once(self) -> None:
        # ... and only once every data topic is matched with its publisher.
        # Announced before, the simulator would run a window ahead while the
        # samples wait in its history for discovery, then stop for our late
        # acknowledgements: a real-time run stalled 0.5-2.4 s early on.
        if not all(subscription.get_publisher_count() for subscription in self._data):
            return
        self.destroy_timer(self._announce)
        if self._acked == 0:
            self._acknowledge(0)

    def _receiver(self, topic: str) -> Any:
        def receive(message: Any) -> None:
            stamp = from_time(message.header.stamp)
            if self.count and stamp <= self._stamps[self.count - 1]:
                return  # a transient-local replay of a sample already complete
            self.on_message(topic, message, stamp)
            parts = self.pending.setdefault(stamp, {})
            parts[topic] = message
            if len(parts) == len(self.output_topics):
                del self.pending[stamp]
                if self.count == self.expected:
                    return  # past the run's end: nothing to keep
                self._stamps[self.count] = stamp
                self._values[self.count] = sample_values(parts)
                self.count += 1
                self._credit()
                self.on_sample(stamp)
        return receive

    def _on_road(self, message: JointState) -> None:
        stamp = from_time(message.header.stamp)
        if stamp <= self._road_stamp:
            return  # a transient-local replay
        self._road_stamp = stamp
        self.on_road(message, stamp)
        self._credit()

    def _credit(self) -> None:
        if not self.count:
            return
        stamp = int(self._stamps[self.count - 1])
        if self._road_stamp is not None:
            stamp = min(stamp, self._road_stamp)
        # Due on progress, not on arrivals: the credit may only advance when a
        # late road sample comes in, after the simulator has stopped for want
        # of credit.
        due = stamp - self._acked >= self.ack_step_ns or stamp >= self.final_ns
        if stamp > self._acked and due:
            self._acked = stamp
            self._acknowledge(stamp)

    def _acknowledge(self, stamp: int) -> None:
        message = TimeReference(source=self.get_fully_qualified_name(), time_ref=to_time(stamp))
        message.header.stamp = to_time(stamp)
        self.ack.publish(message)

    @property
    def stamps(self) -> np.ndarray:
        """Stamps (ns) of the samples received so far."""
        return self._stamps[:self.count]

    @property
    def values(self) -> np.ndarray:
        """Values (columns: SAMPLE_FIELDS) of the samples received so far."""
        return self._values[:self.count]

    @property
    def complete(self) -> bool:
        """Has the last sample of the run arrived?"""
        return self.count > 0 and self._stamps[self.count - 1] >= self.final_ns

    def on_message(self, topic: str, message: Any, stamp: int) -> None:
        """Called for every output message as it arrives, before assembly."""

    def on_road(self, message: Any, stamp: int) -> None:
        """Called for every road sample, with ``track_road``."""

    def on_sample(self, stamp: int) -> None:
        """Called after each complete sample; completes ``done`` after the last."""
        if self.complete and not self.done.done():
            self.done.set_result(0)

    def finish(self) -> None:
        """Called once when the node stops."""
