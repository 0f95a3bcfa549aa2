# SPDX-License-Identifier: Apache-2.0
"""
dressing_record: record every topic of an episode into an MCAP file, as ros2 bag would.

For the pip route, where ``ros2 bag`` is not installed (with ROS, ``ros2 bag record -a -s
mcap`` does the same; the launch file's record:=PATH uses it). Topics are found as they
appear (checked every second); each is subscribed with the QoS its publishers offer
(transient local when all of them are, so latched topics are recorded too; best effort
when any is) and its messages are written as they arrived, in CDR, with the type's
definition (baxter_dressing/recording.py). Stop with Ctrl-C or SIGTERM: the file is then
finished and closed. The file is private (0600): it holds a person's body and what was
learned about them.

    dressing_record --output episode.mcap [--topics /skeleton /user/motion ...]
"""

import argparse
import importlib
import os
import signal
import sys
import time

from baxter_dressing.recording import DefinitionError, McapRecording, qos_metadata
from baxter_dressing.storage.private_files import private_directory
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

EXIT_ERROR = 2
DISCOVERY_PERIOD = 1.0  # s between looks for new topics
DEPTH = 100


def message_class(type_name):
    """Return the Python class of ``pkg/msg/Type``, or raise ImportError/AttributeError."""
    package, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


class Recorder(Node):
    """Subscribes to every topic (or the ones asked for) and writes what arrives."""

    def __init__(self, recording, topics=()):
        """Record into ``recording`` (a McapRecording); ``topics`` empty: every topic."""
        super().__init__('dressing_record')
        self.recording = recording
        self.wanted = set(topics)
        self.skipped = {}
        self._recorded = {}
        self.create_timer(DISCOVERY_PERIOD, self.discover)
        self.discover()

    def _qos(self, topic):
        publishers = self.get_publishers_info_by_topic(topic)
        latched = bool(publishers) and all(
            info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
            for info in publishers)
        best_effort = any(info.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
                          for info in publishers)
        return QoSProfile(
            depth=DEPTH, history=HistoryPolicy.KEEP_LAST,
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                        else DurabilityPolicy.VOLATILE),
            reliability=(ReliabilityPolicy.BEST_EFFORT if best_effort
                         else ReliabilityPolicy.RELIABLE))

    def discover(self):
        """Subscribe to topics not yet recorded."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recorded or topic in self.skipped:
                continue
            if self.wanted and topic not in self.wanted:
                continue
            if not self.get_publishers_info_by_topic(topic):
                continue  # only subscribers so far: its QoS is not known yet
            type_name = types[0]
            try:
                kind = message_class(type_name)
                qos = self._qos(topic)
                self.recording.add_topic(topic, type_name, qos_metadata(
                    qos.durability.value, qos.reliability.value, qos.depth))
            except (ImportError, AttributeError, ValueError, DefinitionError) as error:
                self.skipped[topic] = str(error)
                self.get_logger().warning(f'not recording {topic} ({type_name}): {error}')
                continue
            self._recorded[topic] = self.create_subscription(
                kind, topic, lambda data, topic=topic: self.on_message(topic, data), qos,
                raw=True)
            self.get_logger().info(f'recording {topic} ({type_name})')

    def on_message(self, topic, data):
        """Write one message's bytes, stamped with when it arrived (system time)."""
        self.recording.write(topic, data, time.time_ns())


_signalled = []


def _terminate(signum, frame):
    _signalled.append(signum)
    raise KeyboardInterrupt


def main(argv=None):
    """Record until Ctrl-C or SIGTERM; exit 0, or 2 when the file cannot be written."""
    parser = argparse.ArgumentParser(prog='dressing_record',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('--output', required=True, help='the MCAP file to write (new)')
    parser.add_argument('--topics', nargs='*', default=[], help='only these topics')
    args = parser.parse_args(argv)
    os.umask(0o077)
    try:
        private_directory(os.path.dirname(os.path.abspath(args.output)))
        recording = McapRecording(args.output)
    except OSError as error:
        print(f'dressing_record: cannot write {args.output}: {error}', file=sys.stderr)
        return EXIT_ERROR
    signal.signal(signal.SIGTERM, _terminate)
    signal.signal(signal.SIGINT, _terminate)
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    recorder = None
    try:
        recorder = Recorder(recording, args.topics)
        executor = SingleThreadedExecutor()
        executor.add_node(recorder)
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        if not _signalled:  # a signal raised inside rclpy's C++ code arrives as this
            raise
    finally:
        recording.close()
        total = sum(recording.counts.values())
        print(f'dressing_record: {total} messages on {len(recording.counts)} topics in '
              f'{args.output}', flush=True)
        if recorder is not None:
            recorder.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
