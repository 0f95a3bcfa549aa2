# SPDX-License-Identifier: Apache-2.0
"""
The one description of a dressing episode's nodes: config/bringup.yaml.

Both the pip-route bringup (baxter_dressing.tools.episode) and the ROS launch file read
it through this module, so they start the same nodes with the same parameter files.
"""

from dataclasses import dataclass
import pathlib

import yaml


class DescriptionError(ValueError):
    """A bringup description that cannot be used; the message says why."""


@dataclass(frozen=True)
class NodeSpec:
    """One node: its name (= executable and module), parameter files, clock role."""

    name: str
    parameter_files: tuple
    clock_source: bool = False


def load_description(path):
    """
    Return (nodes, arguments) from a bringup YAML file.

    ``arguments`` maps an argument name to [(node, parameter), ...].
    """
    path = pathlib.Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except (OSError, yaml.YAMLError) as error:
        raise DescriptionError(f'cannot read {path}: {error}') from None
    if not isinstance(data, dict) or not isinstance(data.get('nodes'), list):
        raise DescriptionError(f'{path}: expected a "nodes" list')
    nodes = []
    for entry in data['nodes']:
        if not isinstance(entry, dict) or 'name' not in entry:
            raise DescriptionError(f'{path}: every node needs a name')
        files = tuple(path.parent / name for name in entry.get('parameters', []))
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise DescriptionError(f'{path}: parameter files not found: {missing}')
        nodes.append(NodeSpec(str(entry['name']), files, bool(entry.get('clock_source'))))
    names = {node.name for node in nodes}
    arguments = {}
    for argument, targets in (data.get('arguments') or {}).items():
        pairs = [tuple(target) for target in targets]
        unknown = [node for node, _ in pairs if node not in names]
        if unknown:
            raise DescriptionError(f'{path}: argument {argument} names unknown nodes {unknown}')
        arguments[str(argument)] = pairs
    return nodes, arguments


def node_overrides(arguments, values):
    """Return {node: {parameter: value}} for the argument ``values`` that are not empty."""
    overrides = {}
    for argument, value in values.items():
        if value in (None, ''):
            continue
        if argument not in arguments:
            raise DescriptionError(f'unknown argument {argument!r}; known: '
                                   f'{", ".join(sorted(arguments))}')
        for node, parameter in arguments[argument]:
            overrides.setdefault(node, {})[parameter] = value
    return overrides
