# SPDX-License-Identifier: Apache-2.0
"""decode raises RecordError and nothing else, whatever the text (issue 11), without ROS."""

import json
import random

from bad_inputs import record_corpus, text_corpus
from baxter_dressing.core.constraints import Constraint, Evidence
from baxter_dressing.core.poses import Pose
from baxter_dressing.core.records import (
    ConstraintSetRecord, decode, encode, EpisodeReportRecord, EvidenceRecord,
    ExpectationRecord, nesting_depth, PlanRequestRecord, PlanResultRecord,
    ReachabilityRecord, RecordError, RequestRecord, trajectory_id_matches,
    TrajectoryStatusRecord, VerdictRecord)
import pytest


def valid_records():
    """One valid record of many kinds."""
    pose = Pose((1.0, 0.1, 0.5), (0.0, 0.0, 1.0, 0.0))
    tolerance = [0.05] * 3 + [0.3] * 4
    return [
        RequestRecord('e1-r1', 'forwards', 'torso', 0.3, 'Please move 0.30 m closer.', ''),
        ExpectationRecord('e1-r1', [{'body_part': 'head', 'pose': pose,
                                     'tolerance': tolerance}], 10.0, 60.0),
        VerdictRecord('e1-r1', 'missed', {'head': pose}, {'head': {'x': 0.12}}, 12.5, ''),
        ConstraintSetRecord('alice', [Constraint('head', 'x', '>', 0.9, 2, 1)]),
        EvidenceRecord('ev1', 'alice', [Evidence('shortfall', 'head', 'x', '>', 0.91)]),
        EpisodeReportRecord('e1', 'alice', 'hat', True, 'every goal reached', 31.0, 2, 0, 0,
                            0, 0, 1, 1, 0.2, ['head.x > 0.900 m'], 0.11, True, ['hello']),
        PlanRequestRecord('p1', {'pose': pose, 'tolerance': tolerance}),
        PlanResultRecord('p1', True, '', 0.02, ['right_s0'], [{'positions': [0.1],
                                                              'time': 0.5}], 1.0, 10),
        ReachabilityRecord('m1', 'head', 0.05, [[0.8, 0.0, 0.5]]),
        TrajectoryStatusRecord('12.000000005', 'succeeded', '', 12.0, 0.001),
    ]


def mutations(text, rng):
    """Yield texts derived from a valid record's text by random edits."""
    data = json.loads(text)
    for _ in range(40):
        choice = rng.randrange(6)
        if choice == 0:  # drop or repeat a character
            index = rng.randrange(len(text))
            yield text[:index] + text[index + 1:]
            yield text[:index] + text[index] * rng.randrange(2, 50) + text[index:]
        elif choice == 1:  # replace a value with something of another type
            key = rng.choice(list(data))
            for value in (None, True, -1, 1e308, 'x' * 300, [], {}, [[[]]], 'NaN', '../x'):
                yield json.dumps({**data, key: value})
        elif choice == 2:  # cut the text short
            yield text[:rng.randrange(len(text))]
        elif choice == 3:  # a random byte in the middle
            index = rng.randrange(len(text))
            yield text[:index] + chr(rng.randrange(0, 0x2FFF)) + text[index:]
        elif choice == 4:  # an unknown field
            yield json.dumps({**data, 'extra': 1})
        else:  # a missing field
            key = rng.choice(list(data))
            yield json.dumps({k: v for k, v in data.items() if k != key})


def decodes_or_refuses(text):
    """Return 'ok' or 'refused'; any other exception fails the test."""
    try:
        decode(text)
    except RecordError:
        return 'refused'
    return 'ok'


@pytest.mark.parametrize('name, text', text_corpus() + record_corpus(),
                         ids=lambda value: value if len(value) < 40 else None)
def test_corpus_is_refused_with_a_reason(name, text):
    """Every text of the corpus is refused with a RecordError saying why (or is harmless)."""
    if name in ('verdict unknown id', 'status future id', 'plan short start',
                'map unknown template', 'constraints another user'):
        assert decodes_or_refuses(text) == 'ok'  # valid records; their receivers refuse them
        return
    with pytest.raises(RecordError) as refusal:
        decode(text)
    assert 0 < len(str(refusal.value)) < 400


def test_random_mutations_raise_only_record_errors():
    """Thousands of mutated valid records: decode refuses or accepts, never crashes."""
    rng = random.Random(0)
    outcomes = {'ok': 0, 'refused': 0}
    for item in valid_records():
        text = encode(item)
        assert decode(text) == item
        for mutated in mutations(text, rng):
            outcomes[decodes_or_refuses(mutated)] += 1
    assert outcomes['refused'] > 1000
    print(outcomes)


def test_nesting_depth_skips_brackets_in_strings():
    """Brackets inside strings do not count; escaped quotes do not end a string."""
    assert nesting_depth('{"a": "[[[[", "b": [1, [2]]}') == 3
    assert nesting_depth('{"a": "\\"[[[["}') == 1
    assert nesting_depth('[' * 50) == 50


@pytest.mark.parametrize('text, sec, nanosec, matches', [
    ('12.000000005', 12, 5, True), ('12.5', 12, 500_000_000, True), ('12.5', 12, 5, True),
    ('12.500000000', 12, 5, False), ('1734200000.1234567', 1734200000, 123456789, True),
    ('12', 12, 0, True), ('abc', 12, 0, False), ('-1.5', 0, 0, False), ('12.5.1', 12, 5, False)])
def test_trajectory_ids_match_by_value(text, sec, nanosec, matches):
    """An id names a stamp by value: zero padding and decimal seconds are the same stamp."""
    assert trajectory_id_matches(text, sec * 1_000_000_000 + nanosec) is matches
