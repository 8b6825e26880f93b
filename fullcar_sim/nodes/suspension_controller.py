"""The ``suspension_controller`` node: an example of a controller a user writes.

It knows the car only through the topics: ``body/odom`` (the body's vertical
velocity and roll and pitch rates), ``body/imu`` (the same rates, as a gyro
reads them) and ``suspension/travel`` (each suspension's compression rate).
For each complete sample it sends the four corner forces on
``control/suspension``, stamped with the sample's stamp; the simulator applies
them one publish period later (:mod:`fullcar_sim.core.commands`).  The logic
is :func:`fullcar_sim.core.controllers.skyhook_controller`, the same that
``simulate(params, controller=...)`` runs in process.
"""

from __future__ import annotations

from typing import Any, Optional

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import Imu, JointState

from ..core.controllers import Observation, skyhook_controller
from ..core.model import CORNERS
from .messages import BODY_FRAME, SUSPENSION_TOPIC
from .ros_common import (CONTROL_QOS, DATA_QOS, declare_schema, flush, from_time,
                         parameter_guard, run_node, to_time, with_sim_time)

_TOPICS = {'body/odom': Odometry, 'body/imu': Imu, 'suspension/travel': JointState}


class SuspensionControllerNode(Node):
    """Answers each output sample with the four corner forces."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__('suspension_controller', **with_sim_time(node_options))
        self.done = Future()
        self.params = declare_schema(self)
        self.control = skyhook_controller(self.params, str(self.params['controller_law']))
        self.final_ns = int(round(float(self.params['duration']) * 1e9))
        self.pending: dict[int, dict[str, Any]] = {}
        self.answered = -1
        self.commands = self.create_publisher(JointState, SUSPENSION_TOPIC, CONTROL_QOS)
        for topic, kind in _TOPICS.items():
            self.create_subscription(kind, topic, self._receiver(topic), DATA_QOS)
        parameter_guard(self)

    def _receiver(self, topic: str) -> Any:
        def receive(message: Any) -> None:
            stamp = from_time(message.header.stamp)
            if stamp <= self.answered:
                return  # a transient-local replay of a sample already answered
            parts = self.pending.setdefault(stamp, {})
            parts[topic] = message
            if len(parts) == len(_TOPICS):
                del self.pending[stamp]
                self.answer(stamp, parts)
        return receive

    def observe(self, stamp: int, parts: dict[str, Any]) -> Observation:
        """What the topics say of one sample."""
        twist, gyro = parts['body/odom'].twist.twist, parts['body/imu'].angular_velocity
        travel = dict(zip(parts['suspension/travel'].name, parts['suspension/travel'].velocity))
        return Observation(stamp, twist.linear.z, gyro.x, gyro.y,
                           np.array([travel[c] for c in CORNERS]))

    def answer(self, stamp: int, parts: dict[str, Any]) -> None:
        """Send the command that answers the sample stamped ``stamp``."""
        forces = self.control(self.observe(stamp, parts))
        message = JointState(name=list(CORNERS), effort=[float(f) for f in forces],
                             position=[0.0] * 4, velocity=[0.0] * 4)
        message.header.stamp = to_time(stamp)
        message.header.frame_id = BODY_FRAME
        self.commands.publish(message)
        self.answered = stamp
        if stamp >= self.final_ns and not self.done.done():
            self.done.set_result(0)

    def finish(self) -> None:
        """Let the simulator receive the last commands."""
        flush((self.commands,))


def main(args: Optional[list[str]] = None) -> int:
    """Answer every sample until the run's last, or until stopped."""
    return run_node(SuspensionControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
