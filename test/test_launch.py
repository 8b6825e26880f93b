"""The launch file: the plan it shares with `fullcar-sim run`, and the file itself,
run when `launch` can be imported and checked by its structure when it cannot
(the pip route has no `launch`)."""

import ast
from pathlib import Path

import pytest

from fullcar_sim.app.launch_plan import ARGUMENTS, launch_nodes, pipeline_plan
from fullcar_sim.core.config.schema import ParameterError, defaults

LAUNCH_FILE = Path(__file__).resolve().parent.parent / 'launch' / 'fullcar.launch.py'


def test_the_plan_starts_the_pipeline_paced_by_its_consumers(tmp_path):
    shared, names = pipeline_plan(defaults())
    assert names == ('simulator', 'road_profile', 'analysis') and shared['ack_consumers'] == 1
    shared, names = pipeline_plan(defaults(), record=tmp_path / 'bag', view=True)
    assert names[-2:] == ('recorder', 'visualizer')
    # the recorder paces the simulator, the visualizer never does
    assert shared['ack_consumers'] == 2 and shared['bag_path'] == str(tmp_path / 'bag')


def test_a_controller_answers_the_laws_made_external_or_else_the_suspension():
    shared, names = pipeline_plan(defaults(), controller='my_controller', lockstep=False)
    assert names[-1] == 'my_controller' and shared['controller_in_loop'] is False
    assert shared['suspension_control'] == 'external' and shared['torque_control'] == 'none'
    torque_only = {**defaults(), 'motor_mass': 30.0, 'manoeuvre': 'step_steer',
                   'torque_control': 'external'}
    shared, _ = pipeline_plan(torque_only, controller='my_controller')
    assert shared['suspension_control'] == 'passive' and shared['torque_control'] == 'external'
    assert shared['controller_in_loop'] is True


def test_launch_arguments_become_the_nodes_parameters(tmp_path):
    nodes = launch_nodes({'motor_mass': '30.0', 'profile': 'iso8608', 'namespace': '/car2',
                          'record': str(tmp_path / 'bag')})
    assert [n.executable for n in nodes] == ['simulator', 'road_profile', 'analysis',
                                            'recorder']
    for node in nodes:
        assert node.namespace == '/car2'
        assert node.parameters['motor_mass'] == 30.0 and node.parameters['profile'] == 'iso8608'
        assert node.parameters['ack_consumers'] == 2
    assert launch_nodes({})[0].parameters == pipeline_plan(defaults())[0]


def test_bad_launch_arguments_are_refused_before_anything_starts():
    with pytest.raises(ParameterError, match='write 30.0'):
        launch_nodes({'motor_mass': '30'})
    with pytest.raises(ParameterError, match="profile='gravel'"):
        launch_nodes({'profile': 'gravel'})


def test_the_launch_file_declares_every_argument_and_wraps_the_plan():
    tree = ast.parse(LAUNCH_FILE.read_text())
    functions = {node.name for node in tree.body if isinstance(node, ast.FunctionDef)}
    assert 'generate_launch_description' in functions
    imported = {alias.name for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
                for alias in node.names}
    assert {'ARGUMENTS', 'launch_nodes', 'DeclareLaunchArgument', 'OpaqueFunction',
            'Node'} <= imported
    assert set(ARGUMENTS) >= {'params_file', 'motor_mass', 'profile', 'road_class', 'speed',
                              'duration', 'real_time_factor', 'namespace', 'record', 'view'}


def test_the_launch_file_runs_where_launch_is_installed():
    pytest.importorskip('launch')
    pytest.importorskip('launch_ros')
    from launch.launch_description_sources import PythonLaunchDescriptionSource

    from launch import LaunchContext
    description = PythonLaunchDescriptionSource(str(LAUNCH_FILE)).get_launch_description(
        LaunchContext())
    declared = {a.name for a in description.get_launch_arguments()}
    assert declared == set(ARGUMENTS)
