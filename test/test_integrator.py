"""The integrator: convergence against a tight reference, streaming = whole run."""

import numpy as np
import pytest

from fullcar_sim.core.config.run_config import RunConfig
from fullcar_sim.core.config.schema import ParameterError
from fullcar_sim.core.road.build import road_samples, run_profile
from fullcar_sim.core.sim.integrator import (
    Simulation,
    interpolate_road,
    simulate,
    with_reference_angle,
)
from fullcar_sim.core.sim.reference import reference_states
from fullcar_sim.core.vehicle.model import N_BASE_Q, N_HORIZONTAL


def max_error(changes, physics_rate):
    case = RunConfig.from_values(changes)
    record = simulate(case.replace(physics_rate=physics_rate))
    times, reference = reference_states(case)
    # The rigid passive car: its state is the output row's first columns (the
    # actuator lags, last in the reference's state, are not outputs).
    width = 2 * N_BASE_Q + N_HORIZONTAL
    ours, reference = record.rows[:, :width], reference[:, :width]
    stride = case.road.road_rate // case.simulator.publish_rate
    scale = np.maximum(np.max(np.abs(reference), axis=0), 1e-6)
    return np.max(np.abs(ours - reference[::stride]) / scale)


SMOOTH = dict(profile='sine', sine_amplitude=0.01, sine_wavelength=8.0, speed=15.0,
              manoeuvre='sine_steer', steer_amplitude=0.03, steer_start=0.2,
              duration=1.5, road_rate=250, publish_rate=50)
LIFT_OFF = dict(profile='bump', bump_height=0.12, bump_length=0.6, bump_distance=2.0,
                manoeuvre='step_steer', steer_start=0.1, duration=1.0, road_rate=250,
                publish_rate=50)


def test_converges_at_second_order_on_a_smooth_run():
    errors = [max_error(SMOOTH, rate) for rate in (500, 1000, 2000)]
    assert errors[2] < 1e-4
    assert errors[0] / errors[1] > 3.0 and errors[1] / errors[2] > 3.0


def test_converges_through_lift_off(config):
    record = simulate(config(LIFT_OFF, physics_rate=1000))
    assert np.all(record.off_time > 0)
    errors = [max_error(LIFT_OFF, rate) for rate in (500, 1000, 4000)]
    assert errors[2] < 2e-3
    assert errors[0] > errors[1] > errors[2]


def test_streaming_in_pieces_equals_one_run(config):
    case = config(profile='iso8608', manoeuvre='sine_steer', duration=2.0)
    whole = simulate(case)
    sim = Simulation(case)
    road = road_samples(run_profile(sim.config), sim.config.road, 0, 401, sim.vehicle.wheelbase)
    rows = [sim.advance(road[k:k + 2]).rows for k in range(400)]
    np.testing.assert_array_equal(np.vstack(rows), whole.rows)


def test_interpolation_keeps_the_samples_exactly():
    samples = np.random.default_rng(1).normal(size=(5, 4))
    grid = interpolate_road(samples, 7)
    np.testing.assert_array_equal(grid[::7], samples)
    np.testing.assert_allclose(grid[3], samples[0] + (samples[1] - samples[0]) * 3 / 7)


def test_too_low_physics_rate_is_refused_with_the_rate_needed(config):
    slow = config(physics_rate=100, road_rate=100, publish_rate=100)
    with pytest.raises(ParameterError, match=r'physics_rate=100 is too low.*at least \d+ Hz'):
        Simulation(slow)


def test_refused_update_changes_nothing(config):
    sim = Simulation(config())
    before = sim.discretization
    with pytest.raises(ParameterError, match='static equilibrium'):
        sim.update({'motor_mass': 35.0})
    with pytest.raises(ParameterError, match=r'damping_front=-5.0 is out of range'):
        sim.update({'damping_front': -5.0})
    assert sim.discretization is before
    sim.update({'damping_front': 3000.0})
    assert sim.config.vehicle.damping_front == 3000.0


def test_vehicle_speed_source_follows_the_horizontal_model(config):
    braking = config(profile='sine', road_speed_source='vehicle', drive_torque=-300.0,
                     duration=2.0)
    record = simulate(braking)
    assert record['distance'][-1] < 20.0 * 2.0 - 1.0
    assert record['distance'][-1] > 0.5 * 20.0 * 2.0


def test_the_kernels_matrices_are_contiguous(config):
    # The kernel is compiled for C arrays; a strided view of the matrix
    # exponential made every step about 1.4 times slower.
    d = Simulation(config()).discretization
    matrices = {name: getattr(d, name) for name in ('phi', 'g_road0', 'g_road1', 'g_force0',
                                                    'g_force1', 'a_body', 'b_body', 'packed')}
    assert all(m.flags.c_contiguous for m in matrices.values()), {
        name: m.flags.c_contiguous for name, m in matrices.items()}


def test_a_warm_up_leaves_the_simulation_as_it_was(config):
    params = config(profile='iso8608', duration=1.0)
    road = np.cumsum(np.full((41, 4), 1e-4), axis=0)
    fresh, warmed = Simulation(params), Simulation(params)
    warmed.warm_up()
    assert warmed.step_index == 0 and not np.any(warmed.xv)
    first, second = fresh.advance(road), warmed.advance(road)
    np.testing.assert_array_equal(first.rows, second.rows)
    np.testing.assert_array_equal(first.stamps_ns, second.stamps_ns)


def test_a_change_to_a_sine_with_dwell_finds_its_reference_angle_first(config):
    sim = Simulation(config(manoeuvre='step_steer', speed=22.0, duration=6.0))
    sim.advance(np.zeros((3, 4)))
    sim.update({'manoeuvre': 'sine_with_dwell'})
    found = sim.config.manoeuvre.swd_reference_angle
    alone = with_reference_angle(config(manoeuvre='sine_with_dwell', speed=22.0, duration=6.0))
    assert found > 0.0 and found == alone.manoeuvre.swd_reference_angle
    assert np.all(np.isfinite(sim.advance(np.zeros((3, 4))).rows))
    with pytest.raises(ParameterError, match='needs its swd_reference_angle'):
        Simulation(config(manoeuvre='sine_with_dwell', speed=22.0))
