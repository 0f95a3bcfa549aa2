# SPDX-License-Identifier: Apache-2.0
"""Every node of a dressing episode as its own process, and a client on simulated time."""

import json
import os
import pathlib
import signal
import subprocess
import sys
import time

from baxter_dressing.bringup_description import load_description, node_overrides, switched_on
from baxter_dressing.core.records import decode, EpisodeReportRecord, RecordError
from baxter_dressing.nodes.common import LATCHED, RELIABLE, SENSOR_IN
from baxter_dressing.resources import config_path
from baxter_dressing.tools.episode import start_nodes, stop_nodes
from geometry_msgs.msg import PoseStamped
import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import String
from std_srvs.srv import Trigger


class System:
    """The six nodes of config/bringup.yaml, started, killed and restarted one by one."""

    def __init__(self, folder, maps, switches=(), **values):
        """
        Start every node; ``values`` are bringup arguments (profile, start, limits...).

        Nodes behind a switch (the caregiver page, the voice) are started only when named in
        ``switches``: most tests need neither.
        """
        self.folder = pathlib.Path(folder)
        (self.folder / 'logs').mkdir(parents=True, exist_ok=True)
        nodes, arguments = load_description(config_path('bringup.yaml'))
        self.nodes = switched_on(nodes, set(switches))
        database = str(self.folder / 'constraints.db')
        defaults = {'profile': 'standing_162', 'user_id': 'standing_162', 'database': database,
                    'outbox': f'{database}.outbox.json', 'reachability_cache': str(maps),
                    'real_time_factor': 2.0}
        self.overrides = node_overrides(arguments, {**defaults, **values})
        self.processes = {}
        self.client = None
        for node in self.nodes:
            self.start(node.name)
        self.client = SystemClient()

    def start(self, name):
        """Start (or restart) one node; its output goes to logs/<name>.log, appended."""
        spec = [node for node in self.nodes if node.name == name]
        processes = start_nodes(spec, self.overrides, self.folder / 'logs', dict(os.environ))
        self.processes[name] = processes[name]

    def kill(self, name):
        """SIGKILL one node's process group (a crash) and wait for it."""
        process, log = self.processes[name]
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=10)
        log.close()

    def stop(self, name):
        """Stop one node cleanly (SIGINT, SIGKILL after 10 s) and wait for it."""
        stop_nodes({name: self.processes[name]}, timeout=10.0)

    def alive(self, name):
        """Return True while the node's process runs."""
        return self.processes[name][0].poll() is None

    def log(self, name):
        """Return what one node printed."""
        return (self.folder / 'logs' / f'{name}.log').read_text(errors='replace')

    def logs(self):
        """Return every node's output, for an assertion message."""
        return '\n'.join(f'--- {name}\n{self.log(name)[-3000:]}' for name in self.processes)

    def close(self):
        """Stop the client and every node (SIGINT, then SIGKILL)."""
        if self.client is not None:
            self.client.close()
        stop_nodes(self.processes, timeout=10.0)


def latched_from_a_new_process(topic, timeout=30.0):
    """
    Return the latched String on ``topic`` as a process started now receives it, or None.

    For what a restarted node publishes. Fast DDS 2.14's shared-memory transport can leave a
    process that talked to a node killed with SIGKILL unable to reach the node restarted in
    its place (the new node takes the same port, and the old process keeps writing into the
    segment it removed: eProsima/Fast-DDS#5053): seen here as the test's own client never
    discovering a restarted executive while every node did. A new process has no such state.
    """
    reader = pathlib.Path(__file__).with_name('latched_reader.py')
    result = subprocess.run([sys.executable, str(reader), topic, str(timeout)],
                            capture_output=True, text=True, timeout=timeout + 30.0)
    lines = result.stdout.strip().splitlines()
    return json.loads(lines[-1]) if result.returncode == 0 and lines else None


class SystemClient:
    """Starts episodes and records state, reports, transcript and the gripper's path."""

    def __init__(self):
        """Create the client node on simulated time."""
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(
            'system_test_client', context=self.context,
            parameter_overrides=[Parameter('use_sim_time', Parameter.Type.BOOL, True)])
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        # Only what the tests read: the client handles one message per spin, and a client
        # that falls behind injects its faults late.
        self.states, self.reports, self.transcript, self.tips = [], [], [], []
        node = self.node
        node.create_subscription(String, 'dressing/state',
                                 lambda m: self.states.append(m.data), LATCHED)
        node.create_subscription(String, 'dressing/episode', self._on_report, LATCHED)
        node.create_subscription(String, 'dressing/transcript',
                                 lambda m: self.transcript.append(m.data), RELIABLE)
        node.create_subscription(PoseStamped, 'robot/right_gripper/pose', self._on_tip,
                                 SENSOR_IN)

    def _on_report(self, message):
        try:
            self.reports.append(decode(message.data, EpisodeReportRecord))
        except RecordError:
            pass  # a test's own bad input on the topic

    def _on_tip(self, message):
        stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
        position = message.pose.position
        self.tips.append((stamp, np.array([position.x, position.y, position.z])))

    def now(self):
        """Return the simulated time."""
        return self.node.get_clock().now().nanoseconds * 1e-9

    def spin_until(self, predicate, timeout):
        """Spin until ``predicate()`` or ``timeout`` wall seconds; return predicate()."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not predicate():
            self.executor.spin_once(timeout_sec=0.02)
        return predicate()

    def spin_for(self, seconds):
        """Spin for ``seconds`` of wall time."""
        self.spin_until(lambda: False, seconds)

    def call(self, service, timeout=30.0):
        """Call a std_srvs/Trigger service; return the response or None."""
        client = self.node.create_client(Trigger, service)
        if not self.spin_until(client.service_is_ready, timeout):
            return None
        future = client.call_async(Trigger.Request())
        self.spin_until(future.done, timeout)
        return future.result() if future.done() else None

    def travel_since(self, stamp):
        """Return the gripper's path length (m) over the poses stamped at or after ``stamp``."""
        points = [position for when, position in self.tips if when >= stamp]
        if len(points) < 2:
            return 0.0
        return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))

    def close(self):
        """Shut the client down."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
