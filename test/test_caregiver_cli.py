# SPDX-License-Identifier: Apache-2.0
"""The caregiver's command-line tool on a database file."""

import io
import json

from baxter_dressing.core.constraints import Evidence
from baxter_dressing.storage.constraint_store import ConstraintStore
from baxter_dressing.tools.caregiver import build_parser, run_command


def cli(db, *words):
    """Run dressing_kb with ``words``; return (exit code, output)."""
    out = io.StringIO()
    code = run_command(build_parser().parse_args(['--database', str(db), *words]), out)
    return code, out.getvalue()


def test_list_show_edit_delete_export_import(tmp_path):
    """Every command works and reads back what it wrote."""
    db = tmp_path / 'kb.db'
    with ConstraintStore(db) as store:
        store.apply('alice', 'ev', [Evidence('shortfall', 'head', 'x', '>', 0.9)], 1.0)
    assert cli(db, 'users') == (0, 'alice\n')
    code, text = cli(db, 'show', 'alice')
    assert code == 0 and 'head.x > 0.900 m' in text and 'conf 1.00' in text
    code, text = cli(db, 'set', 'alice', 'head.y', '>', '-0.2', '--confidence', '0.5')
    assert code == 0 and 'head.y > -0.200 m' in text and 'conf 0.50' in text
    assert cli(db, 'delete', 'alice', 'head.x', '>')[0] == 0
    assert cli(db, 'delete', 'alice', 'head.x', '>')[0] == 1
    export = tmp_path / 'alice.json'
    assert cli(db, 'export', 'alice', str(export))[0] == 0
    assert json.loads(export.read_text())['constraints'][0]['dimension'] == 'y'
    code, text = cli(db, 'import', str(export), '--user', 'carol')
    assert code == 0 and 'head.y' in text
    assert cli(db, 'users')[1].split() == ['alice', 'carol']
    assert cli(db, 'reset', 'carol') == (0, 'deleted 1 constraints\n')


def test_errors_are_reported_not_raised(tmp_path, capsys):
    """A missing database, a bad constraint or a bad import file exit 2 with a message."""
    assert cli(tmp_path / 'none.db', 'show', 'alice')[0] == 2
    assert 'no constraint database' in capsys.readouterr().err
    db = tmp_path / 'kb.db'
    assert cli(db, 'set', 'alice', 'tail.x', '>', '1')[0] == 2
    assert 'unknown body part' in capsys.readouterr().err
    bad = tmp_path / 'bad.json'
    bad.write_text('{"schema": "nope"}')
    assert cli(db, 'import', str(bad))[0] == 2
