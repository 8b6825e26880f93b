"""Open-loop driver inputs: road-wheel steering angle and wheel torques.

The steering angle (rad, positive left per REP-103) acts on both front
wheels.  Torques (N m) act per wheel: positive drives, negative brakes.
"""

from __future__ import annotations

import math

import numpy as np

from ..config.corners import axle_mask
from ..config.run_config import ManoeuvreSection, RunConfig
from ..config.schema import GRAVITY, SWEEP_BAND

#: Rise time (s) of the step steer, a fast ramp as in ISO 7401.
STEP_STEER_RISE = 0.2
#: FMVSS 126 (49 CFR 571.126) S7.6: the slowly increasing steer's steering-wheel
#: rate (deg/s), and the sine with dwell's frequency (Hz) and dwell (s).
SIS_RATE = 13.5
SWD_FREQUENCY = 0.7
SWD_DWELL = 0.5
#: The sine with dwell's length, from the beginning of steer to its completion (s):
#: three quarters of a period, the dwell, and the last quarter.
SWD_DURATION = 0.75 / SWD_FREQUENCY + SWD_DWELL + 0.25 / SWD_FREQUENCY


def steering_angle(config: RunConfig, time: np.ndarray, wheelbase: float) -> np.ndarray:
    """Road-wheel steering angle (rad) at ``time`` (s) for the run's manoeuvre.

    The FMVSS 126 manoeuvres (``slowly_increasing_steer``, ``sine_with_dwell``)
    are stated in steering-wheel angle, divided here by ``steering_ratio``.  The
    double lane change and the steady-state circle are closed loop: their
    angle is NaN here, which tells the kernel that its path follower steers
    (doc/model.md, "The driver's path follower"); an angle given instead
    (``control/command``) replaces it.
    """
    m = config.manoeuvre
    kind = m.manoeuvre
    since = np.asarray(time, dtype=float) - m.steer_start
    amplitude = m.steer_amplitude
    if kind == 'straight':
        return np.zeros_like(since)
    if kind == 'step_steer':
        return amplitude * np.clip(since / STEP_STEER_RISE, 0.0, 1.0)
    if kind == 'sine_steer':
        wave = np.sin(2.0 * np.pi * m.steer_frequency * since)
        return np.where(since >= 0.0, amplitude * wave, 0.0)
    if kind == 'steer_sweep':
        return amplitude * steer_sweep(since, config.simulator.duration - m.steer_start)
    ratio = config.vehicle.steering_ratio
    if kind == 'slowly_increasing_steer':
        return np.radians(SIS_RATE * np.clip(since, 0.0, None)) / ratio
    if kind == 'sine_with_dwell':
        reference = m.swd_reference_angle
        if reference <= 0.0:
            raise ValueError('sine_with_dwell needs its swd_reference_angle: '
                             'fullcar_sim.core.sim.integrator.with_reference_angle finds it')
        return np.radians(m.swd_amplitude * reference) / ratio * sine_with_dwell(since)
    # A path manoeuvre: the kernel's path follower steers (NaN: no input).
    return np.full_like(since, np.nan)


def steer_sweep(since: np.ndarray, length: float) -> np.ndarray:
    """A sine of unit amplitude whose frequency rises linearly over ``length`` (s)
    through :data:`~fullcar_sim.core.config.schema.SWEEP_BAND`, ``since`` (s) from its
    start; zero before."""
    since = np.asarray(since, dtype=float)
    low, high = SWEEP_BAND
    phase = 2.0 * np.pi * (low * since + 0.5 * (high - low) / length * since ** 2)
    return np.where((since >= 0.0) & (since <= length), np.sin(phase), 0.0)


def sine_with_dwell(since: np.ndarray) -> np.ndarray:
    """FMVSS 126's sine with dwell of unit amplitude, ``since`` (s) the time from the
    beginning of steer: 0.7 Hz, three quarters of a period to the second peak,
    0.5 s held there, then back to zero over the last quarter."""
    since = np.asarray(since, dtype=float)
    omega = 2.0 * np.pi * SWD_FREQUENCY
    peak = 0.75 / SWD_FREQUENCY
    back = peak + SWD_DWELL
    return np.select([since < 0.0, since < peak, since < back, since < SWD_DURATION],
                     [0.0, np.sin(omega * since), -1.0, -np.cos(omega * (since - back))], 0.0)


def wheel_torques(manoeuvre: ManoeuvreSection) -> np.ndarray:
    """Torque (N m) on each wheel: ``drive_torque`` on the driven axles."""
    return manoeuvre.drive_torque * axle_mask(manoeuvre.driven_axles).astype(float)


#: FMVSS 126's reference lateral acceleration for A (m/s^2): 0.3 g.
REFERENCE_ACCEL = 0.3 * GRAVITY


def reference_angle(steering_wheel: np.ndarray, lateral_accel: np.ndarray) -> float:
    """FMVSS 126's A (deg): the steering-wheel angle at which a slowly increasing
    steer first reaches 0.3 g, interpolated between the samples; NaN if it never
    does.  The standard fits a regression through repeated tests' noisy data;
    one noise-free simulated run needs none."""
    above = np.nonzero(np.abs(lateral_accel) >= REFERENCE_ACCEL)[0]
    if not above.size or above[0] == 0:
        return math.nan
    k = int(above[0])
    a0, a1 = abs(lateral_accel[k - 1]), abs(lateral_accel[k])
    fraction = (REFERENCE_ACCEL - a0) / (a1 - a0)
    return float(abs(steering_wheel[k - 1]) + fraction * (abs(steering_wheel[k])
                                                          - abs(steering_wheel[k - 1])))
