# SPDX-License-Identifier: Apache-2.0
"""Every node publishes its health on /diagnostics at 1 Hz: state, rates, errors."""

from diagnostic_msgs.msg import DiagnosticArray
import pytest
from ros_harness import Client, NodeProcess

pytestmark = pytest.mark.ros


def test_nodes_report_state_rates_and_errors(tmp_path):
    """The vision and constraint_kb nodes report their state, topic rates and failures."""
    nodes = [NodeProcess('vision', {}, tmp_path),
             NodeProcess('constraint_kb', {'database_path': str(tmp_path / 'kb.db')},
                         tmp_path)]
    client = Client()
    try:
        statuses = {}

        def on_diagnostics(array):
            for status in array.status:
                statuses[status.name] = status
        client.node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
        names = ('baxter_dressing: vision', 'baxter_dressing: constraint_kb')
        assert client.spin_until(lambda: all(name in statuses for name in names), 20)
        vision = statuses[names[0]]
        values = {value.key: value.value for value in vision.values}
        assert vision.message == 'the person is lost'
        assert vision.level == b'\x01'  # WARN: nobody is tracked
        assert '/skeleton (Hz)' in values and values['callback failures'] == '0'
        assert values['rejected frames'] == '0'
        kb = {value.key: value.value for value in statuses[names[1]].values}
        assert kb['database'] == str(tmp_path / 'kb.db') and kb['rejected records'] == '0'
    finally:
        client.close()
        for node in nodes:
            node.stop()
