# SPDX-License-Identifier: Apache-2.0
"""dressing_evaluate's results file: written, read back with its types, replotted."""

import csv

from baxter_dressing.tools import evaluate


def report(duration, interactions, failed=0, success=True):
    """Return an episode report with the fields the evaluation reads."""
    return {'success': success, 'hat_on_head': success, 'duration': duration,
            'wall_time': duration / 2.0, 'interactions': interactions,
            'failed_requests': failed, 'pauses': 0, 'replans': 1, 'planning_time': 0.04,
            'min_arm_body_distance': 0.02 if success else None,
            'constraints_learned': ['head.x > 0.9'] if failed else [],
            'peak_memory_mb': {'all': 512.0}}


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
