# SPDX-License-Identifier: Apache-2.0
"""The SQLite constraint store: round trips, migrations, failures, concurrent readers."""

import json
import os
import sqlite3
import stat
import subprocess
import sys
import textwrap

from baxter_dressing.core.constraints import Constraint, Evidence
from baxter_dressing.storage.constraint_store import (
    ConstraintStore, MIGRATIONS, SCHEMA_VERSION, StoreError)
import pytest

SHORT = [Evidence('shortfall', 'head', 'x', '>', 0.93)]


def test_round_trip_and_private_file_mode(tmp_path):
    """Evidence in, constraints out, after reopening; the file is 0600."""
    path = tmp_path / 'kb' / 'constraints.db'
    with ConstraintStore(path) as store:
        constraints, new = store.apply('alice', 'ev-1', SHORT, 1.0)
        assert new and constraints == [Constraint('head', 'x', '>', 0.93)]
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    with ConstraintStore(path) as store:
        assert store.constraints('alice') == constraints
        assert store.users() == ['alice']
        assert store.constraints('bob') == []
        assert store.integrity() == 'ok'


def test_evidence_is_applied_once(tmp_path):
    """A batch delivered twice counts once; a new batch tightens and counts N_s."""
    with ConstraintStore(tmp_path / 'c.db') as store:
        store.apply('alice', 'ev-1', SHORT, 1.0)
        _, new = store.apply('alice', 'ev-1', SHORT, 1.0)
        assert not new
        constraints, _ = store.apply(
            'alice', 'ev-2', [Evidence('shortfall', 'head', 'x', '>', 0.91)], 1.0)
        assert (constraints[0].value, constraints[0].n_satisfied) == (0.91, 1)
        constraints, _ = store.apply(
            'alice', 'ev-3', [Evidence('passed', 'head', 'x', '>', 0.85)], 1.0)
        assert (constraints[0].value, constraints[0].n_failed) == (0.85, 1)
        assert store.evidence_applied('ev-3') and not store.evidence_applied('ev-9')


def test_edit_delete_reset_export_import(tmp_path):
    """Caregiver operations and a JSON export/import round trip."""
    with ConstraintStore(tmp_path / 'c.db') as store:
        store.apply('alice', 'ev-1', SHORT, 1.0)
        store.set_constraint('alice', Constraint('head', 'y', '>', -0.2, 2, 0))
        assert len(store.constraints('alice')) == 2
        assert store.delete_constraint('alice', ('head', 'x', '>'))
        assert not store.delete_constraint('alice', ('head', 'x', '>'))
        exported = store.export_user('alice')
        assert store.import_user(exported, user_id='alice2') == 'alice2'
        assert store.constraints('alice2') == store.constraints('alice')
        assert store.reset('alice') == 1 and store.constraints('alice') == []
        with pytest.raises(ValueError, match='not a user export'):
            store.import_user({'schema': 'x'})
        store.add_episode('alice2', {'episode_id': 'e1', 'template': 'hat', 'success': True,
                                     'reason': '', 'duration': 12.0, 'interactions': 1})
        assert store.episodes('alice2')[0]['outcome'] == 'success'
        assert [json.loads(text)['episode_id'] for text in store.episode_reports('alice2')] == [
            'e1']
        assert store.episode_reports('nobody') == []


def test_caregiver_edits_are_recorded_with_who(tmp_path):
    """set, delete and reset with ``who`` land in the user's history; evidence does not."""
    with ConstraintStore(tmp_path / 'c.db') as store:
        store.apply('bob', 'ev-1', SHORT, 1.0)
        store.set_constraint('bob', Constraint('head', 'x', '>', 0.9, 1, 0), who='nurse Ann')
        assert store.delete_constraint('bob', ('head', 'x', '>'), who='nurse Ann')
        assert not store.delete_constraint('bob', ('head', 'x', '>'), who='nurse Ann')
        store.set_constraint('bob', Constraint('head', 'y', '<', 0.2), who='Dr <b>')
        assert store.reset('bob', who='nurse Ann') == 1
        edits = store.edits('bob')
        assert [(e['who'], e['action']) for e in edits] == [
            ('nurse Ann', 'set'), ('nurse Ann', 'delete'), ('Dr <b>', 'set'),
            ('nurse Ann', 'reset')]
        assert edits[0]['detail'] == 'head.x > 0.900 m'
        assert [e['action'] for e in store.edits('bob', limit=2)] == ['set', 'reset']
        (person,) = store.people()
        assert person['user_id'] == 'bob' and person['constraints'] == []
        assert len(person['edits']) == 4 and person['episodes'] == []


def test_migration_from_version_1_keeps_data(tmp_path):
    """A version-1 database is migrated to the current schema with its rows."""
    path = tmp_path / 'old.db'
    connection = sqlite3.connect(path)
    connection.executescript(MIGRATIONS[0])
    connection.execute("INSERT INTO users VALUES ('alice', 0)")
    connection.execute("INSERT INTO constraints VALUES ('alice', 'head', 'x', '>', 0.9, 1, 0, "
                       '1.0, 0)')
    connection.execute('PRAGMA user_version = 1')
    connection.commit()
    connection.close()
    with ConstraintStore(path) as store:
        assert store.constraints('alice') == [Constraint('head', 'x', '>', 0.9, 1, 0)]
        store.add_episode('alice', {'episode_id': 'e', 'template': 'hat', 'success': False,
                                    'reason': 'r', 'duration': 1.0, 'interactions': 0})
    check = sqlite3.connect(path)
    assert check.execute('PRAGMA user_version').fetchone()[0] == SCHEMA_VERSION
    assert check.execute('PRAGMA journal_mode').fetchone()[0] == 'wal'


def test_newer_schema_is_refused(tmp_path):
    """A database from a newer build is not touched."""
    path = tmp_path / 'new.db'
    connection = sqlite3.connect(path)
    connection.execute(f'PRAGMA user_version = {SCHEMA_VERSION + 1}')
    connection.close()
    with pytest.raises(StoreError, match='newer than this build'):
        ConstraintStore(path)


def test_corrupt_file_is_a_clear_error(tmp_path):
    """A file that is not a database names itself and the way out."""
    path = tmp_path / 'c.db'
    path.write_bytes(b'this is not sqlite' * 100)
    with pytest.raises(StoreError, match=r'corrupt .*move .* aside'):
        ConstraintStore(path)


def test_damaged_pages_fail_the_integrity_check(tmp_path):
    """Overwritten pages inside a real database are caught at open."""
    path = tmp_path / 'c.db'
    with ConstraintStore(path) as store:
        for index in range(300):
            store.set_constraint(f'user{index}', Constraint('head', 'x', '>', 0.9))
    data = bytearray(path.read_bytes())
    for offset in range(4096 * 2, min(len(data), 4096 * 6)):
        data[offset] = 0x5A
    path.write_bytes(bytes(data))
    with pytest.raises(StoreError, match='corrupt|integrity'):
        ConstraintStore(path)


def test_read_only_file_is_a_clear_error(tmp_path):
    """A read-only database is refused for writing, but can be opened read-only."""
    if os.geteuid() == 0:
        pytest.skip('root can write read-only files')
    path = tmp_path / 'c.db'
    ConstraintStore(path).close()
    os.chmod(path, 0o400)
    with pytest.raises(StoreError, match='read-only'):
        ConstraintStore(path)


def test_read_only_open_works_and_refuses_writes(tmp_path):
    """A reader opened read-only sees data and cannot write."""
    path = tmp_path / 'c.db'
    with ConstraintStore(path) as store:
        store.apply('alice', 'ev-1', SHORT, 1.0)
    with ConstraintStore(path, read_only=True) as reader:
        assert reader.constraints('alice')[0].value == 0.93
        with pytest.raises(StoreError, match='read-only'):
            reader.reset('alice')


def test_locked_database_is_a_clear_error(tmp_path, monkeypatch):
    """A writer holding the lock past the busy timeout gives a 'locked' error."""
    import baxter_dressing.storage.constraint_store as module
    path = tmp_path / 'c.db'
    ConstraintStore(path).close()
    holder = sqlite3.connect(path, isolation_level=None)
    holder.execute('BEGIN EXCLUSIVE')
    monkeypatch.setattr(module, 'BUSY_TIMEOUT_MS', 100)
    try:
        with pytest.raises(StoreError, match='locked'):
            store = ConstraintStore(path)
            store.add_user('alice')
    finally:
        holder.execute('ROLLBACK')
        holder.close()


def test_concurrent_reader_while_writing(tmp_path):
    """Another process reads consistent data while this one writes (WAL)."""
    path = tmp_path / 'c.db'
    store = ConstraintStore(path)
    store.add_user('alice')
    reader = subprocess.Popen([sys.executable, '-c', textwrap.dedent(f"""
        import time
        from baxter_dressing.storage.constraint_store import ConstraintStore
        reads = 0
        deadline = time.time() + 1.5
        while time.time() < deadline:
            with ConstraintStore({str(path)!r}, read_only=True) as store:
                constraints = store.constraints('alice')
                assert len(constraints) <= 1
                reads += 1
        print(reads)
        """)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        for index in range(200):
            store.apply('alice', f'ev-{index}',
                        [Evidence('shortfall', 'head', 'x', '>', 0.9 + index * 1e-4)], 1.0)
        out, err = reader.communicate(timeout=30)
    finally:
        reader.kill()
        reader.wait()
        store.close()
    assert reader.returncode == 0, err
    assert int(out.strip().splitlines()[-1]) > 0
    with ConstraintStore(path) as check:
        assert check.constraints('alice')[0].n_satisfied == 199
