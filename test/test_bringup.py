# SPDX-License-Identifier: Apache-2.0
"""The one bringup description, read by dressing_episode and the launch file."""

import ast
import pathlib

from xml.etree import ElementTree

from baxter_dressing.bringup_description import (
    argument_specs, DDS_PROFILE_VARIABLES, default_text, DescriptionError, load_bridge,
    load_description, load_switches, node_overrides, simulation_dds_environment, switched_on,
    typed_value)
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_description_names_every_node_with_existing_parameter_files():
    """Eight nodes, each with its parameter file, and arm_sim is the clock."""
    nodes, arguments = load_description(ROOT / 'config' / 'bringup.yaml')
    names = [node.name for node in nodes]
    assert names == ['arm_sim', 'skeleton_publisher', 'vision', 'constraint_kb',
                     'arm_planner', 'executive', 'caregiver_web', 'speech']
    assert [node.name for node in nodes if node.clock_source] == ['arm_sim']
    for node in nodes:
        assert (ROOT / 'baxter_dressing' / 'nodes' / f'{node.name}.py').is_file()
        text = node.parameter_files[0].read_text()
        assert text.lstrip('#').find(f'{node.name}:') >= 0
    assert ('constraint_kb', 'user_id') in arguments['user_id']


def test_every_node_is_an_entry_point():
    """setup.py installs an executable for each node of the description."""
    setup = (ROOT / 'setup.py').read_text()
    for node in load_description(ROOT / 'config' / 'bringup.yaml')[0]:
        assert f"'{node.name}': 'baxter_dressing.nodes.{node.name}:main'" in setup


def test_a_simulated_episode_brings_its_dds_profile_unless_one_is_set():
    """config/fastdds_simulation.xml: announcements every 0.5 s; a profile already set wins."""
    config = ROOT / 'config'
    environment = simulation_dds_environment(config, {})
    assert environment == {'FASTRTPS_DEFAULT_PROFILES_FILE':
                           str(config / 'fastdds_simulation.xml')}
    for name in DDS_PROFILE_VARIABLES:
        assert simulation_dds_environment(config, {name: '/etc/my_dds.xml'}) == {}
    assert simulation_dds_environment(config, {DDS_PROFILE_VARIABLES[0]: ''}) == environment
    space = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'
    profile = ElementTree.parse(config / 'fastdds_simulation.xml').getroot()
    (participant,) = profile.findall(f'{space}participant')
    assert participant.get('is_default_profile') == 'true'
    period = participant.find(f'{space}rtps/{space}builtin/{space}discovery_config/'
                              f'{space}leaseAnnouncement')
    assert (int(period.find(f'{space}sec').text), int(period.find(f'{space}nanosec').text)) \
        == (0, 500_000_000)
    assert "share('config/*.xml')" in (ROOT / 'setup.py').read_text()


def test_overrides_and_errors(tmp_path):
    """Arguments map onto node parameters; empty values are left out; bad files are named."""
    _, arguments = load_description(ROOT / 'config' / 'bringup.yaml')
    overrides = node_overrides(arguments, {'user_id': 'alice', 'profile': ''})
    assert overrides == {'executive': {'user_id': 'alice'},
                         'constraint_kb': {'user_id': 'alice'}}
    with pytest.raises(DescriptionError, match='unknown argument'):
        node_overrides(arguments, {'colour': 'red'})
    bad = tmp_path / 'bringup.yaml'
    bad.write_text('nodes:\n  - name: vision\n    parameters: [missing.yaml]\n')
    with pytest.raises(DescriptionError, match='not found'):
        load_description(bad)


def test_launch_file_reads_the_same_description():
    """The launch file is valid Python that loads config/bringup.yaml through this module."""
    source = (ROOT / 'launch' / 'dressing.launch.py').read_text()
    tree = ast.parse(source)
    names = {node.name for node in ast.walk(tree) if isinstance(node, ast.FunctionDef)}
    assert 'generate_launch_description' in names
    assert 'load_description' in source and "'bringup.yaml'" in source


def test_arguments_have_types_descriptions_and_the_parameter_files_defaults():
    """Each argument is typed and described; its default is its parameter file's value."""
    specs = argument_specs(ROOT / 'config' / 'bringup.yaml')
    _, arguments = load_description(ROOT / 'config' / 'bringup.yaml')
    assert set(specs) == set(arguments)
    assert all(spec.description for spec in specs.values())
    assert specs['user_id'].kind == 'string' and specs['user_id'].default == 'default'
    assert specs['real_time_factor'].kind == 'double'
    assert specs['real_time_factor'].default == 1.0
    assert specs['seed'].kind == 'integer' and specs['seed'].default == 0
    assert specs['auto_start'].kind == 'bool' and specs['auto_start'].default is False
    assert default_text(specs['auto_start']) == 'false'
    assert specs['profile'].default == 'standing_162'


@pytest.mark.parametrize('name, text, value', [
    ('user_id', '42', '42'), ('user_id', 'yes', 'yes'), ('user_id', 'on', 'on'),
    ('real_time_factor', '3', 3.0), ('seed', '7', 7), ('auto_start', 'True', True),
    ('auto_start', 'false', False), ('profile', '', '')])
def test_launch_text_keeps_its_declared_type(name, text, value):
    """Strings stay strings (user_id:=42 is "42"); numbers and booleans are parsed."""
    spec = argument_specs(ROOT / 'config' / 'bringup.yaml')[name]
    result = typed_value(spec, text)
    assert result == value and type(result) is type(value)


@pytest.mark.parametrize('name, text', [('seed', '1.5'), ('auto_start', 'yes'),
                                        ('real_time_factor', 'fast')])
def test_launch_text_of_the_wrong_type_is_refused(name, text):
    """A value that is not of the argument's type is refused with the reason."""
    with pytest.raises(DescriptionError, match='is not a'):
        typed_value(argument_specs(ROOT / 'config' / 'bringup.yaml')[name], text)


def test_hardware_leaves_out_the_simulators_and_the_bridge_is_described():
    """arm_sim and skeleton_publisher are the simulation; the bridge has its own entry."""
    nodes, _ = load_description(ROOT / 'config' / 'bringup.yaml')
    assert [node.name for node in nodes if node.simulation] == ['arm_sim',
                                                                'skeleton_publisher']
    bridge = load_bridge(ROOT / 'config' / 'bringup.yaml')
    assert bridge.name == 'ros2_control_bridge' and bridge.parameter_files[0].is_file()
    setup = (ROOT / 'setup.py').read_text()
    assert "'ros2_control_bridge': 'baxter_dressing.nodes.ros2_control_bridge:main'" in setup


def test_launch_file_has_the_switches_and_ends_on_a_failed_node():
    """The sim and bridge switches, typed arguments, a shutdown when a node exits badly."""
    source = (ROOT / 'launch' / 'dressing.launch.py').read_text()
    for text in ("'sim'", "'bridge'", 'argument_specs', 'typed_value', 'OnProcessExit',
                 'Shutdown', 'use_sim_time', 'load_bridge'):
        assert text in source, text


def test_the_camera_pose_is_set_in_one_place():
    """config/kinect.yaml holds it; vision, skeleton_publisher, arm_planner load it; no other."""
    from baxter_dressing.bringup_description import camera_pose
    translation, rpy, frame = camera_pose(ROOT / 'config' / 'kinect.yaml')
    assert translation == [0.10, 0.0, 0.80] and rpy == [0.0, 0.25, 0.0] and frame == 'kinect'
    nodes, _ = load_description(ROOT / 'config' / 'bringup.yaml')
    loading = {node.name for node in nodes
               if ROOT / 'config' / 'kinect.yaml' in node.parameter_files}
    assert loading == {'vision', 'skeleton_publisher', 'arm_planner'}
    for path in (ROOT / 'config').glob('*.yaml'):
        if path.name != 'kinect.yaml':
            assert 'kinect_translation:' not in path.read_text(), path


def test_the_rviz_view_shows_topics_the_package_publishes():
    """rviz/dressing.rviz: fixed frame base; every topic it names is in docs/interfaces.md."""
    import yaml
    view = yaml.safe_load((ROOT / 'rviz' / 'dressing.rviz').read_text())
    manager = view['Visualization Manager']
    assert manager['Global Options']['Fixed Frame'] == 'base'
    readme = (ROOT / 'docs' / 'interfaces.md').read_text()
    topics = []
    for display in manager['Displays']:
        for key in ('Topic', 'Description Topic'):
            if key in display:
                topics.append(display[key]['Value'])
    assert '/sim/markers' in topics and '/robot_description' in topics
    for topic in topics:
        assert f'`{topic}`' in readme, topic
    setup = (ROOT / 'setup.py').read_text()
    assert "share('rviz/*.rviz')" in setup


def test_the_page_and_the_voice_are_behind_switches_that_default_on(tmp_path):
    """caregiver_web and speech have switches, on by default; switched off they are left out."""
    description = ROOT / 'config' / 'bringup.yaml'
    nodes, _ = load_description(description)
    switches = load_switches(description)
    defaults = {name: default for name, (default, _) in switches.items()}
    assert defaults == {'web': True, 'speech': True}
    assert {node.name: node.switch for node in nodes if node.switch} == {
        'caregiver_web': 'web', 'speech': 'speech'}
    chosen = [node.name for node in switched_on(nodes, {'speech'})]
    assert chosen[-2:] == ['executive', 'speech']
    assert len(switched_on(nodes, set())) == 6
    source = (ROOT / 'launch' / 'dressing.launch.py').read_text()
    assert 'load_switches' in source and 'switched_on' in source
    bad = tmp_path / 'bringup.yaml'
    bad.write_text('nodes:\n  - name: vision\n    switch: radio\n')
    with pytest.raises(DescriptionError, match='undeclared switches'):
        load_switches(bad)
