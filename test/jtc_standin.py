# SPDX-License-Identifier: Apache-2.0
"""
A stand-in for a ros2_control joint_trajectory_controller's topic interface (tests only).

As the controller does: a JointTrajectory on ``/joint_trajectory_controller/joint_trajectory``
is followed from the current state by interpolating in time between its points (time
counts from when it arrives, for a zero header stamp); an empty one stops and holds the
current position; ``/joint_states`` (the joint state broadcaster) is published at 100 Hz
for both of Baxter's arms. It enforces nothing: limits are the bridge's job.
"""

import sys

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

ARM = ('s0', 's1', 'e0', 'e1', 'w0', 'w1', 'w2')
NEUTRAL = (0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0)
NAMES = [f'{side}_{joint}' for side in ('left', 'right') for joint in ARM]


class StandIn(Node):
    """A kinematic arm behind a joint_trajectory_controller's topics."""

    def __init__(self):
        """Start at Baxter's neutral pose."""
        super().__init__('joint_trajectory_controller')
        self.positions = dict(zip(NAMES, NEUTRAL * 2))
        self.plan = None  # (start wall time, names, times, positions)
        self.publisher = self.create_publisher(JointState, '/joint_states', 10)
        self.create_subscription(JointTrajectory, '~/joint_trajectory', self.on_trajectory,
                                 QoSProfile(depth=10))
        self.create_timer(0.01, self.on_tick)

    def on_trajectory(self, message):
        """Follow a trajectory from where the arm is; an empty one holds."""
        if not message.points:
            self.plan = None
            return
        names = list(message.joint_names)
        start = [self.positions[name] for name in names]
        times = [0.0] + [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
                         for p in message.points]
        positions = np.array([start] + [list(p.positions) for p in message.points])
        self.plan = (self._seconds(), names, np.array(times), positions)

    def _seconds(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def on_tick(self):
        """Move along the plan and publish the joint states."""
        # One reading of the clock for both the positions and their stamp: a preemption
        # between two readings would make the stamps lie about when the arm was there.
        now = self.get_clock().now()
        if self.plan is not None:
            began, names, times, positions = self.plan
            elapsed = now.nanoseconds * 1e-9 - began
            for index, name in enumerate(names):
                self.positions[name] = float(np.interp(elapsed, times, positions[:, index]))
            if elapsed >= times[-1]:
                self.plan = None
        message = JointState(name=NAMES, position=[self.positions[n] for n in NAMES])
        message.header.stamp = now.to_msg()
        self.publisher.publish(message)


def main():
    """Run the stand-in."""
    rclpy.init(args=sys.argv)
    try:
        rclpy.spin(StandIn())
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
