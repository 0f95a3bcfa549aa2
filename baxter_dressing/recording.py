# SPDX-License-Identifier: Apache-2.0
"""
Recorded episodes as MCAP files, the way rosbag2's MCAP storage writes them.

Every message is kept as the CDR bytes it travelled in (message encoding ``cdr``), on a
channel per topic, with its type's full definition as a ``ros2msg`` schema: the type's own
.msg text followed, for each type it uses, by a line of 80 ``=``, ``MSG: pkg/Type`` and that
type's text. That is what ``ros2 bag info``/``ros2 bag play`` and Foxglove read. No rclpy
here: the .msg files come from the ROS packages' share folders.
"""

import os
import pathlib
import re
import sys

from mcap.writer import Writer

PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
              'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
SEPARATOR = '=' * 80
PROFILE = 'ros2'


class DefinitionError(LookupError):
    """A message type whose .msg file cannot be found; the message says where it looked."""


def share_folders():
    """Return the share/ folders to look for .msg files in (AMENT_PREFIX_PATH, then ours)."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    return [pathlib.Path(prefix) / 'share' for prefix in prefixes]


def _msg_file(package, name, folders):
    for folder in folders:
        path = folder / package / 'msg' / f'{name}.msg'
        if path.is_file():
            return path
    raise DefinitionError(f'no {package}/msg/{name}.msg under '
                          f'{", ".join(str(f) for f in folders)}')


def _used_types(text, package):
    """Return the pkg/Type names the fields of a .msg text use (in order, once each)."""
    used = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line or re.match(r'^\S+\s+[A-Za-z_]\w*\s*=', line):
            continue  # blank, comment or constant
        kind = re.sub(r'\[[^\]]*\]$', '', line.split()[0])  # arrays: T[], T[3], T[<=3]
        kind = re.sub(r'<=\d+$', '', kind)  # bounded strings
        if kind in PRIMITIVES:
            continue
        if kind == 'Header':
            kind = 'std_msgs/Header'
        if '/' not in kind:
            kind = f'{package}/{kind}'
        kind = kind.replace('/msg/', '/')
        if kind not in used:
            used.append(kind)
    return used


def message_definition(type_name, folders=None):
    """
    Return the ros2msg definition of ``type_name`` (``pkg/msg/Type`` or ``pkg/Type``).

    Raises DefinitionError when a .msg file it needs is not installed.
    """
    folders = share_folders() if folders is None else folders
    package, name = type_name.replace('/msg/', '/').split('/')
    text = _msg_file(package, name, folders).read_text(encoding='utf-8')
    parts, seen = [text.rstrip('\n')], set()
    pending = _used_types(text, package)
    while pending:
        kind = pending.pop(0)
        if kind in seen:
            continue
        seen.add(kind)
        dependency_package, dependency_name = kind.split('/')
        dependency = _msg_file(dependency_package, dependency_name, folders).read_text(
            encoding='utf-8')
        parts.append(f'{SEPARATOR}\nMSG: {kind}\n{dependency.rstrip(chr(10))}')
        pending += [t for t in _used_types(dependency, dependency_package) if t not in seen]
    return '\n'.join(parts) + '\n'


def qos_metadata(durability, reliability, depth):
    """Return rosbag2's ``offered_qos_profiles`` channel metadata (YAML text) for one QoS."""
    return (f'- history: 1\n  depth: {int(depth)}\n  reliability: {int(reliability)}\n'
            f'  durability: {int(durability)}\n  deadline:\n    sec: 9223372036\n'
            f'    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n'
            f'  liveliness: 1\n  liveliness_lease_duration:\n    sec: 9223372036\n'
            f'    nsec: 854775807\n  avoid_ros_namespace_conventions: false\n')


class McapRecording:
    """One MCAP file being written: a schema per type, a channel per topic."""

    def __init__(self, path, folders=None):
        """Open ``path`` (created; an existing file is refused) and start the file."""
        self.path = pathlib.Path(path)
        self.folders = folders
        self._stream = open(self.path, 'xb')  # noqa: SIM115 (closed in close())
        self._writer = Writer(self._stream)
        self._writer.start(profile=PROFILE, library='baxter_dressing')
        self._schemas = {}
        self._channels = {}
        self.counts = {}
        self.closed = False

    def add_topic(self, topic, type_name, qos_text=''):
        """Register ``topic`` of ``type_name`` (``pkg/msg/Type``); return False if known."""
        if topic in self._channels:
            return False
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding='ros2msg',
                data=message_definition(type_name, self.folders).encode('utf-8'))
        metadata = {'offered_qos_profiles': qos_text} if qos_text else {}
        self._channels[topic] = self._writer.register_channel(
            topic=topic, message_encoding='cdr', schema_id=self._schemas[type_name],
            metadata=metadata)
        self.counts[topic] = 0
        return True

    def write(self, topic, data, log_time_ns, publish_time_ns=None):
        """Write one message's CDR bytes on a registered topic."""
        self.counts[topic] += 1
        self._writer.add_message(
            channel_id=self._channels[topic], log_time=int(log_time_ns), data=bytes(data),
            publish_time=int(log_time_ns if publish_time_ns is None else publish_time_ns),
            sequence=self.counts[topic])

    def close(self):
        """Write the summary and close the file (once)."""
        if not self.closed:
            self.closed = True
            self._writer.finish()
            self._stream.close()
