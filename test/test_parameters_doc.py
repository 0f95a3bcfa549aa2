# SPDX-License-Identifier: Apache-2.0
"""docs/parameters.md is what the nodes declare (issue 14): generated, and checked here."""

import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.mark.ros
def test_the_parameters_page_is_what_the_nodes_declare():
    """Every node is constructed and its declarations compared with the page."""
    completed = subprocess.run(
        [sys.executable, '-m', 'baxter_dressing.tools.parameters_doc', '--check',
         str(ROOT / 'docs' / 'parameters.md')], capture_output=True, text=True, timeout=180)
    assert completed.returncode == 0, completed.stdout[-6000:] + completed.stderr[-3000:]


def test_every_number_has_a_range_and_every_choice_its_values():
    """The page shows a range for every integer and double (issue 14: parameters tell)."""
    rows = [line.split(' | ') for line in
            (ROOT / 'docs' / 'parameters.md').read_text().split('\n')
            if line.startswith('| `')]
    assert len(rows) > 100
    for name, kind, _, _, allowed, *_ in rows:
        if kind in ('double', 'integer'):
            assert allowed.strip(), f'{name} has no range'
    strategies = [row for row in rows if row[0] == '| `selection_strategy`']
    assert strategies and 'nearest' in strategies[0][4]


def test_every_parameter_is_told_beside_its_node_s_topics():
    """interfaces.md names every parameter of docs/parameters.md in its node's section."""
    import re
    generated = (ROOT / 'docs' / 'parameters.md').read_text()
    interfaces = (ROOT / 'docs' / 'interfaces.md').read_text()
    missing = []
    for node, body in re.findall(r'^## (\w+)\n(.*?)(?=^## |\Z)', generated,
                                 re.MULTILINE | re.DOTALL):
        section = re.search(rf'^### {node} \(.*?(?=^### |\Z)', interfaces,
                            re.MULTILINE | re.DOTALL)
        assert section, node
        for name in re.findall(r'^\| `(\w+)` \|', body, re.MULTILINE):
            if f'`{name}`' not in section.group(0):
                missing.append(f'{node}.{name}')
    assert not missing, missing
