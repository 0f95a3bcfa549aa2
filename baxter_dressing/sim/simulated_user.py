# SPDX-License-Identifier: Apache-2.0
"""
A simulated person who answers repositioning requests, and the Kinect that sees them.

The person has a body (stature and posture, see human_model), a place and heading, and
hidden limitations: constraints on body-part coordinates that they cannot pass (the paper's
head.x > 0.9: a wheelchair user who cannot come closer than 0.9 m). Nothing but this
module reads the limitations; the robot has to discover them.

A request is answered after a reaction delay, at a human speed, and ends where asked (give
or take the person's accuracy) or earlier where a limitation blocks the way. A person
blocked from the start makes a visible attempt (a short lift of the upper body) and stays
where they are, so vision sees them move and stop short. Optional: tremor, spontaneous
moves at set times (from the start, or from the arm's first motion), not responding at all.

The body moves as a body: arms are rigid two-link chains (an arm request moves the hand and
the elbow follows, limb lengths kept), arms have a posture (``arms``), a standing person
sways slowly (``sway``). People do not always do what they are asked (``partial``,
``overshoot``, ``wrong_way``, ``wrong_part`` are the probabilities of moving only part of
the way, too far, the other way, or another part; ``hesitation`` adds up to that many
seconds to the reaction delay). All of these default to a person who does exactly as
asked, as the shipped profiles do; the population evaluation draws them.
"""

from dataclasses import dataclass, field
import math
import pathlib

from baxter_dressing.core.actions import MotionRequest, WHOLE_BODY_PARTS
from baxter_dressing.core.body import body_parts_from_skeleton, JOINT_INDEX, SkeletonError
from baxter_dressing.core.constraints import parse_constraint
from baxter_dressing.sim.human_model import (
    ARM_SHAPES, local_skeleton, place_arm, POSTURES, shape_arms, skeleton_in_base)
import numpy as np
import yaml

UPPER_BODY = ('head', 'neck', 'torso', 'left_shoulder', 'left_elbow', 'left_hand',
              'right_shoulder', 'right_elbow', 'right_hand')
ARM_JOINTS = {'left_arm': ('left_elbow', 'left_hand'), 'right_arm': ('right_elbow', 'right_hand')}
ATTEMPT_SECONDS = 1.0
# The hand moves about 1.5 d for the arm's centre (shoulder, elbow, hand) to move d; the
# exact gain of a rigid arm is found by a few corrections (_arm).
ARM_JOINT_GAIN = 1.5
COMPLIANCE = ('partial', 'overshoot', 'wrong_way', 'wrong_part')


class ProfileError(ValueError):
    """A user profile that does not describe a person; the message says why."""


@dataclass
class UserProfile:
    """Who the simulated person is and how they behave; see config/users/*.yaml."""

    name: str
    height: float
    posture: str = 'standing'
    seat_height: float = 0.485
    start: tuple = (1.3, 0.0)
    heading: float = math.pi
    limits: list = field(default_factory=list)
    reaction_delay: float = 1.5
    speed: float = 0.3
    arm_speed: float = 0.25
    turn_speed: float = 30.0
    accuracy: float = 0.01
    tremor: float = 0.0
    tremor_frequency: float = 4.0
    responds: bool = True
    attempt: float = 0.06
    spontaneous: list = field(default_factory=list)
    spontaneous_from: str = 'start'
    arms: str = 'bent'
    sway: float = 0.0
    sway_frequency: float = 0.2
    partial: float = 0.0
    overshoot: float = 0.0
    wrong_way: float = 0.0
    wrong_part: float = 0.0
    hesitation: float = 0.0

    def __post_init__(self):
        if self.posture not in POSTURES:
            raise ProfileError(f'posture must be one of {POSTURES}, got {self.posture!r}')
        for name in ('height', 'speed', 'arm_speed', 'turn_speed'):
            if not getattr(self, name) > 0.0:
                raise ProfileError(f'{name} must be positive')
        for name in ('reaction_delay', 'accuracy', 'tremor', 'attempt', 'sway',
                     'sway_frequency', 'hesitation'):
            if not getattr(self, name) >= 0.0:
                raise ProfileError(f'{name} must be >= 0')
        for name in COMPLIANCE:
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ProfileError(f'{name} is a probability: from 0 to 1')
        if sum(getattr(self, name) for name in COMPLIANCE) > 1.0:
            raise ProfileError(f'{", ".join(COMPLIANCE)} add up to more than 1')
        if self.arms not in ARM_SHAPES:
            raise ProfileError(f'arms must be one of {ARM_SHAPES}, got {self.arms!r}')
        if self.spontaneous_from not in SPONTANEOUS_CLOCKS:
            raise ProfileError(f'spontaneous_from must be one of {SPONTANEOUS_CLOCKS}')


_PROFILE_KEYS = {'name', 'height', 'posture', 'seat_height', 'start', 'heading_degrees',
                 'limits', 'reaction_delay', 'speed', 'arm_speed', 'turn_speed', 'accuracy',
                 'tremor', 'tremor_frequency', 'responds', 'attempt', 'spontaneous',
                 'spontaneous_from', 'arms', 'sway', 'sway_frequency', *COMPLIANCE,
                 'hesitation'}
# When the times of spontaneous moves count from: the start, the episode's start (the
# executive leaving idle), or the arm's first motion.
SPONTANEOUS_CLOCKS = ('start', 'episode', 'arm_motion')


def parse_profile(data, source='profile'):
    """Return a UserProfile from parsed YAML; raise ProfileError saying what is wrong."""
    if not isinstance(data, dict):
        raise ProfileError(f'{source}: expected a mapping')
    unknown = sorted(set(data) - _PROFILE_KEYS)
    if unknown:
        raise ProfileError(f'{source}: unknown keys {unknown}')
    values = dict(data)
    try:
        if 'heading_degrees' in values:
            values['heading'] = math.radians(float(values.pop('heading_degrees')))
        values['limits'] = [parse_constraint(text) for text in values.get('limits') or []]
        values['spontaneous'] = [
            (float(item['at']), MotionRequest(item['action'], item['body_part'],
                                              float(item['amount'])))
            for item in values.get('spontaneous') or []]
        start = values.get('start', (1.3, 0.0))
        if len(start) != 2:
            raise ProfileError('start needs [x, y] of the hips in base')
        values['start'] = (float(start[0]), float(start[1]))
        if 'name' not in values:
            raise ProfileError('missing name')
        if 'height' not in values:
            raise ProfileError('missing height')
        profile = UserProfile(**values)
    except ProfileError as error:
        raise ProfileError(f'{source}: {error}') from None
    except (KeyError, TypeError, ValueError) as error:
        raise ProfileError(f'{source}: {error}') from None
    return profile


def load_profile(path):
    """Load and validate a user profile YAML file."""
    try:
        data = yaml.safe_load(pathlib.Path(path).read_text(encoding='utf-8'))
    except OSError as error:
        raise ProfileError(f'cannot read user profile {path}: {error}') from None
    except yaml.YAMLError as error:
        raise ProfileError(f'{path}: invalid YAML: {error}') from None
    return parse_profile(data, str(path))


@dataclass
class _State:
    hip: np.ndarray
    heading: float
    lift: float  # the whole body raised (sitting up, standing taller) or lowered, metres
    arms: dict  # {arm: offset of the arm's centre, in the person's own frame}

    def copy(self):
        return _State(self.hip.copy(), self.heading, self.lift,
                      {k: v.copy() for k, v in self.arms.items()})


@dataclass
class _Motion:
    request: MotionRequest
    begins: float
    target: _State
    progress: bool = False


class SimulatedUser:
    """The person: answer requests with ``request``, advance time with ``step``."""

    def __init__(self, profile, rng, now=0.0):
        """Place the person at the profile's start; ``rng`` is a numpy Generator."""
        self.profile = profile
        self.rng = rng
        self.local = shape_arms(local_skeleton(profile.height, profile.posture,
                                               profile.seat_height), profile.arms)
        self.behaviours = []  # how each request was carried out (for tests and logs)
        self.state = _State(np.array(profile.start, dtype=float), profile.heading, 0.0,
                            {arm: np.zeros(3) for arm in ARM_JOINTS})
        self.queue = []
        self.motion = None
        self.attempt_started = None
        self.last_step = now
        self.started = now if profile.spontaneous_from == 'start' else None
        self.spontaneous = sorted(profile.spontaneous, key=lambda item: item[0])
        self.blocked = 0
        broken = [c.describe() for c in self._violations(self.state)]
        if broken:
            raise ProfileError(f'{profile.name}: the start pose already breaks the limits '
                               f'{broken}')

    # ---------------------------------------------------------------- the body

    def _arm(self, local, arm, offset):
        """Move ``arm`` rigidly so that its centre moves by ``offset`` (as near as it can)."""
        side = arm.split('_')[0]
        shoulder, elbow, hand = (self.local[JOINT_INDEX[f'{side}_{name}']]
                                 for name in ('shoulder', 'elbow', 'hand'))
        wanted = float(offset @ offset)
        if wanted < 1e-12:
            return
        gain = ARM_JOINT_GAIN
        for _ in range(30):
            new_elbow, new_hand = place_arm(shoulder, elbow, hand, hand + gain * offset)
            moved = ((new_elbow - elbow) + (new_hand - hand)) / 3.0
            along = float(moved @ offset)
            if along <= 1e-12 or abs(along - wanted) < 1e-10 * wanted:
                break
            gain *= wanted / along
        local[JOINT_INDEX[f'{side}_elbow']] = new_elbow
        local[JOINT_INDEX[f'{side}_hand']] = new_hand

    def _joints(self, state, now=None):
        local = self.local.copy()
        for arm in ARM_JOINTS:
            self._arm(local, arm, state.arms[arm])
        joints = skeleton_in_base(local, state.hip, state.heading)
        joints[:, 2] += state.lift
        if now is not None:
            lift = self._attempt_lift(now)
            tremor = self._tremor(now)
            sway = self._sway(now, state.heading)
            for name in UPPER_BODY:
                joints[JOINT_INDEX[name]][2] += lift
                joints[JOINT_INDEX[name]] += sway
            for name in ('left_hand', 'right_hand', 'head'):
                joints[JOINT_INDEX[name]] += tremor
        return joints

    def _sway(self, now, heading):
        """Return the slow sway of a standing person's upper body (fore-aft, and sideways)."""
        if self.profile.sway <= 0.0 or self.profile.posture != 'standing':
            return np.zeros(3)
        phase = 2.0 * math.pi * self.profile.sway_frequency * now
        forward, sideways = math.sin(phase), 0.5 * math.sin(0.7 * phase + 1.0)
        return self.profile.sway * np.array([
            math.cos(heading) * forward - math.sin(heading) * sideways,
            math.sin(heading) * forward + math.cos(heading) * sideways, 0.0])

    def _attempt_lift(self, now):
        if self.attempt_started is None:
            return 0.0
        phase = (now - self.attempt_started) / ATTEMPT_SECONDS
        if phase >= 1.0:
            self.attempt_started = None
            return 0.0
        return self.profile.attempt * math.sin(math.pi * phase)

    def _tremor(self, now):
        if self.profile.tremor <= 0.0:
            return np.zeros(3)
        phase = 2.0 * math.pi * self.profile.tremor_frequency * now
        return self.profile.tremor * np.array([math.sin(phase), math.cos(1.3 * phase), 0.0])

    def joints(self, now):
        """Return the person's true (15, 3) joints in base at ``now``."""
        return self._joints(self.state, now)

    def resting_joints(self):
        """Return the person's true (15, 3) joints in base, without tremor or attempt."""
        return self._joints(self.state)

    def body_parts(self):
        """Return the person's true body parts in base (no tremor or attempt)."""
        return body_parts_from_skeleton(self.resting_joints())

    def _violations(self, state):
        try:
            parts = body_parts_from_skeleton(self._joints(state))
        except SkeletonError:
            return list(self.profile.limits)
        return [c for c in self.profile.limits if not c.allows_pose(parts[c.body_part])]

    # ---------------------------------------------------------------- requests

    def request(self, request, now):
        """Hear a request at ``now``; it is carried out after the reaction delay."""
        if self.profile.responds:
            delay = self.profile.reaction_delay
            if self.profile.hesitation > 0.0:
                delay += self.rng.uniform(0.0, self.profile.hesitation)
            self.queue.append((now + delay, request))

    def _understood(self, request):
        """
        Return (what the person does for ``request``, how): as asked, or one of COMPLIANCE.

        Drawn only when the profile has a compliance error, so that the randomness of
        people who do as asked is what it always was.
        """
        profile = self.profile
        if not any(getattr(profile, name) for name in COMPLIANCE):
            return request, 'as asked'
        draw = self.rng.random()
        for name in COMPLIANCE:
            if draw < getattr(profile, name):
                break
            draw -= getattr(profile, name)
        else:
            return request, 'as asked'
        if name == 'wrong_way':
            opposite = {'forwards': 'backwards', 'backwards': 'forwards', 'left': 'right',
                        'right': 'left', 'up': 'down', 'down': 'up',
                        'turn_left': 'turn_right', 'turn_right': 'turn_left'}
            return MotionRequest(opposite[request.action], request.body_part,
                                 request.amount), name
        if name == 'wrong_part':
            if request.dimension == 'yaw':
                return None, name  # a turn misheard as an arm move: no turn
            other = {'left_arm': 'right_arm', 'right_arm': 'left_arm'}.get(
                request.body_part, 'right_arm')
            return MotionRequest(request.action, other, min(request.amount, 0.25)), name
        factor = (self.rng.uniform(0.4, 0.8) if name == 'partial'
                  else self.rng.uniform(1.2, 1.5))
        return MotionRequest(request.action, request.body_part, request.amount * factor), name

    def arm_started_moving(self, now):
        """Start the clock of spontaneous moves that count from the arm's first motion."""
        if self.started is None and self.profile.spontaneous_from == 'arm_motion':
            self.started = now

    def episode_started(self, now):
        """Start the clock of spontaneous moves that count from the episode's start."""
        if self.started is None and self.profile.spontaneous_from == 'episode':
            self.started = now

    def _target(self, request):
        target = self.state.copy()
        error = self.rng.normal(0.0, self.profile.accuracy) if self.profile.accuracy else 0.0
        change = request.displacement()
        if request.dimension == 'yaw':
            target.heading += change * (1.0 + error)
            return target
        offset = np.zeros(3)
        offset['xyz'.index(request.dimension)] = change + math.copysign(error, change)
        if request.body_part in WHOLE_BODY_PARTS:
            target.hip += offset[:2]
            target.lift += offset[2]
        else:
            c, s = math.cos(-self.state.heading), math.sin(-self.state.heading)
            local = np.array([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1],
                              offset[2]])
            target.arms[request.body_part] += local
        return target

    def _advance(self, motion, dt):
        """Move toward the target for dt seconds; return True while still moving."""
        current, target = self.state, motion.target
        request = motion.request
        if request.dimension == 'yaw':
            remaining = target.heading - current.heading
            step = math.radians(self.profile.turn_speed) * dt
        elif request.body_part in WHOLE_BODY_PARTS:
            remaining = np.append(target.hip - current.hip, target.lift - current.lift)
            step = self.profile.speed * dt
        else:
            remaining = target.arms[request.body_part] - current.arms[request.body_part]
            step = self.profile.arm_speed * dt
        distance = float(np.linalg.norm(remaining))
        if distance < 1e-6:
            return False
        fraction = min(1.0, step / distance)
        candidate = self._interpolate(current, target, fraction)
        if self._violations(candidate):
            # Go as far as the limits allow (bisection on the step), then stop there.
            low, high = 0.0, fraction
            for _ in range(20):
                middle = (low + high) / 2.0
                if self._violations(self._interpolate(current, target, middle)):
                    high = middle
                else:
                    low = middle
            self.state = self._interpolate(current, target, low)
            if not motion.progress and low * distance < 0.01:
                self.attempt_started = self.last_step
            self.blocked += 1
            return False
        self.state = candidate
        motion.progress = True
        return fraction < 1.0

    @staticmethod
    def _interpolate(a, b, fraction):
        return _State(a.hip + fraction * (b.hip - a.hip),
                      a.heading + fraction * (b.heading - a.heading),
                      a.lift + fraction * (b.lift - a.lift),
                      {arm: a.arms[arm] + fraction * (b.arms[arm] - a.arms[arm])
                       for arm in a.arms})

    def step(self, now):
        """Advance the person to ``now`` (seconds); return True while they are moving."""
        dt = max(0.0, now - self.last_step)
        self.last_step = now
        while (self.spontaneous and self.started is not None
               and now - self.started >= self.spontaneous[0][0]):
            _, request = self.spontaneous.pop(0)
            self.queue.append((now, request))
        if self.motion is None and self.queue and now >= self.queue[0][0]:
            begins, request = self.queue.pop(0)
            done, how = self._understood(request)
            self.behaviours.append(how)
            if done is not None:
                self.motion = _Motion(done, begins, self._target(done))
        if self.motion is None:
            return self.attempt_started is not None
        if not self._advance(self.motion, dt):
            self.motion = None
        return True


def kinect_observation(joints_base, translation, rotation, rng, joint_jitter=0.005):
    """
    Return what a Kinect at (translation, rotation) in base sees of the joints.

    The Kinect frame has x out of the camera. Noise: axial sigma 1.2 + 1.9 (Z - 0.4)^2 mm
    along x, lateral 1.4 mm per metre (Nguyen, Izadi and Lovell 2012), plus skeleton-tracker
    jitter of ``joint_jitter`` metres on every coordinate.
    """
    rotation = np.asarray(rotation, dtype=float)
    local = (np.asarray(joints_base, dtype=float) - np.asarray(translation)) @ rotation
    depth = np.clip(local[:, 0], 0.4, None)
    axial = (1.2 + 1.9 * (depth - 0.4) ** 2) * 1e-3
    lateral = 1.4e-3 * depth
    noise = np.stack([axial, lateral, lateral], axis=1) * rng.standard_normal(local.shape)
    return local + noise + joint_jitter * rng.standard_normal(local.shape)
