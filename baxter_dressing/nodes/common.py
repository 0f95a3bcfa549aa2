# SPDX-License-Identifier: Apache-2.0
"""What every node shares: parameter declaration, QoS profiles, the main() pattern."""

import sys
import time

from rcl_interfaces.msg import ParameterDescriptor
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Latched: a late subscriber gets the last message (constraints, motion state, screen).
LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
# Reliable with a deep queue: evidence, requests, verdicts must not be dropped.
RELIABLE = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST,
                      durability=DurabilityPolicy.VOLATILE,
                      reliability=ReliabilityPolicy.RELIABLE)
# Sensor streams: the newest sample matters, not every one.
SENSOR = QoSProfile(depth=5, history=HistoryPolicy.KEEP_LAST,
                    durability=DurabilityPolicy.VOLATILE,
                    reliability=ReliabilityPolicy.RELIABLE)


def declare(node, name, default, description):
    """Declare a parameter with a description and return its value."""
    return node.declare_parameter(
        name, default, ParameterDescriptor(description=description)).value


class RateLimitedLog:
    """Log a repeated complaint at most once every ``period`` seconds, with a count."""

    def __init__(self, logger, period=2.0):
        """Wrap ``logger`` (a node's logger)."""
        self.logger = logger
        self.period = period
        self._last = {}
        self._suppressed = {}

    def warn(self, key, text):
        """Warn ``text`` unless the same ``key`` was warned within the period."""
        now = time.monotonic()
        if now - self._last.get(key, -1e9) >= self.period:
            extra = self._suppressed.pop(key, 0)
            suffix = f' ({extra} more like this suppressed)' if extra else ''
            self.logger.warning(text + suffix)
            self._last[key] = now
        else:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1


class StartupError(RuntimeError):
    """A node cannot start; the message says why and what to do. The process exits 2."""


def run(node_class, args=None, executor_class=None):
    """
    Spin ``node_class()`` until shutdown, as ros2/examples' minimal_publisher does.

    ``executor_class`` (e.g. MultiThreadedExecutor) spins the node instead of rclpy.spin,
    for nodes whose callback groups run in parallel.
    """
    rclpy.init(args=args)
    node = None
    exit_code = 0
    try:
        node = node_class()
        if executor_class is None:
            rclpy.spin(node)
        else:
            executor = executor_class()
            executor.add_node(node)
            executor.spin()
    except StartupError as error:
        rclpy.logging.get_logger(getattr(node_class, 'NODE_NAME', 'baxter_dressing')).fatal(
            str(error))
        exit_code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if exit_code:
        sys.exit(exit_code)
