"""Metrics: the ISO 2631-1 Wk weighting, VDV, and the step-response figures."""

import numpy as np
import pytest

from fullcar_sim.metrics import (METRIC_UNITS, Samples, compute_metrics, step_response,
                                 wk_filter, wk_gain)


@pytest.mark.parametrize('frequency, table_value', [(1.0, 0.482), (6.3, 1.054), (12.5, 0.902)])
def test_wk_matches_the_standards_table(frequency, table_value):
    # ISO 2631-1 Table 3 gives Wk to three digits.
    assert wk_gain(np.array([frequency]))[0] == pytest.approx(table_value, abs=0.0015)


@pytest.mark.parametrize('rate', [100.0, 1000.0])
@pytest.mark.parametrize('frequency', [1.0, 6.3])
def test_discrete_filter_follows_the_analog_weighting(rate, frequency):
    time = np.arange(0, 20.0, 1.0 / rate)
    weighted = wk_filter(np.sin(2 * np.pi * frequency * time), rate)
    amplitude = np.sqrt(2.0) * np.sqrt(np.mean(weighted[len(time) // 2:] ** 2))
    assert amplitude == pytest.approx(wk_gain(np.array([frequency]))[0], rel=0.03)


def make_samples(accel, rate=1000.0, heave=None):
    n = accel.size
    zeros4 = np.zeros((n, 4))
    return Samples(time=np.arange(n) / rate, heave=np.zeros(n) if heave is None else heave,
                   heave_rate=np.zeros(n), body_accel=accel, pitch=np.zeros(n),
                   pitch_rate=np.zeros(n), susp_travel=zeros4, tire_defl=zeros4,
                   tire_load=np.full((n, 4), 3000.0), static_tire_load=np.full(4, 3000.0),
                   motor_travel=zeros4, motor_mounted=np.zeros(4, bool))


def test_vdv_of_a_sine_is_its_fourth_power_integral():
    rate, seconds, frequency, amplitude = 1000.0, 40.0, 6.3, 0.8
    time = np.arange(0, seconds, 1.0 / rate)
    metrics = compute_metrics(make_samples(amplitude * np.sin(2 * np.pi * frequency * time)))
    weighted_amplitude = amplitude * wk_gain(np.array([frequency]))[0]
    assert metrics['vdv'] == pytest.approx(weighted_amplitude * (3 * seconds / 8) ** 0.25,
                                           rel=0.02)
    assert metrics['rms_body_accel'] == pytest.approx(amplitude / np.sqrt(2), rel=1e-3)
    assert metrics['peak_body_accel'] == pytest.approx(amplitude, rel=1e-3)
    assert metrics['min_tire_load_ratio'] == 1.0
    assert metrics['wheel_off_ground_fraction'] == 0.0
    assert set(metrics) == set(METRIC_UNITS) - {'settling_time', 'overshoot'}


def test_step_response_settling_and_overshoot():
    time = np.arange(0, 10.0, 0.001)
    after = np.clip(time - 1.0, 0, None)
    heave = 0.05 * (1 - np.exp(-3 * after) * np.cos(2 * np.pi * after))
    settling, overshoot = step_response(time, heave, 0.05, 1.0)
    # Envelope exp(-3 t) drops below 2 % at t = ln(50)/3 = 1.30 s.
    assert 1.0 < settling < np.log(50) / 3 + 0.01
    peak = (np.pi - np.arctan(3 / (2 * np.pi))) / (2 * np.pi)   # where d(heave)/dt = 0
    expected = -100 * np.exp(-3 * peak) * np.cos(2 * np.pi * peak)
    assert overshoot == pytest.approx(expected, rel=1e-3)
    never = step_response(time, heave * 0.5, 0.05, 1.0)
    assert never[0] == float('inf')
