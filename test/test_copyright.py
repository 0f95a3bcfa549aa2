# SPDX-License-Identifier: Apache-2.0
"""Every source file names its license (ament_copyright is not on PyPI; this checks the same)."""

import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
HEADER = 'SPDX-License-Identifier: Apache-2.0'


def _sources():
    for folder in ('baxter_dressing', 'test', 'launch', 'scripts', 'tools'):
        for path in sorted((ROOT / folder).rglob('*')):
            if path.suffix in ('.py', '.sh') and '__pycache__' not in path.parts:
                yield path
    yield ROOT / 'setup.py'


@pytest.mark.copyright
@pytest.mark.linter
def test_copyright():
    """The license header is in the first three lines of every Python and shell file."""
    missing = [str(path.relative_to(ROOT)) for path in _sources()
               if HEADER not in ''.join(path.read_text(encoding='utf-8').splitlines(True)[:3])]
    assert not missing, f'files without "{HEADER}": {missing}'
    assert (ROOT / 'LICENSE').is_file()
