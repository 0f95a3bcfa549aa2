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

Throughput: ``--jobs N`` runs N episodes at once, each in its own ROS domain (its nodes,
its clock), and ``--shard K/N`` runs only the K-th of N interleaved shares of the episodes,
so that a sweep runs as an array job on a cluster's batch scheduler; ``--from-csv`` with
the shards' CSV files merges them into one results file and its tables. Episodes that
share a knowledge base (the trials with a taught model, the learning curve) stay together
in one share, in order.
"""

import argparse
import contextlib
import csv
from dataclasses import dataclass, field
import io
import multiprocessing
import os
import pathlib
import random
import re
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
          'planning_time', 'min_arm_body_distance', 'constraints_learned', 'peak_memory_mb',
          'achieved_real_time_factor', 'map_cached', 'longest_motion_gap')
# Columns a results file of an earlier version may lack (read as None).
OPTIONAL_FIELDS = ('achieved_real_time_factor', 'map_cached', 'longest_motion_gap')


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
        return not_run(f'did not run (exit {code})')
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
            'peak_memory_mb': report.get('peak_memory_mb', {}).get('all'),
            'achieved_real_time_factor': report.get('achieved_real_time_factor'),
            'map_cached': report.get('map_cached'),
            'longest_motion_gap': report.get('longest_motion_gap')}


def read_rows(path):
    """Return the rows of a results.csv written by an earlier run, with their types."""
    def number(kind):
        return lambda text: kind(text) if text not in ('', 'None') else None

    def flag(text):
        return {'True': True, 'False': False}.get(text)

    types = {'trial': int, 'success': flag, 'hat_on_head': flag, 'duration': float,
             'wall_time': float, 'interactions': int, 'failed_requests': int, 'pauses': int,
             'replans': int, 'planning_time': float, 'min_arm_body_distance': number(float),
             'peak_memory_mb': number(float), 'achieved_real_time_factor': number(float),
             'frames': number(int), 'occluded_frames': number(int),
             'garment_worn': flag, 'map_cached': flag, 'longest_motion_gap': number(float)}
    with open(path, newline='', encoding='utf-8') as stream:
        reader = csv.DictReader(stream)
        missing = set(FIELDS) - set(OPTIONAL_FIELDS) - set(reader.fieldnames or ())
        if missing:
            raise ValueError(f'{path} is not a dressing_evaluate results.csv: no '
                             f'{", ".join(sorted(missing))}')
        rows = []
        for line in reader:
            values = {name: types.get(name, str)(value) for name, value in line.items()}
            for name in OPTIONAL_FIELDS:
                values.setdefault(name, None)
            rows.append(values)
        return rows


POPULATION_FIELDS = FIELDS + (
    'garment_worn', 'posture', 'stature', 'limits', 'compliance', 'reason', 'frames',
    'occluded_frames')
GROUPS = ('posture', 'stature', 'limits', 'compliance')


@dataclass
class Unit:
    """
    Episodes that run in order in one process: one trial, or those sharing a database.

    Each episode is a dict: experiment, case, user, trial, folder, profile, extra (episode
    arguments), seed, database and, for the population, group and template.
    """

    index: int
    episodes: list
    teach: str = None  # the user whose true constraints are taught into the database first
    rows: list = field(default_factory=list)
    session: pathlib.Path = None  # the folder of a Session whose nodes run all the episodes
    order: list = None  # merged session units: the index of each episode's trial


def paper_units(args, output):
    """Return the units of Table 1, section 4.2 and the learning curve, in order."""
    users = [user for user in args.users.split(',') if user]
    units = []

    def add(episodes, teach=None):
        units.append(Unit(len(units), episodes, teach))

    for case in args.cases:
        for user in users:
            for trial in range(args.trials):
                folder = output / 'episodes' / f'{case}-{user}-{trial}'
                add([{'experiment': 'table1', 'case': case, 'user': user, 'trial': trial,
                      'folder': folder, 'profile': user, 'extra': CASES[case], 'seed': trial,
                      'database': folder / 'kb.db'}])
                if not args.fresh_nodes:
                    # A trial of one case of one person: it may share nodes with the others.
                    units[-1].session = output / 'episodes' / f'session-{case}-{user}'
    for user in users:
        database = output / 'episodes' / f'learned-{user}.db'
        add([{'experiment': 'learned', 'case': 'D', 'user': user, 'trial': trial,
              'folder': output / 'episodes' / f'learned-{user}-{trial}', 'profile': user,
              'extra': CASES['D'], 'seed': 100 + trial, 'database': database}
             for trial in range(args.learned_trials)], teach=user)
    if args.curve and users:
        database = output / 'episodes' / 'curve.db'
        add([{'experiment': 'curve', 'case': 'D', 'user': users[0], 'trial': trial,
              'folder': output / 'episodes' / f'curve-{trial}', 'profile': users[0],
              'extra': CASES['D'], 'seed': 200 + trial, 'database': database}
             for trial in range(args.curve)])
    return [unit for unit in units if unit.episodes]


def population_units(args, output):
    """Return one unit per person and garment of the population (profiles written)."""
    units = []
    for person in generate(args.population, args.seed):
        path = write_private_file(output / 'people', f'{person["name"]}.yaml',
                                  profile_yaml(person), replace=True)
        templates = ['hat'] + (['backpack'] if person['posture'] == 'standing' else [])
        for template in templates:
            folder = output / 'episodes' / f'{person["name"]}-{template}'
            units.append(Unit(len(units), [{
                'experiment': 'population', 'case': template, 'user': person['name'],
                'trial': 0, 'folder': folder, 'profile': str(path),
                'extra': ['--template', template], 'seed': args.seed,
                'database': folder / 'kb.db', 'group': person['group'],
                'template': template}]))
    return units


def add_switches(units, occlusion, figures):
    """Give every episode of ``units`` the switches of the whole run (in place)."""
    switches = (['--occlusion'] if occlusion else []) + ([] if figures else ['--no-figures'])
    for unit in units:
        for episode in unit.episodes:
            episode['extra'] = [*episode['extra'], *switches]


def parse_shard(text):
    """Return (k, n) of ``K/N`` (1 <= K <= N); raise argparse.ArgumentTypeError."""
    match = re.fullmatch(r'(\d+)/(\d+)', text or '')
    if not match or not 1 <= int(match.group(1)) <= int(match.group(2)):
        raise argparse.ArgumentTypeError(f'a shard is K/N with 1 <= K <= N, not {text!r}')
    return int(match.group(1)), int(match.group(2))


def shard_of(units, shard):
    """Return the units of shard (k, n): every n-th, from the k-th, so shares are alike."""
    k, n = shard
    return [unit for unit in units if unit.index % n == k - 1]


def in_sessions(units, jobs=1):
    """
    Return ``units`` with those of one session merged: their episodes run in one Session.

    A session's trials are split into ``jobs`` interleaved groups, so that each worker of a
    parallel run has a share. The merged unit keeps its first trial's index, and the rows
    come back in the trials' order (``run_units`` orders them by the trials' indices).
    """
    merged, sessions = [], {}
    for unit in units:
        if unit.session is None:
            merged.append(unit)
            continue
        group = sessions.setdefault(unit.session, [])
        group.append(unit)
    for folder, group in sessions.items():
        for share in range(min(jobs, len(group))):
            members = group[share::jobs]
            merged.append(Unit(members[0].index, [e for m in members for e in m.episodes],
                               session=folder / f'share-{share + 1}' if jobs > 1 else folder,
                               order=[m.index for m in members]))
    return merged


def trial_values(extra):
    """Return {start, limits, strategy} of a Table 1 case's episode arguments."""
    values = dict(zip(extra[::2], extra[1::2]))
    return {'start': values.get('--start', ''), 'limits': values.get('--limits', 'none'),
            'strategy': values.get('--strategy', 'nearest')}


def not_run(reason):
    """Return the report of an episode that did not run, with the reason."""
    return {'success': False, 'reason': reason, 'duration': 0.0,
            'interactions': 0, 'failed_requests': 0, 'pauses': 0, 'replans': 0,
            'planning_time': 0.0, 'hat_on_head': None, 'min_arm_body_distance': None,
            'constraints_learned': [], 'wall_time': 0.0, 'peak_memory_mb': {}}


class SessionRunner:
    """Runs a session unit's episodes in one Session, started again after a failure."""

    def __init__(self, unit, cache, real_time_factor):
        """Keep what a Session for ``unit`` needs; nothing starts until the first episode."""
        self.unit, self.cache, self.real_time_factor = unit, cache, real_time_factor
        self.session = None
        self.started = 0

    def episode(self, episode):
        """Run one episode in the session; return its report (a failed one if it broke)."""
        from baxter_dressing.tools.session import Session, SessionError
        try:
            if self.session is None:
                self.started += 1
                self.session = Session(self.unit.session / f'nodes-{self.started}',
                                       episode['profile'], 'hat', self.real_time_factor,
                                       self.cache, seed=episode['seed'],
                                       occlusion='--occlusion' in episode['extra'])
            return self.session.trial(episode['folder'], seed=episode['seed'],
                                      **trial_values(episode['extra']))
        except SessionError as error:
            self.close()
            return not_run(f'did not run: {error}')

    def close(self):
        """Stop the session's nodes."""
        if self.session is not None:
            self.session.close()
            self.session = None


def run_unit(unit, cache, real_time_factor):
    """Run a unit's episodes in order; return the unit with its rows."""
    if unit.teach:
        teach_perfect_model(unit.episodes[0]['database'], unit.teach)
    unit.rows = []
    runner = SessionRunner(unit, cache, real_time_factor) if unit.session else None
    try:
        for episode in unit.episodes:
            run_one(unit, episode, runner, cache, real_time_factor)
    finally:
        if runner is not None:
            runner.close()
    return unit


def run_one(unit, episode, runner, cache, real_time_factor):
    """Run one episode of ``unit`` (in ``runner``'s session if given); add its row."""
    if runner is not None:
        report = runner.episode(episode)
    else:
        report = one_episode(episode['folder'], episode['profile'], episode['extra'],
                             episode['seed'], episode['database'], cache, real_time_factor)
    line = row(episode['experiment'], episode['case'], episode['user'], episode['trial'],
               report)
    if episode['experiment'] == 'population':
        line.update({'garment_worn': report.get('garment_worn'),
                     'reason': report['reason'], 'frames': report.get('frames'),
                     'occluded_frames': report.get('occluded_frames'),
                     **episode['group']})
        label = f'{episode["user"]} ({", ".join(episode["group"].values())}) ' \
                f'{episode["case"]}'
    else:
        label = f'{episode["experiment"]} {episode["case"]} {episode["user"]} ' \
                f'#{episode["trial"] + 1}'
    unit.rows.append(line)
    print(f'{label}: '
          f'{"dressed" if report["success"] else "FAILED " + report["reason"]}, '
          f'{report["duration"]:.1f} s, {report["interactions"]} requests', flush=True)


def _start_worker(domains):
    """Give a pool worker a ROS domain of its own for all its episodes."""
    os.environ['ROS_DOMAIN_ID'] = str(domains.get())
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.umask(PRIVATE_UMASK)
    signal.signal(signal.SIGTERM, _terminate)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops the pool


def _run_unit_in_worker(arguments):
    return arguments[0](*arguments[1:])


def domain_block(jobs):
    """
    Return ``jobs`` ROS domain ids for parallel episodes.

    From ROS_DOMAIN_ID on when it is set, else a random block within 1-101, the ids that
    are safe on Linux.
    """
    if os.environ.get('ROS_DOMAIN_ID', '').isdigit():
        first = int(os.environ['ROS_DOMAIN_ID'])
    else:
        first = random.randint(1, max(1, 102 - jobs))
    return [first + offset for offset in range(jobs)]


def run_units(units, jobs, cache, real_time_factor, runner=run_unit):
    """
    Run units, ``jobs`` at a time, each worker in its own ROS domain; return their rows.

    The rows come in the units' order whatever order they finished in.
    """
    if jobs <= 1:
        finished = [runner(unit, cache, real_time_factor) for unit in units]
    else:
        context = multiprocessing.get_context('spawn')
        domains = context.Queue()
        for domain in domain_block(jobs):
            domains.put(domain)
        pool = context.Pool(jobs, initializer=_start_worker, initargs=(domains,))
        try:
            finished = list(pool.imap_unordered(
                _run_unit_in_worker, [(runner, unit, cache, real_time_factor)
                                      for unit in units]))
            pool.close()
        except BaseException:
            pool.terminate()  # SIGTERM to the workers: each stops its episode's nodes
            raise
        finally:
            pool.join()
    keyed = []
    for unit in finished:
        order = unit.order or [unit.index] * len(unit.rows)
        keyed += [((index, position), line)
                  for position, (index, line) in enumerate(zip(order, unit.rows))]
    return [line for _, line in sorted(keyed, key=lambda item: item[0])]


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
    print_real_time_factor(rows)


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


def print_real_time_factor(rows):
    """Print the real-time factor the episodes achieved (from the start to the report)."""
    factors = [r['achieved_real_time_factor'] for r in rows
               if r.get('achieved_real_time_factor')]
    if factors:
        print(f'Real-time factor achieved per episode (start to report): median '
              f'{statistics.median(factors):.2f}, lowest {min(factors):.2f}, '
              f'{len(factors)} episodes')
    gaps = [r['longest_motion_gap'] for r in rows if r.get('longest_motion_gap')]
    if gaps:
        # The executive halts the arm when /user/motion is older than its 0.12 s.
        print(f'Longest wait between two /user/motion messages while the arm planned or '
              f'moved, per episode: median {statistics.median(gaps):.3f} s, highest '
              f'{max(gaps):.3f} s (simulated; supervision_timeout 0.12 s)')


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
              f'({simulated / wall:.2f} x real time; the wall time of whole episodes: from the '
              f"nodes' start, through their stop, to the written report)")
    print_real_time_factor(rows)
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


def write_rows(path, rows, fields):
    """Write rows as a CSV file with ``fields``."""
    with open(path, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.DictWriter(stream, fieldnames=fields, extrasaction='ignore')
        writer.writeheader()
        writer.writerows(rows)


def results_name(stem, shard):
    """Return the results file's name: results.csv, or results-shard-K-of-N.csv."""
    return f'{stem}.csv' if shard is None else f'{stem}-shard-{shard[0]}-of-{shard[1]}.csv'


def merge(paths, output):
    """Read one or more results files (shards), write them as one; return the rows."""
    rows = []
    for path in paths:
        rows += read_rows(path)
    population = any(r['experiment'] == 'population' for r in rows)
    order = {name: index for index, name in enumerate(('table1', 'learned', 'curve'))}
    rows.sort(key=lambda r: (order.get(r['experiment'], 9), r['case'], r['user'], r['trial']))
    output.mkdir(parents=True, exist_ok=True)
    if len(paths) > 1:
        name = 'population.csv' if population else 'results.csv'
        write_rows(output / name, rows, POPULATION_FIELDS if population else FIELDS)
        print(f'merged {len(rows)} episodes of {len(paths)} files into {output / name}')
    return rows, population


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
    parser.add_argument('--occlusion', action='store_true',
                        help='every episode with the simulated Kinect losing the joints '
                             'behind the arm and the garment it holds')
    parser.add_argument('--figures', action='store_true',
                        help="draw each episode's final_scene.png and episode.png (about a "
                             'second an episode; left out by default)')
    parser.add_argument('--fresh-nodes', action='store_true',
                        help="start every Table 1 trial's nodes anew (by default one case of "
                             'one person runs in nodes kept running, each trial reset)')
    parser.add_argument('--jobs', type=int, default=1, metavar='N',
                        help='episodes at once, each in its own ROS domain (default 1)')
    parser.add_argument('--shard', type=parse_shard, default=None, metavar='K/N',
                        help='run only the K-th of N shares of the episodes (an array job); '
                             'writes results-shard-K-of-N.csv')
    parser.add_argument('--from-csv', metavar='RESULTS_CSV', nargs='+',
                        help='run nothing: print the tables and write the plot into --output '
                             'from the results of an earlier run; several files (shards) are '
                             'merged into one results file first')
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error('--jobs must be at least 1')
    os.umask(PRIVATE_UMASK)
    signal.signal(signal.SIGTERM, _terminate)
    output = pathlib.Path(args.output)
    if args.from_csv:
        try:
            rows, population = merge([pathlib.Path(path) for path in args.from_csv], output)
        except (OSError, ValueError) as error:
            print(f'dressing_evaluate: {error}', file=sys.stderr)
            return 2
        if population:
            summarise_population(rows)
            plot_population(rows, output / 'population.png')
        else:
            summarise(rows)
            plot(rows, output / 'results.png')
        return 0 if all(r['success'] for r in rows) else 1
    output.mkdir(parents=True, exist_ok=True)
    cache = output / 'reachability'
    began = time.monotonic()
    units = population_units(args, output) if args.population else paper_units(args, output)
    add_switches(units, args.occlusion, args.figures)
    if args.shard:
        units = shard_of(units, args.shard)
    units = in_sessions(units, args.jobs)
    rows = run_units(units, args.jobs, cache, args.real_time_factor)
    stem = 'population' if args.population else 'results'
    path = output / results_name(stem, args.shard)
    write_rows(path, rows, POPULATION_FIELDS if args.population else FIELDS)
    if args.population:
        summarise_population(rows)
        plot_population(rows, output / f'{path.stem}.png')
    else:
        summarise(rows)
        plot(rows, output / f'{path.stem}.png')
    elapsed = time.monotonic() - began
    print(f'\n{len(rows)} episodes in {elapsed:.0f} s with {args.jobs} at once'
          f'{f", shard {args.shard[0]} of {args.shard[1]}" if args.shard else ""}; {path}, '
          f'{output / (path.stem + ".png")}')
    return 0 if all(r['success'] for r in rows) else 1


if __name__ == '__main__':
    sys.exit(main())
