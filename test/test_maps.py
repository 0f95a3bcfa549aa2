# SPDX-License-Identifier: Apache-2.0
"""dressing_reachability: maps built ahead of time, rebuilt, listed and cleared."""

import json

from baxter_dressing.resources import config_path
from baxter_dressing.tools import maps
import pytest
import yaml


@pytest.fixture
def params_file(tmp_path):
    """arm_planner's parameters with a coarse grid, so a map takes a second."""
    data = yaml.safe_load(config_path('arm_planner.yaml').read_text(encoding='utf-8'))
    data['arm_planner']['ros__parameters']['reachability_resolution'] = 0.2
    path = tmp_path / 'arm_planner.yaml'
    path.write_text(yaml.safe_dump(data), encoding='utf-8')
    return str(path)


def run(capsys, *arguments):
    """Run the command; return (exit code, stdout, stderr)."""
    code = maps.main([str(a) for a in arguments])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_build_load_rebuild_list_and_clear(tmp_path, params_file, capsys):
    """A map is built once, loaded after, rebuilt on --force, listed, and cleared."""
    cache = tmp_path / 'cache'
    build = ('--cache', cache, 'build', '--profile', 'standing_162', '--params-file',
             params_file)
    code, out, _ = run(capsys, *build)
    assert code == 0 and 'cells feasible, built in' in out
    (path,) = cache.glob('reachability-*.json')
    data = json.loads(path.read_text(encoding='utf-8'))
    assert data['about']['template'] == 'hat' and data['anchor_part'] == 'head'
    assert 0 < len(data['positions']) < data['statistics']['cells'] == 36
    code, out, _ = run(capsys, *build)
    assert code == 0 and 'already cached' in out
    code, out, _ = run(capsys, *build, '--force')
    assert code == 0 and 'built in' in out
    code, out, _ = run(capsys, '--cache', cache, 'list')
    assert f'{path.name}' in out and 'hat, head at z' in out and 'stale' not in out
    code, out, _ = run(capsys, '--cache', cache, 'clear')
    assert code == 0 and 'removed 1' in out and not list(cache.glob('*'))
    code, out, _ = run(capsys, '--cache', cache, 'list')
    assert 'no reachability maps' in out


def test_bad_input_is_named(tmp_path, params_file, capsys):
    """An unknown profile, template or parameter file is an error with its name."""
    cache = tmp_path / 'cache'
    code, _, err = run(capsys, '--cache', cache, 'build', '--profile', 'nobody',
                       '--params-file', params_file)
    assert code == 2 and 'nobody.yaml' in err
    code, _, err = run(capsys, '--cache', cache, 'build', '--template', 'nothing',
                       '--params-file', params_file)
    assert code == 2 and 'nothing' in err
    other = tmp_path / 'other.yaml'
    other.write_text('vision:\n  ros__parameters: {}\n', encoding='utf-8')
    code, _, err = run(capsys, '--cache', cache, 'build', '--params-file', other)
    assert code == 2 and 'no arm_planner' in err
    assert not cache.exists()
