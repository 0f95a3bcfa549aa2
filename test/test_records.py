# SPDX-License-Identifier: Apache-2.0
"""JSON records: round trips, schema versions and strict validation."""

import json

from baxter_dressing.core.constraints import Constraint, Evidence
from baxter_dressing.core.poses import Pose
from baxter_dressing.core.records import (
    ConstraintSetRecord, decode, encode, EpisodeReportRecord, EvidenceRecord,
    ExpectationRecord, RecordError, RequestRecord, VerdictRecord)
import pytest


def examples():
    """One record of each kind."""
    pose = Pose((1.0, 0.1, 0.5), (0.0, 0.0, 1.0, 0.0))
    return [
        RequestRecord('e1-r1', 'forwards', 'torso', 0.3, 'Please move 0.30 m closer to me.',
                      "I can't reach you from here."),
        ExpectationRecord('e1-r1', [{'body_part': 'head', 'pose': pose,
                                     'tolerance': [0.05] * 3 + [0.3] * 4}], 10.0, 60.0),
        VerdictRecord('e1-r1', 'missed', {'head': pose}, {'head': {'x': 0.12}}, 12.5, ''),
        ConstraintSetRecord('alice', [Constraint('head', 'x', '>', 0.9, 2, 1)]),
        EvidenceRecord('ev1', 'alice', [Evidence('shortfall', 'head', 'x', '>', 0.91)]),
        EpisodeReportRecord('e1', 'alice', 'hat', True, 'every goal reached', 31.0, 2, 0, 0,
                            0, 0, 1, 1, 0.2, ['head.x > 0.900 m'], 0.11, True, ['hello']),
    ]


@pytest.mark.parametrize('record', examples(), ids=lambda r: type(r).__name__)
def test_round_trip(record):
    """Encoding then decoding gives the same record, with its schema."""
    text = encode(record)
    assert json.loads(text)['schema'].startswith('baxter_dressing/')
    assert decode(text) == record
    assert decode(text, type(record)) == record


@pytest.mark.parametrize('text, message', [
    ('{not json', 'invalid JSON'),
    ('[1, 2]', 'JSON object'),
    ('{"id": "x"}', 'missing schema'),
    ('{"schema": "other/request/1"}', 'unknown schema'),
    ('{"schema": "baxter_dressing/request/9", "id": "x"}', 'version 9 is not supported'),
    ('{"schema": "baxter_dressing/request/1", "id": "x", "action": "forwards"}',
     'missing fields body_part, amount'),
    ('{"schema": "baxter_dressing/request/1", "id": "x", "action": "fly", "body_part": "head",'
     ' "amount": 1}', "'fly' is not one of"),
    ('{"schema": "baxter_dressing/request/1", "id": "x", "action": "up", "body_part": "head",'
     ' "amount": NaN}', 'NaN is not a number'),
    ('{"schema": "baxter_dressing/request/1", "id": "x", "action": "up", "body_part": "head",'
     ' "amount": 1, "wording": "shout"}', "'shout' is not one of first, again, plain, step"),
    ('{"schema": "baxter_dressing/request/1", "id": "x", "action": "up", "body_part": "head",'
     ' "amount": "far"}', 'expected a number'),
    ('{"schema": "baxter_dressing/request/1", "id": "x", "action": "up", "body_part": "head",'
     ' "amount": 1, "colour": "red"}', 'unknown fields colour'),
    ('{"schema": "baxter_dressing/verdict/1", "id": "x", "outcome": "complied",'
     ' "actual": {"tail": {"position": [0, 0, 0], "orientation": [0, 0, 0, 1]}}}', "'tail'"),
    ('{"schema": "baxter_dressing/verdict/1", "id": "x", "outcome": "complied",'
     ' "actual": {"head": {"position": [0, 0], "orientation": [0, 0, 0, 1]}}}',
     'list of 3 numbers'),
    ('{"schema": "baxter_dressing/constraints/1", "user_id": "a", "constraints": [{'
     '"body_part": "head", "dimension": "x", "relation": ">", "value": 1, "n_satisfied": -1,'
     ' "n_failed": 0, "initial_confidence": 1}]}', 'must be >= 0'),
])
def test_invalid_records_say_what_is_wrong(text, message):
    """Every malformed record raises RecordError with the reason."""
    with pytest.raises(RecordError, match=message):
        decode(text)


def test_wrong_record_kind_is_refused():
    """Asking for a verdict and getting a request is an error."""
    with pytest.raises(RecordError, match='expected a verdict record'):
        decode(encode(examples()[0]), VerdictRecord)
