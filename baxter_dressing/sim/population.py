# SPDX-License-Identifier: Apache-2.0
"""
Simulated people drawn from published distributions, for an evaluation over a population.

Stature: adults 1.45-2.00 m (normal, mean 1.70 m, standard deviation 0.10 m, truncated; a
mix of women and men from anthropometric surveys). A third are seated (a wheelchair
with a standard 0.485 m seat). Postures of the arms, headings within 40 degrees of facing
the robot, a start 1.1-1.6 m from the robot and up to 0.35 m to either side. Speeds from
the facts: careful steps at 0.2-0.45 m/s standing, 0.15-0.3 m/s in a wheelchair; reaction
times 1-3 s (reading a sentence on a screen, against a simple reaction time of 0.23 s).
Compliance errors for some: moving part of the way, too far, the other way, another part,
hesitating. Hidden limitations from a mix seen in assistive dressing: none, cannot come
close (a wheelchair's footrests, a walker), cannot move far to one side, or both.

``generate`` is deterministic for a seed; each person is a profile dict that
``simulated_user.parse_profile`` reads.
"""

import math

from baxter_dressing.sim.simulated_user import parse_profile, ProfileError, SimulatedUser
import numpy as np

# Arms held straight out (the profile key allows it) are left out: nobody is dressed so.
STANDING_ARMS = (('hanging', 0.45), ('bent', 0.45), ('crossed', 0.10))
SEATED_ARMS = (('bent', 0.7), ('hanging', 0.3))
LIMITATIONS = (('none', 0.5), ('close', 0.2), ('side', 0.15), ('both', 0.15))


def _choose(rng, weighted):
    names, weights = zip(*weighted)
    return names[int(rng.choice(len(names), p=np.asarray(weights) / sum(weights)))]


def _limits(rng, kind, head_x, head_y):
    """Hidden limits that the start pose keeps (the person starts where they can be)."""
    limits = []
    if kind in ('close', 'both'):
        limits.append(f'head.x > {min(head_x - 0.05, rng.uniform(0.85, 1.05)):.3f}')
    if kind in ('side', 'both'):
        if rng.random() < 0.5:
            limits.append(f'head.y > {min(head_y - 0.05, rng.uniform(-0.3, -0.1)):.3f}')
        else:
            limits.append(f'head.y < {max(head_y + 0.05, rng.uniform(0.1, 0.3)):.3f}')
    return limits


def _person(rng, index):
    seated = rng.random() < 1.0 / 3.0
    height = float(np.clip(rng.normal(1.70, 0.10), 1.45, 2.00))
    profile = {
        'name': f'person_{index:03d}',
        'height': round(height, 3),
        'posture': 'seated' if seated else 'standing',
        'arms': _choose(rng, SEATED_ARMS if seated else STANDING_ARMS),
        'start': [round(float(rng.uniform(1.1, 1.5 if seated else 1.6)), 3),
                  round(float(rng.uniform(-0.35, 0.35)), 3)],
        'heading_degrees': round(180.0 + float(np.clip(rng.normal(0.0, 15.0), -40, 40)), 1),
        'reaction_delay': round(float(rng.uniform(1.0, 3.0)), 2),
        'speed': round(float(rng.uniform(0.15, 0.3) if seated else rng.uniform(0.2, 0.45)),
                       3),
        'arm_speed': round(float(rng.uniform(0.15, 0.3)), 3),
        'accuracy': round(float(rng.uniform(0.005, 0.02)), 4),
        'sway': 0.0 if seated else round(float(rng.uniform(0.002, 0.01)), 4),
        'tremor': round(float(rng.uniform(0.002, 0.006)), 4) if rng.random() < 0.15 else 0.0,
    }
    if rng.random() < 0.5:  # half do not always do exactly as asked
        profile.update({'partial': round(float(rng.uniform(0.0, 0.2)), 3),
                        'overshoot': round(float(rng.uniform(0.0, 0.1)), 3),
                        'wrong_way': round(float(rng.uniform(0.0, 0.05)), 3),
                        'wrong_part': round(float(rng.uniform(0.0, 0.05)), 3),
                        'hesitation': round(float(rng.uniform(0.0, 2.0)), 2)})
    return profile


def generate(count, seed=0):
    """Return ``count`` people as profile dicts (each valid, its limits kept at the start)."""
    rng = np.random.default_rng(seed)
    people = []
    while len(people) < count:
        profile = _person(rng, len(people))
        kind = _choose(rng, LIMITATIONS)
        try:
            user = SimulatedUser(parse_profile(profile), np.random.default_rng(0))
            head = user.body_parts()['head'].position
            profile['limits'] = _limits(rng, kind, head[0], head[1])
            SimulatedUser(parse_profile(profile), np.random.default_rng(0))
        except ProfileError:
            continue  # a draw that is no person (its start breaks its limits): draw again
        profile['group'] = {
            'posture': profile['posture'],
            'stature': 'under 1.60 m' if height_of(profile) < 1.60 else (
                '1.60-1.80 m' if height_of(profile) <= 1.80 else 'over 1.80 m'),
            'limits': kind,
            'compliance': 'errors' if 'partial' in profile else 'exact',
        }
        people.append(profile)
    return people


def height_of(profile):
    """Return a profile's stature in metres."""
    return float(profile['height'])


def profile_yaml(profile):
    """Return a profile dict as the YAML text of a profile file (without its group)."""
    import yaml
    data = {key: value for key, value in profile.items() if key != 'group'}
    return yaml.safe_dump(data, sort_keys=False)


def heading_degrees(profile):
    """Return how far a person is turned from facing the robot, in degrees."""
    return abs(math.remainder(profile['heading_degrees'] - 180.0, 360.0))
