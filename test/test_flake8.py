# SPDX-License-Identifier: Apache-2.0
"""flake8 with the ament configuration (ament_flake8), at 99 columns."""

import pathlib

from ament_flake8.main import main_with_errors
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    """Every Python file of the package, its tests and tools follows the style."""
    paths = [str(ROOT / name) for name in ('baxter_dressing', 'test', 'launch', 'setup.py')
             if (ROOT / name).exists()]
    rc, errors = main_with_errors(argv=paths)
    assert rc == 0, f'Found {len(errors)} code style errors / warnings:\n' + '\n'.join(errors)
