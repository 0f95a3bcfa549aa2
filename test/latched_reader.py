# SPDX-License-Identifier: Apache-2.0
"""
Print the latched std_msgs/String on a topic as JSON (null if none came): run as a process.

Usage: python latched_reader.py TOPIC TIMEOUT_SECONDS (system_harness.latched_from_a_new_process).
"""

import json
import sys
import time

from baxter_dressing.nodes.common import LATCHED
import rclpy
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import String


def main():
    """Wait up to TIMEOUT_SECONDS for the latched message and print its data."""
    topic, timeout = sys.argv[1], float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node('system_test_latched_reader')
    seen = []
    node.create_subscription(String, topic, lambda message: seen.append(message.data), LATCHED)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not seen:
        executor.spin_once(timeout_sec=0.05)
    print(json.dumps(seen[-1] if seen else None))
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
