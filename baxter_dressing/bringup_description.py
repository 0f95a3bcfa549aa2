# SPDX-License-Identifier: Apache-2.0
"""
The one description of a dressing episode's nodes: config/bringup.yaml.

Both the pip-route bringup (baxter_dressing.tools.episode) and the ROS launch file read
it through this module, so they start the same nodes with the same parameter files, and
give every argument the same type, default and meaning.
"""

from dataclasses import dataclass
import pathlib

import yaml


class DescriptionError(ValueError):
    """A bringup description that cannot be used; the message says why."""


@dataclass(frozen=True)
class NodeSpec:
    """One node: its name (= executable and module), parameter files, roles."""

    name: str
    parameter_files: tuple
    clock_source: bool = False
    simulation: bool = False  # stands in for hardware: left out on a real robot
    switch: str = ''  # started only while this switch is on (see load_switches)


@dataclass(frozen=True)
class ArgumentSpec:
    """One argument: its type, what it is for, and its default (the parameter file's)."""

    kind: str
    description: str
    default: object


ARGUMENT_KINDS = ('string', 'integer', 'double', 'bool')
# Fast DDS reads its default participant profile from the first (2.x, ROS 2 Jazzy) or the
# second (3.x) of these.
DDS_PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
SIMULATION_DDS_PROFILE = 'fastdds_simulation.xml'  # in config/


def _read(path, required='nodes'):
    path = pathlib.Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except (OSError, yaml.YAMLError) as error:
        raise DescriptionError(f'cannot read {path}: {error}') from None
    if not isinstance(data, dict) or (required and not isinstance(data.get(required), list)):
        raise DescriptionError(f'{path}: expected a "{required}" list')
    return path, data


def _node(entry, folder, path):
    if not isinstance(entry, dict) or 'name' not in entry:
        raise DescriptionError(f'{path}: every node needs a name')
    files = tuple(folder / name for name in entry.get('parameters', []))
    missing = [str(f) for f in files if not f.is_file()]
    if missing:
        raise DescriptionError(f'{path}: parameter files not found: {missing}')
    return NodeSpec(str(entry['name']), files, bool(entry.get('clock_source')),
                    bool(entry.get('simulation')), str(entry.get('switch') or ''))


def load_description(path):
    """
    Return (nodes, arguments) from a bringup YAML file.

    ``arguments`` maps an argument name to [(node, parameter), ...].
    """
    path, data = _read(path)
    nodes = [_node(entry, path.parent, path) for entry in data['nodes']]
    names = {node.name for node in nodes}
    arguments = {}
    for argument, targets in (data.get('arguments') or {}).items():
        pairs = [tuple(target) for target in targets]
        unknown = [node for node, _ in pairs if node not in names]
        if unknown:
            raise DescriptionError(f'{path}: argument {argument} names unknown nodes {unknown}')
        arguments[str(argument)] = pairs
    return nodes, arguments


def load_switches(path):
    """Return {switch: (default, description)}: the nodes that can be left out."""
    path, data = _read(path)
    switches = {}
    for name, entry in (data.get('switches') or {}).items():
        if (not isinstance(entry, list) or len(entry) != 2
                or not isinstance(entry[0], bool)):
            raise DescriptionError(f'{path}: switch {name} needs [true or false, description]')
        switches[str(name)] = (entry[0], str(entry[1]))
    nodes, _ = load_description(path)
    unknown = sorted({node.switch for node in nodes if node.switch} - set(switches))
    if unknown:
        raise DescriptionError(f'{path}: nodes name undeclared switches {unknown}')
    return switches


def switched_on(nodes, on):
    """Return the nodes without a switch and those whose switch is in ``on``."""
    return [node for node in nodes if not node.switch or node.switch in on]


def load_bridge(path):
    """Return the NodeSpec of the ros2_control bridge (started on hardware when asked)."""
    path, data = _read(path)
    if 'bridge' not in data:
        raise DescriptionError(f'{path}: no "bridge" entry')
    return _node(data['bridge'], path.parent, path)


def argument_specs(path):
    """
    Return {argument: ArgumentSpec} from a bringup YAML file.

    Each argument's default is the value its first (node, parameter) has in that node's
    parameter file, so a launch argument shows what a run without it uses.
    """
    nodes, arguments = load_description(path)
    _, data = _read(path)
    declared = data.get('argument_types') or {}
    files = {node.name: node.parameter_files for node in nodes}
    specs = {}
    for name, targets in arguments.items():
        entry = declared.get(name)
        if (not isinstance(entry, list) or len(entry) != 2
                or entry[0] not in ARGUMENT_KINDS):
            raise DescriptionError(f'{path}: argument {name} needs [type, description] with a '
                                   f'type of {", ".join(ARGUMENT_KINDS)}')
        node, parameter = targets[0]
        default = _parameter_default(files[node], node, parameter)
        specs[name] = ArgumentSpec(entry[0], str(entry[1]), default)
    return specs


def default_text(spec):
    """Return an argument's default as launch text (booleans as true or false)."""
    if spec.default is None:
        return ''
    if isinstance(spec.default, bool):
        return 'true' if spec.default else 'false'
    return str(spec.default)


def _parameter_default(parameter_files, node, parameter):
    for path in parameter_files:
        data = yaml.safe_load(path.read_text(encoding='utf-8')) or {}
        values = (data.get(node) or {}).get('ros__parameters') or {}
        if parameter in values:
            return values[parameter]
    return ''


def typed_value(spec, text):
    """
    Return launch-argument ``text`` as the argument's type, or raise DescriptionError.

    Strings stay strings (``42`` is "42", ``yes`` is "yes"); ``true``/``false`` are the
    only booleans; an empty text means "not given".
    """
    if text == '' or spec.kind == 'string':
        return text
    try:
        if spec.kind == 'integer':
            return int(text)
        if spec.kind == 'double':
            return float(text)
    except ValueError:
        raise DescriptionError(f'{text!r} is not a {spec.kind}') from None
    if text.lower() in ('true', 'false'):
        return text.lower() == 'true'
    raise DescriptionError(f'{text!r} is not a bool (true or false)')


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


def camera_pose(path):
    """
    Return (translation, rpy, frame) of the Kinect from ``config/kinect.yaml`` at ``path``.

    The one place the camera pose is set: vision and skeleton_publisher load the file as a
    parameter file, the launch file's static transform base -> kinect reads it here.
    """
    path, data = _read(path, required=None)
    values = ((data.get('/**') or {}).get('ros__parameters') or {})
    try:
        translation = [float(v) for v in values['kinect_translation']]
        rpy = [float(v) for v in values['kinect_rpy']]
        frame = str(values.get('kinect_frame', 'kinect'))
    except (KeyError, TypeError, ValueError) as error:
        raise DescriptionError(f'{path}: kinect_translation and kinect_rpy must be lists of '
                               f'numbers ({error})') from None
    if len(translation) != 3 or len(rpy) != 3:
        raise DescriptionError(f'{path}: kinect_translation and kinect_rpy need three numbers')
    return translation, rpy, frame


def simulation_dds_environment(config_folder, environment):
    """
    Return {variable: path}: the DDS profile a simulated episode's nodes start with.

    config/fastdds_simulation.xml makes participants announce themselves every 0.5 s, so
    processes that start together find each other without waiting out Fast DDS's 3 s
    period. An ``environment`` that names a profile already keeps it: {} is returned.
    """
    if any(environment.get(name) for name in DDS_PROFILE_VARIABLES):
        return {}
    return {DDS_PROFILE_VARIABLES[0]: str(pathlib.Path(config_folder) / SIMULATION_DDS_PROFILE)}
