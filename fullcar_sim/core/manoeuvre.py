"""Open-loop driver inputs: road-wheel steering angle and wheel torques.

The steering angle (rad, positive left per REP-103) acts on both front
wheels.  Torques (N m) act per wheel: positive drives, negative brakes.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from .model import axle_mask

#: Rise time (s) of the step steer, a fast ramp as in ISO 7401.
STEP_STEER_RISE = 0.2
#: ISO 3888-1 double lane change, approximated by its centre line (m): run-in,
#: lane change, offset lane, return.  The lateral offset of the offset lane.
LANE_CHANGE_SECTIONS = (15.0, 30.0, 25.0, 25.0)
LANE_CHANGE_OFFSET = 3.5


def steering_angle(params: Mapping[str, object], time: np.ndarray,
                   wheelbase: float) -> np.ndarray:
    """Road-wheel steering angle (rad) at ``time`` (s) for the chosen manoeuvre.

    The double lane change is an open-loop feedforward: the kinematic angle
    ``wheelbase * curvature`` of a raised-cosine path through the ISO 3888-1
    sections, driven at ``speed``; it is not a closed-loop driver.
    """
    kind = params['manoeuvre']
    since = np.asarray(time, dtype=float) - float(params['steer_start'])
    amplitude = float(params['steer_amplitude'])
    if kind == 'straight':
        return np.zeros_like(since)
    if kind == 'step_steer':
        return amplitude * np.clip(since / STEP_STEER_RISE, 0.0, 1.0)
    if kind == 'sine_steer':
        wave = np.sin(2.0 * np.pi * float(params['steer_frequency']) * since)
        return np.where(since >= 0.0, amplitude * wave, 0.0)
    run_in, change, hold, back = LANE_CHANGE_SECTIONS
    distance = float(params['speed']) * since
    curvature = np.zeros_like(distance)
    for start, length, sign in ((run_in, change, 1.0),
                                (run_in + change + hold, back, -1.0)):
        phase = (distance - start) / length
        inside = (phase >= 0.0) & (phase <= 1.0)
        shape = 0.5 * LANE_CHANGE_OFFSET * (np.pi / length) ** 2 * np.cos(np.pi * phase)
        curvature += np.where(inside, sign * shape, 0.0)
    return wheelbase * curvature


def wheel_torques(params: Mapping[str, object]) -> np.ndarray:
    """Torque (N m) on each wheel: ``drive_torque`` on the driven axles."""
    return float(params['drive_torque']) * axle_mask(str(params['driven_axles'])).astype(float)
