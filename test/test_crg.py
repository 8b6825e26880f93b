"""OpenCRG roads: read through pycrg at each wheel's lateral position, written by
`fullcar-sim road-export`, and a run on an exported road."""

import numpy as np
import pytest

pycrg = pytest.importorskip('pycrg')

from fullcar_sim.app.cli import main  # noqa: E402
from fullcar_sim.core.analysis.contract import samples_from_record  # noqa: E402
from fullcar_sim.core.analysis.metrics import compute_metrics  # noqa: E402
from fullcar_sim.core.config.run_config import RunConfig  # noqa: E402
from fullcar_sim.core.config.schema import ParameterError  # noqa: E402
from fullcar_sim.core.road.build import run_profile  # noqa: E402
from fullcar_sim.core.road.profiles import TabulatedRoad, corner_heights  # noqa: E402
from fullcar_sim.core.sim.integrator import simulate  # noqa: E402

ISO = {'profile': 'iso8608', 'duration': 4.0, 'road_class': 'D', 'seed': 3}


@pytest.fixture
def library_file(tmp_path):
    """A CRG file written by pycrg itself: a cross-sloped, wavy surface from u0 = 2 m."""
    u = 2.0 + 0.1 * np.arange(800)
    v = np.array([-2.0, -0.5, 0.0, 1.0, 2.0])
    z = 0.02 * np.sin(u[:, None] / 3.0) + 0.01 * v[None, :] + 0.001 * np.cos(7.0 * v)[None, :]
    path = tmp_path / 'library.crg'
    pycrg.write(path, z, 0.1, v, u0=2.0, fmt='KDBI')
    return path


def test_a_library_file_gives_the_librarys_own_heights_at_each_wheel(library_file):
    params = RunConfig.load(extra={'profile': 'crg', 'profile_file': str(library_file),
                                   'crg_lateral_offset': 0.3, 'duration': 2.0})
    profile = run_profile(params)
    half = 0.5 * params.vehicle.track_width
    wheelbase = params.vehicle.cg_to_front_axle + params.vehicle.cg_to_rear_axle
    front = np.linspace(0.0, 55.0, 97)
    heights = corner_heights(profile, front, wheelbase)
    with pycrg.RoadSurface.open(library_file) as surface:
        point = surface.contact_point
        for k, d in enumerate(front):
            # v positive to the left; distance 0 is the first cross section, u = 2 m;
            # a rear wheel before it gets the edge height.
            expected = [point.uv_to_z(2.0 + d, 0.3 + half), point.uv_to_z(2.0 + d, 0.3 - half),
                        point.uv_to_z(2.0 + max(d - wheelbase, 0.0), 0.3 + half),
                        point.uv_to_z(2.0 + max(d - wheelbase, 0.0), 0.3 - half)]
            np.testing.assert_allclose(heights[k], expected, rtol=0, atol=1e-9)
    assert np.ptp(heights[:, 0] - heights[:, 1]) > 0.0 and np.ptp(heights[:, 0]) > 0.02


def test_road_export_writes_the_runs_road_which_the_library_reads_back(tmp_path, capsys):
    path = tmp_path / 'iso.crg'
    overrides = [f'{k}:={v!r}' if isinstance(v, float) else f'{k}:={v}' for k, v in ISO.items()]
    assert main(['road-export', *sum((['-p', o] for o in overrides), []),
                 '--output', str(path)]) == 0
    assert 'left and right tracks at v = +-0.541 m' in capsys.readouterr().out
    params = RunConfig.load(extra=ISO)
    road = run_profile(params)
    with pycrg.RoadSurface.open(path) as surface:
        grid = surface.grid()
        assert surface.u_range() == (0.0, pytest.approx(road.distance[-1], abs=1e-9))
        assert tuple(surface.v_range()) == (-0.541, 0.541)
        # OpenCRG holds the elevations in single precision, whatever the file's format
        np.testing.assert_array_equal(grid.elevation[:, 1], road.left.astype(np.float32))
        np.testing.assert_array_equal(grid.elevation[:, 0], road.right.astype(np.float32))
    assert not list(tmp_path.glob('*.partial'))


def test_a_run_on_an_exported_road_is_the_run_on_the_generated_one(tmp_path):
    params = RunConfig.load(extra=ISO)
    path = tmp_path / 'iso.crg'
    assert main(['road-export', '-p', 'profile:=iso8608', '-p', 'duration:=4.0', '-p',
                 'road_class:=D', '-p', 'seed:=3', '--output', str(path)]) == 0
    generated = run_profile(params)
    single = TabulatedRoad(generated.distance, generated.left.astype(np.float32).astype(float),
                           generated.right.astype(np.float32).astype(float))
    on_file = RunConfig.load(extra={**ISO, 'profile': 'crg', 'profile_file': str(path)})

    def metrics(run_params, profile=None):
        return compute_metrics(samples_from_record(simulate(run_params, profile), run_params))

    from_file, expected = metrics(on_file), metrics(params, single)
    for name, value in expected.items():
        if value is not None and not np.isnan(value):
            assert from_file[name] == pytest.approx(value, rel=1e-9, abs=1e-12), name
    # ... and the single precision of OpenCRG is all that parts it from the ISO road
    exact = metrics(params)
    assert from_file['rms_dyn_tire_load_front'] == pytest.approx(
        exact['rms_dyn_tire_load_front'], rel=1e-5)


@pytest.mark.parametrize('content, message', [
    (None, 'does not exist'),
    (b'hello world\n', 'is not a readable OpenCRG file: Failed to load CRG file'),
    ('truncated', 'does not contain enough records'),
])
def test_missing_truncated_or_foreign_files_are_refused_with_the_reason(
        library_file, tmp_path, content, message):
    path = tmp_path / 'road.crg'
    if content == 'truncated':
        data = library_file.read_bytes()
        path.write_bytes(data[:len(data) // 2])
    elif content is not None:
        path.write_bytes(content)
    with pytest.raises(ValueError, match=message):
        simulate(RunConfig.load(extra={'profile': 'crg', 'profile_file': str(path)}))


def test_a_road_too_short_or_a_wheel_off_the_surface_is_refused_before_the_run(library_file):
    with pytest.raises(ValueError, match=r'covers 0 to 79.9 m, but the run needs up to 221 m'):
        simulate(RunConfig.load(extra={'profile': 'crg', 'profile_file': str(library_file),
                                       'duration': 10.0}))
    with pytest.raises(ValueError, match=r'a wheel at v=2.341 m is off the surface, which '
                                         r'spans v from -2 to 2 m'):
        simulate(RunConfig.load(extra={'profile': 'crg', 'profile_file': str(library_file),
                                       'crg_lateral_offset': 1.8, 'duration': 2.0}))
    with pytest.raises(ParameterError, match="profile='crg' needs profile_file"):
        RunConfig.load(extra={'profile': 'crg'})


@pytest.mark.ros
def test_the_road_node_publishes_a_crg_road_as_the_core_reads_it(library_file, tmp_path):
    pytest.importorskip('rclpy')
    from test_pipeline import assert_same_as_core

    from fullcar_sim.app.runner import run_pipeline
    from fullcar_sim.io.results import read_samples
    params = RunConfig.load(extra={'profile': 'crg', 'profile_file': str(library_file),
                                   'duration': 1.5, 'real_time_factor': 0.0})
    result = run_pipeline(params.to_values(), tmp_path, timeout=240)
    assert result['complete'] and result['samples'] == 151
    assert_same_as_core(read_samples(tmp_path, params), params.to_values())
