"""Suspension controllers that run outside the model: one observation of an output
sample in, four corner forces out.  No ROS.

The same logic runs in process (:func:`fullcar_sim.core.integrator.simulate` with
``controller=``) and as the example node ``suspension_controller``, which builds
its :class:`Observation` from the topics alone; both see exactly the same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

from .model import COL, vehicle_from_params
from .schema import Value

_SUSP_RATE = COL['susp_rate_front_left']


@dataclass(frozen=True)
class Observation:
    """What a controller knows of one output sample: its stamp, the body's vertical
    velocity at the CG and its roll and pitch rates (``body/odom``), and each
    suspension's compression rate (``suspension/travel`` velocity)."""

    stamp_ns: int
    heave_rate: float
    roll_rate: float
    pitch_rate: float
    susp_rate: np.ndarray


def observation_from_row(stamp_ns: int, row: np.ndarray) -> Observation:
    """The :class:`Observation` of a kernel output row."""
    return Observation(int(stamp_ns), float(row[COL['heave_rate']]),
                       float(row[COL['roll_rate']]), float(row[COL['pitch_rate']]),
                       np.array(row[_SUSP_RATE:_SUSP_RATE + 4], dtype=float))


#: A controller: an observation in, the four corner forces u (N) out.
Controller = Callable[[Observation], np.ndarray]


def skyhook_controller(params: Mapping[str, Value], law: str) -> Controller:
    """The example controller's logic, with the built-in laws' gains and bounds.

    ``active_skyhook``: ``u = -c_sky * (body velocity at the corner)``.
    ``skyhook``: the actuator, beside the passive damper, makes the pair act as
    the semi-active skyhook damper: ``u = (c - c_passive) * ds/dt``, with ``c``
    the clipped continuous skyhook coefficient.  The limit is the simulator's.
    """
    vehicle = vehicle_from_params({**params, 'suspension_control': 'passive'})
    x, y = vehicle.corner_x, vehicle.corner_y
    gain = float(params['skyhook_damping'])
    low, high = vehicle.damping_min, vehicle.damping_max
    passive = vehicle.damping

    def control(seen: Observation) -> np.ndarray:
        body = seen.heave_rate + y * seen.roll_rate - x * seen.pitch_rate
        if law == 'active_skyhook':
            return -gain * body
        rate = seen.susp_rate
        wanted = -gain * body
        active = body * rate < 0.0
        coefficient = np.where(active, np.divide(wanted, rate, out=np.zeros(4), where=active),
                               low)
        return (np.clip(coefficient, low, high) - passive) * rate
    return control
