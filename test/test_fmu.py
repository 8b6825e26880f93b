"""`fullcar-sim export-fmu`: the FMI 2.0 FMU, validated and simulated by fmpy."""

import json
import subprocess
import sys
import textwrap
import zipfile
from xml.etree import ElementTree

import numpy as np
import pytest

pytest.importorskip('pythonfmu')
fmpy = pytest.importorskip('fmpy')

from fullcar_sim.app.cli import main  # noqa: E402
from fullcar_sim.core.config.run_config import RunConfig  # noqa: E402
from fullcar_sim.core.config.schema import (  # noqa: E402
    ParameterError,
    check_run_time_change,
    resolve,
)
from fullcar_sim.core.road.build import road_samples, run_profile  # noqa: E402
from fullcar_sim.core.sim.cosim import COSIM_PARAMETERS, INPUT_PORTS, OUTPUT_PORTS  # noqa: E402
from fullcar_sim.core.sim.integrator import simulate  # noqa: E402
from fullcar_sim.core.vehicle.model import COL, vehicle_from_config  # noqa: E402

CAR = ['motor_mass:=30.0', 'profile:=step', 'duration:=2.0']
STEP = 0.01


@pytest.fixture(scope='module')
def fmu(tmp_path_factory):
    path = tmp_path_factory.mktemp('fmu') / 'fullcar.fmu'
    assert main(['export-fmu', *sum((['-p', o] for o in CAR), []), '--output', str(path)]) == 0
    return path


def model_description(fmu):
    with zipfile.ZipFile(fmu) as archive:
        return ElementTree.fromstring(archive.read('modelDescription.xml'))


def test_the_model_description_passes_fmpys_validation_with_units_and_ranges(fmu):
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(fmu)) == []
    root = model_description(fmu)
    variables = {v.get('name'): v for v in root.iter('ScalarVariable')}
    damping = variables['damping_front'][0]
    assert damping.get('unit') == 'N s/m' and float(damping.get('min')) == 0.0
    assert float(damping.get('start')) == resolve([], CAR)['damping_front']
    assert variables['tire.load.front_left'][0].get('unit') == 'N'
    units = {u.get('name'): u[0].attrib for u in root.iter('Unit')}
    assert units['N s/m'] == {'kg': '1', 's': '-1'}
    assert root.find('CoSimulation').get('canInterpolateInputs') == 'false'
    names = set(variables)
    assert {p.name for p in INPUT_PORTS + OUTPUT_PORTS} <= names
    assert 'real_time_factor' not in names and 'bag_path' not in names


def test_the_tunable_parameters_are_those_a_running_car_takes(fmu):
    params = resolve([], CAR)
    for variable in model_description(fmu).iter('ScalarVariable'):
        name = variable.get('name')
        if variable.get('causality') != 'parameter' or name == 'road_input':
            continue
        try:
            check_run_time_change({name: params[name]})
            accepted = True
        except ParameterError:
            accepted = False
        assert (variable.get('variability') == 'tunable') == accepted, name


RUNNER = textwrap.dedent('''
    import contextlib, io, json, os, sys
    import numpy as np
    from fmpy import read_model_description, simulate_fmu
    from fmpy.fmi2 import FMU2Slave
    job = json.loads(sys.argv[1])
    unzipped = job['unzipped']
    results = {}
    for name, run in job['runs'].items():
        inputs = None
        if 'inputs' in run:
            table = np.load(run['inputs'])
            inputs = np.zeros(table['time'].size, dtype=[(n, float) for n in table.files])
            for n in table.files:
                inputs[n] = table[n]
        result = simulate_fmu(unzipped, step_size=run['step'], output_interval=run['step'],
                              stop_time=run['stop'], start_values=run['start'], input=inputs,
                              logger=lambda *message: print(*message[2:]))
        results[name] = result
    if results:
        np.savez(job['out'], **{f'{run}:{field}': results[run][field] for run in results
                                for field in results[run].dtype.names})
        print(json.dumps({'core': sys.modules['fullcar_sim'].__file__,
                          'rclpy': 'rclpy' in sys.modules}))
        sys.exit(0)

    # Refusals, call by call through fmpy's FMI 2.0 API, with what the FMU logged.
    description = read_model_description(job['fmu'])
    refs = {v.name: v.valueReference for v in description.modelVariables}
    calls = {}

    def instance(name):
        slave = FMU2Slave(guid=description.guid, unzipDirectory=unzipped, instanceName=name,
                          modelIdentifier=description.coSimulation.modelIdentifier)
        slave.instantiate(loggingOn=True)
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        return slave

    def call(label, slave, action):
        printed = io.StringIO()
        error = None
        with contextlib.redirect_stdout(printed):
            try:
                action()
            except Exception as exception:
                error = str(exception)
        calls[label] = {'error': error, 'log': printed.getvalue()}
        if slave is not None:
            calls[label].update(heave=slave.getReal([refs['body.heave']])[0],
                                damping_front=slave.getReal([refs['damping_front']])[0])

    bad = instance('bad')
    call('bad_start', None, lambda: (bad.setReal([refs['motor_mass']], [-5.0]),
                                     bad.exitInitializationMode()))
    car = instance('car')
    car.setString([refs['profile']], ['iso8608'])
    car.exitInitializationMode()
    step = job['step']
    call('first_step', car, lambda: car.doStep(0.0, step))
    car.setReal([refs['steer_angle']], [float('nan')])
    call('nan_input', car, lambda: car.doStep(step, step))
    car.setReal([refs['steer_angle']], [0.0])
    call('odd_step', car, lambda: car.doStep(step, 0.0123))
    call('bad_change', car, lambda: (car.setReal([refs['damping_front']], [-1.0]),
                                     car.doStep(step, step)))
    call('good_change', car, lambda: (car.setReal([refs['damping_front']], [2000.0]),
                                      car.doStep(step, step)))
    call('fixed_change', car, lambda: (car.setReal([refs['motor_mass']], [40.0]),
                                       car.doStep(2 * step, step)))
    print(json.dumps(calls), flush=True)
    # Past this point only the interpreter's exit is left, where pythonfmu's
    # instances and fmpy's loaded library are torn down in no set order (it
    # corrupted the heap once in many runs; freeing the instances first crashes
    # every time): the answers are out, so leave without that teardown.
    os._exit(0)
''')


@pytest.fixture(scope='module')
def fmpy_runs(fmu, tmp_path_factory):
    """fmpy's runs of the FMU in a process that never imported fullcar_sim."""
    base = tmp_path_factory.mktemp('fmpy')
    params = RunConfig.load([], CAR, {'profile': 'iso8608'})
    profile = run_profile(params)
    wheelbase = vehicle_from_config(params).wheelbase
    runs = {'step': {'step': STEP, 'stop': 2.0, 'start': {}},
            'iso': {'step': STEP, 'stop': 2.0, 'start': {'profile': 'iso8608'}}}
    for name, step in (('fed_10ms', 0.01), ('fed_5ms', 0.005)):
        every = int(round(step * params.road.road_rate))
        count = int(round(2.0 / step)) + 1
        heights = road_samples(profile, params.road, 0, (count - 1) * every + 1,
                               wheelbase)[::every]
        table = {'time': np.arange(count) * step}
        table.update({f'road.height.{c}': heights[:, i] for i, c in
                      enumerate(('front_left', 'front_right', 'rear_left', 'rear_right'))})
        np.savez(base / f'{name}.npz', **table)
        runs[name] = {'step': step, 'stop': 2.0, 'inputs': str(base / f'{name}.npz'),
                      'start': {'profile': 'iso8608', 'road_input': True}}
    # fmpy unloads an FMU's library after simulate_fmu, and pythonfmu's does not
    # survive being loaded again in one process: the calls get a process of their own.
    job = {'fmu': str(fmu), 'unzipped': str(fmpy.extract(str(fmu), base / 'fmu')),
           'out': str(base / 'out.npz'), 'step': STEP}
    answers = []
    for part in (runs, {}):
        done = subprocess.run([sys.executable, '-c', RUNNER, json.dumps({**job, 'runs': part})],
                              cwd=base, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
        answers.append(json.loads(done.stdout.strip().splitlines()[-1]))
    data = np.load(base / 'out.npz')
    runs = {}
    for key in data.files:
        run, field = key.split(':', 1)
        runs.setdefault(run, {})[field] = data[key]
    return runs, {**answers[0], 'calls': answers[1]}, params


def test_the_fmu_carries_its_core_and_no_rclpy(fmpy_runs):
    _, loaded, _ = fmpy_runs
    assert '/resources/fullcar_sim/' in loaded['core'] and not loaded['rclpy']


@pytest.mark.parametrize('road', ['step', 'iso'])
def test_fmpy_at_10_ms_gives_the_outputs_of_simulate_on_the_cars_own_road(fmpy_runs, road):
    runs, _, _ = fmpy_runs
    params = RunConfig.load([], CAR, {'profile': 'iso8608'} if road == 'iso' else {})
    reference = simulate(params)
    result = runs[road]
    np.testing.assert_allclose(result['time'], reference.time, rtol=0, atol=1e-12)
    for port in OUTPUT_PORTS:
        np.testing.assert_allclose(result[port.name], reference.rows[:, COL[port.column]],
                                   rtol=0, atol=1e-9, err_msg=port.name)
    assert np.ptp(result['tire.load.front_left']) > 100.0      # a road that excites the car


def test_a_road_fed_as_inputs_agrees_within_the_error_of_holding_it(fmpy_runs):
    runs, _, params = fmpy_runs
    reference = simulate(params)
    errors = {}
    for name in ('fed_10ms', 'fed_5ms'):
        result = runs[name]
        index = np.round(result['time'] * params.simulator.publish_rate).astype(int)
        on_grid = np.isclose(result['time'] * params.simulator.publish_rate, index)
        heave = reference.rows[index[on_grid], COL['heave']]
        errors[name] = np.sqrt(np.mean((result['body.heave'][on_grid] - heave) ** 2))
        assert errors[name] < 0.05 * np.std(heave), name
    # Held inputs are a first-order hold error: half the step, half the error.
    assert 1.6 < errors['fed_10ms'] / errors['fed_5ms'] < 2.4


def test_an_out_of_range_start_value_fails_the_initialization_with_the_schemas_message(
        fmpy_runs):
    bad = fmpy_runs[1]['calls']['bad_start']
    assert 'fmi2ExitInitializationMode' in bad['error']
    assert 'motor_mass=-5.0 is out of range; allowed: [0, 200] kg' in bad['log']


def test_bad_inputs_steps_and_changes_are_refused_and_leave_the_run_intact(fmpy_runs):
    calls = fmpy_runs[1]['calls']
    assert calls['first_step']['error'] is None
    nan = calls['nan_input']
    assert 'fmi2DoStep' in nan['error'] and 'inputs not finite: steer_angle=nan' in nan['log']
    assert nan['heave'] == calls['first_step']['heave'] != 0.0       # nothing was stepped
    odd = calls['odd_step']
    assert 'not a whole number of road intervals (1/road_rate = 0.005 s)' in odd['log']
    refused = calls['bad_change']                                    # refused when set ...
    assert 'damping_front=-1.0 is out of range' in refused['log']
    assert 'fmi2DoStep' in refused['error']                          # ... and at the next step
    assert refused['damping_front'] == resolve([], CAR)['damping_front']
    assert refused['heave'] == calls['first_step']['heave']
    changed = calls['good_change']                                   # a valid change acts
    assert changed['error'] is None and changed['damping_front'] == 2000.0
    fixed = calls['fixed_change']
    assert 'fmi2DoStep' in fixed['error'] and "motor_mass" in fixed['log']
    assert fixed['heave'] == changed['heave']


def test_the_fmu_refuses_a_car_that_it_cannot_run(tmp_path, capsys):
    assert main(['export-fmu', '-p', 'road_speed_source:=vehicle', '--output',
                 str(tmp_path / 'a.fmu')]) != 0
    assert "road_speed_source='vehicle' is not offered by the FMU" in capsys.readouterr().err
    assert not (tmp_path / 'a.fmu').exists()
    assert {spec.name for spec in COSIM_PARAMETERS} >= {'motor_mass', 'speed', 'profile'}
