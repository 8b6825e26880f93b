"""Suspension control: the built-in laws in the compiled step, checked against the
passive car, against their own definitions at every sample, and on a random road
against an independent frequency-domain model."""

import numpy as np
import pytest
from frequency_domain import random_road_rms

from fullcar_sim.core.analysis.contract import samples_from_record
from fullcar_sim.core.analysis.metrics import compute_metrics
from fullcar_sim.core.config.schema import ParameterError, validate
from fullcar_sim.core.explore.batch import sweep_metrics
from fullcar_sim.core.sim.integrator import Simulation, simulate

ROUGH = {'profile': 'iso8608', 'road_class': 'D', 'duration': 5.0, 'motor_mass': 30.0}
SEMI_ACTIVE = ('skyhook', 'groundhook')


def metrics_of(values):
    return compute_metrics(samples_from_record(simulate(values), values))


def same_outputs(a, b, skip=('actuator_force', 'damper_coefficient')):
    from fullcar_sim.core.vehicle.model import OUTPUT_FIELDS
    keep = [i for i, name in enumerate(OUTPUT_FIELDS) if not name.startswith(skip)]
    scale = np.maximum(np.max(np.abs(a.rows[:, keep]), axis=0), 1e-9)
    return np.max(np.abs(a.rows[:, keep] - b.rows[:, keep]) / scale)


def test_active_skyhook_without_gain_is_the_passive_car(config):
    passive = simulate(config(**ROUGH))
    silent = simulate(config(**ROUGH, suspension_control='active_skyhook', skyhook_damping=0.0))
    assert same_outputs(passive, silent) < 1e-9
    assert not np.any(silent.corners('actuator_force'))


@pytest.mark.parametrize('law', SEMI_ACTIVE)
def test_a_semi_active_law_without_gain_is_a_passive_damper_at_its_lowest(config, law):
    gains = {'skyhook_damping': 0.0, 'groundhook_damping': 0.0}
    controlled = simulate(config(**ROUGH, suspension_control=law, **gains))
    lowest = simulate(config(**ROUGH, damping_front=1500.0, damping_rear=1100.0))
    assert same_outputs(controlled, lowest) < 1e-9
    np.testing.assert_allclose(controlled.corners('damper_coefficient'),
                               np.broadcast_to([1500.0, 1500.0, 1100.0, 1100.0],
                                               (controlled.rows.shape[0], 4)))


@pytest.mark.parametrize('law', SEMI_ACTIVE)
@pytest.mark.parametrize('lag', [0.0, 0.01])
def test_a_semi_active_damper_only_dissipates_within_its_bounds(config, law, lag):
    record = simulate(config(**ROUGH, suspension_control=law, actuator_time_constant=lag,
                             publish_rate=1000))
    force, rate = record.corners('actuator_force'), record.corners('susp_rate')
    coefficient = record.corners('damper_coefficient')
    assert np.all(force * rate >= 0.0)
    np.testing.assert_allclose(force, coefficient * rate, rtol=1e-12, atol=1e-9)
    low, high = np.array([1500.0, 1500.0, 1100.0, 1100.0]), np.array([6000.0] * 2 + [4500.0] * 2)
    assert np.all(coefficient >= low - 1e-9) and np.all(coefficient <= high + 1e-9)
    # the law is at work: the coefficient reaches both bounds on this road
    assert np.any(np.isclose(coefficient, low)) and np.any(coefficient > 0.9 * high)
    metrics = metrics_of(config(**ROUGH, suspension_control=law, actuator_time_constant=lag))
    assert metrics['actuator_energy'] == 0.0 and metrics['rms_actuator_force_front'] > 0.0


def test_the_skyhook_law_asks_for_minus_gain_times_body_velocity_where_it_can(config):
    record = simulate(config(**ROUGH, suspension_control='skyhook', publish_rate=1000))
    x = np.array([1.15, 1.15, -1.65, -1.65])
    y = np.array([0.541, -0.541, 0.541, -0.541])
    body = (record['heave_rate'][:, None] + y * record['roll_rate'][:, None]
            - x * record['pitch_rate'][:, None])
    rate = record.corners('susp_rate')
    wanted = -4000.0 * body
    low, high = np.array([1500.0, 1500.0, 1100.0, 1100.0]), np.array([6000.0] * 2 + [4500.0] * 2)
    inside = (body * rate < 0) & (np.abs(wanted) > low * np.abs(rate) * 1.01) & (
        np.abs(wanted) < high * np.abs(rate) * 0.99)
    assert inside.sum() > 100
    np.testing.assert_allclose(record.corners('actuator_force')[inside], wanted[inside],
                               rtol=1e-9)


def test_the_active_force_is_limited_and_puts_energy_in(config):
    record = simulate(config(**ROUGH, suspension_control='active_skyhook',
                             actuator_force_limit=300.0))
    force = record.corners('actuator_force')
    assert np.max(np.abs(force)) == pytest.approx(300.0)
    metrics = metrics_of(config(**ROUGH, suspension_control='active_skyhook'))
    assert metrics['actuator_energy'] > 0.0
    assert metrics['actuator_power_mean'] == pytest.approx(metrics['actuator_energy'] / 5.0,
                                                           rel=0.01)


def test_the_corner_force_includes_the_controlled_force(config):
    record = simulate(config(**ROUGH, suspension_control='active_skyhook'))
    static = np.array([1.65, 1.65, 1.15, 1.15]) * 1013.0 * 9.81 / (2 * 2.8)
    spring = np.array([36297.0] * 2 + [19620.0] * 2) * record.corners('susp_travel')
    damper = np.array([3924.0] * 2 + [2943.0] * 2) * record.corners('susp_rate')
    np.testing.assert_allclose(record.corners('susp_force'),
                               static + spring + damper + record.corners('actuator_force'),
                               rtol=1e-9)


def test_active_skyhook_on_a_random_road_agrees_with_the_frequency_domain(config):
    p = config(profile='iso8608', road_class='C', duration=200.0, motor_mass=30.0,
               suspension_control='active_skyhook', actuator_force_limit=1e6)
    expected = random_road_rms(p)
    found = metrics_of(p)
    assert found['wheel_off_ground_fraction'] < 0.01   # nearly linear: rare lift-off
    assert found['rms_body_accel_wk'] == pytest.approx(expected['wk'], rel=0.05)
    assert found['rms_dyn_tire_load_front'] == pytest.approx(expected['front'], rel=0.05)
    assert found['rms_dyn_tire_load_rear'] == pytest.approx(expected['rear'], rel=0.05)


def test_stability_counts_the_strongest_damper_a_law_can_reach(config):
    with pytest.raises(ParameterError, match='physics_rate=1000 is too low'):
        Simulation(config(suspension_control='skyhook', damping_max_front=60000.0))
    Simulation(config(suspension_control='skyhook', damping_max_front=60000.0,
                      physics_rate=10000))
    with pytest.raises(ParameterError, match=r'actuator_time_constant=0.001 is shorter than 2 '
                                             r'physics steps \(allowed: 0, or \[0.002, 10\] s'):
        validate({'actuator_time_constant': 0.001})
    with pytest.raises(ParameterError, match='damping_min_rear=5000.0 is above damping_max_rear'):
        validate({'damping_min_rear': 5000.0})


def test_gains_and_bounds_change_at_run_time_but_not_the_law(config):
    sim = Simulation(config(**ROUGH, suspension_control='skyhook'))
    sim.advance(np.zeros((21, 4)))
    with pytest.raises(ParameterError, match='suspension_control cannot change during a run'):
        sim.update({'suspension_control': 'groundhook'})
    sim.update({'skyhook_damping': 8000.0, 'damping_max_front': 7000.0})
    assert sim.vehicle.skyhook_gain == 8000.0 and sim.vehicle.damping_max[0] == 7000.0
    with pytest.raises(ParameterError, match='damping_min_front=9000.0 is above'):
        sim.update({'damping_min_front': 9000.0})
    assert sim.vehicle.damping_min[0] == 1500.0


def test_a_sweep_of_a_gain_runs_the_law_in_the_kernel(config):
    base = config(ROUGH, suspension_control='skyhook')
    gains = [0.0, 4000.0, 8000.0]
    swept = sweep_metrics([base.replace(skyhook_damping=g) for g in gains])
    for gain, metrics in zip(gains, swept, strict=True):
        alone = metrics_of(base.replace(skyhook_damping=gain))
        for name, value in alone.items():
            assert metrics[name] == pytest.approx(value, rel=1e-9, abs=1e-12,
                                                  nan_ok=True), name
    # the gain matters: the sky-hooked body pitches less
    assert swept[2]['rms_pitch'] < 0.9 * swept[0]['rms_pitch']


@pytest.mark.ros
def test_a_built_in_law_through_the_nodes_gives_the_core_samples(config, tmp_path):
    pytest.importorskip('rclpy')
    from test_pipeline import assert_same_as_core

    from fullcar_sim.app.runner import run_pipeline
    from fullcar_sim.io.bags import read_run
    from fullcar_sim.io.results import read_samples
    p = config(profile='iso8608', duration=2.0, real_time_factor=0.0, motor_mass=30.0,
               suspension_control='skyhook', actuator_time_constant=0.01)
    result = run_pipeline(p.to_values(), tmp_path / 'run', record=tmp_path / 'bag', timeout=240)
    assert result['complete'] and result['metrics']['rms_actuator_force_front'] > 0.0
    samples = read_samples(tmp_path / 'run', p)
    assert_same_as_core(samples, p.to_values())
    recorded = read_run(tmp_path / 'bag')
    assert recorded.counts['suspension/actuator'] == 201
