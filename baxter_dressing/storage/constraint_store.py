# SPDX-License-Identifier: Apache-2.0
"""
The constraint knowledge base on disk: SQLite, per user, persistent across episodes.

Constraint data is health data about a person: the file is created with mode 0600, opened
in WAL mode with ``synchronous=FULL`` (a committed update survives a crash or power loss),
and every update is one transaction. Evidence records carry an id that is stored in the
same transaction as their effect, so an update acknowledged once is never lost and a
record delivered twice is applied once.

Problems with the file (locked, read-only, not a database, failing its integrity check,
written by a newer version) raise ``StoreError`` with the path and what to do, never a
silently empty knowledge base.
"""

import contextlib
import json
import os
import pathlib
import sqlite3
import time

from baxter_dressing.core.constraints import apply_evidence, Constraint
from baxter_dressing.core.records import (
    check_user_id, constraint_to_json, ID_PATTERN, MAX_ID_LENGTH, RecordError,
    USER_EXPORT_SCHEMA, validate_user_export)

# Each entry brings the schema from version i to i + 1.
MIGRATIONS = (
    """
    CREATE TABLE users (
        user_id TEXT PRIMARY KEY,
        created REAL NOT NULL
    );
    CREATE TABLE constraints (
        user_id TEXT NOT NULL REFERENCES users(user_id) ON DELETE CASCADE,
        body_part TEXT NOT NULL,
        dimension TEXT NOT NULL,
        relation TEXT NOT NULL,
        value REAL NOT NULL,
        n_satisfied INTEGER NOT NULL DEFAULT 0,
        n_failed INTEGER NOT NULL DEFAULT 0,
        initial_confidence REAL NOT NULL DEFAULT 1.0,
        updated REAL NOT NULL,
        PRIMARY KEY (user_id, body_part, dimension, relation)
    );
    """,
    """
    CREATE TABLE episodes (
        episode_id TEXT NOT NULL,
        user_id TEXT NOT NULL REFERENCES users(user_id) ON DELETE CASCADE,
        recorded REAL NOT NULL,
        template TEXT NOT NULL,
        outcome TEXT NOT NULL,
        duration REAL NOT NULL,
        interactions INTEGER NOT NULL,
        report TEXT NOT NULL,
        PRIMARY KEY (user_id, episode_id)
    );
    CREATE TABLE applied_evidence (
        evidence_id TEXT PRIMARY KEY,
        user_id TEXT NOT NULL REFERENCES users(user_id) ON DELETE CASCADE,
        applied REAL NOT NULL
    );
    """,
    """
    CREATE TABLE edits (
        user_id TEXT NOT NULL REFERENCES users(user_id) ON DELETE CASCADE,
        recorded REAL NOT NULL,
        who TEXT NOT NULL,
        action TEXT NOT NULL,
        detail TEXT NOT NULL
    );
    CREATE INDEX edits_by_user ON edits (user_id, recorded);
    """,
)
SCHEMA_VERSION = len(MIGRATIONS)
BUSY_TIMEOUT_MS = 5000
MAX_REPORT_BYTES = 256 * 1024


class StoreError(RuntimeError):
    """The database cannot be used; the message names the file and what to do."""


def valid_user_id(user_id):
    """Return ``user_id`` if it is a valid user id (a short name), else raise ValueError."""
    try:
        return check_user_id(user_id)
    except RecordError as error:
        raise ValueError(str(error)) from None


def default_database_path():
    """Return ``$ROS_HOME/baxter_dressing/constraints.db`` (ROS_HOME defaults to ~/.ros)."""
    ros_home = os.environ.get('ROS_HOME') or os.path.join(os.path.expanduser('~'), '.ros')
    return pathlib.Path(ros_home) / 'baxter_dressing' / 'constraints.db'


class ConstraintStore:
    """Per-user constraints and episode history in one SQLite file."""

    def __init__(self, path, read_only=False):
        """Open (creating if needed) the database at ``path``; raise StoreError if unusable."""
        self.path = pathlib.Path(path).expanduser()
        self.read_only = read_only
        self._connection = self._open()

    # ------------------------------------------------------------------ opening

    def _open(self):
        path = self.path
        advice = (f'move {path} aside and restore it from an export '
                  f'(dressing_kb import), or point database_path elsewhere')
        if path.exists() and not os.access(path, os.R_OK):
            raise StoreError(f'cannot read the constraint database {path}: permission denied')
        if not self.read_only:
            if path.exists() and not os.access(path, os.W_OK):
                raise StoreError(f'the constraint database {path} is read-only: make it '
                                 f'writable (chmod 600) or open it read-only')
            try:
                path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
            except OSError as error:
                raise StoreError(f'cannot create the folder of {path}: {error}') from None
            if path.parent.exists() and not os.access(path.parent, os.W_OK):
                raise StoreError(f'cannot write in {path.parent}, which holds the constraint '
                                 f'database and its journal: make it writable')
        elif not path.exists():
            raise StoreError(f'no constraint database at {path}')
        old_umask = os.umask(0o077)  # the -wal and -shm files too are for this user only
        try:
            uri = f'file:{path}?mode={"ro" if self.read_only else "rwc"}'
            connection = sqlite3.connect(uri, uri=True, timeout=BUSY_TIMEOUT_MS / 1000.0,
                                         isolation_level=None, check_same_thread=False)
            if not self.read_only:
                os.chmod(path, 0o600)
            self._configure(connection, advice)
        except sqlite3.DatabaseError as error:
            raise StoreError(self._explain(error, advice)) from None
        finally:
            os.umask(old_umask)
        return connection

    def _explain(self, error, advice):
        text = str(error)
        if 'locked' in text or 'busy' in text:
            return (f'the constraint database {self.path} is locked by another process '
                    f'({text}): stop the other writer or wait, then retry')
        if 'not a database' in text or 'malformed' in text or 'corrupt' in text:
            return f'the constraint database {self.path} is corrupt ({text}): {advice}'
        if 'readonly' in text or 'read-only' in text:
            return (f'the constraint database {self.path} is read-only ({text}): make it '
                    f'writable (chmod 600)')
        return f'cannot open the constraint database {self.path}: {text}'

    def _configure(self, connection, advice):
        connection.execute(f'PRAGMA busy_timeout = {BUSY_TIMEOUT_MS}')
        connection.execute('PRAGMA foreign_keys = ON')
        result = connection.execute('PRAGMA quick_check').fetchone()[0]
        if result != 'ok':
            raise StoreError(f'the constraint database {self.path} fails its integrity check '
                             f'({result}): {advice}')
        if self.read_only:
            version = connection.execute('PRAGMA user_version').fetchone()[0]
            if version != SCHEMA_VERSION:
                raise StoreError(f'{self.path} has schema version {version}, this build reads '
                                 f'{SCHEMA_VERSION}; open it read-write once to migrate')
            return
        mode = connection.execute('PRAGMA journal_mode = WAL').fetchone()[0]
        if mode.lower() != 'wal':
            raise StoreError(f'cannot switch {self.path} to WAL mode (got {mode})')
        connection.execute('PRAGMA synchronous = FULL')
        self._migrate(connection)

    def _migrate(self, connection):
        version = connection.execute('PRAGMA user_version').fetchone()[0]
        if version > SCHEMA_VERSION:
            raise StoreError(f'{self.path} has schema version {version}, newer than this '
                             f'build ({SCHEMA_VERSION}): upgrade baxter_dressing')
        for target in range(version + 1, SCHEMA_VERSION + 1):
            connection.execute('BEGIN IMMEDIATE')
            try:
                for statement in MIGRATIONS[target - 1].split(';'):
                    if statement.strip():
                        connection.execute(statement)
                connection.execute(f'PRAGMA user_version = {target}')
                connection.execute('COMMIT')
            except sqlite3.DatabaseError:
                connection.execute('ROLLBACK')
                raise

    def close(self):
        """Close the database (checkpointing the WAL)."""
        if self._connection is not None:
            self._connection.close()
            self._connection = None

    def __enter__(self):
        """Use the store as a context manager."""
        return self

    def __exit__(self, *exc_info):
        """Close on leaving the context."""
        self.close()

    @contextlib.contextmanager
    def _transaction(self):
        if self.read_only:
            raise StoreError(f'{self.path} is open read-only')
        connection = self._connection
        try:
            connection.execute('BEGIN IMMEDIATE')
        except sqlite3.OperationalError as error:
            raise StoreError(self._explain(error, '')) from None
        try:
            yield connection
        except BaseException:
            connection.execute('ROLLBACK')
            raise
        connection.execute('COMMIT')

    # ------------------------------------------------------------------ reading

    def users(self):
        """Return every user id, sorted."""
        rows = self._connection.execute('SELECT user_id FROM users ORDER BY user_id')
        return [row[0] for row in rows]

    def constraints(self, user_id):
        """Return every constraint of the user (an unknown user has none)."""
        rows = self._connection.execute(
            'SELECT body_part, dimension, relation, value, n_satisfied, n_failed, '
            'initial_confidence FROM constraints WHERE user_id = ? '
            'ORDER BY body_part, dimension, relation', (user_id,))
        return [Constraint(*row) for row in rows]

    def episodes(self, user_id):
        """Return the user's episode log, oldest first, as dicts."""
        rows = self._connection.execute(
            'SELECT episode_id, recorded, template, outcome, duration, interactions '
            'FROM episodes WHERE user_id = ? ORDER BY recorded', (user_id,))
        keys = ('episode_id', 'recorded', 'template', 'outcome', 'duration', 'interactions')
        return [dict(zip(keys, row)) for row in rows]

    def episode_reports(self, user_id):
        """Return the user's logged episode reports as JSON texts (add_episode's), oldest first."""
        rows = self._connection.execute(
            'SELECT report FROM episodes WHERE user_id = ? ORDER BY recorded', (user_id,))
        return [row[0] for row in rows]

    def edits(self, user_id, limit=None):
        """Return the caregiver edits of the user, oldest first (the newest ``limit``)."""
        rows = self._connection.execute(
            'SELECT recorded, who, action, detail FROM edits WHERE user_id = ? '
            'ORDER BY recorded DESC, rowid DESC LIMIT ?',
            (user_id, -1 if limit is None else int(limit))).fetchall()
        keys = ('recorded', 'who', 'action', 'detail')
        return [dict(zip(keys, row)) for row in reversed(rows)]

    def people(self, history=50):
        """Return every user with constraints, the newest ``history`` episodes and edits."""
        people = []
        for user_id in self.users():
            episodes = self.episodes(user_id)[-history:]
            people.append({'user_id': user_id, 'constraints': self.constraints(user_id),
                           'episodes': episodes, 'edits': self.edits(user_id, history)})
        return people

    def evidence_applied(self, evidence_id):
        """Return True when the evidence record with this id has been committed."""
        row = self._connection.execute(
            'SELECT 1 FROM applied_evidence WHERE evidence_id = ?', (evidence_id,)).fetchone()
        return row is not None

    def integrity(self):
        """Return the result of ``PRAGMA integrity_check`` ('ok' when intact)."""
        return self._connection.execute('PRAGMA integrity_check').fetchone()[0]

    # ------------------------------------------------------------------ writing

    @staticmethod
    def _ensure_user(connection, user_id):
        valid_user_id(user_id)
        connection.execute('INSERT OR IGNORE INTO users (user_id, created) VALUES (?, ?)',
                           (user_id, time.time()))

    @staticmethod
    def _write_constraints(connection, user_id, constraints):
        connection.execute('DELETE FROM constraints WHERE user_id = ?', (user_id,))
        now = time.time()
        connection.executemany(
            'INSERT INTO constraints (user_id, body_part, dimension, relation, value, '
            'n_satisfied, n_failed, initial_confidence, updated) '
            'VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)',
            [(user_id, c.body_part, c.dimension, c.relation, c.value, c.n_satisfied,
              c.n_failed, c.initial_confidence, now) for c in constraints])

    def add_user(self, user_id):
        """Create a user with no constraints (nothing happens if they exist)."""
        with self._transaction() as connection:
            self._ensure_user(connection, user_id)

    def apply(self, user_id, evidence_id, evidence, initial_confidence):
        """
        Apply a batch of evidence in one transaction; return (constraints, was_new).

        A batch whose ``evidence_id`` was already applied changes nothing.
        """
        if (not isinstance(evidence_id, str) or len(evidence_id) > MAX_ID_LENGTH
                or not ID_PATTERN.fullmatch(evidence_id)):
            raise ValueError(f'evidence id must be 1-{MAX_ID_LENGTH} characters of letters, '
                             f'digits and _ . : -')
        with self._transaction() as connection:
            self._ensure_user(connection, user_id)
            seen = connection.execute('SELECT 1 FROM applied_evidence WHERE evidence_id = ?',
                                      (evidence_id,)).fetchone()
            if seen:
                return self.constraints(user_id), False
            constraints = self.constraints(user_id)
            for item in evidence:
                constraints = apply_evidence(constraints, item, initial_confidence)
            self._write_constraints(connection, user_id, constraints)
            connection.execute(
                'INSERT INTO applied_evidence (evidence_id, user_id, applied) VALUES (?, ?, ?)',
                (evidence_id, user_id, time.time()))
        return constraints, True

    @staticmethod
    def _record_edit(connection, user_id, who, action, detail):
        if who is not None:
            connection.execute(
                'INSERT INTO edits (user_id, recorded, who, action, detail) '
                'VALUES (?, ?, ?, ?, ?)', (user_id, time.time(), str(who)[:64], action,
                                           str(detail)[:1000]))

    def set_constraint(self, user_id, constraint, who=None):
        """Insert or replace one constraint (caregiver edit, recorded with ``who``)."""
        with self._transaction() as connection:
            self._ensure_user(connection, user_id)
            others = [c for c in self.constraints(user_id) if c.key != constraint.key]
            self._write_constraints(connection, user_id, others + [constraint])
            self._record_edit(connection, user_id, who, 'set', constraint.describe())

    def delete_constraint(self, user_id, key, who=None):
        """Delete the constraint with ``key`` (part, dimension, relation); return if it existed."""
        with self._transaction() as connection:
            cursor = connection.execute(
                'DELETE FROM constraints WHERE user_id = ? AND body_part = ? AND dimension = ? '
                'AND relation = ?', (user_id, *key))
            existed = cursor.rowcount > 0
            if existed:
                self._record_edit(connection, user_id, who, 'delete',
                                  f'{key[0]}.{key[1]} {key[2]}')
            return existed

    def reset(self, user_id, who=None):
        """Delete every constraint of the user; return how many there were."""
        with self._transaction() as connection:
            cursor = connection.execute('DELETE FROM constraints WHERE user_id = ?', (user_id,))
            count = cursor.rowcount
            exists = connection.execute('SELECT 1 FROM users WHERE user_id = ?',
                                        (user_id,)).fetchone()
            if exists:
                self._record_edit(connection, user_id, who, 'reset',
                                  f'deleted {count} constraints')
            return count

    def add_episode(self, user_id, report):
        """Log an episode report (an EpisodeReportRecord as a dict); ValueError if too big."""
        text = json.dumps(report)
        if len(text) > MAX_REPORT_BYTES:
            raise ValueError(f'episode report of {len(text)} bytes, more than '
                             f'{MAX_REPORT_BYTES}')
        with self._transaction() as connection:
            self._ensure_user(connection, user_id)
            connection.execute(
                'INSERT OR REPLACE INTO episodes (episode_id, user_id, recorded, template, '
                'outcome, duration, interactions, report) VALUES (?, ?, ?, ?, ?, ?, ?, ?)',
                (report['episode_id'], user_id, time.time(), report['template'],
                 'success' if report['success'] else f'failed: {report["reason"]}',
                 report['duration'], report['interactions'], text))

    def export_user(self, user_id):
        """Return the user's constraints and episodes as a JSON-ready dict."""
        return {'schema': USER_EXPORT_SCHEMA, 'user_id': user_id,
                'constraints': [constraint_to_json(c) for c in self.constraints(user_id)],
                'episodes': self.episodes(user_id)}

    def import_user(self, data, user_id=None):
        """Replace a user's constraints with those of an export; return the user id."""
        try:
            user, constraints = validate_user_export(data)
        except RecordError as error:
            raise ValueError(f'not a user export: {error}') from None
        user = user_id or user
        with self._transaction() as connection:
            self._ensure_user(connection, user)
            self._write_constraints(connection, user, constraints)
        return user
