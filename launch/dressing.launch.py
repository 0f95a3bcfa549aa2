# SPDX-License-Identifier: Apache-2.0
"""
Launch a dressing episode: ros2 launch baxter_dressing dressing.launch.py.

The nodes and parameter files come from config/bringup.yaml, the same description the
pip-route bringup (dressing_episode) reads. Every argument there is a launch argument with
its type, default and description (``ros2 launch baxter_dressing dressing.launch.py -s``),
e.g. profile:=wheelchair_175 template:=hat real_time_factor:=2.0 user_id:=42.

sim:=false is a real robot: arm_sim and skeleton_publisher are left out, every node runs
on the wall clock, and bridge:=true adds ros2_control_bridge in front of a ros2_control
joint_trajectory_controller. When a node exits with an error (a bad parameter, a database
that cannot be opened), the whole launch ends, saying which node and why.

rviz:=true opens RViz with the package's rviz/dressing.rviz (fixed frame base), with
robot_state_publisher (the URDF on /robot_description, TF from /robot/joint_states) and
the static transform base -> kinect from config/kinect.yaml, each where it is installed.
record:=PATH records every topic with ros2 bag (MCAP) into PATH. web:=false leaves out the
caregiver page and speech:=false the voice (both on by default, as in config/bringup.yaml).
"""

import os
import pathlib

from ament_index_python.packages import (
    get_package_prefix, get_package_share_directory, PackageNotFoundError)
from baxter_dressing.bringup_description import (
    argument_specs, camera_pose, default_text, load_bridge, load_description, load_switches,
    node_overrides, simulation_dds_environment, switched_on, typed_value)
from launch import LaunchDescription
from launch.actions import (
    DeclareLaunchArgument, EmitEvent, ExecuteProcess, LogInfo, OpaqueFunction,
    RegisterEventHandler)
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

SWITCHES = {
    'sim': ('true', 'true: the simulated arm and person (arm_sim is the clock); '
                    'false: a real robot on the wall clock'),
    'bridge': ('false', 'with sim:=false: start ros2_control_bridge in front of a '
                        'joint_trajectory_controller'),
    'rviz': ('false', 'true: open RViz (rviz/dressing.rviz) with robot_state_publisher and '
                      'the base -> kinect transform, where they are installed'),
}
RECORD = ('', 'a folder: record every topic there with ros2 bag, MCAP storage; empty: no')


def _installed(package):
    try:
        get_package_prefix(package)
        return True
    except PackageNotFoundError:
        return False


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
    # Simulation: quick DDS discovery (config/fastdds_simulation.xml) unless a profile is set.
    environment = (simulation_dds_environment(description.parent, os.environ) if sim else {})
    for node in chosen:
        action = Node(package='baxter_dressing', executable=node.name, name=node.name,
                      output='screen', additional_env=environment,
                      parameters=[str(path) for path in node.parameter_files]
                      + [{'use_sim_time': sim and not node.clock_source},
                         overrides.get(node.name, {})])
        actions += [action, RegisterEventHandler(OnProcessExit(target_action=action,
                                                               on_exit=_on_exit))]
    return actions + _viewers(context, description.parent.parent, sim)


def _viewers(context, share, sim):
    actions = []
    record = LaunchConfiguration('record').perform(context).strip()
    if record:
        actions.append(ExecuteProcess(cmd=['ros2', 'bag', 'record', '--all', '--storage',
                                           'mcap', '--output', record], output='screen'))
    if not _switch(context, 'rviz'):
        return actions
    missing = [package for package in ('rviz2', 'robot_state_publisher', 'tf2_ros')
               if not _installed(package)]
    if missing:
        actions.append(LogInfo(msg=f'rviz:=true: not installed here: {", ".join(missing)} '
                                   f'(apt install ros-jazzy-desktop); left out'))
    translation, rpy, frame = camera_pose(share / 'config' / 'kinect.yaml')
    if 'tf2_ros' not in missing:
        actions.append(Node(
            package='tf2_ros', executable='static_transform_publisher', name='kinect_frame',
            arguments=['--x', str(translation[0]), '--y', str(translation[1]),
                       '--z', str(translation[2]), '--roll', str(rpy[0]), '--pitch',
                       str(rpy[1]), '--yaw', str(rpy[2]), '--frame-id', 'base',
                       '--child-frame-id', frame]))
    if 'robot_state_publisher' not in missing:
        urdf = (share / 'urdf' / 'baxter.urdf').read_text(encoding='utf-8')
        actions.append(Node(
            package='robot_state_publisher', executable='robot_state_publisher',
            parameters=[{'robot_description': urdf, 'use_sim_time': sim}],
            remappings=[('joint_states', '/robot/joint_states')]))
    if 'rviz2' not in missing:
        actions.append(Node(package='rviz2', executable='rviz2', output='screen',
                            arguments=['-d', str(share / 'rviz' / 'dressing.rviz')],
                            parameters=[{'use_sim_time': sim}]))
    return actions


def generate_launch_description():
    """Declare the switches and one typed launch argument per bringup argument."""
    share = pathlib.Path(get_package_share_directory('baxter_dressing'))
    description = share / 'config' / 'bringup.yaml'
    specs = argument_specs(description)
    declared = [DeclareLaunchArgument(name, default_value=default, description=text)
                for name, (default, text) in SWITCHES.items()]
    declared.append(DeclareLaunchArgument('record', default_value=RECORD[0],
                                          description=RECORD[1]))
    declared += [DeclareLaunchArgument(name, default_value='true' if default else 'false',
                                       description=f'true: start {text}')
                 for name, (default, text) in load_switches(description).items()]
    declared += [DeclareLaunchArgument(name, default_value=default_text(spec),
                                       description=f'{spec.description} ({spec.kind})')
                 for name, spec in specs.items()]
    return LaunchDescription(declared + [
        OpaqueFunction(function=_nodes, args=[description, specs])])
