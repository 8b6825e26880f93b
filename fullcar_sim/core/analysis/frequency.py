"""Frequency responses of the linear model, and its response to an ISO 8608 road.

:func:`frequency_response` evaluates ``H(jw) = C (jw I - A)^-1 B + D`` of the
named state space (:mod:`fullcar_sim.core.vehicle.statespace`) for a road input that
excites the car in one of four ways (:data:`INPUTS`), per unit road height:

- ``heave``: all four wheels in phase;
- ``pitch``: one track at the car's ``speed`` under both sides, so that the
  rear wheels see the front's input delayed by wheelbase / speed, as on a road;
- ``roll``: the left wheels against the right;
- ``corner``: the front-left wheel alone.

The road rate input is the height's derivative, ``jw`` times it.

:func:`iso8608_rms` integrates the output spectra on the car's ISO 8608 road
into the RMS values of :func:`fullcar_sim.core.analysis.metrics.compute_metrics`, by
the same names, in milliseconds where a 20 s time-domain realisation scatters
by several percent.  It counts what the simulator's road has:

- the road model's band (:data:`fullcar_sim.core.road.profiles.ISO8608_BAND`): no
  content outside it;
- independent left and right tracks (coherence 0), or one track on both
  sides with ``tracks_correlated``; the rear wheels follow the front ones;
- the samples at ``road_rate`` and the straight lines the simulator draws
  between them: the sampled spectrum's images at multiples of the road rate,
  weighted by the hold's ``sinc^4``.

It leaves out what a linear model cannot have: a tire that leaves the road.
No ROS.
"""

from __future__ import annotations

import math
from typing import Mapping, Optional, Sequence

import numpy as np

from ..config.corners import CORNERS
from ..config.run_config import RunConfig
from ..road.profiles import ISO8608_BAND, iso8608_psd
from ..vehicle.model import vehicle_from_config
from ..vehicle.statespace import StateSpace, state_space

#: The road inputs, by what they excite.
INPUTS = ('heave', 'pitch', 'roll', 'corner')
#: The frequencies of :func:`frequency_response` unless given (Hz): log-spaced.
DEFAULT_BAND = (0.1, 30.0)
#: Images of the sampled road counted on either side of the base band.
ROAD_IMAGES = 3
#: Points of the spectral integration in the base band and in each image band
#: (log-spaced in road frequency); the images carry little (sinc^4 of the hold).
INTEGRATION_POINTS = (2000, 200)


def road_shape(kind: str, frequency: np.ndarray, delay: float) -> np.ndarray:
    """The road height under each corner (n, 4) per unit input at ``frequency`` (Hz)
    for the input ``kind``; ``delay`` (s) is the wheelbase over the speed."""
    if kind not in INPUTS:
        raise ValueError(f'input {kind!r} is not one of {", ".join(INPUTS)}')
    ones = np.ones_like(np.asarray(frequency, float), dtype=complex)
    rear = np.exp(-2j * np.pi * frequency * delay) if kind == 'pitch' else ones
    columns = {'heave': (ones, ones, ones, ones), 'pitch': (ones, ones, rear, rear),
               'roll': (ones, -ones, ones, -ones), 'corner': (ones, 0 * ones, 0 * ones, 0 * ones)}
    return np.column_stack(columns[kind])


def corner_responses(model: StateSpace, frequency: np.ndarray) -> np.ndarray:
    """Every output's response (n, outputs, 4) to a unit road height under each
    corner alone, its rate following it."""
    omega = 2.0 * np.pi * np.asarray(frequency, float)
    s = 1j * omega[:, None, None]
    n_x = model.a.shape[0]
    forcing = model.b[:, :4] + s * model.b[:, 4:8]                     # (n, n_x, 4)
    states = np.linalg.solve(s * np.eye(n_x) - model.a, forcing)
    return model.c @ states + model.d[:, :4] + s * model.d[:, 4:8]


def frequency_response(config: RunConfig, kind: str,
                       frequency: np.ndarray) -> dict[str, np.ndarray]:
    """Each output's complex response to the road input ``kind`` per metre of road
    height, at ``frequency`` (Hz), for the car of ``config``; with
    ``body_accel_wk``, the body acceleration weighted by ISO 2631-1 Wk."""
    from .metrics import wk_response  # here: metrics brings numba (handling, kernel)
    model = state_space(config)
    frequency = np.asarray(frequency, float)
    delay = vehicle_from_config(config).wheelbase / config.road.speed
    responses = np.einsum('nok,nk->no', corner_responses(model, frequency),
                          road_shape(kind, frequency, delay))
    result = {name: responses[:, k] for k, name in enumerate(model.outputs)}
    result['body_accel_wk'] = result['body_accel'] * wk_response(frequency)
    return result


def _image_bands(image: int, rate: float, low: float, high: float
                 ) -> list[tuple[float, float, float]]:
    """``(sign, start, stop)``: the road frequencies ``f' = sign * r``, ``r`` in
    ``[start, stop]`` within the band ``[low, high]``, whose image
    ``f = image * rate + f'`` is a positive frequency."""
    bands = []
    start = max(low, -image * rate)
    if high > start:
        bands.append((1.0, start, high))
    stop = min(high, image * rate)
    if stop > low:
        bands.append((-1.0, low, stop))
    return bands


def iso8608_rms(config: RunConfig, images: int = ROAD_IMAGES,
                points: tuple[int, int] = INTEGRATION_POINTS) -> dict[str, Optional[float]]:
    """The RMS metrics of the car of ``config`` on its ISO 8608 road at
    ``speed`` (see the module for what is counted); None where a metric does not
    apply (the motor travel of an axle without damper-mounted motors)."""
    from .metrics import wk_response  # here: metrics brings numba (handling, kernel)
    model = state_space(config)
    road = config.road
    speed, rate = road.speed, float(road.road_rate)
    delay = vehicle_from_config(config).wheelbase / speed
    low, high = (n * speed for n in ISO8608_BAND)
    wanted = ['body_accel', 'pitch', 'pitch_rate'] + [
        name for name in model.outputs if name.startswith(
            ('susp_travel_', 'tire_defl_', 'dyn_tire_load_', 'motor_travel_', 'actuator_force_'))]
    rows = [model.index('outputs', name) for name in wanted]
    variance = {name: 0.0 for name in wanted + ['body_accel_wk']}
    for image in range(-images, images + 1):
        for sign, start, stop in _image_bands(image, rate, low, high):
            road_frequency = np.geomspace(start, stop, points[image != 0])   # |f - image rate|
            frequency = image * rate + sign * road_frequency
            response = corner_responses(model, frequency)[:, rows, :]
            # The rear wheels see the road of the front ones, later: the
            # delay of the continuous road, before sampling.
            late = np.exp(-2j * np.pi * sign * road_frequency * delay)[:, None]
            if road.tracks_correlated:
                power = np.abs(response[..., :2].sum(axis=2)
                               + response[..., 2:].sum(axis=2) * late) ** 2
            else:
                power = (np.abs(response[..., 0] + response[..., 2] * late) ** 2
                         + np.abs(response[..., 1] + response[..., 3] * late) ** 2)
            two_sided = iso8608_psd(road_frequency / speed, road.road_class) / (
                2.0 * speed)
            weight = two_sided * np.sinc(frequency / rate) ** 4
            # Twice the positive frequencies: the images of -image mirror these.
            step = np.abs(np.diff(frequency))
            for k, name in enumerate(wanted):
                variance[name] += 2.0 * _integral(power[:, k] * weight, step)
            accel = power[:, wanted.index('body_accel')]
            variance['body_accel_wk'] += 2.0 * _integral(
                accel * np.abs(wk_response(frequency)) ** 2 * weight, step)
    return _metrics(config, variance)


def _integral(values: np.ndarray, step: np.ndarray) -> float:
    return float(np.sum(0.5 * (values[1:] + values[:-1]) * step))


def _metrics(config: RunConfig, variance: Mapping[str, float]
             ) -> dict[str, Optional[float]]:
    """The metrics' names and values from each output's variance."""
    static = vehicle_from_config(config).static_tire_load
    metrics: dict[str, Optional[float]] = {
        'rms_body_accel': math.sqrt(variance['body_accel']),
        'rms_body_accel_wk': math.sqrt(variance['body_accel_wk']),
        'rms_pitch': math.sqrt(variance['pitch']),
        'rms_pitch_rate': math.sqrt(variance['pitch_rate'])}
    for axle, corners in (('front', CORNERS[:2]), ('rear', CORNERS[2:])):
        for output, metric in (('susp_travel', 'rms_susp_travel'), ('tire_defl', 'rms_tire_defl'),
                               ('dyn_tire_load', 'rms_dyn_tire_load'),
                               ('motor_travel', 'rms_motor_travel'),
                               ('actuator_force', 'rms_actuator_force')):
            names = [f'{output}_{c}' for c in corners]
            present = [variance[n] for n in names if n in variance]
            metrics[f'{metric}_{axle}'] = (math.sqrt(sum(present) / len(present)) if present
                                          else 0.0 if output == 'actuator_force' else None)
        ratio = [variance[f'dyn_tire_load_{c}'] / static[CORNERS.index(c)] ** 2 for c in corners]
        metrics[f'dyn_load_coefficient_{axle}'] = math.sqrt(sum(ratio) / 2.0)
    return metrics


def log_frequencies(band: Sequence[float] = DEFAULT_BAND, count: int = 500) -> np.ndarray:
    """``count`` log-spaced frequencies (Hz) over ``band``."""
    return np.geomspace(float(band[0]), float(band[1]), int(count))
