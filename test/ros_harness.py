# SPDX-License-Identifier: Apache-2.0
"""Real nodes as separate processes, and an in-test rclpy client that talks to them."""

import os
import pathlib
import signal
import subprocess
import sys
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor

ROOT = pathlib.Path(__file__).resolve().parents[1]


class NodeProcess:
    """One node started as ``python -m baxter_dressing.nodes.<module>`` in its own group."""

    def __init__(self, module, parameters=None, log_dir=None, extra_args=()):
        """Start the node with ``parameters`` ({name: value}) as --ros-args -p."""
        args = [sys.executable, '-m', f'baxter_dressing.nodes.{module}', '--ros-args']
        for name, value in (parameters or {}).items():
            args += ['-p', f'{name}:={_parameter_text(value)}']
        args += list(extra_args)
        self.log_path = pathlib.Path(log_dir or '/tmp') / f'{module}-{time.time_ns()}.log'
        self._log = open(self.log_path, 'w')
        self.process = subprocess.Popen(args, cwd=ROOT, stdout=self._log,
                                        stderr=subprocess.STDOUT, start_new_session=True,
                                        env=dict(os.environ, PYTHONUNBUFFERED='1',
                                                 BAXTER_DRESSING_EXIT_WITH_PARENT='1'))

    def log(self):
        """Return what the node printed so far."""
        self._log.flush()
        return self.log_path.read_text(errors='replace')

    def alive(self):
        """Return True while the process runs."""
        return self.process.poll() is None

    def kill(self):
        """SIGKILL the whole process group (a crash)."""
        if self.alive():
            os.killpg(self.process.pid, signal.SIGKILL)
        self.process.wait(timeout=10)

    def stop(self, timeout=5.0):
        """SIGINT, then SIGKILL after ``timeout``; return the exit code."""
        if self.alive():
            os.killpg(self.process.pid, signal.SIGINT)
            try:
                self.process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.kill()
        self._log.close()
        return self.process.returncode


def _parameter_text(value):
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return str(value)


class Client:
    """An rclpy node in the test process with its own context and executor."""

    def __init__(self, name='test_client'):
        """Create the context, node and executor."""
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate, timeout=15.0):
        """Spin until ``predicate()`` is true; return whether it became true in time."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return predicate()

    def spin_for(self, seconds):
        """Spin for ``seconds``."""
        self.spin_until(lambda: False, seconds)

    def call(self, client, request, timeout=10.0):
        """Call a service and return its response (or None on timeout)."""
        if not client.wait_for_service(timeout_sec=timeout):
            return None
        future = client.call_async(request)
        self.spin_until(future.done, timeout)
        return future.result() if future.done() else None

    def close(self):
        """Destroy the node and shut the context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
