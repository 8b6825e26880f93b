"""The fullcar_sim pipeline, paced as `fullcar-sim run` paces it.

    ros2 launch fullcar_sim fullcar.launch.py motor_mass:=30.0 profile:=iso8608
    ros2 launch fullcar_sim fullcar.launch.py namespace:=/car2 record:=bags/car2 view:=true

A thin wrapper over :func:`fullcar_sim.app.launch_plan.launch_nodes`, the plan that
`fullcar-sim run` uses too: which nodes start, and every node's parameters.
"""

from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from fullcar_sim.app.launch_plan import ARGUMENTS, launch_nodes
from launch import LaunchDescription


def _nodes(context):
    arguments = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    return [Node(package='fullcar_sim', executable=node.executable,
                 namespace=node.namespace or None, parameters=[node.parameters],
                 output='screen')
            for node in launch_nodes(arguments)]


def generate_launch_description():
    """The launch arguments (ARGUMENTS), then the nodes they make."""
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text)
         for name, (default, text) in ARGUMENTS.items()]
        + [OpaqueFunction(function=_nodes)])
