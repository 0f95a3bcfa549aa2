# SPDX-License-Identifier: Apache-2.0
"""dressing_evaluate's results file: written, read back with its types, replotted."""

import argparse
import csv
import os
import pathlib
import time

from baxter_dressing.tools import evaluate
import pytest


def report(duration, interactions, failed=0, success=True):
    """Return an episode report with the fields the evaluation reads."""
    return {'success': success, 'hat_on_head': success, 'duration': duration,
            'wall_time': duration / 2.0, 'interactions': interactions,
            'failed_requests': failed, 'pauses': 0, 'replans': 1, 'planning_time': 0.04,
            'min_arm_body_distance': 0.02 if success else None,
            'constraints_learned': ['head.x > 0.9'] if failed else [],
            'peak_memory_mb': {'all': 512.0}, 'achieved_real_time_factor': 2.0}


def write(path, rows):
    """Write rows as dressing_evaluate does."""
    with open(path, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.DictWriter(stream, fieldnames=evaluate.FIELDS)
        writer.writeheader()
        writer.writerows(rows)


def test_rows_read_back_with_their_types(tmp_path):
    """A row written and read back is the same row, None and booleans included."""
    rows = [evaluate.row('table1', 'C', 'standing_162', 0, report(12.5, 2, failed=1)),
            evaluate.row('table1', 'C', 'standing_162', 1, report(0.0, 0, success=False))]
    write(tmp_path / 'results.csv', rows)
    assert evaluate.read_rows(tmp_path / 'results.csv') == rows


def test_from_csv_prints_the_tables_and_replots(tmp_path, capsys):
    """--from-csv runs no episode: it prints Table 1 (with replans) and writes the PNG."""
    rows = [evaluate.row('table1', case, 'standing_162', trial, report(10.0 + trial, n))
            for case, n in (('A', 0), ('B', 2)) for trial in range(3)]
    rows += [evaluate.row('curve', 'D', 'standing_162', trial, report(12.0, 1, 1 - trial))
             for trial in range(2)]
    write(tmp_path / 'results.csv', rows)
    code = evaluate.main(['--from-csv', str(tmp_path / 'results.csv'),
                          '--output', str(tmp_path / 'replot')])
    printed = capsys.readouterr().out
    assert code == 0
    assert 'replans' in printed and '11.0 +- 1.0' in printed
    assert 'episode  1:   12.0 s, 1 requests, 1 failed' in printed
    assert '2.00 x real time' in printed
    assert (tmp_path / 'replot' / 'results.png').stat().st_size > 10000


def test_a_file_that_is_not_results_is_refused(tmp_path, capsys):
    """A CSV without the evaluation's columns is an error, and nothing is written."""
    (tmp_path / 'other.csv').write_text('a,b\n1,2\n', encoding='utf-8')
    code = evaluate.main(['--from-csv', str(tmp_path / 'other.csv'),
                          '--output', str(tmp_path / 'out')])
    assert code == 2
    assert 'not a dressing_evaluate results.csv' in capsys.readouterr().err
    assert not (tmp_path / 'out').exists()


def paper_arguments(**changes):
    """Return dressing_evaluate's arguments for the paper's experiments, with ``changes``."""
    values = {'users': 'standing_162,standing_183', 'cases': 'ABCD', 'trials': 3,
              'learned_trials': 2, 'curve': 3, 'fresh_nodes': False}
    values.update(changes)
    return argparse.Namespace(**values)


def test_shards_split_the_episodes_and_keep_a_shared_database_together(tmp_path):
    """Every unit is in exactly one shard; trials on one database stay one unit, in order."""
    units = evaluate.paper_units(paper_arguments(), tmp_path)
    assert len(units) == 4 * 2 * 3 + 2 + 1
    learned = [unit for unit in units if unit.episodes[0]['experiment'] == 'learned']
    assert [len(unit.episodes) for unit in learned] == [2, 2]
    assert all(unit.teach for unit in learned)
    curve, = [unit for unit in units if unit.episodes[0]['experiment'] == 'curve']
    assert [episode['trial'] for episode in curve.episodes] == [0, 1, 2]
    assert len({episode['database'] for episode in curve.episodes}) == 1
    for n in (1, 2, 3, 7, 40):
        shards = [evaluate.shard_of(units, (k, n)) for k in range(1, n + 1)]
        indices = sorted(unit.index for shard in shards for unit in shard)
        assert indices == list(range(len(units)))
        assert max(map(len, shards)) - min(map(len, shards)) <= 1


def test_the_trials_of_one_case_and_person_share_nodes_and_their_rows_keep_the_order():
    """In sessions: one a case and person (split among the jobs); --fresh-nodes: none."""
    units = evaluate.paper_units(paper_arguments(), pathlib.Path('out'))
    merged = evaluate.in_sessions(units)
    sessions = [unit for unit in merged if unit.session]
    assert len(sessions) == 4 * 2 and all(len(unit.episodes) == 3 for unit in sessions)
    for unit in sessions:
        assert len({(e['case'], e['user']) for e in unit.episodes}) == 1
        assert [e['trial'] for e in unit.episodes] == [0, 1, 2]
    assert len(merged) == len(sessions) + 3  # the learned trials and the curve as they were
    shared = evaluate.in_sessions(units, jobs=2)
    assert sorted(len(unit.episodes) for unit in shared if unit.session) == [1] * 8 + [2] * 8
    for unit in shared:  # the rows of a finished run come back in the trials' order
        unit.rows = [{'index': index} for index in (unit.order or [unit.index] * len(
            unit.episodes))]
    rows = evaluate.run_units(shared, 1, None, 5.0,
                              runner=lambda unit, cache, factor: unit)
    assert [r['index'] for r in rows] == sorted(
        unit.index for unit in units for _ in unit.episodes)
    fresh = evaluate.paper_units(paper_arguments(fresh_nodes=True), pathlib.Path('out'))
    assert not any(unit.session for unit in evaluate.in_sessions(fresh))
    # Sharded first, then merged: every trial in exactly one shard's sessions.
    shards = [evaluate.in_sessions(evaluate.shard_of(units, (k, 2))) for k in (1, 2)]
    trials = sorted((e['case'], e['user'], e['trial'])
                    for shard in shards for unit in shard if unit.session for e in unit.episodes)
    assert trials == sorted((c, u, t) for c in 'ABCD' for u in ('standing_162', 'standing_183')
                            for t in range(3))


def test_episodes_leave_out_their_figures_unless_asked():
    """dressing_evaluate's episodes draw no PNGs (a second each) unless --figures."""
    parser_of_episodes = evaluate.episode_parser()
    for occlusion, figures in ((False, False), (True, False), (False, True)):
        units = evaluate.paper_units(paper_arguments(cases='AC', trials=1, learned_trials=1,
                                                     curve=1), pathlib.Path('unused'))
        evaluate.add_switches(units, occlusion, figures)
        for unit in units:
            for episode in unit.episodes:
                parsed = parser_of_episodes.parse_args(episode['extra'])
                assert (parsed.figures, parsed.occlusion) == (figures, occlusion), episode


@pytest.mark.parametrize('text', ['0/3', '4/3', '1', 'a/b', '-1/2', ''])
def test_a_bad_shard_is_refused(text):
    """--shard is K/N with 1 <= K <= N."""
    with pytest.raises(argparse.ArgumentTypeError):
        evaluate.parse_shard(text)


def fake_runner(unit, cache, real_time_factor):
    """Stand in for an episode: say which process and ROS domain ran the unit."""
    time.sleep(0.3 if unit.index % 2 else 0.1)
    unit.rows = [{'index': unit.index, 'pid': os.getpid(),
                  'domain': os.environ.get('ROS_DOMAIN_ID'),
                  'range': os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')}]
    return unit


def test_jobs_run_in_processes_of_their_own_domains_and_keep_the_order(tmp_path, monkeypatch):
    """--jobs 2: two workers, each with one ROS domain for all its episodes; rows in order."""
    monkeypatch.setenv('ROS_DOMAIN_ID', '40')
    units = evaluate.paper_units(paper_arguments(cases='AB', trials=2, learned_trials=0,
                                                 curve=0), tmp_path)
    rows = evaluate.run_units(units, 2, tmp_path, 3.0, runner=fake_runner)
    assert [r['index'] for r in rows] == list(range(len(units)))
    domains = {}
    for r in rows:
        domains.setdefault(r['pid'], set()).add(r['domain'])
    assert len(domains) == 2 and all(len(d) == 1 for d in domains.values())
    assert set.union(*domains.values()) == {'40', '41'}
    assert {r['range'] for r in rows} == {'LOCALHOST'}


def test_from_csv_merges_the_shards(tmp_path, capsys):
    """Shards' results files become one results.csv in the experiments' order."""
    rows = [evaluate.row('table1', case, 'standing_162', trial, report(10.0 + trial, 1))
            for case in 'AB' for trial in range(4)]
    write(tmp_path / 'results-shard-1-of-2.csv', rows[1::2])
    write(tmp_path / 'results-shard-2-of-2.csv', rows[0::2])
    code = evaluate.main(['--from-csv', str(tmp_path / 'results-shard-1-of-2.csv'),
                          str(tmp_path / 'results-shard-2-of-2.csv'),
                          '--output', str(tmp_path / 'merged')])
    assert code == 0
    assert 'merged 8 episodes of 2 files' in capsys.readouterr().out
    assert evaluate.read_rows(tmp_path / 'merged' / 'results.csv') == rows
    assert evaluate.results_name('results', (2, 5)) == 'results-shard-2-of-5.csv'


def test_an_older_results_file_without_the_real_time_factor_reads(tmp_path):
    """A results.csv written before achieved_real_time_factor existed still reads."""
    rows = [evaluate.row('table1', 'A', 'standing_162', 0, report(10.0, 0))]
    fields = [name for name in evaluate.FIELDS if name not in evaluate.OPTIONAL_FIELDS]
    with open(tmp_path / 'old.csv', 'w', newline='', encoding='utf-8') as stream:
        writer = csv.DictWriter(stream, fieldnames=fields, extrasaction='ignore')
        writer.writeheader()
        writer.writerows(rows)
    old = evaluate.read_rows(tmp_path / 'old.csv')[0]
    assert old['achieved_real_time_factor'] is None and old['map_cached'] is None


@pytest.mark.ros
def test_a_session_begins_each_trial_as_a_fresh_world(tmp_path):
    """Nodes kept running: each trial from neutral, an empty knowledge base, its own report."""
    from baxter_dressing.tools.session import Session, SessionError
    with Session(tmp_path / 'session', 'standing_162', 'hat', 5.0, tmp_path / 'maps') as session:
        moved = session.trial(tmp_path / 'b', limits='none', seed=0)  # out of reach: asks
        assert moved['success'] and moved['interactions'] >= 1, moved
        near = session.trial(tmp_path / 'a', start='0.9,0.0', limits='none', seed=1)
        assert near['success'] and near['interactions'] == 0, near
        assert near['episode_id'] != moved['episode_id']
        assert near['achieved_real_time_factor'] > 1.0
        with pytest.raises(SessionError, match='refused.*head.q'):
            session.trial(tmp_path / 'bad', limits='head.q > 1')
    logs = tmp_path / 'session' / 'logs'
    assert (logs / 'executive.log').read_text().count('(0 known constraints)') == 2
    assert (logs / 'arm_sim.log').read_text().count('reset: the arm at neutral') == 3
    assert (tmp_path / 'a' / 'report.json').exists()
