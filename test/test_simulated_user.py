# SPDX-License-Identifier: Apache-2.0
"""The simulated person: requests answered at human speed, limitations, the Kinect view."""

import math
import pathlib

from baxter_dressing.core.actions import MotionRequest
from baxter_dressing.core.body import body_parts_from_skeleton, JOINT_INDEX
from baxter_dressing.nodes.vision import rotation_from_rpy
from baxter_dressing.sim.simulated_user import (
    kinect_observation, load_profile, parse_profile, ProfileError, SimulatedUser)
import numpy as np
import pytest

USERS = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'users'


def run(user, until, start=0.0, rate=30.0):
    """Step the user at ``rate`` Hz from start to until; return the moving flags."""
    flags = []
    steps = int(round((until - start) * rate))
    for k in range(1, steps + 1):
        flags.append(user.step(start + k / rate))
    return flags


def quiet(**changes):
    """Return a 1.62 m profile without noise, with ``changes``."""
    data = {'name': 't', 'height': 1.62, 'start': [1.4, 0.0], 'accuracy': 0.0,
            'reaction_delay': 1.0, 'speed': 0.3}
    data.update(changes)
    return parse_profile(data)


def test_shipped_profiles_load():
    """Every shipped profile loads; the wheelchair user has the paper's two limits."""
    names = {path.stem: load_profile(path) for path in USERS.glob('*.yaml')}
    assert {'standing_162', 'standing_183', 'wheelchair_175'} <= set(names)
    assert [c.describe() for c in names['wheelchair_175'].limits] == [
        'head.x > 0.900 m', 'head.y > -0.200 m']


def test_forwards_obeyed_after_the_delay_at_human_speed():
    """forwards(0.3): nothing for the reaction delay, then 0.3 m at 0.3 m/s, then still."""
    user = SimulatedUser(quiet(), np.random.default_rng(0))
    head_before = user.body_parts()['head'].position[0]
    user.request(MotionRequest('forwards', 'torso', 0.3), 0.0)
    flags = run(user, 0.95)
    assert not any(flags)
    run(user, 1.5, start=0.95)
    halfway = user.body_parts()['head'].position[0]
    assert halfway == pytest.approx(head_before - 0.15, abs=0.02)
    run(user, 3.0, start=1.5)
    assert user.body_parts()['head'].position[0] == pytest.approx(head_before - 0.3, abs=1e-6)
    assert not user.step(3.1)


def test_a_limitation_stops_the_person_at_the_boundary():
    """head.x > 0.9: asked to come 0.6 m closer, the person stops with the head at 0.9."""
    user = SimulatedUser(quiet(limits=['head.x > 0.9']), np.random.default_rng(0))
    user.request(MotionRequest('forwards', 'torso', 0.6), 0.0)
    run(user, 5.0)
    assert user.body_parts()['head'].position[0] == pytest.approx(0.9, abs=2e-3)
    assert user.blocked == 1


def test_blocked_from_the_start_makes_a_visible_attempt():
    """At the limit already, the person lifts and lowers the upper body and stays put."""
    user = SimulatedUser(quiet(start=[0.9, 0.0], limits=['head.x > 0.899']),
                         np.random.default_rng(0))
    before = user.joints(0.0)
    user.request(MotionRequest('forwards', 'torso', 0.3), 0.0)
    heights = []
    for k in range(1, 90):
        user.step(k / 30.0)
        heights.append(user.joints(k / 30.0)[JOINT_INDEX['head']][2])
    assert max(heights) - before[JOINT_INDEX['head']][2] > 0.05
    assert np.allclose(user.joints(3.0), before, atol=2e-3)


def test_arm_and_turn_requests():
    """up(0.2) on the left arm lifts only that arm's centre; turn_left turns the person."""
    user = SimulatedUser(quiet(), np.random.default_rng(0))
    before = user.body_parts()
    user.request(MotionRequest('up', 'left_arm', 0.2), 0.0)
    run(user, 3.0)
    after = user.body_parts()
    assert after['left_arm'].position[2] - before['left_arm'].position[2] == pytest.approx(0.2)
    assert after['right_arm'].position == pytest.approx(before['right_arm'].position)
    user.request(MotionRequest('turn_left', 'torso', 30), 3.0)
    run(user, 6.0, start=3.0)
    from baxter_dressing.core.body import heading
    assert heading(user.body_parts()['torso']) == pytest.approx(
        -math.pi + math.radians(30), abs=1e-6)


def test_unresponsive_and_spontaneous_people():
    """A person who does not respond stays; a spontaneous move happens at its time."""
    still = SimulatedUser(quiet(responds=False), np.random.default_rng(0))
    still.request(MotionRequest('forwards', 'torso', 0.3), 0.0)
    assert not any(run(still, 4.0))
    restless = SimulatedUser(quiet(spontaneous=[{'at': 2.0, 'action': 'right',
                                                 'body_part': 'torso', 'amount': 0.1}]),
                             np.random.default_rng(0))
    flags = run(restless, 4.0)
    assert not any(flags[:59]) and any(flags[60:])
    assert restless.body_parts()['torso'].position[1] == pytest.approx(0.1)


def test_bad_profiles_are_refused():
    """Unknown keys, impossible values and a start that breaks the limits are errors."""
    with pytest.raises(ProfileError, match='unknown keys'):
        quiet(wings=2)
    with pytest.raises(ProfileError, match='speed must be positive'):
        quiet(speed=0)
    with pytest.raises(ProfileError, match='expected'):
        quiet(limits=['head is far'])
    with pytest.raises(ProfileError, match='already breaks'):
        SimulatedUser(quiet(limits=['head.x > 2.0']), np.random.default_rng(0))


def test_kinect_sees_the_person_with_depth_dependent_noise():
    """Observed joints, put back in base, are within centimetres of the truth."""
    user = SimulatedUser(quiet(), np.random.default_rng(0))
    truth = user.joints(0.0)
    translation, rotation = np.array([0.1, 0.0, 0.8]), rotation_from_rpy(0.0, 0.25, 0.0)
    rng = np.random.default_rng(1)
    seen = kinect_observation(truth, translation, rotation, rng, joint_jitter=0.0)
    back = seen @ rotation.T + translation
    error = np.abs(back - truth).max()
    assert 0.0 < error < 0.01
    noisy = kinect_observation(truth, translation, rotation, rng, joint_jitter=0.005)
    assert body_parts_from_skeleton(noisy @ rotation.T + translation)


def test_spontaneous_moves_can_count_from_the_episode_or_the_arm():
    """spontaneous_from: episode waits for the episode; arm_motion for the arm's motion."""
    for clock, start in (('episode', 'episode_started'), ('arm_motion', 'arm_started_moving')):
        user = SimulatedUser(quiet(spontaneous=[{'at': 1.0, 'action': 'right',
                                                 'body_part': 'torso', 'amount': 0.2}],
                                   spontaneous_from=clock), np.random.default_rng(0))
        assert not any(run(user, 5.0))  # nothing yet: the clock has not started
        other = 'arm_started_moving' if start == 'episode_started' else 'episode_started'
        getattr(user, other)(5.0)
        assert not any(run(user, 8.0, start=5.0))  # the other clock does not start it
        getattr(user, start)(8.0)
        assert any(run(user, 12.0, start=8.0))
