# SPDX-License-Identifier: Apache-2.0
"""A person's data is written 0600 in 0700 folders, never through links or over files."""

import json
import os
import stat

from baxter_dressing.storage.constraint_store import ConstraintStore
from baxter_dressing.storage.outbox import Outbox
from baxter_dressing.storage.private_files import write_private_file, write_private_path
from baxter_dressing.tools.caregiver import main as dressing_kb
import pytest


def mode(path):
    """Return the permission bits of a path."""
    return stat.S_IMODE(os.stat(path).st_mode)


def test_private_file_and_folder_modes(tmp_path):
    """Files are 0600; the package's own folders 0700, even when they existed before."""
    folder = tmp_path / 'out'
    folder.mkdir(mode=0o755)
    os.chmod(folder, 0o755)
    path = write_private_file(folder, 'report.json', '{}')
    assert mode(path) == 0o600 and mode(folder) == 0o700


def test_no_overwrite_no_link_no_path(tmp_path):
    """O_EXCL: an existing file is an error; a planted link is never followed."""
    write_private_file(tmp_path, 'a.json', 'one')
    with pytest.raises(FileExistsError):
        write_private_file(tmp_path, 'a.json', 'two')
    target = tmp_path / 'elsewhere'
    target.write_text('keep')
    (tmp_path / 'link.json').symlink_to(target)
    with pytest.raises(OSError):
        write_private_file(tmp_path, 'link.json', 'x')
    write_private_file(tmp_path, 'link.json', 'x', replace=True)  # replaces the link itself
    assert not (tmp_path / 'link.json').is_symlink()
    assert target.read_text() == 'keep'
    for name in ('../escape.json', '/etc/x', '', '..', 'a\x00b'):
        with pytest.raises(ValueError):
            write_private_file(tmp_path, name, 'x')


def test_a_chosen_path_keeps_its_folder_mode(tmp_path):
    """Exporting into a folder a person chose does not change that folder's mode."""
    os.chmod(tmp_path, 0o755)
    path = write_private_path(tmp_path / 'alice.json', 'x', replace=False)
    assert mode(path) == 0o600 and mode(tmp_path) == 0o755


def test_caregiver_export_is_private_and_refuses_to_overwrite(tmp_path, capsys):
    """dressing_kb export writes a new 0600 file and refuses an existing one."""
    database = tmp_path / 'kb.db'
    assert dressing_kb(['--database', str(database), 'set', 'alice', 'head.x', '>', '0.9']) == 0
    target = tmp_path / 'alice.json'
    assert dressing_kb(['--database', str(database), 'export', 'alice', str(target)]) == 0
    assert mode(target) == 0o600
    assert json.loads(target.read_text())['user_id'] == 'alice'
    assert dressing_kb(['--database', str(database), 'export', 'alice', str(target)]) == 2
    assert 'exists' in capsys.readouterr().err
    assert mode(database) == 0o600


def test_store_refuses_path_like_user_ids(tmp_path):
    """A user id is a short name: a path, a NUL or an escape never reaches the database."""
    with ConstraintStore(tmp_path / 'kb.db') as store:
        for user in ('../../etc/x', 'a/b', 'a\x00', '\x1b[2J', 'u' * 65, '', '.hidden'):
            with pytest.raises(ValueError):
                store.add_user(user)
        assert store.users() == []


def test_outbox_is_private_atomic_and_survives_a_restart(tmp_path):
    """The outbox file is 0600, reloads what is pending, and moves an unreadable file aside."""
    path = tmp_path / 'state' / 'outbox.json'
    outbox = Outbox(path)
    outbox.put('ev1', 'evidence', '{"a": 1}')
    outbox.begin_episode({'episode_id': 'e1'})
    assert mode(path) == 0o600 and mode(path.parent) == 0o700
    again = Outbox(path)
    assert again.pending == {'ev1': {'kind': 'evidence', 'data': '{"a": 1}'}}
    assert again.episode == {'episode_id': 'e1'}
    assert again.acknowledge('ev1') and not Outbox(path).pending
    path.write_text('{broken')
    broken = Outbox(path)
    assert 'could not be read' in broken.problem and not broken.pending
    assert [p.name for p in path.parent.iterdir() if 'unreadable' in p.name]
