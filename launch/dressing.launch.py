# SPDX-License-Identifier: Apache-2.0
"""
Launch a dressing episode: ros2 launch baxter_dressing dressing.launch.py.

The nodes and parameter files come from config/bringup.yaml, the same description the
pip-route bringup (dressing_episode) reads. Every argument there is a launch argument with
its type, default and description (``ros2 launch baxter_dressing dressing.launch.py -s``),
e.g. profile:=wheelchair_175 template:=hat real_time_factor:=2.0 user_id:=42.

sim:=false is a real robot: arm_sim and skeleton_publisher are left out, every node runs
on the wall clock, and bridge:=true adds ros2_control_bridge in front of a ros2_control
joint_trajectory_controller. web:=false leaves out the caregiver page and speech:=false the
voice (both on by default, as in config/bringup.yaml). When a node exits with an error (a
bad parameter, a database that cannot be opened), the whole launch ends, saying which node
and why.
"""

import pathlib

from ament_index_python.packages import get_package_share_directory
from baxter_dressing.bringup_description import (
    argument_specs, default_text, load_bridge, load_description, load_switches,
    node_overrides, switched_on, typed_value)
from launch import LaunchDescription
from launch.actions import (
    DeclareLaunchArgument, EmitEvent, LogInfo, OpaqueFunction, RegisterEventHandler)
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

SWITCHES = {
    'sim': ('true', 'true: the simulated arm and person (arm_sim is the clock); '
                    'false: a real robot on the wall clock'),
    'bridge': ('false', 'with sim:=false: start ros2_control_bridge in front of a '
                        'joint_trajectory_controller'),
}


def _switch(context, name):
    text = LaunchConfiguration(name).perform(context).strip().lower()
    if text not in ('true', 'false'):
        raise RuntimeError(f'{name}:={text!r}: expected true or false')
    return text == 'true'


def _on_exit(event, context):
    if event.returncode == 0:
        return None
    reason = (f'{event.action.name} exited with code {event.returncode}; see its log above '
              f'(a bad parameter or an unusable file stops a node at start-up)')
    return [LogInfo(msg=f'dressing launch ends: {reason}'), EmitEvent(event=Shutdown(
        reason=reason))]


def _nodes(context, description, specs):
    nodes, arguments = load_description(description)
    sim = _switch(context, 'sim')
    values = {name: typed_value(spec, LaunchConfiguration(name).perform(context))
              for name, spec in specs.items()}
    overrides = node_overrides(arguments, values)
    on = {name for name in load_switches(description) if _switch(context, name)}
    chosen = [node for node in switched_on(nodes, on) if sim or not node.simulation]
    if not sim and _switch(context, 'bridge'):
        chosen.append(load_bridge(description))
    actions = []
    for node in chosen:
        action = Node(package='baxter_dressing', executable=node.name, name=node.name,
                      output='screen',
                      parameters=[str(path) for path in node.parameter_files]
                      + [{'use_sim_time': sim and not node.clock_source},
                         overrides.get(node.name, {})])
        actions += [action, RegisterEventHandler(OnProcessExit(target_action=action,
                                                               on_exit=_on_exit))]
    return actions


def generate_launch_description():
    """Declare the switches and one typed launch argument per bringup argument."""
    share = pathlib.Path(get_package_share_directory('baxter_dressing'))
    description = share / 'config' / 'bringup.yaml'
    specs = argument_specs(description)
    declared = [DeclareLaunchArgument(name, default_value=default, description=text)
                for name, (default, text) in SWITCHES.items()]
    declared += [DeclareLaunchArgument(name, default_value='true' if default else 'false',
                                       description=f'true: start {text}')
                 for name, (default, text) in load_switches(description).items()]
    declared += [DeclareLaunchArgument(name, default_value=default_text(spec),
                                       description=f'{spec.description} ({spec.kind})')
                 for name, spec in specs.items()]
    return LaunchDescription(declared + [
        OpaqueFunction(function=_nodes, args=[description, specs])])
