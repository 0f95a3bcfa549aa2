# SPDX-License-Identifier: Apache-2.0
"""
skeleton_publisher: a simulated person seen by a simulated Kinect.

Publishes what a Kinect skeleton tracker would on /skeleton, answers requests from
/user/request as the person in the chosen profile would, and publishes the person's true
joints on /sim/user/skeleton for the simulated arm. A real tracker replaces this node.

With ``occlusion`` the Kinect does not see joints behind the robot's right arm (from
/robot/joint_states) or behind the garment it holds (the hat or a strap, from arm_sim's
/sim/garment; sim/occlusion.py): they go out with all three coordinates NaN, as the
driver contract says a tracker reports a joint it does not see. ``untracked_joints`` are
never reported (a tracker in a seated or upper-body mode: the knees and feet).
"""

from baxter_dressing.core.body import JOINT_INDEX, SKELETON_JOINTS
from baxter_dressing.core.constraints import parse_constraint
from baxter_dressing.core.records import decode, GarmentRecord, RecordError, RequestRecord
from baxter_dressing.nodes.common import (
    declare, GuardedNode, LATCHED, RateLimitedLog, RELIABLE, run, SENSOR, SENSOR_IN,
    StartupError)
from baxter_dressing.nodes.conversions import joints_to_pose_array
from baxter_dressing.nodes.vision import rotation_from_rpy
from baxter_dressing.resources import named_config
from baxter_dressing.robot_model import (
    NEUTRAL_POSITIONS, right_arm_capsules, right_arm_frames, RIGHT_ARM_JOINTS)
from baxter_dressing.sim.occlusion import garment_capsules, held_garment, hidden_joints
from baxter_dressing.sim.simulated_user import (
    kinect_observation, load_profile, ProfileError, SimulatedUser)
from geometry_msgs.msg import PoseArray
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from sensor_msgs.msg import JointState
from std_msgs.msg import String


class SkeletonPublisher(GuardedNode):
    """The simulated person and Kinect."""

    NODE_NAME = 'skeleton_publisher'

    def __init__(self):
        """Load the profile and start publishing."""
        super().__init__(self.NODE_NAME)
        # The person may be changed while the node runs (an evaluation's next trial, with
        # the nodes kept running): set any of these four and the person starts anew.
        person = {
            'profile': declare(self, 'profile', 'standing_162',
                               'User profile: a name in config/users/ or a YAML path; set '
                               'while running: a new person', read_only=False),
            'start_override': declare(self, 'start_override', '',
                                      'Hip position "x,y" in base instead of the profile '
                                      'start', read_only=False),
            'limits_override': declare(self, 'limits_override', '',
                                       'Hidden limits instead of the profile ones, '
                                       '";"-separated (e.g. "head.x > 0.9; head.y > -0.2"), '
                                       'or "none"', read_only=False),
            'seed': declare(self, 'seed', 0,
                            'Seed of the randomness of the person and the Kinect',
                            low=0, high=2 ** 32 - 1, read_only=False)}
        rate = declare(self, 'rate', 30.0, 'Skeleton frames per second (the Kinect runs 30)',
                       low=1.0, high=240.0)
        translation = declare(self, 'kinect_translation', [0.10, 0.0, 0.80],
                              'Position (m) of the kinect frame in base')
        rpy = declare(self, 'kinect_rpy', [0.0, 0.25, 0.0],
                      'Orientation of the kinect frame in base: roll, pitch, yaw (rad)')
        self.kinect_frame = declare(self, 'kinect_frame', 'kinect', 'Frame of /skeleton')
        self.base_frame = declare(self, 'base_frame', 'base', 'The robot base frame')
        self.joint_jitter = declare(self, 'joint_jitter', 0.003,
                                    'Skeleton tracker jitter (m, standard deviation)',
                                    low=0.0, high=0.1)
        self.dropout_rate = declare(self, 'dropout_rate', 0.0,
                                    'Probability that a frame has nobody tracked',
                                    low=0.0, high=1.0)
        self.loss_start = declare(self, 'tracking_loss_start', -1.0,
                                  'Seconds after start when tracking is lost; < 0: never',
                                  low=-1.0, high=1e6)
        self.loss_after_motion = declare(
            self, 'tracking_loss_after_motion', -1.0,
            'Seconds after the first arm motion starts when tracking is lost (the arm '
            'occluding the Kinect, as in the paper); < 0: never', low=-1.0, high=1e6)
        self.loss_duration = declare(self, 'tracking_loss_duration', 2.0,
                                     'How long tracking stays lost (s)', low=0.0, high=3600.0)
        self.occlusion = declare(self, 'occlusion', False,
                                 "Hide the joints behind the robot's arm and the garment it "
                                 'holds, as a depth camera would (reported NaN)')
        untracked = declare(
            self, 'untracked_joints', '',
            'Joints the simulated tracker never reports (sent NaN), comma-separated, as a '
            'tracker in a seated or upper-body mode never reports the legs; empty: none')
        untracked = [name.strip() for name in untracked.split(',') if name.strip()]
        unknown = [name for name in untracked if name not in JOINT_INDEX]
        if unknown:
            raise StartupError(f'untracked_joints: unknown joints {", ".join(unknown)}; the '
                               f'joints are {", ".join(SKELETON_JOINTS)}')
        self.untracked = np.zeros(len(SKELETON_JOINTS), dtype=bool)
        self.untracked[[JOINT_INDEX[name] for name in untracked]] = True
        try:
            self.person = person
            self.rng, self.user = self._new_person(person)
        except (ProfileError, FileNotFoundError, ValueError) as error:
            raise StartupError(f'simulated user not started: {error}') from None
        if rate <= 0.0 or len(translation) != 3 or len(rpy) != 3:
            raise StartupError('rate must be positive; kinect_translation and kinect_rpy '
                               'need three numbers')
        self.translation = np.array(translation, dtype=float)
        self.rotation = rotation_from_rpy(*rpy)
        self.started = self.now()
        self._complaints = RateLimitedLog(self.get_logger())
        self.skeleton_publisher = self.create_publisher(PoseArray, 'skeleton', SENSOR)
        self.truth_publisher = self.create_publisher(PoseArray, 'sim/user/skeleton', SENSOR)
        self.create_subscription(String, 'user/request', self.on_request, RELIABLE)
        self.create_subscription(String, 'robot/limb/right/trajectory_status',
                                 self.on_arm_status, RELIABLE)
        self.create_subscription(String, 'dressing/state', self.on_episode_state, LATCHED)
        self.arm_capsules = right_arm_capsules(NEUTRAL_POSITIONS)
        self.tip_frame = right_arm_frames(NEUTRAL_POSITIONS)[-1]
        self.held = None  # what the gripper holds, by /sim/garment: hat, strap or None
        self.hidden_frames = 0
        if self.occlusion:
            self.create_subscription(JointState, 'robot/joint_states', self.on_joint_states,
                                     SENSOR_IN)
            self.create_subscription(String, 'sim/garment', self.on_garment, LATCHED)
        self.loss_start_asked = self.loss_start
        self.create_timer(1.0 / rate, self.on_frame)
        self.add_on_set_parameters_callback(self.on_parameters)
        self._log_person()

    def _new_person(self, person):
        """Return (rng, SimulatedUser) of the person parameters; raise for bad ones."""
        profile = load_profile(named_config(person['profile'], 'users'))
        if person['start_override']:
            x, y = (float(v) for v in person['start_override'].split(','))
            profile.start = (x, y)
        limits = person['limits_override']
        if limits:
            profile.limits = [] if limits.strip() == 'none' else [
                parse_constraint(text.strip()) for text in limits.split(';') if text.strip()]
        rng = np.random.default_rng(person['seed'])
        return rng, SimulatedUser(profile, rng, self.now())

    def _log_person(self):
        profile = self.user.profile
        self.get_logger().info(
            f'simulated user {profile.name}: {profile.height:.2f} m {profile.posture}, hips at '
            f'({profile.start[0]:.2f}, {profile.start[1]:.2f}), '
            f'{len(profile.limits)} hidden limitations')

    def on_parameters(self, parameters):
        """Start a new person on changed person parameters, or refuse them all with the reason."""
        changes = {p.name: p.value for p in parameters if p.name in self.person}
        if not changes:
            return SetParametersResult(successful=True)
        person = {**self.person, **changes}
        try:
            rng, user = self._new_person(person)
        except (ProfileError, FileNotFoundError, ValueError, TypeError) as error:
            return SetParametersResult(successful=False, reason=f'no such person: {error}')
        # The person steps in anew where the profile says: as a trial of the paper begins.
        self.person, self.rng, self.user = person, rng, user
        self.started = self.now()
        self.loss_start = self.loss_start_asked
        self._log_person()
        return SetParametersResult(successful=True)

    def now(self):
        """Return the ROS clock's time in seconds."""
        return self.get_clock().now().nanoseconds * 1e-9

    def on_request(self, message):
        """Hear a request; a malformed one is logged and ignored, as a person would."""
        try:
            record = decode(message.data, RequestRecord)
            request = record.motion_request()
        except (RecordError, ValueError) as error:
            self._complaints.warn('request', f'rejected request: {error}')
            return
        self.get_logger().info(f'heard request {record.id}: {record.text or request}')
        self.user.request(request, self.now())

    def on_episode_state(self, message):
        """Note the episode's start: spontaneous moves may count from it."""
        if message.data not in ('idle', 'succeeded', 'failed'):
            self.user.episode_started(self.now())

    def on_arm_status(self, message):
        """Note the arm's first motion: occlusion and spontaneous moves may count from it."""
        if '"executing"' not in message.data:
            return
        self.user.arm_started_moving(self.now())
        if self.loss_after_motion >= 0.0 and self.loss_start < 0.0:
            self.loss_start = self.now() - self.started + self.loss_after_motion
            self.get_logger().info(f'tracking will be lost at {self.loss_start:.1f} s')

    def on_joint_states(self, message):
        """Place the arm that may hide the person from the camera."""
        positions = dict(zip(message.name, message.position))
        values = [positions.get(name) for name in RIGHT_ARM_JOINTS]
        if None in values or not np.all(np.isfinite(values)):
            return
        self.arm_capsules = right_arm_capsules(values)
        self.tip_frame = right_arm_frames(values)[-1]

    def on_garment(self, message):
        """Note what the gripper holds, which hides the person too; bad records are logged."""
        try:
            self.held = held_garment(decode(message.data, GarmentRecord))
        except (RecordError, ValueError) as error:
            self._complaints.warn('garment', f'rejected /sim/garment record: {error}')

    def _tracked(self, now):
        since = now - self.started
        if 0.0 <= self.loss_start <= since < self.loss_start + self.loss_duration:
            return False
        return not (self.dropout_rate > 0.0 and self.rng.random() < self.dropout_rate)

    def on_frame(self):
        """Advance the person and publish one Kinect frame and the truth."""
        now = self.now()
        self.user.step(now)
        joints = self.user.joints(now)
        stamp = self.get_clock().now().to_msg()
        self.truth_publisher.publish(joints_to_pose_array(joints, self.base_frame, stamp))
        if not self._tracked(now):
            empty = PoseArray()
            empty.header.frame_id = self.kinect_frame
            empty.header.stamp = stamp
            self.skeleton_publisher.publish(empty)
            return
        seen = kinect_observation(joints, self.translation, self.rotation, self.rng,
                                  self.joint_jitter)
        if self.occlusion:
            occluders = self.arm_capsules + garment_capsules(self.held, self.tip_frame)
            hidden = hidden_joints(joints, self.translation, occluders)
            if hidden.any():
                self.hidden_frames += 1
                seen[hidden] = np.nan
        seen[self.untracked] = np.nan
        self.skeleton_publisher.publish(joints_to_pose_array(seen, self.kinect_frame, stamp))


def main(args=None):
    """Run the skeleton_publisher node."""
    run(SkeletonPublisher, args)


if __name__ == '__main__':
    main()
