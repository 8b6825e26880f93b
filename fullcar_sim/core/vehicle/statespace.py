"""The linear vertical model as a named state space ``dx/dt = A x + B u``, ``y = C x + D u``.

Built on :meth:`fullcar_sim.core.vehicle.model.Vehicle.state_space` (every tire on
the road, no wheel leaving it: the one nonlinearity of the vertical model
that this leaves out), with names for every state, input and output, so
that a control library takes it as it is::

    import control
    model = state_space(RunConfig.from_values(params))
    system = control.ss(model.a, model.b, model.c, model.d)

States are the vehicle's :class:`~fullcar_sim.core.vehicle.model.Layout` coordinates,
their rates, then, for a controlled car whose actuator has a lag, each
corner's actuator force.  Inputs are the road height and its rate under each
wheel and a force per corner beside the suspension (N, + pushes the body up
and the wheel down: the ``control/suspension`` convention), added to what the
car's own law asks for.  A controlled car is its closed loop, without its
force limit: the active skyhook, or the LQR (:mod:`fullcar_sim.core.vehicle.lqr`),
whose feedback of the road height is a feedthrough of the road input.  The
semi-active laws are not linear (the damper's coefficient depends on the motion)
and are refused, and so is an external controller, whose law the model does not
know.  The horizontal
model is not part of it.  No ROS.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config.corners import CORNERS
from ..config.run_config import ControlSection, RunConfig
from ..config.schema import ParameterError
from .model import LAW_ACTIVE_SKYHOOK, LAW_LQR, LAW_PASSIVE, Vehicle, vehicle_from_config

#: The body's outputs and their units, each at the CG; the corners' follow them.
BODY_OUTPUTS = {'body_accel': 'm/s^2', 'roll_accel': 'rad/s^2', 'pitch_accel': 'rad/s^2',
                'heave': 'm', 'roll': 'rad', 'pitch': 'rad', 'pitch_rate': 'rad/s'}
#: The laws whose closed loop is linear.
LINEAR_LAWS = ('passive', 'active_skyhook', 'lqr')


@dataclass(frozen=True)
class StateSpace:
    """``A, B, C, D`` with the names of the states, inputs and outputs, and each
    output's unit."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    units: dict[str, str]

    def index(self, kind: str, name: str) -> int:
        """Where ``name`` is among the ``kind`` (``states``, ``inputs``, ``outputs``)."""
        names = getattr(self, kind)
        if name not in names:
            raise KeyError(f'{name!r} is not one of the {kind}: {", ".join(names)}')
        return names.index(name)


def check_linear(control: ControlSection) -> None:
    """Refuse a car whose vertical model is not linear, with the reason."""
    law = control.suspension_control
    if law not in LINEAR_LAWS:
        why = ('an external controller\'s law is not known to the model'
               if law == 'external' else
               f"the semi-active {law} damper's coefficient depends on the motion")
        raise ParameterError([f'suspension_control={law!r} has no linear model: {why} '
                              f'(allowed: {", ".join(repr(v) for v in LINEAR_LAWS)})'])


def state_space(config: RunConfig) -> StateSpace:
    """The named state space of a run's car (see the module)."""
    check_linear(config.control)
    return vehicle_state_space(vehicle_from_config(config))


def vehicle_state_space(vehicle: Vehicle) -> StateSpace:
    """The named state space of ``vehicle``, whose law must be linear."""
    layout = vehicle.layout
    n_q = layout.n_q
    a_v, b_height, b_rate, _ = vehicle.state_space()
    deflection = vehicle.deflection_map()
    b_force = vehicle.corner_force_map()
    controlled = vehicle.control_law in (LAW_ACTIVE_SKYHOOK, LAW_LQR)
    lagged = controlled and vehicle.time_constant > 0.0
    n_x = 2 * n_q + (4 if lagged else 0)
    a = np.zeros((n_x, n_x))
    a[:2 * n_q, :2 * n_q] = a_v
    b = np.zeros((n_x, 12))
    b[:2 * n_q, :4], b[:2 * n_q, 4:8], b[:2 * n_q, 8:] = b_height, b_rate, b_force
    # The law's force (its command, with a lag), a row per corner over the
    # states and over the road heights: the active skyhook pushes against the
    # body's absolute vertical velocity at the corner; the LQR is -K.
    law, law_road = np.zeros((4, n_x)), np.zeros((4, 4))
    if vehicle.control_law == LAW_ACTIVE_SKYHOOK:
        law[:, n_q:n_q + 3] = -vehicle.skyhook_gain * vehicle.corner_map()
    elif vehicle.control_law == LAW_LQR:
        gain = vehicle.feedback_gain
        law[:, :2 * n_q] = -gain[:, :2 * n_q]
        law_road = -gain[:, 2 * n_q:2 * n_q + 4]
        if lagged:
            law[:, 2 * n_q:] = -gain[:, 2 * n_q + 4:]
    if lagged:
        rows = slice(2 * n_q, n_x)
        a[rows] = law / vehicle.time_constant
        a[rows, rows] -= np.eye(4) / vehicle.time_constant
        b[rows, :4] = law_road / vehicle.time_constant
        a[:2 * n_q, rows] = b_force
        force, force_road = np.zeros((4, n_x)), np.zeros((4, 4))
        force[:, rows] = np.eye(4)
    else:
        a[:2 * n_q] += b_force @ law
        b[:2 * n_q, :4] += b_force @ law_road
        force, force_road = law, law_road
    # Outputs: rows of C over x and D over u.
    rows_c, rows_d, names, units = [], [], [], {}
    zeros_u = np.zeros(12)

    def add(name: str, c_row: np.ndarray, d_row: np.ndarray, unit: str) -> None:
        rows_c.append(c_row)
        rows_d.append(d_row)
        names.append(name)
        units[name] = unit

    # The accelerations are rows of A and B; the coordinates and rates, of I.
    sources = {'body_accel': (a[n_q], b[n_q]), 'roll_accel': (a[n_q + 1], b[n_q + 1]),
               'pitch_accel': (a[n_q + 2], b[n_q + 2]), 'heave': (np.eye(n_x)[0], zeros_u),
               'roll': (np.eye(n_x)[1], zeros_u), 'pitch': (np.eye(n_x)[2], zeros_u),
               'pitch_rate': (np.eye(n_x)[n_q + 2], zeros_u)}
    for name, unit in BODY_OUTPUTS.items():
        add(name, *sources[name], unit)
    wheel = vehicle.wheel_map()
    for i, corner in enumerate(CORNERS):
        c_row = np.zeros(n_x)
        c_row[:n_q] = deflection[i]
        add(f'susp_travel_{corner}', c_row, zeros_u, 'm')
    for i, corner in enumerate(CORNERS):
        c_row, d_row = np.zeros(n_x), zeros_u.copy()
        c_row[:n_q] = -wheel[i]
        d_row[i] = 1.0
        add(f'tire_defl_{corner}', c_row, d_row, 'm')
    for i, corner in enumerate(CORNERS):
        c_row, d_row = np.zeros(n_x), zeros_u.copy()
        c_row[:n_q] = -vehicle.tire_stiffness[i] * wheel[i]
        c_row[n_q:2 * n_q] = -vehicle.tire_damping[i] * wheel[i]
        d_row[i], d_row[4 + i] = vehicle.tire_stiffness[i], vehicle.tire_damping[i]
        add(f'dyn_tire_load_{corner}', c_row, d_row, 'N')
    mount = vehicle.mount_map()
    for row, motor in enumerate(layout.motors):
        c_row = np.zeros(n_x)
        c_row[:n_q] = mount[row]
        add(f'motor_travel_{CORNERS[motor]}', c_row, zeros_u, 'm')
    if vehicle.control_law != LAW_PASSIVE:
        for i, corner in enumerate(CORNERS):
            d_row = zeros_u.copy()
            d_row[:4] = force_road[i]
            d_row[8 + i] = 1.0
            add(f'actuator_force_{corner}', force[i], d_row, 'N')
    states = (layout.coordinates + tuple(f'{name}_rate' for name in layout.coordinates)
              + (tuple(f'actuator_force_{c}' for c in CORNERS) if lagged else ()))
    inputs = (tuple(f'road_height_{c}' for c in CORNERS)
              + tuple(f'road_rate_{c}' for c in CORNERS) + tuple(f'force_{c}' for c in CORNERS))
    return StateSpace(a, b, np.array(rows_c), np.array(rows_d), states, inputs, tuple(names),
                      units)
