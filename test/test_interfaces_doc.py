# SPDX-License-Identifier: Apache-2.0
"""
docs/interfaces.md against the running graph: every table tells the truth (issue 14).

Every node of the simulation (and ros2_control_bridge on its own) is started; the ROS graph
says what each publishes, subscribes, serves and calls, with the types. Each node's table
in docs/interfaces.md must name all of it, with the same kind and type, and every row of
the table must be there. Only what every rclpy node has (parameter services, /rosout,
/parameter_events, the type description service) and what the page documents once for
every node (/dressing/alive, /diagnostics, /clock under simulated time) are left out.
"""

import pathlib
import re
import time

import pytest
import rclpy
from ros_harness import NodeProcess
from system_harness import System

pytestmark = pytest.mark.ros
ROOT = pathlib.Path(__file__).resolve().parents[1]
PAGE = ROOT / 'docs' / 'interfaces.md'
EVERY_NODE = {'/rosout', '/parameter_events', '/dressing/alive', '/diagnostics', '/clock'}
EVERY_NODE_SERVICE = ('/describe_parameters', '/get_parameter_types', '/get_parameters',
                      '/list_parameters', '/set_parameters', '/set_parameters_atomically',
                      '/get_type_description')
KINDS = {'publishes': 'pub', 'subscribes': 'sub', 'service': 'srv', 'services': 'srv',
         'service client': 'cli', 'service clients': 'cli', 'serves': 'http'}


def documented(node_name):
    """Return {(name, kind): type or None} from the node's table in docs/interfaces.md."""
    text = PAGE.read_text()
    match = re.search(rf'^### {node_name} \(`ros2 run baxter_dressing {node_name}`\)$(.*?)'
                      r'(?=^### |\Z)', text, re.MULTILINE | re.DOTALL)
    assert match, f'no section for {node_name}'
    rows = {}
    for line in match.group(1).split('\n'):
        if not line.startswith('| `') and not line.startswith('| /'):
            continue
        cells = [cell.strip() for cell in line.strip('|').split(' | ')]
        names = re.findall(r'`(/[^`]+)`', cells[0])
        words = [kind.strip().strip('()').replace('and ', '')
                 for kind in re.split(r',| \(', cells[1]) if kind.strip()]
        if not names or not all(word in KINDS for word in words):
            continue  # another table of the section (the profile keys, say)
        kinds = [KINDS[word] for word in words]
        types = [f'{package}/{name}' for package, name in re.findall(
            r'\b([a-z_]+_msgs|std_srvs|rosgraph_msgs)/(\w+)', cells[2])]
        if not types and 'record' in cells[2]:
            types = ['std_msgs/String']  # the JSON records travel in std_msgs/String
        if len(kinds) == len(names) > 1 and cells[1].count(',') == len(names) - 1 \
                and '(' not in cells[1]:
            pairs = zip(names, kinds)  # 'publishes, subscribes' for two names: in order
        else:
            pairs = [(name, kind) for name in names for kind in kinds]
        for name, kind in pairs:
            # One type for all the row's names, or one for each, in order.
            type_name = (types[names.index(name)] if len(types) == len(names) > 1
                         else types[0] if types else None)
            rows[(name, kind)] = type_name
    return rows


def in_graph(node, node_name):
    """Return {(name, kind): [types]} that the graph shows for ``node_name``."""
    found = {}
    queries = (('pub', node.get_publisher_names_and_types_by_node),
               ('sub', node.get_subscriber_names_and_types_by_node),
               ('srv', node.get_service_names_and_types_by_node),
               ('cli', node.get_client_names_and_types_by_node))
    for kind, query in queries:
        for name, types in query(node_name, '/'):
            if name in EVERY_NODE or (kind in ('srv', 'cli') and name.startswith(
                    f'/{node_name}/') and name.endswith(EVERY_NODE_SERVICE)):
                continue
            found[(name, kind)] = [t.replace('/msg/', '/').replace('/srv/', '/')
                                   for t in types]
    return found


def wait_for_graph(client, names, timeout=60.0, complete=lambda graph: True):
    """
    Spin until every node of ``names`` is in the graph and has stopped growing.

    Stopped growing: unchanged for 20 spins once ``complete(graph)`` holds (every documented
    row is there), else for 10 s. A node is in the graph before its topics are: arm_planner
    loads its planning scene first, and on a busy machine its topics came after a shorter
    pause (CI of f8b6431), which a comparison then reported missing.
    """
    previous = None
    stable = 0
    since = time.monotonic()

    def settled():
        nonlocal previous, stable, since
        present = set(client.node.get_node_names())
        if not set(names) <= present:
            return False
        now = {name: in_graph(client.node, name) for name in names}
        if now != previous:
            stable, since = 0, time.monotonic()
        else:
            stable += 1
        previous = now
        return stable >= 20 and (complete(now) or time.monotonic() - since > 10.0)

    assert client.spin_until(settled, timeout), (set(names) - set(client.node.get_node_names()))
    return previous


def compare(node_name, graph, also=()):
    """
    Return the differences between the node's table and the graph, as sentences.

    ``also`` names nodes whose tables the node keeps too (the bridge keeps arm_sim's
    contract rows): what the graph shows may be in them, what they say is not required.
    """
    rows = documented(node_name)
    others = {}
    for other in also:
        others.update(documented(other))
    problems = []
    for (name, kind), types in sorted(graph.items()):
        if (name, kind) in others and (name, kind) not in rows:
            if others[(name, kind)] and others[(name, kind)] not in types:
                problems.append(f'{node_name}: {kind} {name} is {types}, the table says '
                                f'{others[(name, kind)]}')
            continue
        if (name, kind) not in rows:
            problems.append(f'{node_name}: {kind} {name} ({types}) is not in its table')
        elif rows[(name, kind)] and rows[(name, kind)] not in types:
            problems.append(f'{node_name}: {kind} {name} is {types}, the table says '
                            f'{rows[(name, kind)]}')
    for (name, kind) in sorted(rows):
        if kind != 'http' and (name, kind) not in graph and name not in EVERY_NODE:
            problems.append(f'{node_name}: the table says {kind} {name}; the node does not')
    return problems


def test_every_table_of_the_simulation_is_the_graph(tmp_path):
    """The eight nodes of a simulated episode, with the page and the voice."""
    system = System(tmp_path, tmp_path / 'maps', switches=('web', 'speech'),
                    web_port=0)
    try:
        names = [node.name for node in system.nodes]
        assert len(names) == 8, names
        graph = wait_for_graph(system.client, names, complete=lambda graph: not any(
            compare(name, graph[name]) for name in names))
        problems = []
        for name in names:
            problems += compare(name, graph[name])
        assert not problems, '\n'.join(problems)
        # The README's table at a glance names every one of them too.
        readme = (ROOT / 'README.md').read_text()
        absent = sorted({topic for node in graph.values() for topic, _ in node
                         if f'`{topic}`' not in readme})
        assert not absent, f'not in the README: {absent}'
    finally:
        system.close()


def test_the_bridge_table_is_the_graph(tmp_path):
    """ros2_control_bridge alone: its contract side and its controller side."""
    bridge = NodeProcess('ros2_control_bridge', log_dir=tmp_path)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('interfaces_doc_client', context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)

    class Client:
        pass

    client = Client()
    client.node = node

    def spin_until(predicate, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not predicate():
            executor.spin_once(timeout_sec=0.02)
        return predicate()

    client.spin_until = spin_until
    try:
        graph = wait_for_graph(client, ['ros2_control_bridge'], complete=lambda graph: not compare(
            'ros2_control_bridge', graph['ros2_control_bridge'], also=('arm_sim',)))
        # Toward the dressing nodes it is the arm driver: arm_sim's contract rows.
        problems = compare('ros2_control_bridge', graph['ros2_control_bridge'],
                           also=('arm_sim',))
        assert not problems, '\n'.join(problems)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        bridge.stop()
