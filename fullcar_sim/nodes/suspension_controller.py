"""The ``suspension_controller`` node: an example of a controller a user writes.

It knows the car only through the output topics that the car publishes: the
body's heave and vertical velocity (``body/odom``), its roll and pitch
(``body/attitude``) and their rates (``body/imu``, as a gyro reads them),
each suspension's compression and rate (``suspension/travel``), each tire's
deflection and rate (``tire/deflection``), the motor mounts' (``motor/travel``)
and the actuators' forces (``suspension/actuator``).  For each complete sample
it sends the four corner forces on ``control/suspension``, stamped with the
sample's stamp; the simulator applies them one publish period later
(:mod:`fullcar_sim.core.sim.commands`).  The logic is
:func:`fullcar_sim.core.sim.controllers.example_controller` of ``controller_law``,
the same that ``simulate(params, controller=...)`` runs in process.  With
``torque_control: external`` and a ``controller_torque_law`` it sends the four
wheel torques on ``control/wheel_torque``, from the yaw rate and speed
(``body/odom``), the steering angle and wheel speeds (``wheel/state``) and the
driver's split (``driver/demand``):
:func:`fullcar_sim.core.sim.controllers.example_torque_controller`, as
``simulate(params, torque_controller=...)`` runs it.  It answers only the
laws the parameters make external, and reads only the topics those laws read.
"""

from __future__ import annotations

from typing import Any, Optional

import numpy as np
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.task import Future
from sensor_msgs.msg import JointState

from ..core.config.corners import CORNERS
from ..core.config.run_config import RunConfig
from ..core.config.schema import ParameterError
from ..core.sim.controllers import (
    Controller,
    Observation,
    example_controller,
    example_torque_controller,
)
from ..io.results import (
    ACTUATOR_TOPIC,
    DEMAND_TOPIC,
    HANDLING_TOPICS,
    MOTOR_TOPIC,
    output_topic_names,
)
from .messages import BODY_FRAME, OUTPUT_TOPICS, SUSPENSION_TOPIC, WHEEL_TORQUE_TOPIC
from .ros_common import (
    CONTROL_QOS,
    DATA_QOS,
    declare_schema,
    flush,
    from_time,
    parameter_guard,
    run_node,
    to_time,
    with_sim_time,
)

#: The topics each suspension law reads (the skyhooks: the body's vertical
#: velocity at each corner and, for the emulated damper, the suspension's rate;
#: the lqr: its whole state), and those the torque law reads.
SUSPENSION_READS = {'active_skyhook': ('body/odom', 'body/imu'),
                    'skyhook': ('body/odom', 'body/imu', 'suspension/travel'),
                    'lqr': ('body/odom', 'body/imu', 'body/attitude', 'suspension/travel',
                            'tire/deflection', MOTOR_TOPIC, ACTUATOR_TOPIC)}
TORQUE_READS = ('body/odom', HANDLING_TOPICS[0], DEMAND_TOPIC)


def _vector(message: Optional[Any]) -> tuple[float, float, float]:
    """A Vector3's components; zeros for a topic not read."""
    return (0.0, 0.0, 0.0) if message is None else (message.x, message.y, message.z)


def _by_corner(message: Optional[Any], field: str) -> np.ndarray:
    """A JointState's ``field`` in corner order; 0 for a corner it does not name."""
    if message is None:
        return np.zeros(4)
    values = dict(zip(message.name, getattr(message, field), strict=False))
    return np.array([float(values.get(corner, 0.0)) for corner in CORNERS])


class SuspensionControllerNode(Node):
    """Answers each output sample with the four corner forces, the wheel torques, or both."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__('suspension_controller', **with_sim_time(node_options))
        self.done = Future()
        self.params = declare_schema(self)
        config = RunConfig.from_values(self.params)
        self.final_ns = int(round(float(self.params['duration']) * 1e9))
        self.pending: dict[int, dict[str, Any]] = {}
        self.answered = -1
        # Each law the simulator takes from outside, with its publisher and reads.
        self.laws: list[tuple[Controller, Publisher]] = []
        read: tuple[str, ...] = ()
        force_law = example_controller(config, config.control.controller_law)
        if self.params['suspension_control'] == 'external' and force_law is not None:
            self.laws.append((force_law, self.create_publisher(JointState, SUSPENSION_TOPIC,
                                                               CONTROL_QOS)))
            read += SUSPENSION_READS[str(self.params['controller_law'])]
        torque_law = example_torque_controller(config)
        if self.params['torque_control'] == 'external' and torque_law is not None:
            self.laws.append((torque_law, self.create_publisher(JointState, WHEEL_TORQUE_TOPIC,
                                                                CONTROL_QOS)))
            read += TORQUE_READS
        if not self.laws:
            raise ParameterError(["the example controller has no law to answer: it needs "
                                  "suspension_control='external' with a controller_law other "
                                  "than 'none', or torque_control='external' with "
                                  "controller_torque_law='torque_vectoring'"])
        # Only the topics its laws read: each one more is a message to take per sample.
        self.topics = tuple(t for t in output_topic_names(config) if t in read)
        for topic in self.topics:
            self.create_subscription(OUTPUT_TOPICS[topic], topic, self._receiver(topic),
                                     DATA_QOS)
        parameter_guard(self)

    def _receiver(self, topic: str) -> Any:
        def receive(message: Any) -> None:
            stamp = from_time(message.header.stamp)
            if stamp <= self.answered:
                return  # a transient-local replay of a sample already answered
            parts = self.pending.setdefault(stamp, {})
            parts[topic] = message
            if len(parts) == len(self.topics):
                del self.pending[stamp]
                self.answer(stamp, parts)
        return receive

    def observe(self, stamp: int, parts: dict[str, Any]) -> Observation:
        """What the topics say of one sample."""
        odom = parts['body/odom'].twist.twist
        gyro = _vector(getattr(parts.get('body/imu'), 'angular_velocity', None))
        attitude = _vector(getattr(parts.get('body/attitude'), 'vector', None))
        travel, tire = parts.get('suspension/travel'), parts.get('tire/deflection')
        motor, actuator = parts.get(MOTOR_TOPIC), parts.get(ACTUATOR_TOPIC)
        wheel, demand = parts.get(HANDLING_TOPICS[0]), parts.get(DEMAND_TOPIC)
        return Observation(stamp, parts['body/odom'].pose.pose.position.z, odom.linear.z,
                           attitude[0], gyro[0], attitude[1], gyro[1],
                           _by_corner(travel, 'position'), _by_corner(travel, 'velocity'),
                           _by_corner(tire, 'position'), _by_corner(tire, 'velocity'),
                           _by_corner(motor, 'position'), _by_corner(motor, 'velocity'),
                           _by_corner(actuator, 'effort'), odom.angular.z, odom.linear.x,
                           float(_by_corner(wheel, 'position')[0]),
                           _by_corner(wheel, 'velocity'), _by_corner(demand, 'effort'))

    def answer(self, stamp: int, parts: dict[str, Any]) -> None:
        """Send the command that answers the sample stamped ``stamp``."""
        seen = self.observe(stamp, parts)
        for law, publisher in self.laws:
            publisher.publish(self._command(stamp, law(seen)))
        self.answered = stamp
        if stamp >= self.final_ns and not self.done.done():
            self.done.set_result(0)

    @staticmethod
    def _command(stamp: int, efforts: np.ndarray) -> JointState:
        message = JointState(name=list(CORNERS), effort=[float(f) for f in efforts],
                             position=[0.0] * 4, velocity=[0.0] * 4)
        message.header.stamp = to_time(stamp)
        message.header.frame_id = BODY_FRAME
        return message

    def finish(self) -> None:
        """Let the simulator receive the last commands."""
        flush(tuple(publisher for _, publisher in self.laws))


def main(args: Optional[list[str]] = None) -> int:
    """Answer every sample until the run's last, or until stopped."""
    return run_node(SuspensionControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
