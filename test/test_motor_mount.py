"""The dynamic-damper motor mount: equivalences, modes, energy, a frequency-domain
check on a random road, and the refusals of bad mount parameters."""

import math

import numpy as np
import pytest
from frequency_domain import matrices, random_road_rms
from scipy import linalg

from fullcar_sim.app.cli import main as cli_main
from fullcar_sim.core.analysis.contract import samples_from_record
from fullcar_sim.core.analysis.metrics import MOTOR_METRICS, compute_metrics
from fullcar_sim.core.config.corners import CORNERS
from fullcar_sim.core.config.run_config import RunConfig
from fullcar_sim.core.config.schema import SPECS, ParameterError
from fullcar_sim.core.explore.batch import sweep_metrics
from fullcar_sim.core.sim.integrator import Simulation, simulate
from fullcar_sim.core.vehicle.model import den_hartog_mount, vehicle_from_config
from fullcar_sim.core.vehicle.modes import modes

DAMPED = {'motor_mass': 30.0, 'motor_mount': 'dynamic_damper'}


def metrics_of(config):
    return compute_metrics(samples_from_record(simulate(config), config))


def relative_difference(a, b):
    scale = np.maximum(np.max(np.abs(a.rows), axis=0), 1e-9)
    return np.max(np.abs(a.rows - b.rows) / scale)


# --- the equivalences --------------------------------------------------------------

def test_a_rigid_motor_is_unsprung_mass_and_a_massless_mount_is_the_standard_car(config):
    road = {'profile': 'iso8608', 'road_class': 'D', 'duration': 5.0}
    rigid = simulate(config(road, motor_mass=30.0))
    heavier_wheels = simulate(config(road, unsprung_mass_front=93.0, unsprung_mass_rear=90.0))
    assert relative_difference(rigid, heavier_wheels) < 1e-9
    standard = simulate(config(road))
    no_motor_body = simulate(config(road, motor_mount='dynamic_damper'))
    assert relative_difference(standard, no_motor_body) < 1e-9
    assert not np.any(no_motor_body.corners('motor_travel'))


def test_a_very_stiff_mount_is_a_rigid_one(config):
    stiff = {'motor_mount_stiffness_front': 1e9, 'motor_mount_stiffness_rear': 1e9,
             'motor_mount_damping_front': 2000.0, 'motor_mount_damping_rear': 2000.0}
    with pytest.raises(ParameterError, match='physics_rate=1000 is too low'):
        Simulation(config(DAMPED, stiff))
    road = {'profile': 'iso8608', 'duration': 10.0, 'physics_rate': 40000}
    hung = metrics_of(config(DAMPED, stiff, road))
    bolted = metrics_of(config(road, motor_mass=30.0))
    for name, value in bolted.items():
        if name in MOTOR_METRICS:
            assert math.isnan(value) and hung[name] < 1e-4, name
        elif name == 'min_tire_load_ratio':
            assert hung[name] == pytest.approx(value, abs=1e-3), name
        else:
            assert hung[name] == pytest.approx(value, rel=1e-3, abs=1e-9, nan_ok=True), name


def test_static_equilibrium_holds_the_motor_on_its_mount(config):
    record = simulate(config(DAMPED, step_height=0.0, duration=1.0))
    assert np.max(np.abs(record.rows[:, :14])) < 1e-12
    np.testing.assert_allclose(record.corners('motor_force'), 30.0 * 9.81, rtol=1e-12)
    np.testing.assert_allclose(record.corners('tire_load').sum(axis=1),
                               (1013.0 + 2 * 63.0 + 2 * 60.0 + 4 * 30.0) * 9.81, rtol=1e-12)


# --- tuning ------------------------------------------------------------------------

def test_the_defaults_are_den_hartogs_tuning_of_a_30_kg_motor(config):
    # The numbers for the front axle: about 51.6 kN/m and 866 N s/m.
    wheel, motor = 63.0, 30.0
    primary = math.sqrt((36297.0 + 200000.0) / wheel)
    ratio = motor / wheel
    assert motor * (primary / (1 + ratio)) ** 2 == pytest.approx(51636.0, rel=1e-4)
    assert 2 * motor * primary * math.sqrt(3 * ratio / (8 * (1 + ratio) ** 3)) == \
        pytest.approx(865.8, rel=1e-4)
    tuned = den_hartog_mount(config(motor_mass=30.0).vehicle)
    for name, value in tuned.items():
        assert SPECS[name].default == pytest.approx(value, rel=1e-4), name


def test_mount_tuning_prints_a_parameter_file_that_runs(config, tmp_path, capsys):
    assert cli_main(['mount-tuning', '-p', 'motor_mass:=40.0']) == 0
    path = tmp_path / 'tuned.yaml'
    path.write_text(capsys.readouterr().out)
    tuned = RunConfig.load([path])
    assert tuned.vehicle.motor_mount == 'dynamic_damper' and tuned.vehicle.motor_mass == 40.0
    expected = den_hartog_mount(config(motor_mass=40.0).vehicle)
    for name, value in expected.items():
        assert tuned.value(name) == pytest.approx(value, abs=0.05)
    assert cli_main(['mount-tuning']) == 2
    assert 'motor_mass=0.0' in capsys.readouterr().err


# --- modes -------------------------------------------------------------------------

def test_modes_match_an_independent_eigen_analysis_and_the_wheel_modes_split(config):
    p = config(DAMPED, damping_front=0.0, damping_rear=0.0, motor_mount_damping_front=0.0,
               motor_mount_damping_rear=0.0)
    mass, _, stiffness, _ = matrices(p)
    expected = np.sqrt(linalg.eigh(stiffness, mass, eigvals_only=True)) / (2 * np.pi)
    found = modes(p)
    np.testing.assert_allclose([m.frequency for m in found], expected, rtol=1e-9)
    assert all(m.damping_ratio == 0.0 for m in found)
    rigid = {m.name: m.frequency for m in modes(config(motor_mass=30.0, damping_front=0.0,
                                                       damping_rear=0.0))}
    for axle, spring in (('front', 'motor_mount_stiffness_front'),
                         ('rear', 'motor_mount_stiffness_rear')):
        tuned = math.sqrt(p.value(spring) / 30.0) / (2 * np.pi)
        for motion, motor in (('hop', 'in phase'), ('tramp', 'anti-phase')):
            wheel = [m for m in found if m.name == f'{axle} wheel {motion}']
            absorber = [m for m in found if m.name == f'{axle} motor {motor}']
            assert len(wheel) == len(absorber) == 1
            assert absorber[0].frequency < tuned < wheel[0].frequency
            # the rigid car's single wheel mode lies between the two
            assert absorber[0].frequency < rigid[f'{axle} wheel {motion}'] < wheel[0].frequency
            assert wheel[0].shares[f'{axle} wheel {motion}'] > 0.5
            assert absorber[0].shares[f'{axle} motor {motor}'] > 0.5


def test_modes_command_prints_every_mode(config, capsys):
    assert cli_main(['modes', '-p', 'motor_mass:=30.0', '-p', "motor_mount:=dynamic_damper"]) == 0
    table = capsys.readouterr().out
    assert table.count('\n') == 2 + len(modes(config(DAMPED)))
    assert 'front motor in phase' in table and 'damping ratio' in table


# --- energy ------------------------------------------------------------------------

def energy_of(record, config):
    """Kinetic plus elastic energy (J) from the output columns alone."""
    p = config.to_values()

    def axle(name):
        return np.array([p[f'{name}_front']] * 2 + [p[f'{name}_rear']] * 2)
    wheel_rate = record.corners('wheel_rate')
    motor_rate = wheel_rate - record.corners('motor_travel_rate')
    kinetic = 0.5 * (p['sprung_mass'] * record['heave_rate'] ** 2
                     + p['roll_inertia'] * record['roll_rate'] ** 2
                     + p['pitch_inertia'] * record['pitch_rate'] ** 2
                     + (axle('unsprung_mass') * wheel_rate ** 2).sum(axis=1)
                     + (p['motor_mass'] * motor_rate ** 2).sum(axis=1))
    elastic = 0.5 * ((axle('spring_rate') * record.corners('susp_travel') ** 2).sum(axis=1)
                     + (axle('tire_stiffness') * record.corners('tire_defl') ** 2).sum(axis=1)
                     + (axle('motor_mount_stiffness')
                        * record.corners('motor_travel') ** 2).sum(axis=1))
    return kinetic + elastic


@pytest.mark.parametrize('damped', [False, True])
def test_free_vibration_never_gains_energy(config, damped):
    mount_damping = 865.8 if damped else 0.0
    p = config(DAMPED, publish_rate=1000, damping_front=0.0, damping_rear=0.0,
               motor_mount_damping_front=mount_damping, motor_mount_damping_rear=mount_damping)
    sim = Simulation(p)
    n_q = sim.vehicle.layout.n_q
    sim.xv[0], sim.xv[2] = 0.02, 0.01
    sim.xv[n_q + 3] = 0.3                       # front-left wheel moving up
    sim.xv[n_q + sim.vehicle.layout.motor_coordinate(3)] = -0.4   # rear-right motor down
    record = sim.advance(np.zeros((3 * p.road.road_rate + 1, 4)))
    assert np.all(record.corners('tire_load') > 0.0)
    energy = energy_of(record, p)
    assert energy[0] > 1.0
    if damped:
        assert np.all(np.diff(energy) <= 1e-12 * energy[0])
        assert energy[-1] < 0.9 * energy[0]
    else:
        np.testing.assert_allclose(energy, energy[0], rtol=1e-9)


# --- a random road against the frequency domain ---------------------------------------

def test_the_damped_car_on_a_random_road_agrees_with_the_frequency_domain(config):
    p = config(DAMPED, profile='iso8608', road_class='C', speed=20.0, duration=200.0)
    expected = random_road_rms(p)
    found = metrics_of(p)
    assert found['wheel_off_ground_fraction'] < 1e-3   # the linear model applies
    assert found['rms_body_accel_wk'] == pytest.approx(expected['wk'], rel=0.05)
    assert found['rms_dyn_tire_load_front'] == pytest.approx(expected['front'], rel=0.05)
    assert found['rms_dyn_tire_load_rear'] == pytest.approx(expected['rear'], rel=0.05)


# --- what is published and measured -------------------------------------------------

def test_motor_travel_metrics_exist_only_where_motors_hang(config):
    front_only = metrics_of(config(DAMPED, motor_axles='front', profile='iso8608',
                                   duration=5.0))
    assert front_only['rms_motor_travel_front'] > 0.0
    assert front_only['peak_motor_travel_front'] >= front_only['rms_motor_travel_front']
    assert math.isnan(front_only['rms_motor_travel_rear'])
    rigid = metrics_of(config(motor_mass=30.0, duration=2.0))
    assert all(math.isnan(rigid[name]) for name in MOTOR_METRICS)


def test_a_sweep_of_motor_mass_from_zero_mixes_layouts(config):
    base = {**DAMPED, 'profile': 'iso8608', 'duration': 5.0}
    masses = [0.0, 30.0, 0.0, 45.0]
    swept = sweep_metrics([config(base, motor_mass=m) for m in masses])
    for mass, metrics in zip(masses, swept, strict=True):
        alone = metrics_of(config(base, motor_mass=mass))
        for name, value in alone.items():
            assert metrics[name] == pytest.approx(value, rel=1e-7, abs=1e-12, nan_ok=True), name
    assert math.isnan(swept[0]['rms_motor_travel_front'])
    assert swept[3]['rms_motor_travel_front'] > 0.0


def test_the_mount_force_carries_the_motor(config):
    record = simulate(config(DAMPED, profile='bump', duration=2.0, publish_rate=1000))
    force = record.corners('motor_force')
    travel = record.corners('motor_travel')
    rate = record.corners('motor_travel_rate')
    np.testing.assert_allclose(force, 30.0 * 9.81 + np.array([51636.0] * 2 + [48804.0] * 2)
                               * travel + np.array([865.8] * 2 + [855.6] * 2) * rate,
                               rtol=1e-12)
    # m a = F_mount - m g for the motor body, from the motor's own velocity
    motor_rate = record.corners('wheel_rate') - rate
    accel = np.gradient(motor_rate, record.time, axis=0)
    np.testing.assert_allclose(30.0 * accel[5:-5], (force - 30.0 * 9.81)[5:-5], atol=5.0)


# --- reliability -----------------------------------------------------------------------

@pytest.mark.parametrize('name,value', [
    ('motor_mount_stiffness_front', 0.0), ('motor_mount_stiffness_rear', -1000.0),
    ('motor_mount_damping_front', -1.0), ('motor_mount', 'bolted')])
def test_bad_mount_values_are_refused_with_their_range(config, name, value):
    with pytest.raises(ParameterError) as error:
        config(DAMPED, {name: value})
    text = str(error.value)
    assert name in text and repr(value) in text and SPECS[name].range_text() in text


def test_the_mount_may_change_its_damping_during_a_run_but_nothing_else(config):
    sim = Simulation(config(DAMPED, profile='iso8608'))
    road = np.zeros((21, 4))
    sim.advance(road)
    state = sim.xv.copy()
    for change in ({'motor_mount': 'rigid'}, {'motor_mount_stiffness_front': 40000.0}):
        with pytest.raises(ParameterError, match='defines the static equilibrium'):
            sim.update(change)
        assert sim.config.vehicle.motor_mount == 'dynamic_damper'
        np.testing.assert_array_equal(sim.xv, state)
    with pytest.raises(ParameterError, match='motor_mount_damping_rear'):
        sim.update({'motor_mount_damping_rear': -5.0})
    sim.update({'motor_mount_damping_front': 1200.0})
    assert sim.vehicle.mount_damping[0] == 1200.0
    assert sim.advance(road).rows.shape[0] == 10


def test_the_corner_names_of_motor_travel_follow_the_axles(config):
    rear = vehicle_from_config(config(DAMPED, motor_axles='rear'))
    assert [CORNERS[i] for i in rear.layout.motors] == ['rear_left', 'rear_right']
    assert rear.layout.n_xv == 18
