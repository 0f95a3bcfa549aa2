# SPDX-License-Identifier: Apache-2.0
"""
dressing_check_driver: check a live arm driver and skeleton source against the contract.

Start the driver (and the skeleton source) alone, without this package's vision and
executive: the checker plays both. It exercises each point of docs/driver_contract.md,
prints one PASS or FAIL line per point with what it measured, and exits 0 only when every
point passes (1 when one fails, 2 when it could not run). It moves the right arm by small
amounts around where it is (s0 by up to 0.4 rad); keep the workspace clear. ``--no-arm``
checks a skeleton source alone (no driver running), ``--no-skeleton`` an arm driver alone.
"""

import argparse
import math
import sys
import time

from baxter_dressing.core.records import (
    decode, RecordError, trajectory_id_matches, TrajectoryStatusRecord)
from baxter_dressing.robot_model import (
    LOWER_LIMITS, MAX_TIP_SPEED, RIGHT_ARM_JOINTS, tip_position, UPPER_LIMITS)

EXIT_PASS, EXIT_FAIL, EXIT_ERROR = 0, 1, 2
SKELETON_JOINTS = 15
LOST_TIMEOUT = 0.15  # s: vision's default lost_timeout (config/vision.yaml)


class Checker:
    """An rclpy client that plays vision and the executive toward a driver under test."""

    def __init__(self, args):
        """Create the node; use simulated time when something publishes /clock."""
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from baxter_dressing.nodes.common import RELIABLE, SENSOR_IN, STREAM
        from geometry_msgs.msg import PoseArray
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Header, String
        from std_srvs.srv import Trigger
        from trajectory_msgs.msg import JointTrajectory
        self.rclpy, self.args = rclpy, args
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        sim_time = self._clock_ticking()
        self.node = rclpy.create_node(
            'dressing_check_driver', context=self.context,
            parameter_overrides=[Parameter('use_sim_time', Parameter.Type.BOOL, sim_time)])
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.types = {'String': String, 'Header': Header, 'JointTrajectory': JointTrajectory,
                      'Trigger': Trigger}
        self.joint_states, self.skeletons, self.statuses, self.bad_statuses = [], [], [], []
        self.joint_stamps = []  # the driver's own stamps, for speeds free of delivery jitter
        node = self.node
        node.create_subscription(JointState, 'robot/joint_states', self._on_joints, SENSOR_IN)
        node.create_subscription(PoseArray, args.skeleton_topic, self._on_skeleton, SENSOR_IN)
        node.create_subscription(String, 'robot/limb/right/trajectory_status',
                                 self._on_status, RELIABLE)
        self.trajectory = node.create_publisher(JointTrajectory,
                                                'robot/limb/right/joint_trajectory', RELIABLE)
        self.motion = node.create_publisher(String, 'user/motion', STREAM)
        self.heartbeat = node.create_publisher(Header, 'executive/heartbeat', STREAM)
        self.motion_state, self.send_motion, self.send_heartbeat = 'stopped', True, True
        node.create_timer(1.0 / 30.0, self._supervise)
        self.halt = node.create_client(Trigger, 'robot/limb/right/halt')
        self.release = node.create_client(Trigger, 'robot/right_gripper/release')
        self.sim_time = sim_time
        self.stamp_counter = 0

    def _clock_ticking(self):
        """Return True when /clock messages arrive (the driver is a simulator's clock)."""
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock
        probe = self.rclpy.create_node('dressing_check_driver_probe', context=self.context)
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(probe)
        heard = []
        probe.create_subscription(Clock, '/clock', heard.append, 10)
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline and len(heard) < 3:
            executor.spin_once(timeout_sec=0.05)
        executor.shutdown()
        probe.destroy_node()
        return len(heard) >= 3

    # ------------------------------------------------------------------ plumbing

    def now(self):
        """Return the checker's ROS time in seconds."""
        return self.node.get_clock().now().nanoseconds * 1e-9

    def _on_joints(self, message):
        positions = dict(zip(message.name, message.position))
        stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
        self.joint_stamps.append(stamp)
        if all(name in positions for name in RIGHT_ARM_JOINTS):
            self.joint_states.append((self.now(), [positions[n] for n in RIGHT_ARM_JOINTS],
                                      list(message.name)))
        else:
            self.joint_states.append((self.now(), None, list(message.name)))

    def _on_skeleton(self, message):
        self.skeletons.append((self.now(), message))

    def _on_status(self, message):
        try:
            self.statuses.append((self.now(), decode(message.data, TrajectoryStatusRecord)))
        except RecordError as error:
            self.bad_statuses.append(str(error))

    def _supervise(self):
        if self.send_motion:
            self.motion.publish(self.types['String'](data=self.motion_state))
        if self.send_heartbeat:
            self.heartbeat.publish(self.types['Header'](stamp=self.node.get_clock().now().to_msg(),
                                                        frame_id='executing'))

    def spin_until(self, predicate, timeout):
        """Spin until ``predicate()`` or ``timeout`` wall seconds pass; return predicate()."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not predicate():
            self.executor.spin_once(timeout_sec=0.005)
        return predicate()

    def spin_for(self, seconds):
        """Spin for ``seconds`` of wall time."""
        self.spin_until(lambda: False, seconds)

    def positions(self):
        """Return the latest positions of the right arm's joints (or None)."""
        for _, positions, _ in reversed(self.joint_states):
            if positions is not None:
                return list(positions)
        return None

    def send(self, positions_and_times, names=None):
        """Publish a trajectory (positions, seconds) stamped uniquely; return its stamp (ns)."""
        from builtin_interfaces.msg import Duration
        from trajectory_msgs.msg import JointTrajectoryPoint
        message = self.types['JointTrajectory'](joint_names=list(names or RIGHT_ARM_JOINTS))
        stamp = self.node.get_clock().now()
        self.stamp_counter += 1
        nanoseconds = stamp.nanoseconds + self.stamp_counter  # unique even on a still clock
        sec, nanosec = divmod(nanoseconds, 1_000_000_000)
        message.header.stamp.sec, message.header.stamp.nanosec = sec, nanosec
        for positions, seconds in positions_and_times:
            whole = int(math.floor(seconds))
            message.points.append(JointTrajectoryPoint(
                positions=[float(v) for v in positions],
                time_from_start=Duration(sec=whole, nanosec=int((seconds - whole) * 1e9))))
        self.trajectory.publish(message)
        return nanoseconds

    def status(self, stamp, wanted, timeout):
        """Wait for a status of the trajectory ``stamp``; return (arrival, record) or None."""
        def found():
            return next(((when, record) for when, record in self.statuses
                         if record.status in wanted
                         and trajectory_id_matches(record.trajectory_id, stamp)), None)
        self.spin_until(lambda: found() is not None, timeout)
        return found()

    def call(self, client, timeout=5.0):
        """Call a Trigger service; return (response, seconds) or (None, seconds)."""
        began = time.monotonic()
        if not self.spin_until(client.service_is_ready, timeout):
            return None, time.monotonic() - began
        future = client.call_async(self.types['Trigger'].Request())
        self.spin_until(future.done, timeout)
        return (future.result() if future.done() else None), time.monotonic() - began

    def stopped_after(self, since, window=0.05):
        """Return when the joints last changed after ``since`` (ROS time), or None."""
        samples = [(when, positions) for when, positions, _ in self.joint_states
                   if positions is not None and when >= since]
        last_change = None
        for (_, before), (when, after) in zip(samples, samples[1:]):
            if max(abs(a - b) for a, b in zip(after, before)) > 1e-4:
                last_change = when
        return last_change

    def close(self):
        """Stop publishing and shut the client down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def offset(positions, joint, amount):
    """Return ``positions`` with ``joint`` moved by ``amount``, toward the middle of its range."""
    moved = list(positions)
    middle = (LOWER_LIMITS[joint] + UPPER_LIMITS[joint]) / 2.0
    moved[joint] += amount if positions[joint] <= middle else -amount
    return moved


# ---------------------------------------------------------------------- the checks

def check_joint_states(checker):
    """Check: the driver publishes /robot/joint_states with the seven joints, at 50 Hz or more."""
    checker.spin_for(2.0)
    samples = checker.joint_states
    if not samples:
        return False, 'no /robot/joint_states within 2 s'
    if checker.positions() is None:
        return False, f'the seven right-arm joints are missing (names: {samples[-1][2][:8]})'
    span = samples[-1][0] - samples[0][0]
    rate = (len(samples) - 1) / span if span > 0 else 0.0
    return rate >= 50.0, f'{rate:.0f} Hz, names include {", ".join(RIGHT_ARM_JOINTS)}'


def check_skeleton(checker):
    """Check: /skeleton has 15 joints, the frame, increasing fresh stamps, 30 Hz."""
    if checker.args.no_skeleton:
        return None, 'skipped (--no-skeleton)'
    checker.spin_until(lambda: len(checker.skeletons) > 30, 5.0)
    frames = [message for _, message in checker.skeletons if message.poses]
    if len(frames) < 2:
        return False, f'{len(checker.skeletons)} messages on /skeleton in 5 s, ' \
                      f'{len(frames)} with a person'
    problems = []
    if any(len(message.poses) != SKELETON_JOINTS for message in frames):
        problems.append('not 15 joints')
    if any(message.header.frame_id != checker.args.kinect_frame for message in frames):
        problems.append(f'frame is not {checker.args.kinect_frame!r}')
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in frames]
    if any(b <= a for a, b in zip(stamps, stamps[1:])):
        problems.append('stamps do not increase')
    skew = checker.skeletons[-1][0] - stamps[-1]
    if not -0.5 <= skew <= 1.0:
        problems.append(f'stamps are {skew:+.2f} s off the clock')
    # A joint the tracker does not see is all three coordinates NaN (the contract); any
    # other non-finite coordinate is malformed.
    untracked = 0
    for message in frames:
        for pose in message.poses:
            values = (pose.position.x, pose.position.y, pose.position.z)
            if all(math.isnan(value) for value in values):
                untracked += 1
            elif not all(math.isfinite(value) for value in values):
                problems.append('a joint has a non-finite coordinate (an untracked joint is '
                                'all three NaN)')
                break
    if frames and untracked == len(frames) * SKELETON_JOINTS:
        problems.append('every joint of every frame is untracked')
    arrivals = [when for when, _ in checker.skeletons]
    rate = (len(arrivals) - 1) / max(1e-9, arrivals[-1] - arrivals[0])
    if rate < 20.0:
        problems.append(f'{rate:.0f} Hz')
    # Vision counts a frame stamped more than lost_timeout (0.15 s) after the one before as
    # a loss, and the arm halts: what matters for a tracker is its longest gap.
    gap = max(b - a for a, b in zip(stamps, stamps[1:]))
    if gap > LOST_TIMEOUT:
        problems.append(f'a gap of {gap:.2f} s between stamps (vision: lost after '
                        f'{LOST_TIMEOUT:g} s)')
    return not problems, ('; '.join(problems) or
                          f'15 joints in {checker.args.kinect_frame!r}, increasing stamps '
                          f'{skew * 1000:.0f} ms behind the clock, {rate:.0f} Hz, longest gap '
                          f'{gap * 1000:.0f} ms')


def check_follows(checker):
    """Check: a short trajectory: executing within 0.5 s, then succeeded at the target."""
    start = checker.positions()
    target = offset(start, 0, 0.1)
    sent_at = checker.now()
    stamp = checker.send([(target, 1.0)])
    executing = checker.status(stamp, ('executing', 'rejected'), 3.0)
    if executing is None or executing[1].status != 'executing':
        return False, f'no executing status ({executing[1].reason if executing else "none"})'
    done = checker.status(stamp, ('succeeded', 'halted'), 6.0)
    if done is None or done[1].status != 'succeeded':
        detail = f'{done[1].status}: {done[1].reason}' if done else 'no status'
        return False, f'not succeeded ({detail})'
    checker.spin_for(0.2)
    error = max(abs(a - b) for a, b in zip(checker.positions(), target))
    latency = executing[0] - sent_at
    return latency <= 0.5 and error <= 0.02, (
        f'executing after {latency * 1000:.0f} ms, succeeded after {done[0] - sent_at:.2f} s '
        f'(asked 1.00 s), final error {error:.4f} rad (status says {done[1].error:.4f})')


def check_refusals(checker):
    """Check: beyond the limits, too few positions, times going back: rejected, the arm still."""
    start = checker.positions()
    beyond = list(start)
    beyond[0] = UPPER_LIMITS[0] + 0.3
    cases = {'beyond the limits': ([(beyond, 2.0)], None),
             'three positions for seven names': ([(start[:3], 1.0)], None),
             'times going back': ([(offset(start, 0, 0.05), 2.0), (start, 1.0)], None)}
    results = []
    for name, (points, names) in cases.items():
        stamp = checker.send(points, names)
        answer = checker.status(stamp, ('rejected', 'executing'), 2.0)
        if answer is None or answer[1].status != 'rejected':
            return False, f'{name}: {answer[1].status if answer else "no status"}'
        results.append(f'{name}: rejected ({answer[1].reason[:50]})')
    checker.spin_for(0.3)
    moved = max(abs(a - b) for a, b in zip(checker.positions(), start))
    return moved < 1e-3, '; '.join(results) + f'; the arm moved {moved:.4f} rad'


def _moving(checker, seconds=4.0, amount=0.3):
    """Start a slow move; return (stamp, start) once the arm is moving."""
    start = checker.positions()
    stamp = checker.send([(offset(start, 0, amount), seconds)])
    checker.status(stamp, ('executing',), 2.0)
    checker.spin_for(0.5)
    return stamp, start


def _halt_measure(checker, stamp, action, bound):
    """Do ``action``; return (passed, text) on the halted status and the arm stopping."""
    began = checker.now()
    action()
    halted = checker.status(stamp, ('halted',), 3.0)
    checker.spin_for(0.5)
    last_change = checker.stopped_after(began)
    stopped = 0.0 if last_change is None else last_change - began
    if halted is None:
        return False, f'no halted status; the arm moved until {stopped * 1000:.0f} ms'
    return stopped <= bound, (f'halted ({halted[1].reason[:40]}); the arm stopped '
                              f'{stopped * 1000:.0f} ms after (bound {bound * 1000:.0f} ms)')


def check_halt_service(checker):
    """Check: the halt service stops the arm within one control step (0.1 s here)."""
    stamp, _ = _moving(checker)
    answers = []

    def call():
        response, seconds = checker.call(checker.halt)
        answers.append((response, seconds))
    passed, text = _halt_measure(checker, stamp, call, 0.1)
    response, seconds = answers[0]
    if response is None or not response.success:
        return False, f'halt service answered {response} after {seconds:.2f} s'
    return passed, text


def check_empty_trajectory(checker):
    """Check: an empty trajectory stops the arm; the running one ends halted."""
    stamp, _ = _moving(checker, amount=-0.3)
    return _halt_measure(checker, stamp, lambda: checker.send([]), 0.1)


def check_person_moving(checker):
    """/user/motion saying moving halts the arm, and a trajectory is refused meanwhile."""
    stamp, start = _moving(checker)

    def moving():
        checker.motion_state = 'moving'
        checker._supervise()
    passed, text = _halt_measure(checker, stamp, moving, 0.1)
    refused = checker.status(checker.send([(offset(checker.positions(), 0, 0.05), 1.0)]),
                             ('rejected', 'executing'), 2.0)
    checker.motion_state = 'stopped'
    checker.spin_for(0.3)
    if refused is None or refused[1].status != 'rejected':
        return False, text + '; a trajectory sent while moving was not rejected'
    return passed, text + f'; while moving: rejected ({refused[1].reason[:30]})'


def check_stale(checker, which):
    """Check: a supervision stream going silent halts the arm within 0.15 s (+0.1 s)."""
    stamp, _ = _moving(checker, amount=-0.3)

    def silence():
        setattr(checker, which, False)
    passed, text = _halt_measure(checker, stamp, silence, 0.25)
    refused = checker.status(checker.send([(offset(checker.positions(), 0, 0.05), 1.0)]),
                             ('rejected', 'executing'), 2.0)
    setattr(checker, which, True)
    checker.spin_for(0.3)
    if refused is None or refused[1].status != 'rejected':
        return False, text + '; a trajectory sent meanwhile was not rejected'
    return passed, text


SPEED_WINDOW = 0.05  # s: the shortest span a speed is measured over


def peak_tip_speed(samples, window=SPEED_WINDOW):
    """
    Return the gripper's peak speed (m/s) from [(stamp, joint positions)] in stamp order.

    Each speed is the tip's displacement from one sample to the first at least ``window``
    later, over the time between: at 100 Hz a measured position's 1 mm of noise between two
    consecutive samples would read as 0.1 m/s on its own, over 50 ms as 0.02 m/s.
    """
    tips = [(when, tip_position(positions)) for when, positions in samples]
    peak, later = 0.0, 0
    for index, (t0, p0) in enumerate(tips):
        later = max(later, index + 1)
        while later < len(tips) and tips[later][0] - t0 < window:
            later += 1
        if later == len(tips):
            break
        t1, p1 = tips[later]
        peak = max(peak, math.dist(p1, p0) / (t1 - t0))
    return peak


def check_tip_speed(checker):
    """Check: a move timed far too fast is followed at 0.25 m/s at the gripper at most."""
    start = checker.positions()
    target = offset(start, 0, 0.4)
    first = len(checker.joint_states)
    stamp = checker.send([(target, 0.05)])
    done = checker.status(stamp, ('succeeded', 'halted', 'rejected'), 10.0)
    checker.spin_for(0.2)
    pairs = zip(checker.joint_stamps[first:], checker.joint_states[first:])
    samples = [(when, entry[1]) for when, entry in pairs if entry[1] is not None]
    peak = peak_tip_speed(samples)
    reached = max(abs(a - b) for a, b in zip(checker.positions(), target)) <= 0.02
    status = done[1].status if done else 'no status'
    # Speeds come from joint states by their own stamps, over SPEED_WINDOW; 10 % over the
    # cap allows for a stamp taken a little before or after the positions were read.
    return (peak <= MAX_TIP_SPEED * 1.1 and reached and status == 'succeeded',
            f'0.4 rad asked in 0.05 s: {status}, peak gripper speed {peak:.3f} m/s '
            f'(cap {MAX_TIP_SPEED} m/s), reached: {reached}')


def check_release(checker):
    """Check: the release service answers (within the executive's 5 s)."""
    response, seconds = checker.call(checker.release)
    if response is None:
        return False, f'no answer within {seconds:.1f} s'
    return True, f'answered {response.success} ({response.message[:40]}) in {seconds:.2f} s'


def check_status_records(checker):
    """Check: every status on the topic was a valid trajectory_status record."""
    return not checker.bad_statuses, (f'{len(checker.statuses)} valid statuses' if not
                                      checker.bad_statuses else checker.bad_statuses[0][:80])


CHECKS = (
    ('joint states: names and rate', check_joint_states),
    ('skeleton source: joints, frame, stamps, rate', check_skeleton),
    ('a short trajectory is followed', check_follows),
    ('bad trajectories are rejected', check_refusals),
    ('halt service latency', check_halt_service),
    ('an empty trajectory stops', check_empty_trajectory),
    ('halts when the person moves', check_person_moving),
    ('halts when /user/motion goes silent', lambda c: check_stale(c, 'send_motion')),
    ('halts when the heartbeat goes silent', lambda c: check_stale(c, 'send_heartbeat')),
    ('gripper speed capped at 0.25 m/s', check_tip_speed),
    ('gripper release answers', check_release),
    ('statuses are valid records', check_status_records),
)


def build_parser():
    """Return the argument parser."""
    parser = argparse.ArgumentParser(prog='dressing_check_driver',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('--no-skeleton', action='store_true',
                        help='check the arm driver only')
    parser.add_argument('--no-arm', action='store_true',
                        help='check the skeleton source only (no arm driver running)')
    parser.add_argument('--skeleton-topic', default='skeleton')
    parser.add_argument('--kinect-frame', default='kinect')
    return parser


def main(argv=None):
    """Run every check; print one line each; exit 0 only when all pass."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.no_arm and args.no_skeleton:
        parser.error('--no-arm and --no-skeleton leave nothing to check')
    checks = [(name, check) for name, check in CHECKS
              if not args.no_arm or check is check_skeleton]
    checker = Checker(args)
    failed = 0
    try:
        if not args.no_arm:
            checker.spin_until(lambda: checker.positions() is not None, 10.0)
        if not args.no_arm and checker.positions() is None:
            print('dressing_check_driver: no /robot/joint_states with the joints of the right arm '
                  'within 10 s: is the driver running (on this ROS_DOMAIN_ID)?',
                  file=sys.stderr)
            return EXIT_ERROR
        for name, check in checks:
            try:
                passed, measured = check(checker)
            except Exception as error:  # noqa: B902 (a check that breaks is a failure)
                passed, measured = False, f'{type(error).__name__}: {error}'
            if passed is None:
                print(f'SKIP  {name}: {measured}', flush=True)
                continue
            failed += not passed
            print(f'{"PASS" if passed else "FAIL"}  {name}: {measured}', flush=True)
    finally:
        checker.close()
    print(f'{len(checks) - failed} of {len(checks)} checks passed'
          + (' (simulated time)' if checker.sim_time else ''))
    return EXIT_FAIL if failed else EXIT_PASS


if __name__ == '__main__':
    sys.exit(main())
