"""`colcon build` of the package installs what `ros2 run` and the ament index need."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
COLCON = Path(sys.executable).parent / 'colcon'
PACKAGE_FILES = ('package.xml', 'setup.py', 'setup.cfg', 'README.md', 'resource', 'config',
                 'launch', 'fullcar_sim')


@pytest.fixture(scope='module')
def install(tmp_path_factory):
    if not COLCON.exists():
        pytest.skip('colcon is not installed (pip route: make test installs it)')
    workspace = tmp_path_factory.mktemp('ws')
    source = workspace / 'src' / 'fullcar_sim'
    source.mkdir(parents=True)
    for name in PACKAGE_FILES:
        path = REPO / name
        if path.is_dir():
            shutil.copytree(path, source / name, ignore=shutil.ignore_patterns('__pycache__'))
        else:
            shutil.copy2(path, source / name)
    completed = subprocess.run([str(COLCON), 'build', '--event-handlers', 'console_cohesion-'],
                               cwd=workspace, capture_output=True, text=True, timeout=600)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    return workspace / 'install' / 'fullcar_sim'


def test_executables_are_installed_where_ros2_run_looks(install):
    site = next((install / 'lib').glob('python3*/site-packages'))
    env = {**os.environ, 'PYTHONPATH': str(site), 'AMENT_PREFIX_PATH': str(install)}
    for name in ('simulator', 'road_profile', 'analysis'):
        executable = install / 'lib' / 'fullcar_sim' / name
        assert executable.is_file() and os.access(executable, os.X_OK), executable
        # The installed script runs the installed package: it refuses an
        # integer for a double with the schema's hint, and exits 2.
        completed = subprocess.run([str(executable), '--ros-args', '-p', 'motor_mass:=30'],
                                   capture_output=True, text=True, env=env, cwd=install,
                                   timeout=60)
        assert completed.returncode == 2, completed.stderr
        assert 'write 30.0' in completed.stderr


def test_index_marker_and_config_are_installed(install):
    assert (install / 'share' / 'ament_index' / 'resource_index' / 'packages'
            / 'fullcar_sim').is_file()
    assert (install / 'share' / 'fullcar_sim' / 'package.xml').is_file()
    for name in ('fullcar.yaml', 'in_wheel_motor.yaml', 'in_wheel_motor_damped.yaml'):
        assert (install / 'share' / 'fullcar_sim' / 'config' / name).is_file()
    assert (install / 'share' / 'fullcar_sim' / 'launch' / 'fullcar.launch.py').is_file()
    assert (install / 'share' / 'fullcar_sim' / 'config' / 'fullcar.rviz').is_file()


def test_ament_index_finds_the_package(install):
    code = ('from ament_index_python.packages import get_package_share_directory as g, '
            'get_package_prefix as p; print(g("fullcar_sim")); print(p("fullcar_sim"))')
    env = {**os.environ, 'AMENT_PREFIX_PATH': str(install)}
    completed = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                               env=env, timeout=60, cwd=install)
    assert completed.returncode == 0, completed.stderr
    share, prefix = completed.stdout.split()
    assert Path(share) == install / 'share' / 'fullcar_sim'
    assert Path(prefix) == install
