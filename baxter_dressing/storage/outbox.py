# SPDX-License-Identifier: Apache-2.0
"""
The executive's durable outbox: what the knowledge base has not acknowledged yet.

Evidence (what a person's responses taught) and episode reports are written here before
they are sent and removed when constraint_kb acknowledges them, so that neither a
knowledge base that is down nor an executive that restarts loses them: a restarted
executive resends everything still here. The file also remembers the episode in progress,
so a restarted executive can end it with a reason instead of forgetting it.

The file is JSON, private to the user (0600 in a 0700 folder), replaced atomically
(written beside, flushed, fsynced and renamed), so a crash leaves the old or the new
version, never half of one. A file that cannot be read is moved aside, never overwritten.
"""

import json
import os
import pathlib
import time

OUTBOX_SCHEMA = 'baxter_dressing/outbox/1'
MAX_ENTRIES = 1000
KINDS = ('evidence', 'episode')


class OutboxError(RuntimeError):
    """The outbox file cannot be written; the message names it."""


class Outbox:
    """Pending messages by id, and the episode in progress, in one small file."""

    def __init__(self, path):
        """Open (or create) the outbox at ``path``; a corrupt file is moved aside."""
        self.path = pathlib.Path(path).expanduser()
        self.pending = {}  # id -> {'kind': ..., 'data': ...}, oldest first
        self.episode = None
        self.problem = ''
        self._load()

    def _load(self):
        if not self.path.exists():
            return
        try:
            data = json.loads(self.path.read_text(encoding='utf-8'))
            if not isinstance(data, dict) or data.get('schema') != OUTBOX_SCHEMA:
                raise ValueError('not an outbox file')
            pending = data.get('pending', {})
            if not isinstance(pending, dict):
                raise ValueError('pending is not an object')
            for identifier, entry in pending.items():
                if (not isinstance(entry, dict) or entry.get('kind') not in KINDS
                        or not isinstance(entry.get('data'), str)):
                    raise ValueError(f'entry {identifier[:40]!r} is malformed')
                self.pending[str(identifier)] = {'kind': entry['kind'], 'data': entry['data']}
            episode = data.get('episode')
            self.episode = episode if isinstance(episode, dict) else None
        except (OSError, ValueError, UnicodeDecodeError) as error:
            aside = self.path.with_name(f'{self.path.name}.unreadable-{time.time_ns()}')
            try:
                os.replace(self.path, aside)
            except OSError:
                aside = self.path
            self.pending, self.episode = {}, None
            self.problem = f'the outbox {self.path} could not be read ({error}); kept as {aside}'

    def save(self):
        """Write the outbox atomically; raise OutboxError if it cannot be written."""
        data = {'schema': OUTBOX_SCHEMA, 'pending': self.pending, 'episode': self.episode}
        temporary = self.path.with_name(f'.{self.path.name}.{os.getpid()}.tmp')
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
            descriptor = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_TRUNC
                                 | getattr(os, 'O_NOFOLLOW', 0), 0o600)
            with os.fdopen(descriptor, 'w', encoding='utf-8') as stream:
                json.dump(data, stream)
                stream.flush()
                os.fsync(stream.fileno())
            os.replace(temporary, self.path)
            directory = os.open(self.path.parent, os.O_RDONLY)
            try:
                os.fsync(directory)
            finally:
                os.close(directory)
        except OSError as error:
            raise OutboxError(f'cannot write the outbox {self.path}: {error}') from None

    def put(self, identifier, kind, data):
        """Keep ``data`` (a record's text) under ``identifier`` until acknowledged; save."""
        if kind not in KINDS:
            raise ValueError(f'unknown outbox kind {kind!r}')
        if identifier not in self.pending and len(self.pending) >= MAX_ENTRIES:
            raise OutboxError(f'the outbox {self.path} holds {MAX_ENTRIES} unacknowledged '
                              f'records: is constraint_kb running?')
        self.pending[identifier] = {'kind': kind, 'data': data}
        self.save()

    def acknowledge(self, identifier):
        """Forget an acknowledged record; return whether it was pending."""
        if self.pending.pop(identifier, None) is None:
            return False
        self.save()
        return True

    def begin_episode(self, info):
        """Remember the episode in progress (a small dict); save."""
        self.episode = dict(info)
        self.save()

    def end_episode(self):
        """Forget the episode in progress; save."""
        if self.episode is not None:
            self.episode = None
            self.save()
