# SPDX-License-Identifier: Apache-2.0
"""
dressing_benchmark_safety: how fast the system stops for the person, through real nodes.

Starts vision and arm_sim (real time, no simulated clock) as processes and plays a
synthetic person into /skeleton at 30 Hz. Measures: halt latency (from the first skeleton
frame in which the person starts moving to the arm's `halted` status, in frames and ms of
wall time), the tracking-loss watchdog (from the last frame to the halt), vision's
throughput (the highest skeleton rate it keeps up with) and its CPU share at 30 Hz.
"""

import argparse
import json
import math
import os
import pathlib
import random
import sys
import tempfile
import time

from baxter_dressing.bringup_description import NodeSpec
from baxter_dressing.resources import config_path
from baxter_dressing.sim.human_model import local_skeleton, skeleton_in_base
from baxter_dressing.tools.episode import start_nodes, stop_nodes
import numpy as np

FRAME = 1.0 / 30.0
WALK_SPEED = 0.5  # m/s
EPSILON = 0.04  # vision's default
# The first frame whose displacement exceeds epsilon: the motion is detectable from it.
DETECTABLE_FRAME = math.floor(EPSILON / (WALK_SPEED * FRAME)) + 1
ARM = [f'right_{j}' for j in ('s0', 's1', 'e0', 'e1', 'w0', 'w1', 'w2')]


class Rig:
    """vision and arm_sim running, and a client that plays the person and the executive."""

    def __init__(self, log_dir):
        """Start the nodes and the client."""
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from baxter_dressing.core.records import decode
        from baxter_dressing.nodes.common import LATCHED, RELIABLE, SENSOR
        from geometry_msgs.msg import PoseArray
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String
        from trajectory_msgs.msg import JointTrajectory
        env = dict(os.environ)
        env.setdefault('ROS_DOMAIN_ID', str(random.randint(1, 100)))
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        os.environ.update({key: env[key] for key in ('ROS_DOMAIN_ID',
                                                     'ROS_AUTOMATIC_DISCOVERY_RANGE')})
        nodes = [NodeSpec('vision', (config_path('vision.yaml'),)),
                 NodeSpec('arm_sim', (config_path('arm_sim.yaml'),), clock_source=True)]
        self.processes = start_nodes(nodes, {'arm_sim': {'publish_clock': False}}, log_dir, env,
                                     sim_time=False)
        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('safety_benchmark', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.statuses, self.motion, self.parts, self.joints = [], [], [], []
        self.node.create_subscription(String, 'robot/limb/right/trajectory_status',
                                      lambda m: self.statuses.append(
                                          (time.monotonic(), decode(m.data))), RELIABLE)
        self.node.create_subscription(String, 'user/motion', lambda m: self.motion.append(
            (time.monotonic(), m.data)), LATCHED)
        self.node.create_subscription(PoseArray, 'user/body_parts', lambda m: self.parts.append(
            time.monotonic()), SENSOR)
        self.node.create_subscription(JointState, 'robot/joint_states', self.joints.append,
                                      SENSOR)
        self.skeleton = self.node.create_publisher(PoseArray, 'skeleton', SENSOR)
        self.trajectory = self.node.create_publisher(
            JointTrajectory, 'robot/limb/right/joint_trajectory', RELIABLE)
        self.String = String
        self.spin_until(lambda: self.joints and self.skeleton.get_subscription_count(), 60)

    def spin_until(self, predicate, timeout):
        """Spin until predicate() or timeout seconds."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not predicate():
            self.executor.spin_once(timeout_sec=0.005)
        return bool(predicate())

    def send_person(self, x, rate=30.0, seconds=None, frames=None):
        """Publish the person with hips at x (a float or a function of the frame index)."""
        from baxter_dressing.nodes.conversions import joints_to_pose_array
        from baxter_dressing.nodes.vision import rotation_from_rpy
        rotation = rotation_from_rpy(0.0, 0.25, 0.0)
        translation = np.array([0.10, 0.0, 0.80])
        local = local_skeleton(1.62)
        count = frames if frames is not None else int(seconds * rate)
        sent_at = []
        for index in range(count):
            position = x(index) if callable(x) else x
            joints = skeleton_in_base(local, (position, 0.0), math.pi)
            seen = (joints - translation) @ rotation
            stamp = self.node.get_clock().now().to_msg()
            self.skeleton.publish(joints_to_pose_array(seen, 'kinect', stamp))
            sent_at.append(time.monotonic())
            deadline = time.monotonic() + 1.0 / rate
            while time.monotonic() < deadline:
                self.executor.spin_once(timeout_sec=max(0.0, deadline - time.monotonic()))
        return sent_at

    def start_motion(self, sec):
        """Send a slow 20 s trajectory; return its id once executing."""
        from builtin_interfaces.msg import Duration
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
        state = dict(zip(self.joints[-1].name, self.joints[-1].position))
        target = [state[name] for name in ARM]
        target[0] += 0.5
        message = JointTrajectory(joint_names=ARM)
        message.header.stamp.sec = sec
        message.points.append(JointTrajectoryPoint(positions=target,
                                                   time_from_start=Duration(sec=20)))
        self.trajectory.publish(message)
        identifier = f'{sec}.000000000'
        self.spin_until(lambda: any(s.trajectory_id == identifier and s.status == 'executing'
                                    for _, s in self.statuses), 10)
        return identifier

    def halted_at(self, identifier):
        """Return the wall time of the trajectory's halted status, or None."""
        return next((at for at, s in self.statuses
                     if s.trajectory_id == identifier and s.status == 'halted'), None)

    def close(self):
        """Stop the client and the nodes."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)
        stop_nodes(self.processes)


def measure(repeats=5):
    """Return the figures as a dict."""
    import psutil
    log_dir = pathlib.Path(tempfile.mkdtemp(prefix='dressing-safety-'))
    rig = Rig(log_dir)
    figures = {'halt_frames': [], 'halt_ms': [], 'halt_ms_after_detectable': [],
               'watchdog_ms': []}
    try:
        rig.motion.append((time.monotonic(), 'lost'))
        rig.send_person(1.3, seconds=1.5)
        rig.spin_until(lambda: rig.motion[-1][1] == 'stopped', 5)
        for repeat in range(repeats):
            rig.send_person(1.3, seconds=1.0)
            identifier = rig.start_motion(10 + repeat)
            # Walks toward the robot at 0.5 m/s from frame 0 of this stream.
            sent = rig.send_person(lambda k: 1.3 - WALK_SPEED * FRAME * (k + 1), frames=20)
            rig.spin_until(lambda: rig.halted_at(identifier) is not None, 2)
            halted = rig.halted_at(identifier)
            if halted is not None:
                figures['halt_ms'].append(1000 * (halted - sent[0]))
                figures['halt_frames'].append(sum(1 for t in sent if t <= halted))
                figures['halt_ms_after_detectable'].append(
                    1000 * (halted - sent[DETECTABLE_FRAME - 1]))
            rig.send_person(1.3 - WALK_SPEED * FRAME * 20, seconds=1.5)
            rig.spin_until(lambda: rig.motion[-1][1] == 'stopped', 5)
        for repeat in range(repeats):
            rig.send_person(1.0, seconds=2.0)
            identifier = rig.start_motion(50 + repeat)
            # Frames stop now (the tracker lost the person); the last one is the reference.
            last = rig.send_person(1.0, frames=1)[-1]
            rig.spin_until(lambda: rig.halted_at(identifier) is not None, 3)
            halted = rig.halted_at(identifier)
            if halted is not None:
                figures['watchdog_ms'].append(1000 * (halted - last))
        vision = psutil.Process(rig.processes['vision'][0].pid)
        vision.cpu_percent(None)
        before = len(rig.parts)
        rig.send_person(1.0, rate=30.0, seconds=5.0)
        figures['vision_cpu_percent_at_30hz'] = vision.cpu_percent(None)
        figures['vision_output_hz_at_30hz'] = (len(rig.parts) - before) / 5.0
        throughput = {}
        for rate in (30, 60, 120, 240):
            before = len(rig.parts)
            rig.send_person(1.0, rate=rate, seconds=3.0)
            rig.spin_until(lambda: False, 0.3)
            throughput[rate] = (len(rig.parts) - before) / 3.0
        figures['vision_output_hz'] = throughput
        kept = [rate for rate, hz in throughput.items() if hz >= 0.9 * rate]
        figures['vision_max_rate_kept_hz'] = max(kept) if kept else 0
    finally:
        rig.close()
    return figures


def main(argv=None):
    """Print the safety figures (and write them as JSON with --json)."""
    parser = argparse.ArgumentParser(prog='dressing_benchmark_safety',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('--repeats', type=int, default=5)
    parser.add_argument('--json', help='also write the figures to this file')
    args = parser.parse_args(argv)
    figures = measure(args.repeats)

    def median(values):
        return float(np.median(values)) if values else float('nan')
    print(f'halt latency: median {median(figures["halt_frames"]):.0f} frames, '
          f'{median(figures["halt_ms"]):.0f} ms from the first moving frame '
          f'({len(figures["halt_ms"])} of {args.repeats} halts); the motion is detectable '
          f'(> epsilon) from frame {DETECTABLE_FRAME}, and the arm halted '
          f'{median(figures["halt_ms_after_detectable"]):.0f} ms after it')
    print(f'tracking-loss watchdog: median {median(figures["watchdog_ms"]):.0f} ms from the '
          f'last frame to the halt')
    print(f'vision at 30 Hz: {figures["vision_output_hz_at_30hz"]:.1f} Hz out, '
          f'{figures["vision_cpu_percent_at_30hz"]:.0f} % of a core')
    print(f'vision throughput: {figures["vision_output_hz"]} (kept up with '
          f'{figures["vision_max_rate_kept_hz"]} Hz)')
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(figures, indent=2), encoding='utf-8')
    return 0


if __name__ == '__main__':
    sys.exit(main())
