"""An external suspension controller: the timing rule and the checks of its commands
(no ROS), and any ROS node as the controller, in lockstep and deterministic."""

from pathlib import Path

import numpy as np
import pytest

from fullcar_sim.core.config.schema import ParameterError
from fullcar_sim.core.sim.commands import CommandInput, ControllerLink, schedule
from fullcar_sim.core.sim.controllers import (
    design_state,
    example_controller,
    lqr_controller,
    observation_from_row,
    skyhook_controller,
)
from fullcar_sim.core.sim.integrator import simulate
from fullcar_sim.core.vehicle.lqr import delayed_lqr_gain, lqr_gain
from fullcar_sim.core.vehicle.model import COL, vehicle_from_config
from fullcar_sim.io.results import SAMPLE_FIELDS

CORNERS = ('front_left', 'front_right', 'rear_left', 'rear_right')
#: Where a collected sample holds the four actuator forces.
ACTUATOR_COLUMNS = [i for i, name in enumerate(SAMPLE_FIELDS)
                    if name.startswith('actuator_force')]
EXTERNAL = {'suspension_control': 'external', 'motor_mass': 30.0, 'profile': 'iso8608',
            'duration': 3.0}


def test_a_command_acts_one_publish_period_after_its_sample_and_is_held():
    # 10 physics steps per sample: command 0 (sample at step 0) acts from step 10
    forces = schedule({0: np.full(4, 1.0), 2: np.full(4, 3.0)}, 0, 40, 10)
    assert np.all(forces[:10] == 0.0) and np.all(forces[10:30] == 1.0)
    assert np.all(forces[30:] == 3.0)
    np.testing.assert_array_equal(schedule({0: np.ones(4)}, 25, 5, 10), np.ones((5, 4)))


def test_bad_commands_are_refused_and_counted_and_big_ones_clipped():
    commands = CommandInput(out_every=10, physics_rate=1000, limit=100.0)
    assert commands.offer(0, CORNERS, [1.0, 2.0, 3.0, 4.0], published_ns=0) is None
    assert 'not finite' in commands.offer(10_000_000, CORNERS, [1.0, np.nan, 0.0, 0.0],
                                          10_000_000)
    assert 'rear_right' in commands.offer(10_000_000, CORNERS[:3], [1.0] * 3, 10_000_000)
    assert 'answers no published' in commands.offer(20_000_000, CORNERS, [0.0] * 4,
                                                    10_000_000)
    assert 'answers no published' in commands.offer(15_000_000, CORNERS, [0.0] * 4,
                                                    20_000_000)
    assert commands.rejected == 4 and commands.latest == 0
    assert commands.offer(10_000_000, CORNERS, [500.0, -500.0, 0.0, 0.0], 10_000_000) is None
    assert commands.clipped == 1
    np.testing.assert_array_equal(commands.commands[1], [100.0, -100.0, 0.0, 0.0])
    # lockstep: the steps up to 20 need command 0 at most, those to 30 command 1
    assert commands.answered(20) and commands.answered(30) and not commands.answered(31)


def test_without_lockstep_a_silent_controller_falls_back_to_no_force():
    link = ControllerLink(10, 1000, 100.0, lockstep=False, timeout=0.5)
    link.published(0, wall=0.0)
    assert link.arrived(0, CORNERS, [5.0] * 4, wall=0.01) is None
    assert np.all(link.forces(10, 10, wall=0.2) == 5.0) and not link.fallen_back
    assert link.allows(1000)                       # never held
    assert np.all(link.forces(20, 10, wall=1.0) == 0.0) and link.fallen_back
    assert link.latency_ms()['max'] == pytest.approx(10.0)


def test_the_in_process_controller_needs_the_external_law(config):
    params = config(EXTERNAL, suspension_control='skyhook')
    with pytest.raises(ParameterError, match="needs suspension_control='external'"):
        simulate(params, controller=skyhook_controller(params, 'skyhook'))
    with pytest.raises(ParameterError, match='publish_rate <= road_rate'):
        config(EXTERNAL, publish_rate=500, road_rate=250)


def test_a_delay_of_one_period_is_what_the_external_controller_costs(config):
    external = config(EXTERNAL, actuator_force_limit=1e5)
    delayed = simulate(external, controller=skyhook_controller(external, 'active_skyhook'))
    built_in = simulate(external.replace(suspension_control='active_skyhook'))
    force = delayed.corners('actuator_force')
    # no force until the first command acts, then one; the delayed law is another car
    assert np.all(force[:2] == 0.0) and np.any(force[2:] != 0.0)
    assert not np.allclose(delayed.rows, built_in.rows)


#: A car whose motors hang on damper mounts at the front, with an actuator lag: every
#: part of the LQR's design state is in it.
LQR_CAR = {**EXTERNAL, 'motor_axles': 'front', 'motor_mount': 'dynamic_damper',
           'physics_rate': 4000, 'actuator_time_constant': 0.01,
           'lqr_weight_road_holding': 3e-6}


def test_the_lqr_design_state_is_the_kernels_state_rebuilt_from_the_topics_values(config):
    params = config(LQR_CAR, suspension_control='lqr')
    vehicle = vehicle_from_config(params)
    record = simulate(params)
    n_q = vehicle.layout.n_q
    motors = [COL['wheel_' + c] for c in ('front_left', 'front_right')]
    for row in record.rows[::50]:
        state = design_state(vehicle, observation_from_row(0, row))
        np.testing.assert_allclose(state[:7], row[:7], rtol=0, atol=1e-12)
        mounts = row[COL['motor_travel_front_left']:COL['motor_travel_front_left'] + 2]
        np.testing.assert_allclose(state[7:n_q], row[motors] - mounts, rtol=0, atol=1e-12)
        np.testing.assert_allclose(state[2 * n_q:2 * n_q + 4], row[COL['road_front_left']:
                                   COL['road_front_left'] + 4], rtol=0, atol=1e-12)


@pytest.mark.parametrize('lag', [0.0, 0.01])
def test_the_delayed_lqr_tends_to_the_continuous_one_as_its_period_shrinks(config, lag):
    # The continuous design is solved on its own (solve_continuous_are): the sampled
    # and delayed design must approach it at first order in the period.
    params = config(LQR_CAR, actuator_time_constant=lag, suspension_control='lqr')
    vehicle = vehicle_from_config(params)
    continuous = lqr_gain(vehicle)
    errors = []
    for period in (1e-3, 1e-4):
        delayed = delayed_lqr_gain(vehicle, period)
        errors.append(np.abs(delayed[:, :continuous.shape[1]] - continuous).max()
                      / np.abs(continuous).max())
        assert delayed.shape == (4, continuous.shape[1] + 4)
    assert errors[1] < 0.02 and errors[1] < errors[0] / 5


def test_the_example_lqr_acts_within_the_limit_and_unknown_laws_are_named(config):
    params = config(LQR_CAR, actuator_time_constant=0.0, actuator_force_limit=300.0)
    controlled = simulate(params, controller=lqr_controller(params))
    forces = controlled.corners('actuator_force')
    assert np.all(np.isfinite(controlled.rows))
    assert np.abs(forces).max() == pytest.approx(300.0)      # it reaches the limit, not beyond
    with pytest.raises(ValueError, match="'hinfinity' is not one of skyhook, active_skyhook"):
        example_controller(params, 'hinfinity')


@pytest.mark.ros
def test_a_controller_process_in_lockstep_gives_the_in_process_samples(config, tmp_path):
    pytest.importorskip('rclpy')
    from test_pipeline import assert_same_as_core, cpu_load

    from fullcar_sim.app.runner import run_pipeline
    from fullcar_sim.io.results import read_samples
    params = config(EXTERNAL, real_time_factor=0.0)
    controller = str(Path(__file__).resolve().parent / 'slow_controller.py')
    with cpu_load():
        result = run_pipeline(params.to_values(), tmp_path, timeout=240, controller=controller)
    assert result['complete'] and result['samples'] == 301
    shared = params.replace(controller_in_loop=True)
    assert_same_as_core(read_samples(tmp_path, shared), shared.to_values(),
                        controller=skyhook_controller(shared, 'skyhook'))


def wait_for_line(path, text, timeout=60.0):
    """Whether ``text`` appears in the log ``path`` within ``timeout`` s (polled)."""
    import time
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and text in path.read_text(errors='replace'):
            return True
        time.sleep(0.1)   # polling a file for a condition, not a fixed wait
    return False


@pytest.mark.ros
def test_a_killed_controller_holds_the_lockstep_until_a_new_one_answers(config):
    pytest.importorskip('rclpy')
    from test_pipeline import assert_same_as_core

    from fullcar_sim.app.testing import Pipeline
    overrides = {**EXTERNAL, 'real_time_factor': 0.0, 'duration': 4.0}
    with Pipeline(overrides, controller='suspension_controller') as pipeline:
        assert pipeline.collector.wait_for_samples(100, timeout=120), pipeline.log_tails()
        pipeline.kill('suspension_controller')
        assert wait_for_line(pipeline.output_dir / 'logs' / 'simulator.log',
                             'waiting for controller')
        held = pipeline.collector.count
        pipeline.start('suspension_controller')      # a new one picks up
        result = pipeline.wait(timeout=120)
    assert held < 401 and result.columns['time'].size == 401
    assert_same_as_core(result.samples, result.params,
                        controller=skyhook_controller(config(result.params), 'skyhook'))


@pytest.mark.ros
def test_without_lockstep_a_killed_controller_leaves_the_actuators_at_no_force():
    pytest.importorskip('rclpy')
    from fullcar_sim.app.testing import Pipeline
    overrides = {**EXTERNAL, 'real_time_factor': 1.0, 'duration': 3.0,
                 'controller_in_loop': False, 'controller_timeout': 0.2}
    with Pipeline(overrides, controller='suspension_controller') as pipeline:
        collector = pipeline.collector
        while not np.any(collector.values[:, ACTUATOR_COLUMNS]):   # the controller is in
            assert collector.wait_for_samples(collector.count + 5, timeout=60)
        killed_at = collector.count
        pipeline.kill('suspension_controller')
        result = pipeline.wait(timeout=60)
        log = (pipeline.output_dir / 'logs' / 'simulator.log').read_text()
    assert result.columns['time'].size == 301     # never held
    assert killed_at < 240 and 'fall back to no force' in log
    assert np.all(result.samples.actuator_force[-50:] == 0.0)
    assert 'controller latency ms' in log


@pytest.mark.ros
def test_the_example_lqr_node_in_lockstep_gives_the_in_process_lqr(config):
    pytest.importorskip('rclpy')
    from test_pipeline import assert_same_as_core

    from fullcar_sim.app.testing import Pipeline
    overrides = {**LQR_CAR, 'real_time_factor': 0.0, 'duration': 1.0, 'controller_law': 'lqr'}
    with Pipeline(overrides, controller='suspension_controller') as pipeline:
        result = pipeline.wait(timeout=120)
    assert result.columns['time'].size == 101
    assert np.any(result.samples.actuator_force != 0.0)
    assert_same_as_core(result.samples, result.params,
                        controller=lqr_controller(config(result.params)))
