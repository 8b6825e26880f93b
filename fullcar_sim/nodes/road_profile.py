"""The ``road_profile`` node: publishes the road under each wheel.

Sample k is the road at sim time ``k / road_rate``, with the car moving at the
constant ``speed``.  The node publishes against the simulator's ``sim/clock``:
never more than :data:`~fullcar_sim.nodes.ros_common.ROAD_WINDOW` samples ahead of
it, so no sample can be lost in a reliable history of
:data:`~fullcar_sim.nodes.ros_common.DATA_DEPTH`.  A restarted node resumes at the
clock; the simulator ignores what it already has.
"""

from __future__ import annotations

from typing import Any, Optional

from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from ..core.config.run_config import RunConfig
from ..core.config.schema import ParameterError
from ..core.road.build import road_samples, run_profile
from ..core.vehicle.model import vehicle_from_config
from .messages import CREDIT_TOPIC, ROAD_TOPIC, road_message
from .ros_common import (
    DATA_QOS,
    LATEST_QOS,
    ROAD_WINDOW,
    declare_schema,
    from_time,
    parameter_guard,
    run_node,
    with_sim_time,
)


class RoadProfileNode(Node):
    """Publishes ``road/heights`` for the configured profile, paced by ``/clock``."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__('road_profile', **with_sim_time(node_options))
        self.done = Future()
        self.config = RunConfig.from_values(declare_schema(self))
        self.rate = self.config.road.road_rate
        self.last = int(round(self.config.simulator.duration * self.rate))
        self.wheelbase = vehicle_from_config(self.config).wheelbase
        try:
            self.profile = run_profile(self.config)
        except ValueError as error:
            raise ParameterError([str(error)]) from error
        self.next_index: Optional[int] = None
        self.publisher = self.create_publisher(JointState, ROAD_TOPIC, DATA_QOS)
        self.create_subscription(Clock, CREDIT_TOPIC, self._on_clock, LATEST_QOS)
        parameter_guard(self)

    def _on_clock(self, message: Clock) -> None:
        now = from_time(message.clock) * self.rate // 1_000_000_000
        if self.next_index is None:
            self.next_index = now
        end = min(now + ROAD_WINDOW, self.last)
        if end >= self.next_index:
            count = end - self.next_index + 1
            # One sample more than published: the rate is the slope to the next.
            heights = road_samples(self.profile, self.config.road, self.next_index, count + 1,
                                   self.wheelbase)
            rates = (heights[1:] - heights[:-1]) * self.rate
            for offset in range(count):
                stamp = (self.next_index + offset) * 1_000_000_000 // self.rate
                self.publisher.publish(road_message(stamp, heights[offset], rates[offset]))
            self.next_index = end + 1
        if now >= self.last and not self.done.done():
            self.done.set_result(0)

    def finish(self) -> None:
        """Nothing to flush: the simulator has consumed every sample when done."""


def main(args: Optional[list[str]] = None) -> int:
    """Run the road-profile node until the simulator's clock reaches the duration."""
    return run_node(RoadProfileNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
