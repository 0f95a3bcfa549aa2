# SPDX-License-Identifier: Apache-2.0
"""Parameters tell the truth: live ones take effect, bad values and read-only ones are refused."""

import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters
from ros_harness import Client, NodeProcess

pytestmark = pytest.mark.ros


def value(kind, item):
    """Return a ParameterValue of a Python value."""
    if kind == 'double':
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=item)
    if kind == 'integer':
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=item)
    return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=item)


class Parameters:
    """The parameter services of one node."""

    def __init__(self, client, node):
        """Connect to ``node``'s services."""
        self.client = client
        self.set_service = client.node.create_client(SetParameters, f'/{node}/set_parameters')
        self.get_service = client.node.create_client(GetParameters, f'/{node}/get_parameters')
        self.describe_service = client.node.create_client(DescribeParameters,
                                                          f'/{node}/describe_parameters')

    def set(self, name, kind, item):  # noqa: A003
        """Set one parameter; return its SetParametersResult."""
        request = SetParameters.Request(parameters=[Parameter(name=name,
                                                              value=value(kind, item))])
        return self.client.call(self.set_service, request).results[0]

    def get(self, name):
        """Return one parameter's ParameterValue."""
        return self.client.call(self.get_service, GetParameters.Request(names=[name])).values[0]

    def describe(self, name):
        """Return one parameter's descriptor."""
        return self.client.call(self.describe_service,
                                DescribeParameters.Request(names=[name])).descriptors[0]


def test_executive_parameters_are_live_and_validated(tmp_path):
    """position_tolerance -5 and a bogus strategy are refused; 0.08 takes effect."""
    node = NodeProcess('executive', {'outbox_path': str(tmp_path / 'outbox.json')}, tmp_path)
    client = Client()
    try:
        parameters = Parameters(client, 'executive')
        refused = parameters.set('position_tolerance', 'double', -5.0)
        assert not refused.successful and 'position_tolerance' in refused.reason
        refused = parameters.set('selection_strategy', 'string', 'bogus')
        assert not refused.successful and 'nearest or uniform' in refused.reason
        assert parameters.set('position_tolerance', 'double', 0.08).successful
        assert parameters.get('position_tolerance').double_value == 0.08
        assert 'position_tolerance = 0.08' in node.log()
        refused = parameters.set('seed', 'integer', 5)
        assert not refused.successful  # read-only: its draws begin at start-up
        assert parameters.describe('seed').read_only
        assert parameters.describe('template').read_only
    finally:
        client.close()
        node.stop()


def test_ranges_are_declared_and_enforced(tmp_path):
    """The epsilon of vision has a range that describe shows and a set cannot leave."""
    node = NodeProcess('vision', {}, tmp_path)
    client = Client()
    try:
        parameters = Parameters(client, 'vision')
        descriptor = parameters.describe('epsilon')
        assert descriptor.read_only and descriptor.floating_point_range
        assert descriptor.floating_point_range[0].from_value == pytest.approx(0.001)
        assert not parameters.set('epsilon', 'double', 0.05).successful  # read at start-up
    finally:
        client.close()
        node.stop()


def test_a_bad_start_up_value_stops_the_node_with_the_reason(tmp_path):
    """An override outside its range, or of the wrong type, exits 2 and says why."""
    for parameters, expected in (({'gamma': 100.0}, 'gamma'), ({'gamma': 'slow'}, 'gamma')):
        node = NodeProcess('vision', parameters, tmp_path)
        assert node.process.wait(timeout=20) == 2
        assert f'parameter {expected}' in node.log(), node.log()
        node.stop()


def test_an_unknown_collision_backend_stops_the_planner_with_the_reason(tmp_path):
    """arm_planner's collision_backend must be pybullet or numpy."""
    node = NodeProcess('arm_planner', {'collision_backend': 'fcl',
                                       'reachability_cache': str(tmp_path / 'maps')}, tmp_path)
    assert node.process.wait(timeout=60) == 2
    assert 'parameter collision_backend' in node.log(), node.log()
    node.stop()
