# SPDX-License-Identifier: Apache-2.0
"""
dressing_evaluate: the paper's experiments (Klee et al., section 4) in simulation.

Table 1: cases A (starts feasible), B (out of reach, no limitation), C (head.x > 0.9) and
D (head.x > 0.9 and head.y > -0.2) for the 1.62 m and 1.83 m simulated people, each trial a
whole episode of real nodes over DDS with an empty knowledge base. Section 4.2: a perfect
constraint model taught first, then trials with it; and the learning curve of one
constrained person over consecutive episodes on one knowledge base. Prints the results
beside the paper's, writes them as CSV and the plots as PNG.

``--population N --seed S`` instead runs N people drawn from published distributions
(sim/population.py: stature, seated or standing, arm postures, headings, speeds, reaction
times, compliance errors, hidden limitations) through a hat episode each, and the standing
ones through the backpack too, and breaks the results down by group.
"""

import argparse
import contextlib
import csv
import io
import os
import pathlib
import signal
import statistics
import sys
import time

from baxter_dressing.core.constraints import parse_constraint
from baxter_dressing.sim.population import generate, profile_yaml
from baxter_dressing.storage.constraint_store import ConstraintStore
from baxter_dressing.storage.private_files import PRIVATE_UMASK, write_private_file
from baxter_dressing.tools.episode import _terminate
from baxter_dressing.tools.episode import build_parser as episode_parser
from baxter_dressing.tools.episode import run as run_episode

LIMITS_C = 'head.x > 0.9'
LIMITS_D = 'head.x > 0.9; head.y > -0.2'
CASES = {
    'A': ['--start', '0.9,0.0', '--limits', 'none'],
    'B': ['--limits', 'none'],
    'C': ['--limits', LIMITS_C, '--strategy', 'uniform'],
    'D': ['--limits', LIMITS_D, '--strategy', 'uniform'],
}
# Table 1 of the paper and section 4.2 (Baxter, two users, 40 trials a case).
PAPER = {'A': (11.6, 1.8, 0.0), 'B': (32.0, 12.3, 2.1), 'C': (53.0, None, 3.3),
         'D': (78.0, None, 3.5)}
PAPER_LEARNED = {'standing_162': (34.2, 29.4), 'standing_183': (36.5, 8.5)}
PAPER_LEARNED_INTERACTIONS = 2.6
FIELDS = ('experiment', 'case', 'user', 'trial', 'success', 'hat_on_head', 'duration',
          'wall_time', 'interactions', 'failed_requests', 'pauses', 'replans',
          'planning_time', 'min_arm_body_distance', 'constraints_learned', 'peak_memory_mb')


def one_episode(output, user, extra, seed, database, cache, real_time_factor):
    """Run one episode quietly; return its report dict (success False if it did not run)."""
    arguments = ['--profile', user, '--seed', str(seed), '--output', str(output),
                 '--database', str(database), '--reachability-cache', str(cache),
                 '--real-time-factor', str(real_time_factor), '--quiet',
                 # Neither the page nor the voice changes an outcome; both cost CPU.
                 '--no-web', '--no-speech', *extra]
    with contextlib.redirect_stdout(io.StringIO()):
        code, report = run_episode(episode_parser().parse_args(arguments))
    if report is None:
        return {'success': False, 'reason': f'did not run (exit {code})', 'duration': 0.0,
                'interactions': 0, 'failed_requests': 0, 'pauses': 0, 'replans': 0,
                'planning_time': 0.0, 'hat_on_head': None, 'min_arm_body_distance': None,
                'constraints_learned': [], 'wall_time': 0.0, 'peak_memory_mb': {}}
    return report


def row(experiment, case, user, trial, report):
    """Return the CSV row of one trial."""
    return {'experiment': experiment, 'case': case, 'user': user, 'trial': trial,
            'success': report['success'], 'hat_on_head': report['hat_on_head'],
            'duration': round(report['duration'], 2),
            'wall_time': round(report.get('wall_time', 0.0), 2),
            'interactions': report['interactions'],
            'failed_requests': report['failed_requests'], 'pauses': report['pauses'],
            'replans': report['replans'], 'planning_time': round(report['planning_time'], 3),
            'min_arm_body_distance': report['min_arm_body_distance'],
            'constraints_learned': '; '.join(report['constraints_learned']),
            'peak_memory_mb': report.get('peak_memory_mb', {}).get('all')}


def read_rows(path):
    """Return the rows of a results.csv written by an earlier run, with their types."""
    def number(kind):
        return lambda text: kind(text) if text not in ('', 'None') else None

    def flag(text):
        return {'True': True, 'False': False}.get(text)

    types = {'trial': int, 'success': flag, 'hat_on_head': flag, 'duration': float,
             'wall_time': float, 'interactions': int, 'failed_requests': int, 'pauses': int,
             'replans': int, 'planning_time': float, 'min_arm_body_distance': number(float),
             'peak_memory_mb': number(float)}
    with open(path, newline='', encoding='utf-8') as stream:
        reader = csv.DictReader(stream)
        missing = set(FIELDS) - set(reader.fieldnames or ())
        if missing:
            raise ValueError(f'{path} is not a dressing_evaluate results.csv: no '
                             f'{", ".join(sorted(missing))}')
        return [{name: types.get(name, str)(value) for name, value in line.items()}
                for line in reader]


POPULATION_FIELDS = FIELDS + (
    'garment_worn', 'posture', 'stature', 'limits', 'compliance', 'reason', 'frames',
    'occluded_frames')
GROUPS = ('posture', 'stature', 'limits', 'compliance')


def run_population(args, output, cache):
    """Run the population evaluation; return its rows (see POPULATION_FIELDS)."""
    people = generate(args.population, args.seed)
    rows = []
    for person in people:
        path = write_private_file(output / 'people', f'{person["name"]}.yaml',
                                  profile_yaml(person), replace=True)
        templates = ['hat'] + (['backpack'] if person['posture'] == 'standing' else [])
        for template in templates:
            folder = output / 'episodes' / f'{person["name"]}-{template}'
            report = one_episode(folder, str(path), ['--template', template], args.seed,
                                 folder / 'kb.db', cache, args.real_time_factor)
            line = row('population', template, person['name'], 0, report)
            line.update({'garment_worn': report.get('garment_worn'),
                         'reason': report['reason'], 'frames': report.get('frames'),
                         'occluded_frames': report.get('occluded_frames'),
                         **person['group']})
            rows.append(line)
            print(f'{person["name"]} ({", ".join(person["group"].values())}) {template}: '
                  f'{"dressed" if report["success"] else "FAILED " + report["reason"]}, '
                  f'{report["duration"]:.1f} s, {report["interactions"]} requests',
                  flush=True)
    return rows


def summarise_population(rows):
    """Print the population's results, whole and by group."""
    def line(name, group):
        dressed = sum(r['success'] for r in group)
        times = [r['duration'] for r in group if r['success']]
        mean, sd = mean_sd(times)
        distances = [r['min_arm_body_distance'] for r in group
                     if r['min_arm_body_distance'] is not None]
        touched = sum('touched' in (r['reason'] or '') for r in group)
        print(f'{name:<26} {len(group):>5} {100.0 * dressed / len(group):>7.0f}% '
              f'{mean:>6.1f} +- {sd:<5.1f} '
              f'{statistics.mean(r["interactions"] for r in group):>8.2f} '
              f'{statistics.mean(r["failed_requests"] for r in group):>6.2f} '
              f'{statistics.mean(r["pauses"] for r in group):>6.2f} '
              f'{(min(distances) if distances else float("nan")):>8.3f} {touched:>7}')
    print('\nPopulation (simulated people drawn from published distributions)')
    print(f'{"group":<26} {"runs":>5} {"dressed":>8} {"time (s)":>14} {"requests":>8} '
          f'{"failed":>6} {"pauses":>6} {"min dist":>8} {"touched":>7}')
    for template in sorted({r['case'] for r in rows}):
        line(f'all, {template}', [r for r in rows if r['case'] == template])
    for key in GROUPS:
        for value in sorted({r[key] for r in rows}):
            for template in sorted({r['case'] for r in rows}):
                group = [r for r in rows if r[key] == value and r['case'] == template]
                if group:
                    line(f'{value}, {template}', group)
    counted = [r for r in rows if r.get('frames')]
    if counted:
        shares = [100.0 * int(r['occluded_frames'] or 0) / int(r['frames']) for r in counted]
        print(f'frames with a joint hidden by the arm: {statistics.mean(shares):.1f} % per '
              f'episode on average, at most {max(shares):.1f} % ({len(counted)} episodes)')
    failures = [r for r in rows if not r['success']]
    for failure in failures:
        print(f'  failed: {failure["user"]} {failure["case"]}: {failure["reason"]}')


def plot_population(rows, path):
    """Write a PNG: the share dressed per group, and the episode times."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    figure, (shares, times) = plt.subplots(1, 2, figsize=(12, 5))
    labels, values = [], []
    for key in GROUPS:
        for value in sorted({r[key] for r in rows}):
            group = [r for r in rows if r[key] == value]
            labels.append(f'{value} ({len(group)})')
            values.append(100.0 * sum(r['success'] for r in group) / len(group))
    shares.barh(labels, values, color='#1565c0')
    shares.set_xlim(0, 100)
    shares.set_xlabel('dressed (%)')
    shares.set_title('by group (hat and backpack)')
    for template, colour in (('hat', '#1565c0'), ('backpack', '#ef6c00')):
        durations = [r['duration'] for r in rows if r['case'] == template and r['success']]
        if durations:
            times.hist(durations, bins=20, alpha=0.6, color=colour, label=template)
    times.set_xlabel('simulated time to dress (s)')
    times.set_ylabel('episodes')
    times.legend()
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)


def teach_perfect_model(database, user):
    """Store the person's true constraints (confidence 1) before the trials."""
    with ConstraintStore(database) as store:
        store.reset(user)
        for text in LIMITS_D.split(';'):
            store.set_constraint(user, parse_constraint(text.strip(), n_satisfied=1))


def mean_sd(values):
    """Return (mean, standard deviation) or (nan, nan)."""
    if not values:
        return float('nan'), float('nan')
    return statistics.fmean(values), (statistics.stdev(values) if len(values) > 1 else 0.0)


def summarise(rows):
    """Print Table 1 and section 4.2 beside the paper's numbers."""
    print('\nTable 1 (simulated) beside the paper (Baxter, 2 users, 40 trials a case)')
    print(f'{"case":<5}{"trials":>7}{"success":>9}{"time (s)":>16}{"paper":>14}'
          f'{"requests":>10}{"paper":>7}{"failed":>8}{"pauses":>8}{"replans":>9}'
          f'{"min dist (m)":>14}')
    for case in CASES:
        trials = [r for r in rows if r['experiment'] == 'table1' and r['case'] == case]
        if not trials:
            continue
        times = [r['duration'] for r in trials if r['success']]
        mean, sd = mean_sd(times)
        paper = PAPER[case]
        paper_time = f'{paper[0]:.1f}' + (f' +- {paper[1]:.1f}' if paper[1] else '')
        distances = [r['min_arm_body_distance'] for r in trials
                     if r['min_arm_body_distance'] is not None]
        print(f'{case:<5}{len(trials):>7}'
              f'{100 * sum(r["success"] for r in trials) / len(trials):>8.0f}%'
              f'{mean:>9.1f} +- {sd:<4.1f}{paper_time:>14}'
              f'{statistics.fmean(r["interactions"] for r in trials):>10.2f}{paper[2]:>7.1f}'
              f'{statistics.fmean(r["failed_requests"] for r in trials):>8.2f}'
              f'{statistics.fmean(r["pauses"] for r in trials):>8.2f}'
              f'{statistics.fmean(r["replans"] for r in trials):>9.2f}'
              f'{min(distances) if distances else float("nan"):>14.3f}')
    learned = [r for r in rows if r['experiment'] == 'learned']
    if learned:
        print('\nSection 4.2: with a perfect constraint model (paper: 2.6 requests)')
        for user, (paper_mean, paper_sd) in PAPER_LEARNED.items():
            trials = [r for r in learned if r['user'] == user]
            if trials:
                mean, sd = mean_sd([r['duration'] for r in trials if r['success']])
                print(f'  {user}: {mean:.1f} +- {sd:.1f} s (paper {paper_mean} +- {paper_sd}), '
                      f'{statistics.fmean(r["interactions"] for r in trials):.2f} requests, '
                      f'{sum(r["success"] for r in trials)}/{len(trials)} dressed')
    curve = [r for r in rows if r['experiment'] == 'curve']
    if curve:
        print('\nLearning curve (one person, head.x > 0.9 and head.y > -0.2, one database)')
        for r in curve:
            print(f'  episode {r["trial"] + 1:>2}: {r["duration"]:6.1f} s, '
                  f'{r["interactions"]} requests, {r["failed_requests"]} failed')
    ran = [r for r in rows if r['wall_time']]
    if ran:
        simulated = sum(r['duration'] for r in ran)
        wall = sum(r['wall_time'] for r in ran)
        print(f'\nSimulated {simulated:.0f} s of dressing in {wall:.0f} s of wall time '
              f'({simulated / wall:.2f} x real time; wall time runs from the start request to '
              f'the written report)')
    memory = [r['peak_memory_mb'] for r in rows if r['peak_memory_mb']]
    if memory:
        print(f'\nPeak resident memory of all nodes together: {max(memory):.0f} MB '
              f'(target < 1536 MB)')


def plot(rows, path):
    """Write the time and requests per case, and the learning curve, as one PNG."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    figure, (times, requests, curve) = plt.subplots(1, 3, figsize=(15, 4.5))
    cases = [c for c in CASES if any(r['case'] == c for r in rows
                                     if r['experiment'] == 'table1')]
    for offset, (label, source) in enumerate((('simulated', None), ('paper', PAPER))):
        xs = [i + 0.2 * (1 if offset else -1) for i in range(len(cases))]
        if source is None:
            stats = [mean_sd([r['duration'] for r in rows if r['experiment'] == 'table1'
                              and r['case'] == c and r['success']]) for c in cases]
            times.bar(xs, [m for m, _ in stats], 0.4, yerr=[s for _, s in stats],
                      label=label)
            requests.bar(xs, [statistics.fmean(r['interactions'] for r in rows
                                               if r['experiment'] == 'table1'
                                               and r['case'] == c) for c in cases], 0.4,
                         label=label)
        else:
            times.bar(xs, [PAPER[c][0] for c in cases], 0.4, label=label)
            requests.bar(xs, [PAPER[c][2] for c in cases], 0.4, label=label)
    for axis, title in ((times, 'execution time (s)'), (requests, 'requests')):
        axis.set_xticks(range(len(cases)), cases)
        axis.set_title(title)
        axis.legend()
    points = [r for r in rows if r['experiment'] == 'curve']
    if points:
        curve.plot([r['trial'] + 1 for r in points], [r['duration'] for r in points], 'o-',
                   label='time (s)')
        curve.plot([r['trial'] + 1 for r in points], [r['interactions'] for r in points],
                   's-', label='requests')
        curve.plot([r['trial'] + 1 for r in points], [r['failed_requests'] for r in points],
                   'x-', label='failed requests')
        curve.set_xlabel('episode')
        curve.legend()
    curve.set_title('learning curve')
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)


def main(argv=None):
    """Run the experiments; print, and write CSV and PNG into --output."""
    parser = argparse.ArgumentParser(prog='dressing_evaluate',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('--trials', type=int, default=20,
                        help='trials per user and case (the paper: 20, so 40 a case)')
    parser.add_argument('--learned-trials', type=int, default=5)
    parser.add_argument('--curve', type=int, default=10, help='episodes of the curve')
    parser.add_argument('--users', default='standing_162,standing_183')
    parser.add_argument('--cases', default='ABCD')
    parser.add_argument('--real-time-factor', type=float, default=3.0)
    parser.add_argument('--output', default='evaluation')
    parser.add_argument('--population', type=int, default=0, metavar='N',
                        help='instead of the paper: N people drawn from published '
                             'distributions, a hat episode each and the backpack for those '
                             'who stand')
    parser.add_argument('--seed', type=int, default=0, help='seed of the population')
    parser.add_argument('--from-csv', metavar='RESULTS_CSV',
                        help='run nothing: print the tables and write results.png into '
                             '--output from the results.csv of an earlier run')
    args = parser.parse_args(argv)
    os.umask(PRIVATE_UMASK)
    signal.signal(signal.SIGTERM, _terminate)
    output = pathlib.Path(args.output)
    if args.from_csv:
        try:
            rows = read_rows(args.from_csv)
        except (OSError, ValueError) as error:
            print(f'dressing_evaluate: {error}', file=sys.stderr)
            return 2
        output.mkdir(parents=True, exist_ok=True)
        summarise(rows)
        plot(rows, output / 'results.png')
        return 0 if all(r['success'] for r in rows) else 1
    output.mkdir(parents=True, exist_ok=True)
    cache = output / 'reachability'
    if args.population:
        began = time.monotonic()
        rows = run_population(args, output, cache)
        with open(output / 'population.csv', 'w', newline='', encoding='utf-8') as stream:
            writer = csv.DictWriter(stream, fieldnames=POPULATION_FIELDS)
            writer.writeheader()
            writer.writerows(rows)
        summarise_population(rows)
        plot_population(rows, output / 'population.png')
        print(f'\n{len(rows)} episodes of {args.population} people in '
              f'{time.monotonic() - began:.0f} s; {output / "population.csv"}, '
              f'{output / "population.png"}')
        return 0 if all(r['success'] for r in rows) else 1
    users = [user for user in args.users.split(',') if user]
    rows = []
    began = time.monotonic()

    def record(experiment, case, user, trial, report):
        rows.append(row(experiment, case, user, trial, report))
        print(f'{experiment} {case} {user} #{trial + 1}: '
              f'{"dressed" if report["success"] else "FAILED " + report["reason"]}, '
              f'{report["duration"]:.1f} s, {report["interactions"]} requests', flush=True)

    for case in args.cases:
        for user in users:
            for trial in range(args.trials):
                folder = output / 'episodes' / f'{case}-{user}-{trial}'
                report = one_episode(folder, user, CASES[case], trial, folder / 'kb.db', cache,
                                     args.real_time_factor)
                record('table1', case, user, trial, report)
    for user in users:
        database = output / 'episodes' / f'learned-{user}.db'
        teach_perfect_model(database, user)
        for trial in range(args.learned_trials):
            report = one_episode(output / 'episodes' / f'learned-{user}-{trial}', user,
                                 CASES['D'], 100 + trial, database, cache,
                                 args.real_time_factor)
            record('learned', 'D', user, trial, report)
    if args.curve:
        database = output / 'episodes' / 'curve.db'
        for trial in range(args.curve):
            report = one_episode(output / 'episodes' / f'curve-{trial}', users[0], CASES['D'],
                                 200 + trial, database, cache, args.real_time_factor)
            record('curve', 'D', users[0], trial, report)
    with open(output / 'results.csv', 'w', newline='', encoding='utf-8') as stream:
        writer = csv.DictWriter(stream, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    summarise(rows)
    plot(rows, output / 'results.png')
    print(f'\n{len(rows)} episodes in {time.monotonic() - began:.0f} s; '
          f'{output / "results.csv"}, {output / "results.png"}')
    return 0 if all(r['success'] for r in rows) else 1


if __name__ == '__main__':
    sys.exit(main())
