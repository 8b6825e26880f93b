"""Physics of the core, without ROS: equilibrium, steps, symmetry, modes, energy."""

import numpy as np
import pytest

from fullcar_sim.core.sim.integrator import Simulation, simulate
from fullcar_sim.core.vehicle.model import GRAVITY, N_BASE_Q, vehicle_from_config


def test_static_equilibrium_stays_put(config):
    record = simulate(config(profile='step', step_height=0.0, duration=2.0))
    state = record.rows[:, :2 * N_BASE_Q]
    assert np.max(np.abs(state)) < 1e-12
    loads = record.corners('tire_load')
    vehicle = vehicle_from_config(config())
    np.testing.assert_allclose(loads, np.broadcast_to(vehicle.static_tire_load, loads.shape),
                               rtol=1e-12)


def test_static_loads_carry_the_whole_weight(config):
    vehicle = vehicle_from_config(config(motor_mass=30.0))
    assert vehicle.static_tire_load.sum() == pytest.approx(vehicle.total_mass * GRAVITY)
    # Moments about the CG balance: front load x L_f = rear load x L_r (sprung part).
    springs = vehicle.static_spring_force
    assert springs[:2].sum() * 1.15 == pytest.approx(springs[2:].sum() * 1.65)


def test_steady_state_after_step_equals_step(config):
    height = 0.04
    record = simulate(config(profile='step', step_height=height, duration=6.0))
    last = record.rows[-1]
    for name in ('heave', 'wheel_front_left', 'wheel_rear_right'):
        assert record[name][-1] == pytest.approx(height, abs=1e-6)
    assert abs(record['pitch'][-1]) < 1e-6
    np.testing.assert_allclose(record.corners('susp_travel')[-1], 0.0, atol=1e-6)
    assert last is not None


def test_symmetric_input_gives_zero_roll(config):
    record = simulate(config(profile='bump', bump_height=0.08, duration=3.0))
    assert np.max(np.abs(record['pitch'])) > 1e-3
    assert np.max(np.abs(record['roll'])) < 1e-12
    assert np.max(np.abs(record['yaw_rate'])) < 1e-12


def test_one_sided_input_rolls_the_body_the_right_way(config):
    record = simulate(config(profile='iso8608', tracks_correlated=False, duration=3.0))
    assert np.max(np.abs(record['roll'])) > 1e-4


def quarter_car_frequencies(sprung, unsprung, spring, tire):
    stiffness = np.array([[spring, -spring], [-spring, spring + tire]])
    mass = np.array([sprung, unsprung])
    scaled = stiffness / np.sqrt(np.outer(mass, mass))
    return np.sqrt(np.sort(np.linalg.eigvalsh(scaled))) / (2 * np.pi)


def test_natural_frequencies_match_quarter_cars_when_decoupled(config):
    # With pitch inertia m*lf*lr (dynamic index 1) the symmetric (heave and
    # pitch) motions split exactly into a front and a rear quarter car; roll
    # and the antisymmetric wheel hops are the other three modes.
    base = config()
    lf, lr = base.vehicle.cg_to_front_axle, base.vehicle.cg_to_rear_axle
    m = base.vehicle.sprung_mass
    vehicle = vehicle_from_config(config(pitch_inertia=m * lf * lr))
    got = vehicle.natural_frequencies()
    for axle, share in (('front', lr / (lf + lr)), ('rear', lf / (lf + lr))):
        for expected in quarter_car_frequencies(
                m * share / 2, base.value(f'unsprung_mass_{axle}'),
                base.value(f'spring_rate_{axle}'), base.value(f'tire_stiffness_{axle}')):
            assert np.min(np.abs(got - expected)) < 1e-9 * expected


def test_default_body_and_wheel_modes_lie_in_the_quarter_car_bands(config):
    base = config().vehicle
    vehicle = vehicle_from_config(config())
    lf, lr = base.cg_to_front_axle, base.cg_to_rear_axle
    front = quarter_car_frequencies(base.sprung_mass * lr / (lf + lr) / 2,
                                    base.unsprung_mass_front, base.spring_rate_front,
                                    base.tire_stiffness_front)
    rear = quarter_car_frequencies(base.sprung_mass * lf / (lf + lr) / 2,
                                   base.unsprung_mass_rear, base.spring_rate_rear,
                                   base.tire_stiffness_rear)
    frequencies = vehicle.natural_frequencies()
    body, wheels = frequencies[:3], frequencies[3:]
    assert np.all(body < min(front[1], rear[1]) / 3)
    np.testing.assert_allclose(np.sort(wheels), np.repeat(np.sort([front[1], rear[1]]), 2),
                               rtol=0.05)


def run_free(config, changes, seconds=3.0):
    sim = Simulation(config(changes, publish_rate=1000))
    sim.xv[0] = 0.02
    sim.xv[2] = 0.01
    sim.xv[N_BASE_Q + 1] = 0.05
    road = np.zeros((int(seconds * sim.config.road.road_rate) + 1, 4))
    record = sim.advance(road)
    energy = [sim.vehicle.energy(row[:2 * N_BASE_Q], np.zeros(4)) for row in record.rows]
    return np.array(energy)


def test_energy_is_conserved_without_damping(config):
    energy = run_free(config, {'damping_front': 0.0, 'damping_rear': 0.0, 'tire_damping': 0.0})
    assert energy[0] > 1.0
    np.testing.assert_allclose(energy, energy[0], rtol=1e-9)


def test_energy_decays_with_damping(config):
    energy = run_free(config, {})
    assert np.all(np.diff(energy) <= 1e-12 * energy[0])
    assert energy[-1] < 1e-3 * energy[0]


def test_big_bump_lifts_a_wheel_and_the_tire_never_pulls(config):
    record = simulate(config(profile='bump', bump_height=0.15, bump_length=0.5, duration=3.0,
                             publish_rate=1000))
    loads = record.corners('tire_load')
    assert np.min(loads) == 0.0
    assert np.all(loads >= 0.0)
    assert np.all(record.off_time > 0.0)
    # Off the road, the tire deflection is below its static value by more than
    # the static load's deflection: the wheel really is in the air.
    static = vehicle_from_config(config()).static_tire_load
    airborne = loads == 0.0
    defl = record.corners('tire_defl')
    assert np.all(defl[airborne] <= -(static / 200000.0)[None, :].repeat(len(defl), 0)[airborne]
                  + 1e-12)


def test_left_step_steer_turns_left_and_loads_the_outer_wheels(config):
    record = simulate(config(profile='step', step_height=0.0, manoeuvre='step_steer',
                             steer_amplitude=0.03, steer_start=0.5, duration=4.0))
    assert record['yaw_rate'][-1] > 0.05
    assert record['ay'][-1] > 1.0
    loads = record.corners('tire_load')[-1]
    assert loads[1] > loads[0] and loads[3] > loads[2]     # right (outer) side heavier
    assert record['roll'][-1] > 0.0       # REP-103: +roll lifts the left (inner) side


def test_braking_pitches_nose_down_and_moves_load_forward(config):
    record = simulate(config(profile='step', step_height=0.0, drive_torque=-400.0,
                             duration=2.0))
    assert record['vx'][-1] < record['vx'][0]
    assert record['ax'][-1] < -1.0
    assert record['pitch'][-1] > 0.0                          # REP-103: nose down is +pitch
    loads = record.corners('tire_load')[-1]
    static = vehicle_from_config(config()).static_tire_load
    assert loads[0] > static[0] and loads[2] < static[2]


def test_motor_mass_adds_to_the_chosen_axles_only(config):
    front = vehicle_from_config(config(motor_mass=30.0, motor_axles='front'))
    assert front.unsprung_mass.tolist() == [93.0, 93.0, 60.0, 60.0]
    rear = vehicle_from_config(config(motor_mass=30.0, motor_axles='rear'))
    assert rear.unsprung_mass.tolist() == [63.0, 63.0, 90.0, 90.0]
