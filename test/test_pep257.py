# SPDX-License-Identifier: Apache-2.0
"""Docstrings follow PEP 257 (ament_pep257)."""

import pathlib

from ament_pep257.main import main
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    """Every docstring of the package and its tests follows PEP 257."""
    paths = [str(ROOT / name) for name in ('baxter_dressing', 'test', 'launch')
             if (ROOT / name).exists()]
    rc = main(argv=paths)
    assert rc == 0, 'Found code style errors / warnings'
