"""Bad input, faults and stops: clear refusals, nothing lost, nothing corrupt."""

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fullcar_sim.core.analysis.contract import samples_from_record
from fullcar_sim.core.config.schema import (
    SCHEMA,
    SPECS,
    ParameterError,
    resolve,
    validate,
)
from fullcar_sim.core.sim.integrator import DivergenceError, Simulation, simulate

BIN = Path(sys.executable).parent
NUMERIC = [s for s in SCHEMA if s.kind in (float, int)]

bad_numbers = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, -1.0, -1e300, 1e300, 0.0]),
    st.floats(allow_nan=True, allow_infinity=True))
wrong_types = st.one_of(st.text(max_size=5), st.booleans(), st.lists(st.integers(), max_size=2),
                        st.none())


def refused(spec, value):
    return spec.check(value) is not None


@settings(max_examples=300, deadline=None)
@given(spec=st.sampled_from(NUMERIC), value=st.one_of(bad_numbers, wrong_types,
                                                      st.integers(-10**12, 10**12)))
def test_every_refusal_names_the_parameter_the_value_and_the_range(spec, value):
    try:
        validate({spec.name: value}, partial=True)
    except ParameterError as error:
        message = str(error)
        assert spec.name in message
        assert repr(value) in message
        assert spec.range_text() in message
    else:
        assert not refused(spec, value)
        assert isinstance(value, spec.kind) and not isinstance(value, bool)


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(spec=st.sampled_from(NUMERIC), value=bad_numbers)
def test_bad_values_in_a_yaml_file_are_refused_by_name(tmp_path, spec, value):
    if not refused(spec, value):
        return
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': {spec.name: value}}}))
    with pytest.raises(ParameterError, match=spec.name):
        resolve([path])


@settings(max_examples=40, deadline=None)
@given(name=st.text(alphabet='abcdefghijklmnopqrstuvwxyz_', min_size=1, max_size=20))
def test_unknown_names_are_refused(name):
    if name in SPECS:
        return
    with pytest.raises(ParameterError, match=f'unknown parameter {name!r}'):
        validate({name: 1.0})


def test_a_non_finite_step_raises_and_keeps_the_last_good_state(config):
    sim = Simulation(config())
    good = sim.advance(np.zeros((2, 4)))
    state = sim.xv.copy()
    with pytest.raises(DivergenceError, match=r'physics_rate of at least \d+ Hz'):
        sim.advance(np.array([[0.0] * 4, [1e308, 0.0, 0.0, 0.0]]))
    np.testing.assert_array_equal(sim.xv, state)
    assert np.all(np.isfinite(good.rows))


@pytest.mark.ros
class TestNodes:
    """Faults met by the nodes themselves."""

    @pytest.fixture(autouse=True)
    def _rclpy(self):
        pytest.importorskip('rclpy')

    @pytest.mark.parametrize('content, expected', [
        ('/**:\n  ros__parameters: [unclosed\n', 'not valid YAML'),
        ("/**:\n  ros__parameters:\n    motor_mass: -3.0\n", 'motor_mass=-3.0 is out of range'),
        ("/**:\n  ros__parameters:\n    motr_mass: 3.0\n", "unknown parameter 'motr_mass'"),
    ])
    def test_a_bad_parameter_file_stops_startup_with_its_message(self, tmp_path, content,
                                                                 expected):
        path = tmp_path / 'params.yaml'
        path.write_text(content)
        for node in ('simulator', 'road_profile', 'analysis'):
            completed = subprocess.run([str(BIN / node), '--ros-args', '--params-file',
                                        str(path)], capture_output=True, text=True, timeout=60)
            assert completed.returncode == 2, (node, completed.stderr)
            assert expected in completed.stderr
            assert 'Traceback' not in completed.stderr

    def test_a_missing_parameter_file_is_named(self, tmp_path):
        missing = tmp_path / 'nope.yaml'
        completed = subprocess.run([str(BIN / 'simulator'), '--ros-args', '--params-file',
                                    str(missing)], capture_output=True, text=True, timeout=60)
        assert completed.returncode == 2
        assert f"parameter file '{missing}' does not exist" in completed.stderr

    def test_bad_road_messages_are_rejected_counted_and_never_reach_the_outputs(self):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.parameter import Parameter
        from sensor_msgs.msg import JointState

        from fullcar_sim.nodes.messages import road_message
        from fullcar_sim.nodes.ros_common import DATA_QOS, make_executor
        from fullcar_sim.nodes.simulator import SimulatorNode

        context = rclpy.Context()
        rclpy.init(context=context)
        sim = SimulatorNode(context=context, parameter_overrides=[
            Parameter('duration', value=0.02), Parameter('real_time_factor', value=0.0)])
        probe = rclpy.create_node('probe', context=context)
        received, diagnostics = [], []
        probe.create_subscription(JointState, 'tire/deflection', received.append, DATA_QOS)
        probe.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, 10)
        road = probe.create_publisher(JointState, 'road/heights', DATA_QOS)
        executor = make_executor('single_threaded', context=context)
        executor.add_node(sim)
        executor.add_node(probe)

        def send(message):
            road.publish(message)
            before = sim.road.rejected + sim.road.last_index
            deadline = time.monotonic() + 10
            while sim.road.rejected + sim.road.last_index == before:
                executor.spin_once(timeout_sec=0.1)
                assert time.monotonic() < deadline

        zero = np.zeros(4)
        try:
            send(road_message(0, zero, zero))
            bad = [road_message(5_000_000, np.array([math.nan, 0, 0, 0]), zero),
                   road_message(5_000_000, np.array([2.0, 0, 0, 0]), zero),
                   road_message(0, zero, zero),
                   road_message(15_000_000, zero, zero)]
            renamed = road_message(5_000_000, zero, zero)
            renamed.name = ['a', 'b', 'c', 'd']
            short = road_message(5_000_000, zero, zero)
            short.position = [0.0, 0.0]
            for message in bad + [renamed, short]:
                send(message)
            assert sim.road.rejected == 6
            assert sim.sim.step_index == 0                 # it waits for a valid sample
            for k in (1, 2, 3, 4):
                send(road_message(k * 5_000_000, zero + 0.001 * k, zero))
            while len(received) < 3:
                executor.spin_once(timeout_sec=0.1)
            sim._publish_diagnostics()
            while not diagnostics:
                executor.spin_once(timeout_sec=0.1)
        finally:
            sim.destroy_node()
            probe.destroy_node()
            rclpy.try_shutdown(context=context)
        assert all(np.all(np.isfinite(m.position)) and np.all(np.isfinite(m.effort))
                   for m in received)
        values = {kv.key: kv.value for kv in diagnostics[-1].status[0].values}
        assert values['road_samples_rejected'] == '6'
        assert values['road_rejected_non-finite_height'] == '1'

    def test_a_refused_update_leaves_the_run_identical(self):
        from rclpy.parameter import Parameter

        from fullcar_sim.app.testing import Pipeline
        overrides = {'duration': 2.0, 'real_time_factor': 0.0, 'profile': 'iso8608'}
        with Pipeline(overrides, processes=False) as pipeline:
            simulator = pipeline.node('simulator')
            assert pipeline.collector.wait_for_samples(50, timeout=60)
            results = simulator.set_parameters([Parameter('motor_mass', value=-5.0),
                                                Parameter('motor_mass', value=35.0),
                                                Parameter('sprung_mass', value=math.nan)])
            result = pipeline.wait()
        assert not any(r.successful for r in results)
        core = samples_from_record(simulate(result.config), result.config)
        np.testing.assert_array_equal(result.samples.tire_load, core.tire_load)
        np.testing.assert_array_equal(result.samples.heave, core.heave)

    def test_killing_and_restarting_the_road_node_changes_nothing(self, tmp_path):
        from fullcar_sim.app.testing import Pipeline
        overrides = {'duration': 6.0, 'real_time_factor': 0.0, 'profile': 'iso8608'}
        with Pipeline(overrides, output_dir=tmp_path) as pipeline:
            assert pipeline.collector.wait_for_samples(150, timeout=120)
            pipeline.restart('road_profile')
            result = pipeline.wait(timeout=180)
        assert result.metrics['complete']
        core = samples_from_record(simulate(result.config), result.config)
        np.testing.assert_allclose(result.samples.tire_load, core.tire_load, atol=1e-9)
        assert result.metrics['samples'] == 601

    @pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
    def test_every_node_stops_within_two_seconds_and_writes_complete_files(self, tmp_path, sig):
        from fullcar_sim.app.runner import log_tail, start_nodes, write_params_file
        params = resolve([], [], {'duration': 20.0, 'real_time_factor': 1.0,
                                  'ack_consumers': 1, 'output_dir': str(tmp_path)})
        children = start_nodes(write_params_file(tmp_path / 'params.yaml', params),
                               tmp_path / 'logs')
        log = tmp_path / 'logs' / 'analysis.log'
        try:
            # The analysis node logs its progress once it holds samples.
            with subprocess.Popen(['tail', '-F', '-n', '+1', str(log)], stdout=subprocess.PIPE,
                                  stderr=subprocess.DEVNULL, text=True) as tail:
                for line in tail.stdout:
                    if 'progress' in line or 'samples' in line:
                        break
                tail.kill()
        finally:
            start = time.monotonic()
            for process in children.values():
                process.send_signal(sig)
            codes = {name: p.wait(timeout=10) for name, p in children.items()}
            elapsed = time.monotonic() - start
        # A stuck teardown logs every thread's stack (faulthandler): show them.
        tails = {name: log_tail(tmp_path / 'logs' / f'{name}.log', 40) for name in children}
        assert elapsed < 2.0, (elapsed, codes, tails)
        assert set(codes.values()) == {0}, (codes, tails)
        metrics = json.loads((tmp_path / 'metrics.json').read_text())
        assert metrics['complete'] is False and metrics['samples'] > 0
        assert not list(tmp_path.glob('.*.tmp'))
        for name in ('simulator', 'road_profile', 'analysis'):
            assert 'Traceback' not in (tmp_path / 'logs' / f'{name}.log').read_text()


@pytest.mark.slow
@pytest.mark.ros
def test_soak_ten_minutes_memory_flat_and_every_sample_accounted_for(tmp_path):
    """make soak: 10 min of sim time as fast as possible."""
    pytest.importorskip('rclpy')
    from fullcar_sim.app.testing import Pipeline
    overrides = {'duration': 600.0, 'real_time_factor': 0.0, 'profile': 'iso8608'}

    def rss_kib(pid):
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
        raise AssertionError('no VmRSS')

    with Pipeline(overrides, output_dir=tmp_path) as pipeline:
        pids = {n: p.pid for n, p in pipeline.children.items()}
        assert pipeline.collector.wait_for_samples(6000, timeout=600)      # warm-up: 60 s
        warm = {n: rss_kib(pid) for n, pid in pids.items()}
        assert pipeline.collector.wait_for_samples(59000, timeout=1800)
        late = {n: rss_kib(pid) for n, pid in pids.items()}
        result = pipeline.wait(timeout=600)
    growth = {n: (late[n] - warm[n]) / warm[n] for n in warm}
    report = {'rss_kib_after_warmup': warm, 'rss_kib_near_end': late, 'growth': growth,
              'samples': result.metrics['samples'], 'road_samples': int(result.road.shape[0])}
    (Path(__file__).parent.parent / 'doc' / 'soak_figures.json').write_text(
        json.dumps(report, indent=2) + '\n')
    assert result.metrics['samples'] == 60001
    assert result.road.shape[0] == 120001
    for name, value in growth.items():
        assert value < 0.05, (name, growth)


@pytest.mark.ros
def test_a_teardown_that_hangs_ends_within_its_budget_with_the_files_written(tmp_path):
    pytest.importorskip('rclpy')
    from fullcar_sim.app.runner import node_environment
    from fullcar_sim.nodes.ros_common import TEARDOWN_BUDGET
    marker = tmp_path / 'finished'
    start = time.monotonic()
    completed = subprocess.run([sys.executable, str(Path(__file__).parent / 'hanging_node.py'),
                                str(marker)], capture_output=True, text=True, timeout=60,
                               env=node_environment())
    assert completed.returncode == 0, completed.stderr
    assert marker.read_text() == 'finished'
    assert 'the DDS teardown did not finish' in completed.stderr
    # Python and rclpy take a few seconds to start; the hang costs only the budget.
    assert time.monotonic() - start < 30.0 + TEARDOWN_BUDGET


@pytest.mark.ros
def test_a_teardown_that_hangs_holding_the_gil_still_ends_and_says_where(tmp_path):
    # The watchdog's Python thread cannot run then: faulthandler's native one
    # logs every thread's stack and ends the process (status 1).
    pytest.importorskip('rclpy')
    from fullcar_sim.app.runner import node_environment
    marker = tmp_path / 'finished'
    completed = subprocess.run([sys.executable, str(Path(__file__).parent / 'hanging_node.py'),
                                str(marker), 'gil'], capture_output=True, text=True,
                               timeout=60, env=node_environment())
    assert completed.returncode == 1, completed.stderr
    assert marker.read_text() == 'finished'
    assert 'Timeout' in completed.stderr and 'in destroy_node' in completed.stderr
