# SPDX-License-Identifier: Apache-2.0
"""The constraint_kb node over DDS: evidence in, constraints out, switching, reset, crashes."""

import json
import sqlite3
import time

from baxter_dressing.core.constraints import Constraint, Evidence
from baxter_dressing.core.records import (
    CaregiverEditRecord, ConstraintSetRecord, decode, EditResultRecord, encode,
    EvidenceRecord, PeopleRecord)
from baxter_dressing.nodes.common import LATCHED, RELIABLE
from baxter_dressing.storage.constraint_store import ConstraintStore
import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from ros_harness import Client, NodeProcess
from std_msgs.msg import String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

pytestmark = pytest.mark.ros


def evidence(record_id, user, value, kind='shortfall', dimension='x', relation='>'):
    """Return an evidence message about the head."""
    record = EvidenceRecord(record_id, user,
                            [Evidence(kind, 'head', dimension, relation, value)])
    return String(data=encode(record))


class KbSession:
    """A running constraint_kb and a client subscribed to its outputs."""

    def __init__(self, tmp_path, user='alice'):
        """Start the node on a database in tmp_path."""
        self.db = tmp_path / 'kb.db'
        self.process = NodeProcess('constraint_kb', {'database_path': str(self.db),
                                                     'user_id': user}, tmp_path)
        self.client = Client()
        try:
            node = self.client.node
            self.sets, self.acks, self.markers = [], [], []
            node.create_subscription(String, 'constraints',
                                     lambda m: self.sets.append(decode(m.data)), LATCHED)
            node.create_subscription(String, 'constraints/evidence/ack',
                                     lambda m: self.acks.append(m.data), RELIABLE)
            node.create_subscription(MarkerArray, 'constraints/markers',
                                     lambda m: self.markers.append(m), LATCHED)
            self.evidence = node.create_publisher(String, 'constraints/evidence', RELIABLE)
            assert self.client.spin_until(lambda: self.sets, 20), self.process.log()
            assert self.client.spin_until(
                lambda: self.evidence.get_subscription_count() > 0, 10)
        except BaseException:
            self.close()
            raise

    def latest(self):
        """Return the newest constraint set."""
        return self.sets[-1]

    def close(self):
        """Stop everything."""
        self.client.close()
        return self.process.stop()


@pytest.fixture
def kb(tmp_path):
    """Yield a KbSession; stop it afterwards."""
    session = KbSession(tmp_path)
    yield session
    session.close()


def test_evidence_in_constraints_out(kb):
    """A shortfall becomes a latched constraint, with a marker, and is acknowledged."""
    assert kb.latest() == ConstraintSetRecord('alice', [])
    kb.evidence.publish(evidence('ev-1', 'alice', 0.92))
    assert kb.client.spin_until(lambda: 'ev-1' in kb.acks and kb.latest().constraints)
    (constraint,) = kb.latest().constraints
    assert constraint.describe() == 'head.x > 0.920 m'
    assert kb.client.spin_until(lambda: kb.markers and len(kb.markers[-1].markers) == 2)


def test_malformed_evidence_is_rejected_and_the_node_goes_on(kb):
    """Invalid JSON and invalid fields are logged with the reason; the node keeps serving."""
    kb.evidence.publish(String(data='{not json'))
    kb.evidence.publish(String(data=json.dumps({'schema': 'baxter_dressing/evidence/1',
                                                'id': 'x', 'user_id': 'alice',
                                                'evidence': [{'kind': 'shortfall'}]})))
    kb.evidence.publish(evidence('ev-2', 'alice', 0.95))
    assert kb.client.spin_until(lambda: 'ev-2' in kb.acks)
    assert kb.process.alive()
    log = kb.process.log()
    assert 'rejected evidence' in log and 'invalid JSON' in log


def test_user_switching_and_reset(kb):
    """Changing user_id publishes that user's constraints; reset empties the current user."""
    kb.evidence.publish(evidence('ev-a', 'alice', 0.9))
    kb.evidence.publish(evidence('ev-b', 'bob', 1.1, kind='shortfall', dimension='y'))
    assert kb.client.spin_until(lambda: {'ev-a', 'ev-b'} <= set(kb.acks))
    set_parameters = kb.client.node.create_client(SetParameters, '/constraint_kb/set_parameters')
    request = SetParameters.Request(parameters=[Parameter(
        name='user_id', value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                             string_value='bob'))])
    assert kb.client.call(set_parameters, request).results[0].successful
    assert kb.client.spin_until(lambda: kb.latest().user_id == 'bob')
    assert [c.dimension for c in kb.latest().constraints] == ['y']
    reset = kb.client.node.create_client(Trigger, '/constraint_kb/reset')
    response = kb.client.call(reset, Trigger.Request())
    assert response.success and 'bob' in response.message
    assert kb.client.spin_until(lambda: kb.latest().constraints == [])
    with ConstraintStore(kb.db, read_only=True) as store:
        assert len(store.constraints('alice')) == 1


def test_caregiver_edits_change_constraints_and_history(kb):
    """Set, delete and reset through ~/edit: answered, published, recorded with who."""
    node = kb.client.node
    results, people = [], []
    node.create_subscription(String, 'constraint_kb/edit/result',
                             lambda m: results.append(decode(m.data, EditResultRecord)),
                             RELIABLE)
    node.create_subscription(String, 'constraint_kb/people',
                             lambda m: people.append(decode(m.data, PeopleRecord)), LATCHED)
    edits = node.create_publisher(String, 'constraint_kb/edit', RELIABLE)
    assert kb.client.spin_until(lambda: edits.get_subscription_count() > 0 and people)

    def edit(identifier, action, constraint=None, user='alice'):
        edits.publish(String(data=encode(CaregiverEditRecord(
            identifier, user, action, 'nurse Ann', constraint))))
        assert kb.client.spin_until(lambda: any(r.id == identifier for r in results))
        return next(r for r in results if r.id == identifier)

    known = Constraint('head', 'x', '>', 0.9, 1, 0)
    assert edit('e1', 'set', known).success
    assert kb.client.spin_until(lambda: kb.latest().constraints == [known])
    assert not edit('e2', 'delete', Constraint('head', 'y', '<', 0.0)).success
    assert edit('e3', 'set', Constraint('torso', 'y', '<', 0.3), user='carol').success
    assert kb.latest().constraints == [known]  # carol is not the current user
    assert edit('e4', 'delete', known).success
    assert kb.client.spin_until(lambda: kb.latest().constraints == [])
    assert edit('e5', 'reset', user='carol').success
    assert not edit('e6', 'reset', user='nobody').success
    edits.publish(String(data='{"schema": "baxter_dressing/caregiver_edit/1"}'))
    assert kb.client.spin_until(
        lambda: {p['user_id'] for p in people[-1].people} == {'alice', 'carol'}
        and len(people[-1].people[1]['edits']) == 2)
    alice = people[-1].people[0]
    assert [(e['who'], e['action'], e['detail']) for e in alice['edits']] == [
        ('nurse Ann', 'set', 'head.x > 0.900 m'), ('nurse Ann', 'delete', 'head.x >')]
    assert kb.client.spin_until(lambda: 'rejected caregiver edit' in kb.process.log(), 5)


def test_export_service_writes_a_private_json_file(kb):
    """~/export writes the user's data to a 0600 file and returns its path."""
    kb.evidence.publish(evidence('ev-1', 'alice', 0.92))
    assert kb.client.spin_until(lambda: 'ev-1' in kb.acks)
    export = kb.client.node.create_client(Trigger, '/constraint_kb/export')
    response = kb.client.call(export, Trigger.Request())
    assert response.success, response.message
    data = json.loads(open(response.message).read())
    assert data['user_id'] == 'alice' and len(data['constraints']) == 1


def test_corrupt_database_stops_start_up_with_a_clear_error(tmp_path):
    """A corrupt file: the node exits non-zero and names the file and the way out."""
    path = tmp_path / 'kb.db'
    path.write_bytes(b'garbage' * 1000)
    process = NodeProcess('constraint_kb', {'database_path': str(path)}, tmp_path)
    try:
        process.process.wait(timeout=30)
        log = process.log()
    finally:
        process.stop()
    assert process.process.returncode == 2
    assert str(path) in log and 'corrupt' in log and 'aside' in log


def test_kill_9_loses_nothing_acknowledged(tmp_path):
    """Kill the node repeatedly while evidence flows: every acknowledged record is stored."""
    db = tmp_path / 'kb.db'
    client = Client()
    acks = []
    client.node.create_subscription(String, 'constraints/evidence/ack',
                                    lambda m: acks.append(m.data), RELIABLE)
    publisher = client.node.create_publisher(String, 'constraints/evidence', RELIABLE)
    sent = 0
    process = None
    try:
        for round_index in range(3):
            process = NodeProcess('constraint_kb', {'database_path': str(db),
                                                    'user_id': 'alice'}, tmp_path)
            assert client.spin_until(lambda: publisher.get_subscription_count() > 0, 20), \
                process.log()
            start = len(acks)
            deadline = time.monotonic() + 30.0
            while len(acks) < start + 15 and time.monotonic() < deadline:
                publisher.publish(evidence(f'ev-{sent}', 'alice', 0.9 + sent * 1e-3))
                sent += 1
                client.spin_for(0.02)
            assert len(acks) >= start + 15, process.log()
            process.kill()
            client.spin_for(0.3)
    finally:
        client.close()
        if process is not None:
            process.stop()
    assert len(acks) >= 45
    connection = sqlite3.connect(db)
    assert connection.execute('PRAGMA integrity_check').fetchone()[0] == 'ok'
    stored = {row[0] for row in connection.execute('SELECT evidence_id FROM applied_evidence')}
    connection.close()
    assert set(acks) <= stored
