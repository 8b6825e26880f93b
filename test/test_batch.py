"""Batches: the linear path equals the kernel, lift-off falls back, sweeps keep only metrics."""

import numpy as np
import pytest

from fullcar_sim.core.analysis.contract import samples_from_record
from fullcar_sim.core.analysis.metrics import compute_metrics, step_info
from fullcar_sim.core.config.run_config import RunConfig
from fullcar_sim.core.config.schema import ParameterError
from fullcar_sim.core.explore.batch import prepare, simulate_batch, sweep_metrics
from fullcar_sim.core.sim import linear
from fullcar_sim.core.sim.integrator import Simulation, simulate

#: The runs of this file last 2 s unless they say otherwise.
SHORT = {'duration': 2.0}


def assert_same_run(batch_record, single_record):
    """Equal to rounding: 1e-9 of each output's own scale."""
    scale = np.maximum(np.max(np.abs(single_record.rows), axis=0), 1e-9)
    np.testing.assert_array_less(np.abs(batch_record.rows - single_record.rows) / scale, 1e-9)
    np.testing.assert_array_equal(batch_record.stamps_ns, single_record.stamps_ns)
    np.testing.assert_array_equal(batch_record.off_time, single_record.off_time)


# Class A stays on the road; class E with heavy motors lifts the wheels off.
ON_ROAD = RunConfig.from_values({**SHORT, 'profile': 'iso8608', 'road_class': 'A',
                                  'motor_mass': 0.0})
LIFT_OFF = ON_ROAD.replace(road_class='E', motor_mass=60.0)


def test_the_linear_path_is_the_kernel_while_the_tires_stay_on_the_road():
    variants = [ON_ROAD, ON_ROAD.replace(motor_mass=45.0), ON_ROAD.replace(seed=3)]
    batch = prepare(variants)
    assert batch.linear_applies
    records = simulate_batch(variants)
    for variant, record in zip(variants, records, strict=True):
        assert_same_run(record, simulate(variant))
    assert not np.allclose(records[0].rows, records[2].rows)  # the seed was not shared


def test_lift_off_is_handed_to_the_kernel_interval_by_interval(config):
    variants = [config(profile='iso8608', road_class=c, motor_mass=m, duration=4.0)
                for c in 'BCDE' for m in (0.0, 60.0)]
    lifted = []
    for variant, record in zip(variants, simulate_batch(variants), strict=True):
        single = simulate(variant)
        assert_same_run(record, single)
        lifted.append(single.off_time.max() > 0.0)
    assert any(lifted) and not all(lifted)


def test_inside_a_road_interval_the_loads_keep_to_the_slack_bound():
    sim = Simulation(ON_ROAD)
    maps = linear.interval_maps(sim.discretization, sim.road_ratio, 20.0)
    rng = np.random.default_rng(4)
    width = linear.arguments(sim.discretization)[0]
    for z in rng.normal(size=(200, width)) * rng.uniform(0.0, 1.0, (200, 1)):
        loads = maps.loads @ z  # (substeps, 4)
        lowest_end = np.minimum(loads[0], loads[-1])
        assert np.all(loads[1:-1] >= lowest_end - maps.slack @ np.abs(z) - 1e-9)


@pytest.mark.parametrize('rates', [
    {'publish_rate': 250},                       # outputs inside the road intervals
    {'road_rate': 1000, 'publish_rate': 1000},   # one physics step per road interval
    {'road_rate': 100, 'publish_rate': 200},
    {'road_rate': 500, 'publish_rate': 250, 'road_class': 'D', 'motor_mass': 60.0},
])
def test_any_rates_give_the_kernels_run(rates):
    variant = ON_ROAD.replace(duration=1.0, **rates)
    assert_same_run(simulate_batch([variant])[0], simulate(variant))


def test_other_manoeuvres_are_run_by_the_kernel(config):
    variants = [config(SHORT, profile='iso8608', manoeuvre='sine_steer', motor_mass=m)
                for m in (0.0, 40.0)]
    assert not prepare(variants).linear_applies
    for variant, record in zip(variants, simulate_batch(variants), strict=True):
        assert_same_run(record, simulate(variant))


def test_a_sweep_gives_each_variants_metrics(config):
    variants = [ON_ROAD, LIFT_OFF, config(SHORT, profile='step', motor_mass=30.0),
                config(SHORT, profile='step', step_height=0.05)]
    for group in (variants[:2], variants[2:]):
        for variant, metrics in zip(group, sweep_metrics(group), strict=True):
            expected = compute_metrics(samples_from_record(simulate(variant), variant),
                                       step_info(variant.road))
            assert metrics.keys() == expected.keys()
            for name, value in expected.items():
                assert metrics[name] == pytest.approx(value, rel=1e-7, abs=1e-12,
                                                      nan_ok=True), name


def test_a_sweep_larger_than_a_chunk_reports_progress_up_to_one():
    variants = [ON_ROAD.replace(duration=0.5, motor_mass=float(m)) for m in range(70)]
    done = []
    metrics = sweep_metrics(variants, progress=done.append)
    assert len(metrics) == 70 and done[-1] == 1.0 and done == sorted(done)
    rms = [m['rms_dyn_tire_load_front'] for m in metrics]
    assert rms[-1] > rms[0]  # heavier wheels, larger dynamic loads


def test_batch_refuses_variants_that_cannot_share_a_run(config):
    with pytest.raises(ParameterError, match='duration'):
        simulate_batch([config(duration=1.0), config(duration=2.0)])
    with pytest.raises(ParameterError, match='at least one'):
        sweep_metrics([])
    with pytest.raises(ParameterError, match='all step roads or none'):
        sweep_metrics([ON_ROAD, config(SHORT, profile='step')])


def test_the_studys_motor_mass_sweep_is_one_metrics_table(config):
    from fullcar_sim.app.study import motor_mass_sweep
    tables = motor_mass_sweep(config(duration=3.0).to_values(), masses=(0.0, 30.0, 60.0))
    rigid, damped = tables['rigid'], tables['dynamic_damper']
    for table in (rigid, damped):
        assert table['motor_mass'] == [0.0, 30.0, 60.0]
        assert all(len(values) == 3 for values in table.values())
    assert rigid['rms_dyn_tire_load_front'][2] > rigid['rms_dyn_tire_load_front'][0]
    # no motor, no mount: the same car; with a motor, the retuned mount wins some back
    assert damped['rms_dyn_tire_load_front'][0] == rigid['rms_dyn_tire_load_front'][0]
    assert damped['rms_dyn_tire_load_front'][2] < rigid['rms_dyn_tire_load_front'][2]


def test_the_sweep_command_writes_a_csv_and_a_plot(tmp_path, capsys):
    import csv

    from fullcar_sim.app.cli import main, sweep_values
    assert sweep_values(['0:60:4', '75.0']) == [0.0, 20.0, 40.0, 60.0, 75.0]
    assert sweep_values(['30']) == [30]  # an integer, as -p would type it
    status = main(['sweep', 'spring_rate_front', '20000.0', '40000.0', '-p', 'duration:=2.0',
                   '-p', 'profile:=iso8608', '--output', str(tmp_path)])
    assert status == 0
    rows = list(csv.DictReader(open(tmp_path / 'sweep.csv')))
    assert [float(r['spring_rate_front']) for r in rows] == [20000.0, 40000.0]
    travel = [float(r['rms_susp_travel_front']) for r in rows]
    assert travel[1] < travel[0]  # stiffer
    assert (tmp_path / 'sweep.csv').read_text().startswith('spring_rate_front,rms_body_accel')
    assert (tmp_path / 'sweep.png').stat().st_size > 10_000
    assert main(['sweep', 'motor_mass', '30', '--output', str(tmp_path / 'bad')]) == 2
    assert 'write 30.0' in capsys.readouterr().err
    assert not (tmp_path / 'bad').exists()


def test_a_sweep_of_a_parameter_that_cannot_act_is_refused_with_the_reason(capsys):
    from fullcar_sim.app.cli import main
    # as a new user tried: three road classes on the default step profile
    assert main(['sweep', 'road_class', 'A', 'B', 'C', '-p', 'duration:=1.0']) == 2
    assert "road_class has no effect here: it acts only with profile='iso8608'" in \
        capsys.readouterr().err
    assert main(['sweep', 'skyhook_damping', '0.0', '100.0', '-p', 'duration:=1.0']) == 2
    assert 'acts only with a skyhook law' in capsys.readouterr().err
    assert main(['sweep', 'motr_mass', '0.0', '-p', 'duration:=1.0']) == 2
    assert 'did you mean motor_mass' in capsys.readouterr().err
