# SPDX-License-Identifier: Apache-2.0
"""Test-run isolation: every run gets its own ROS domain, discovery stays on this host."""

import os
import random

# Set before any rclpy import, so that every node a test starts inherits them. A domain id
# from 1 to 100 keeps Fast DDS's ports valid; the process id spreads parallel runs apart.
os.environ['ROS_DOMAIN_ID'] = os.environ.get(
    'BAXTER_DRESSING_TEST_DOMAIN_ID', str(1 + (os.getpid() + random.randrange(100)) % 100))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)
