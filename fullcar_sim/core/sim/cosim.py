"""The model as a co-simulation slave: stepped from outside, inputs held.  No ROS.

:class:`CoSimulation` is what the FMI 2.0 FMU of ``fullcar-sim export-fmu``
runs (:mod:`fullcar_sim.io.fmu`), and it can be driven from Python the same
way.  It advances the one :class:`~fullcar_sim.core.sim.integrator.Simulation` in
whole road intervals.  Its ports carry the topics' names and units
(:data:`OUTPUT_PORTS`, :data:`INPUT_PORTS`), its parameters are the schema's
(:data:`COSIM_PARAMETERS`).

Inputs are held constant over each communication step (the FMI norm for a
slave that cannot interpolate them):

* ``road.height.<corner>`` (m): the road under each wheel, used only with
  ``road_input``; otherwise the car drives its own road (``profile``), built,
  as :func:`~fullcar_sim.core.sim.integrator.simulate` builds it, for the run's
  speed and duration.  Held, a fed road is a staircase: the first road sample
  of a step is its new value.
* ``steer_angle`` (rad) and ``wheel.torque.<corner>`` (N m): added to the
  built-in manoeuvre's (``manoeuvre: straight`` and ``drive_torque: 0`` give
  just the inputs).
* ``actuator.command.<corner>`` (N): the actuator's commanded force with
  ``suspension_control: external``, acting over the coming step through the
  actuator's lag and clipped to its limit.  Not one publish period late, as a
  ROS controller's commands on ``control/suspension`` act.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Mapping, Optional

import numpy as np

from ..config.corners import CORNERS
from ..config.run_config import RunConfig
from ..config.schema import SCHEMA, ParameterError, ParamSpec, Value, validate
from ..road.build import road_samples, run_profile
from ..vehicle.model import COL
from .integrator import Simulation, with_reference_angle


@dataclass(frozen=True)
class Port:
    """An input or output: its name, unit, meaning and, for an output, the kernel's
    output column (:data:`~fullcar_sim.core.vehicle.model.OUTPUT_FIELDS`) it reads."""

    name: str
    unit: str
    description: str
    column: str = ''


def _per_corner(stem: str, column: str, unit: str, description: str) -> tuple[Port, ...]:
    return tuple(Port(f'{stem}.{corner}', unit, f'{description} [{corner}]',
                      f'{column}_{corner}' if column else '') for corner in CORNERS)


#: The outputs, named after the topics (REP-103 axes; heights and travel from static).
OUTPUT_PORTS: tuple[Port, ...] = (
    Port('body.heave', 'm', "body/odom pose.position.z: the CG's height", 'heave'),
    Port('body.heave_rate', 'm/s', 'body/odom twist.linear.z', 'heave_rate'),
    Port('body.roll', 'rad', 'body/attitude vector.x', 'roll'),
    Port('body.pitch', 'rad', 'body/attitude vector.y (+: nose down)', 'pitch'),
    Port('body.roll_rate', 'rad/s', 'body/imu angular_velocity.x', 'roll_rate'),
    Port('body.pitch_rate', 'rad/s', 'body/imu angular_velocity.y', 'pitch_rate'),
    Port('body.yaw_rate', 'rad/s', 'body/imu angular_velocity.z', 'yaw_rate'),
    Port('body.accel', 'm/s^2', "the CG's vertical acceleration, behind body/imu "
         'linear_acceleration', 'heave_acc'),
) + _per_corner('suspension.travel', 'susp_travel', 'm',
                'suspension/travel position: compression') \
  + _per_corner('suspension.rate', 'susp_rate', 'm/s', 'suspension/travel velocity') \
  + _per_corner('suspension.force', 'susp_force', 'N', 'suspension/travel effort') \
  + _per_corner('tire.deflection', 'tire_defl', 'm', 'tire/deflection position') \
  + _per_corner('tire.load', 'tire_load', 'N', 'tire/deflection effort') \
  + _per_corner('motor.travel', 'motor_travel', 'm',
                'motor/travel position: the mount\'s compression (0 without a mount)') \
  + _per_corner('actuator.force', 'actuator_force', 'N', 'suspension/actuator effort')

#: The inputs, in the order of :meth:`CoSimulation.step`'s array.
INPUT_PORTS: tuple[Port, ...] = (
    _per_corner('road.height', '', 'm', 'the road under the wheel (with road_input)')
    + (Port('steer_angle', 'rad', "the front wheels' steering angle, added to the "
            "manoeuvre's"),)
    + _per_corner('wheel.torque', '', 'N m', "drive torque, added to the manoeuvre's")
    + _per_corner('actuator.command', '', 'N',
                  "the actuator's force (suspension_control: external)"))
_ROAD, _STEER, _TORQUE, _COMMAND = slice(0, 4), 4, slice(5, 9), slice(9, 13)

#: Schema groups and parameters that belong to the ROS nodes, not to the model.
_NODE_GROUPS = ('recorder', 'analysis', 'visualizer')
_NODE_PARAMETERS = ('controller_in_loop', 'controller_timeout', 'controller_law',
                    'publish_rate', 'real_time_factor', 'ack_consumers', 'ack_window',
                    'executor', 'cpu_latency_limit', 'timing_file', 'road_speed_source')

#: The schema's parameters that a co-simulation takes.  ``publish_rate`` is the
#: road rate (an output at every road interval); the road moves at ``speed``.
COSIM_PARAMETERS: tuple[ParamSpec, ...] = tuple(
    spec for spec in SCHEMA
    if spec.group not in _NODE_GROUPS and spec.name not in _NODE_PARAMETERS)


def check_cosim(config: RunConfig) -> None:
    """Refuse what a co-simulation cannot run, with the reason."""
    if config.road.road_speed_source != 'constant':
        raise ParameterError(["road_speed_source='vehicle' is not offered by the FMU: its "
                              'road moves at speed (or comes from the road.height inputs)'])


def tunable(spec: ParamSpec) -> bool:
    """Whether a running co-simulation takes a change of ``spec`` (what
    :func:`~fullcar_sim.core.config.schema.check_run_time_change` accepts)."""
    return spec.live and not spec.read_only


class CoSimulation:
    """One car stepped by a master, each step a whole number of road intervals.

    ``config`` is the car's run; ``road_input`` makes the car take its road
    from the inputs.  ``duration`` (s) overrides the parameter of that name: the
    length of the car's own ISO road follows it.  Every refusal is a
    :class:`~fullcar_sim.core.config.schema.ParameterError` that names the value and
    changes nothing.
    """

    def __init__(self, config: RunConfig, road_input: bool = False,
                 duration: Optional[float] = None,
                 inputs: Optional[np.ndarray] = None) -> None:
        check_cosim(config)
        changes: dict[str, Value] = {'publish_rate': config.road.road_rate}
        if duration is not None:
            changes['duration'] = float(duration)
        self.sim = Simulation(with_reference_angle(config.replace(**changes)))
        self.road_input = bool(road_input)
        self.road_rate = self.config.road.road_rate
        self.intervals = 0
        self._profile = None
        if self.road_input:
            self._road_now = self._checked(inputs)[None, _ROAD]
        else:
            self._profile = run_profile(self.config)
            self._road_now = road_samples(self._profile, self.config.road, 0, 1,
                                          self.sim.vehicle.wheelbase)
        # The outputs at the start (a sample reads its road's rate over the first
        # interval): the first row of an interval stepped on a copy of the car.
        first = copy.deepcopy(self.sim).advance(*self._held(0, 1, inputs))
        self.outputs = self._read(first.rows[0])

    @property
    def config(self) -> RunConfig:
        """The car's run as it is now (changes included)."""
        return self.sim.config

    @property
    def time(self) -> float:
        """The time of the state (s)."""
        return self.intervals / self.road_rate

    def _read(self, row: np.ndarray) -> dict[str, float]:
        return {port.name: float(row[COL[port.column]]) for port in OUTPUT_PORTS}

    def update(self, changes: Mapping[str, Value]) -> None:
        """Change tunable parameters between steps, or refuse all of them."""
        self.sim.update(changes)

    @staticmethod
    def _checked(inputs: Optional[np.ndarray]) -> np.ndarray:
        if inputs is None:
            return np.zeros(len(INPUT_PORTS))
        inputs = np.asarray(inputs, dtype=float)
        if inputs.shape != (len(INPUT_PORTS),):
            raise ParameterError([f'{inputs.size} inputs given; the ports are '
                                  f'{len(INPUT_PORTS)}: {", ".join(p.name for p in INPUT_PORTS)}'])
        bad = [f'{port.name}={float(value)!r}'
               for port, value in zip(INPUT_PORTS, inputs, strict=True) if not math.isfinite(value)]
        if bad:
            raise ParameterError([f'inputs not finite: {", ".join(bad)}; nothing was stepped'])
        return inputs

    def _held(self, first: int, intervals: int, inputs: Optional[np.ndarray]
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The road samples, steering angles, torques and commands of ``intervals``
        road intervals from interval ``first``, with ``inputs`` held."""
        inputs = self._checked(inputs)
        steps = intervals * self.sim.road_ratio
        steer, torque = self.sim.inputs(steps)
        if self.road_input:
            road = np.tile(inputs[_ROAD], (intervals + 1, 1))
        else:
            assert self._profile is not None  # built where the road is not an input
            ahead = road_samples(self._profile, self.config.road, first + 1, intervals,
                                 self.sim.vehicle.wheelbase)
            road = np.vstack((self._road_now, ahead))
        limit = self.config.control.actuator_force_limit
        command = np.tile(np.clip(inputs[_COMMAND], -limit, limit), (steps, 1))
        return road, steer + inputs[_STEER], torque + inputs[_TORQUE], command

    def step(self, time: float, step_size: float, inputs: np.ndarray) -> dict[str, float]:
        """Advance from ``time`` over ``step_size`` (s) with ``inputs`` (the
        :data:`INPUT_PORTS`, held) and return the outputs at the end."""
        inputs = self._checked(inputs)
        if abs(time - self.time) > 1e-9 * max(1.0, abs(time)):
            raise ParameterError([f'a step from {time!r} s: the state is at {self.time!r} s '
                                  '(the FMU steps forward only, without going back)'])
        count = step_size * self.road_rate
        intervals = round(count)
        if intervals < 1 or abs(count - intervals) > 1e-6:
            raise ParameterError([f'communication step {step_size!r} s is not a whole number '
                                  f'of road intervals (1/road_rate = {1.0 / self.road_rate!r} '
                                  f's): use a multiple of it'])
        command = inputs[_COMMAND]
        law = self.config.control.suspension_control
        if np.any(command != 0.0) and law != 'external':
            raise ParameterError([f'actuator.command inputs {command.tolist()} act only with '
                                  "suspension_control='external' (it is "
                                  f"{law!r})"])
        road, steer, torque, commands = self._held(self.intervals, intervals, inputs)
        record = self.sim.advance(road, steer, torque, commands)
        self._road_now = road[-1:]
        self.intervals += intervals
        self.outputs = self._read(record.rows[-1])
        return self.outputs


def check_values(values: Mapping[str, Value]) -> dict[str, Value]:
    """The schema's check of some co-simulation parameters on their own (their
    ranges and types; the checks across parameters come with the whole set)."""
    known = {spec.name for spec in COSIM_PARAMETERS}
    unknown = [name for name in values if name not in known]
    if unknown:
        raise ParameterError([f'{name} is not a parameter of the co-simulation'
                              for name in unknown])
    return validate(dict(values), partial=True)
