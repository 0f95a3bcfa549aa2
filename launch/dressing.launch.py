# SPDX-License-Identifier: Apache-2.0
"""
Launch a simulated dressing episode: ros2 launch baxter_dressing dressing.launch.py.

The nodes and parameter files come from config/bringup.yaml, the same description the
pip-route bringup (dressing_episode) reads. Every argument of that file is a launch
argument, e.g. profile:=wheelchair_175 template:=hat real_time_factor:=2.0.
"""

import pathlib

from ament_index_python.packages import get_package_share_directory
from baxter_dressing.bringup_description import load_description, node_overrides
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
import yaml


def _nodes(context, nodes, arguments):
    values = {name: LaunchConfiguration(name).perform(context) for name in arguments}
    # Launch arguments are text; parameters keep their types (3.0 is a double).
    typed = {name: yaml.safe_load(value) if value else value for name, value in values.items()}
    overrides = node_overrides(arguments, typed)
    return [Node(package='baxter_dressing', executable=node.name, name=node.name,
                 output='screen',
                 parameters=[str(path) for path in node.parameter_files]
                 + [{'use_sim_time': not node.clock_source}, overrides.get(node.name, {})])
            for node in nodes]


def generate_launch_description():
    """Declare one launch argument per bringup argument and start every node."""
    share = pathlib.Path(get_package_share_directory('baxter_dressing'))
    nodes, arguments = load_description(share / 'config' / 'bringup.yaml')
    declared = [DeclareLaunchArgument(name, default_value='',
                                      description=f'sets {", ".join(f"{n}.{p}" for n, p in t)}')
                for name, t in arguments.items()]
    return LaunchDescription(declared + [
        OpaqueFunction(function=_nodes, args=[nodes, arguments])])
