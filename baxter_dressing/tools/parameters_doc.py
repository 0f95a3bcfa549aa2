# SPDX-License-Identifier: Apache-2.0
"""
Write docs/parameters.md from the nodes' own parameter declarations (or check it).

Every node of the package is constructed once, in this process, with rclpy, and every
``declare_parameter`` call is recorded as it happens: the default the code passes, and the
descriptor (type, description, range, allowed values, read-only). The page also gives the
value each node's parameter file in config/ sets, which the bringup and the launch file
pass. ``--check PAGE`` exits 1, with a diff, when the page is not what the code declares
(test/test_parameters_doc.py), so the page cannot go stale.

Usage: ``python -m baxter_dressing.tools.parameters_doc [--output docs/parameters.md]``.
"""

import argparse
import difflib
import importlib
import os
import pathlib
import sys
import tempfile

import yaml

from ..resources import config_path

NODE_MODULES = ('executive', 'vision', 'skeleton_publisher', 'arm_planner', 'arm_sim',
                'constraint_kb', 'ros2_control_bridge', 'caregiver_web', 'speech')

# Values that let every node be constructed here without touching the user's files or
# ports; the page shows the declared defaults, never these.
SAFE_OVERRIDES = {
    'caregiver_web': {'port': 0},
    'constraint_kb': {'database_path': '{tmp}/constraints.db'},
    'executive': {'outbox_path': '{tmp}/outbox.json'},
    'speech': {'output': 'wav', 'output_directory': '{tmp}/speech'},
    'arm_planner': {'reachability_cache': '{tmp}/reachability'},
    'arm_sim': {'snapshot_path': '{tmp}/scene.png'},
}

# Declared by rclpy's Node itself, not by this package.
RCLPY_OWN = ('use_sim_time', 'start_type_description_service')

TYPE_NAMES = {1: 'bool', 2: 'integer', 3: 'double', 4: 'string', 5: 'byte[]', 6: 'bool[]',
              7: 'integer[]', 8: 'double[]', 9: 'string[]'}

HEADER = """# Parameters of every node

Generated from the nodes' own declarations by `python -m baxter_dressing.tools.parameters_doc`
(`test/test_parameters_doc.py` fails when this page differs from what the code declares).
*default* is the node's own, when it is started without a parameter file (`ros2 run
baxter_dressing <node>`); *parameter file* is what `config/<node>.yaml` (and, for the
camera pose, `config/kinect.yaml`) sets, which `dressing_episode` and the launch file pass.
*at run time*: `set` takes effect when set with `ros2 param set` (validated first, refused
with the reason when invalid); `read-only` is read at start-up, and `ros2 param set`
refuses it. A start-up value of the wrong type or outside its range stops the node with
exit code 2 and the reason. What each parameter does is told beside each node's topics in
[interfaces.md](interfaces.md).
"""


def _text(value):
    """Return a parameter value as the page shows it."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return f'`{value}`' if value else '(empty)'
    if isinstance(value, (list, tuple)):
        items = [repr(item) if isinstance(item, str) and not item else _text(item).strip('`')
                 for item in value]
        return '`[' + ', '.join(items) + ']`'
    if isinstance(value, float):
        return f'{value:g}'
    return str(value)


def _range(descriptor):
    """Return the range or allowed values of a descriptor, as text."""
    for ranges in (descriptor.floating_point_range, descriptor.integer_range):
        if ranges:
            low, high = ranges[0].from_value, ranges[0].to_value
            low_text = '' if abs(low) > 1e300 or low <= -2 ** 63 else f'{low:g}'
            high_text = '' if abs(high) > 1e300 or high >= 2 ** 63 - 1 else f'{high:g}'
            if low_text and high_text:
                return f'{low_text} to {high_text}'
            return f'at least {low_text}' if low_text else f'at most {high_text}'
    if descriptor.additional_constraints:
        return descriptor.additional_constraints.replace('|', '\\|')
    return ''


def _parameter_file(node_name, declared):
    """
    Return the ros__parameters that config/ sets for a node.

    Its own file counts whole; config/kinect.yaml (for every node, ``/**``) only for the
    parameters the node declares, as the bringup gives it to the nodes that read the pose.
    """
    values = {}
    for name in (f'{node_name}.yaml', 'kinect.yaml'):
        path = config_path(name)
        if not path.exists():
            continue
        data = yaml.safe_load(path.read_text()) or {}
        for key, section in data.items():
            if key in (node_name, '/**'):
                for parameter, value in (section or {}).get('ros__parameters', {}).items():
                    if name != 'kinect.yaml' or parameter in declared:
                        values[parameter] = value
    return values


def collect():
    """Construct every node and return {node name: [(name, default, descriptor), ...]}."""
    import rclpy
    from rclpy.node import Node

    declared = []
    original = Node.declare_parameter

    def recording(node, name, value=None, descriptor=None, ignore_override=False):
        result = original(node, name, value, descriptor, ignore_override)
        declared.append((name, value, result.type_, descriptor))
        return result

    found = {}
    with tempfile.TemporaryDirectory() as tmp:
        os.environ.setdefault('ROS_HOME', tmp)
        Node.declare_parameter = recording
        try:
            for module_name in NODE_MODULES:
                module = importlib.import_module(f'baxter_dressing.nodes.{module_name}')
                node_class = next(value for value in vars(module).values()
                                  if isinstance(value, type) and issubclass(value, Node)
                                  and getattr(value, 'NODE_NAME', None) == module_name)
                overrides = [f'{module_name}:{key}:={str(value).format(tmp=tmp)}'
                             for key, value in SAFE_OVERRIDES.get(module_name, {}).items()]
                arguments = ['--ros-args']
                for override in overrides:
                    arguments += ['-p', override]
                rclpy.init(args=arguments)
                del declared[:]
                node = node_class()
                try:
                    found[module_name] = [
                        (name, value, kind, descriptor) for name, value, kind, descriptor
                        in declared if name not in RCLPY_OWN]
                finally:
                    shutdown = getattr(node, 'on_shutdown', None)
                    if callable(shutdown):
                        shutdown()
                    node.destroy_node()
                    rclpy.try_shutdown()
        finally:
            Node.declare_parameter = original
    return found


def render(found):
    """Return the page for what ``collect`` found."""
    lines = [HEADER]
    for node_name, parameters in found.items():
        in_file = _parameter_file(node_name, {name for name, *_ in parameters})
        lines.append(f'## {node_name}\n')
        lines.append(f'`ros2 run baxter_dressing {node_name}`; parameter file '
                     f'`config/{node_name}.yaml`.\n')
        lines.append('| name | type | default | parameter file | range or values | at run time '
                     '| description |')
        lines.append('|---|---|---|---|---|---|---|')
        for name, value, kind, descriptor in sorted(parameters, key=lambda item: item[0]):
            file_value = _text(in_file[name]) if name in in_file else ''
            description = (descriptor.description if descriptor else '').replace('|', '\\|')
            lines.append(
                f'| `{name}` | {TYPE_NAMES.get(kind.value, "?")} | {_text(value)} | '
                f'{file_value} | {_range(descriptor) if descriptor else ""} | '
                f'{"read-only" if descriptor is None or descriptor.read_only else "set"} | '
                f'{description} |')
        unknown = sorted(set(in_file) - {name for name, *_ in parameters})
        if unknown:
            lines.append(f'\nIn the parameter file but not declared: {", ".join(unknown)}.')
        lines.append('')
    return '\n'.join(lines)


def main(argv=None):
    """Write or check the page; return the exit code."""
    parser = argparse.ArgumentParser(prog='parameters_doc', description=__doc__.split('\n')[1])
    parser.add_argument('--output', type=pathlib.Path, help='write the page here')
    parser.add_argument('--check', type=pathlib.Path, help='exit 1 when this page differs')
    args = parser.parse_args(argv)
    text = render(collect())
    if args.check:
        current = args.check.read_text() if args.check.exists() else ''
        if current != text:
            sys.stdout.writelines(difflib.unified_diff(
                current.splitlines(True), text.splitlines(True), str(args.check), 'declared'))
            print(f'\n{args.check} is not what the nodes declare: run '
                  f'python -m baxter_dressing.tools.parameters_doc --output {args.check}')
            return 1
        return 0
    if args.output:
        args.output.write_text(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
