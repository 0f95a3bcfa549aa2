# SPDX-License-Identifier: Apache-2.0
"""The one bringup description, read by dressing_episode and the launch file."""

import ast
import pathlib

from baxter_dressing.bringup_description import (
    DescriptionError, load_description, node_overrides)
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_description_names_every_node_with_existing_parameter_files():
    """Six nodes, each with its parameter file, and arm_sim is the clock."""
    nodes, arguments = load_description(ROOT / 'config' / 'bringup.yaml')
    names = [node.name for node in nodes]
    assert names == ['arm_sim', 'skeleton_publisher', 'vision', 'constraint_kb',
                     'arm_planner', 'executive']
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
