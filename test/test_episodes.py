# SPDX-License-Identifier: Apache-2.0
"""
Whole dressing episodes: every node its own process, over DDS, under simulated time.

The paper's cases A-D (section 4.1) with the simulated people, and the safety behaviours:
a person moving while the arm moves, a person lost from tracking, a person who never answers.
"""

import json
import pathlib
import re
import subprocess
import sys

from baxter_dressing.caregiver.voice import expected_seconds, wav_seconds
from baxter_dressing.storage.constraint_store import ConstraintStore
import pytest
import yaml

pytestmark = pytest.mark.ros
ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope='module')
def maps(tmp_path_factory):
    """One reachability cache for the module: each person's map is built once."""
    return tmp_path_factory.mktemp('reachability')


def episode(tmp_path, maps, *arguments, timeout=240):
    """Run dressing_episode; return (exit code, report dict or None, output folder)."""
    output = tmp_path / 'episode'
    command = [sys.executable, '-m', 'baxter_dressing.tools.episode', '--output', str(output),
               '--reachability-cache', str(maps), '--quiet', '--timeout', str(timeout - 30),
               '--no-web', *arguments]  # the page has its own tests (test_caregiver_page)
    completed = subprocess.run(command, cwd=ROOT, capture_output=True, text=True,
                               timeout=timeout)
    report_path = output / 'report.json'
    report = json.loads(report_path.read_text()) if report_path.exists() else None
    assert report is not None or completed.returncode == 2, completed.stdout + completed.stderr
    return completed.returncode, report, output


def profile(tmp_path, **changes):
    """Write a 1.62 m standing profile with ``changes``; return its path."""
    data = yaml.safe_load((ROOT / 'config/users/standing_162.yaml').read_text())
    data.update(changes)
    path = tmp_path / 'person.yaml'
    path.write_text(yaml.safe_dump(data))
    return str(path)


def assert_dressed_without_contact(code, report, output):
    """Check the hat rests on the head, no link but the hand came near the body, files written."""
    assert code == 0 and report['success'], report
    assert report['hat_on_head'] is True
    assert 'touched' not in report['reason'], report['reason']
    assert report['min_arm_body_distance'] is not None
    assert report['min_arm_body_distance'] > 0.0, report['min_arm_body_distance']
    assert (output / 'episode.png').stat().st_size > 10000
    assert (output / 'final_scene.png').stat().st_size > 10000


def learned(output, user):
    """Return the constraints stored for ``user``."""
    with ConstraintStore(output / 'constraints.db', read_only=True) as store:
        return {c.key: c for c in store.constraints(user)}


def test_case_a_starts_feasible(tmp_path, maps):
    """A: the person is in reach; the hat goes on without a single request."""
    code, report, output = episode(tmp_path, maps, '--profile', 'standing_162',
                                   '--start', '0.9,0.0', '--limits', 'none')
    assert_dressed_without_contact(code, report, output)
    assert report['interactions'] == 0


def test_case_b_repositioned(tmp_path, maps):
    """B: out of reach, no limitation: asked to come closer, then dressed."""
    code, report, output = episode(tmp_path, maps, '--profile', 'standing_162',
                                   '--limits', 'none')
    assert_dressed_without_contact(code, report, output)
    assert report['interactions'] >= 1 and report['failed_requests'] == 0, report['transcript']
    assert_every_request_was_spoken(report, output)


def assert_every_request_was_spoken(report, output):
    """Each request of the transcript has its WAV, listed in the report, of a fitting length."""
    requests = [match.group(1) for match in (
        re.fullmatch(r'Request [0-9]+: "(.*)"', line) for line in report['transcript'])
        if match]
    assert requests, report['transcript']
    spoken = [entry for entry in report['speech'] if entry['kind'] == 'request']
    assert [entry['text'] for entry in spoken] == requests
    assert {'moving', 'closing'} <= {entry['kind'] for entry in report['speech']}
    for entry in report['speech']:
        seconds = wav_seconds(output / entry['file'])
        assert seconds == pytest.approx(entry['seconds'], abs=0.01)
        ratio = seconds / expected_seconds(entry['text'])
        assert 0.5 < ratio < 1.6, (entry, seconds)


TRUTH = {('head', 'x', '>'): 0.9, ('head', 'y', '>'): -0.2}
SEEDS = range(1, 6)


def discover(tmp_path, maps, limits, database=None):
    """
    Run the 1.62 m user with the paper's uniform sampling until a request fails.

    Seed after seed, until the robot asks for the impossible; return that run.
    """
    for seed in SEEDS:
        arguments = ['--profile', 'standing_162', '--limits', limits, '--strategy',
                     'uniform', '--seed', str(seed)]
        if database:
            arguments += ['--database', database]
        code, report, output = episode(tmp_path / f'seed{seed}', maps, *arguments)
        assert_dressed_without_contact(code, report, output)
        if report['failed_requests']:
            return report, output
    pytest.fail(f'no seed of {list(SEEDS)} asked for a pose beyond {limits}')


def assert_learned_truly(output):
    """Every head constraint in the knowledge base is one the person has, to 3 cm."""
    head = {k: c for k, c in learned(output, 'standing_162').items() if k[0] == 'head'}
    assert head
    for key, constraint in head.items():
        assert constraint.value == pytest.approx(TRUTH[key], abs=0.03)
    return head


def test_case_c_discovers_head_x(tmp_path, maps):
    """C: head.x > 0.9 is hidden; sampling as the paper does, the robot finds it."""
    _, output = discover(tmp_path, maps, 'head.x > 0.9')
    assert ('head', 'x', '>') in assert_learned_truly(output)


def test_wheelchair_user_is_dressed(tmp_path, maps):
    """The seated 1.75 m user with both limitations: dressed, and nothing false learned."""
    code, report, output = episode(tmp_path, maps, '--profile', 'wheelchair_175')
    assert_dressed_without_contact(code, report, output)
    for key, constraint in learned(output, 'wheelchair_175').items():
        if key[0] == 'head':
            assert constraint.value == pytest.approx(TRUTH[key], abs=0.03)


def test_a_tracker_that_never_reports_the_legs_dresses_the_seated_user(tmp_path, maps):
    """An upper-body tracker: vision places the legs, and the seated user is dressed."""
    legs = 'left_knee,left_foot,right_knee,right_foot'
    code, report, output = episode(tmp_path, maps, '--profile', 'wheelchair_175',
                                   '--limits', 'none', '--untracked-joints', legs)
    assert_dressed_without_contact(code, report, output)
    assert 'never seen by the camera: left_knee, left_foot, right_knee, right_foot' in (
        output / 'logs' / 'vision.log').read_text()


def test_case_d_two_limitations(tmp_path, maps):
    """D: head.x > 0.9 and head.y > -0.2; what is learned is true, and the hat goes on."""
    _, output = discover(tmp_path, maps, 'head.x > 0.9; head.y > -0.2')
    assert_learned_truly(output)


def test_second_episode_learns_from_the_first(tmp_path, maps):
    """The same person again on the same database: no request fails the second time."""
    database = str(tmp_path / 'kb.db')
    first, _ = discover(tmp_path, maps, 'head.x > 0.9', database)
    code, second, output = episode(tmp_path / 'again', maps, '--profile', 'standing_162',
                                   '--limits', 'head.x > 0.9', '--strategy', 'uniform',
                                   '--database', database)
    assert_dressed_without_contact(code, second, output)
    assert second['failed_requests'] < first['failed_requests']


def test_person_moving_while_the_arm_moves(tmp_path, maps):
    """Spontaneous moves during the motion: the arm halts, replans and still dresses."""
    moves = [{'at': at, 'action': action, 'body_part': 'torso', 'amount': 0.06}
             for at, action in ((1.0, 'right'), (5.0, 'left'))]
    person = profile(tmp_path, start=[0.9, 0.0], spontaneous=moves,
                     spontaneous_from='arm_motion')
    code, report, output = episode(tmp_path, maps, '--profile', person, '--user-id', 'restless')
    assert_dressed_without_contact(code, report, output)
    assert report['pauses'] >= 1 and report['replans'] >= 1


def test_person_lost_from_tracking(tmp_path, maps):
    """Tracking lost during the motion: the arm halts; once seen still again, it finishes."""
    code, report, output = episode(tmp_path, maps, '--profile', 'standing_162',
                                   '--start', '0.9,0.0', '--limits', 'none',
                                   '--tracking-loss-after-motion', '1.0')
    assert_dressed_without_contact(code, report, output)
    # Which hears of it first decides how it is counted: the executive (a pause) or the
    # arm, halting by itself on /user/motion (a trajectory stopped, planned again).
    assert report['pauses'] + report['replans'] >= 1, report['transcript']
    assert any('lost' in line for line in report['transcript']), report['transcript']


def test_person_who_never_responds(tmp_path, maps):
    """No answer to requests: the episode ends, with the reason, long before the timeout."""
    person = profile(tmp_path, responds=False)
    code, report, output = episode(tmp_path, maps, '--profile', person, '--user-id', 'silent',
                                   '--no-figures')
    assert code == 1 and not report['success']
    assert 'did not respond' in report['reason']
    assert report['unanswered_requests'] == 2
    assert not list(output.glob('*.png'))  # --no-figures: the report without the pictures


def assert_recording_reads_back(path):
    """Check the episode's MCAP has the package's topics, each decoded from its schema."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        topics = {channel.topic for channel in reader.get_summary().channels.values()}
        for topic in ('/skeleton', '/user/motion', '/dressing/episode', '/robot_description',
                      '/sim/markers', '/robot/joint_states', '/user/occlusion'):
            assert topic in topics, (topic, sorted(topics))
        last = {}
        for _, channel, _, message in reader.iter_decoded_messages():
            last[channel.topic] = message
    assert len(last['/skeleton'].poses) == 15
    assert '<robot' in last['/robot_description'].data
    assert 'baxter_dressing/episode_report/1' in last['/dressing/episode'].data
    assert {m.ns for m in last['/sim/markers'].markers} >= {'robot_arm', 'person'}


def test_everything_written_about_the_person_is_private(tmp_path, maps):
    """Report, pictures, logs, database, outbox, recording are 0600; their folders 0700."""
    import os
    import stat
    code, report, output = episode(tmp_path, maps, '--profile', 'standing_162',
                                   '--start', '0.9,0.0', '--limits', 'none', '--record')
    assert code == 0, report
    assert report['recording'] == str(output / 'episode.mcap')
    assert_recording_reads_back(output / 'episode.mcap')
    assert report['frames'] > 100 and 0 <= report['occluded_frames'] <= report['frames']
    for path in [output, *output.rglob('*')]:
        expected = 0o700 if path.is_dir() else 0o600
        assert stat.S_IMODE(os.stat(path).st_mode) == expected, path
    cached = list(maps.glob('*.json'))
    assert cached and all(stat.S_IMODE(os.stat(p).st_mode) == 0o600 for p in cached)


def test_a_node_that_cannot_start_ends_the_bringup_with_the_reason(tmp_path, maps):
    """A profile that does not exist: skeleton_publisher exits 2, and so does the bringup."""
    output = tmp_path / 'episode'
    completed = subprocess.run(
        [sys.executable, '-m', 'baxter_dressing.tools.episode', '--output', str(output),
         '--reachability-cache', str(maps), '--quiet', '--no-web', '--profile',
         'nobody_at_all'],
        cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert completed.returncode == 2, completed.stdout + completed.stderr
    assert 'skeleton_publisher' in completed.stderr and 'code 2' in completed.stderr, (
        completed.stderr)
    assert 'nobody_at_all' in (output / 'logs' / 'skeleton_publisher.log').read_text()


@pytest.mark.parametrize('person', [
    {'arms': 'bent'},
    {'arms': 'hanging'},
    {'arms': 'crossed'},
    {'arms': 'bent', 'heading_degrees': 143, 'start': [1.05, -0.5]},
    {'arms': 'hanging', 'heading_degrees': 0, 'start': [1.2, 0.0]}],
    ids=['bent', 'hanging', 'crossed', 'turned', 'back to the robot'])
def test_backpack_both_straps_end_on_the_shoulders(tmp_path, maps, person):
    """
    The four-goal backpack: each hand through its strap, both straps on the shoulders.

    Whichever way the person holds their arms or is turned: the straps are held at the
    hands, on the way a step "forwards" takes them (held at the arm's centre, hanging and
    crossed arms missed the loops; held ahead in the person's own frame, a turned person's
    hand passed beside it). No link behind the gripper touches the person: held level, a
    hanging arm's hand swung on past the loop into the wrist (2 of 5 runs); the gripper now
    points down at 45 degrees, with the wrist above and behind the loop.
    """
    path = profile(tmp_path, name='backpack_person', **person)
    code, report, output = episode(tmp_path, maps, '--profile', path,
                                   '--template', 'backpack', '--limits', 'none')
    assert code == 0 and report['success'], report
    assert report['garment_worn'] is True, report
    assert report['goals_done'] == report['goals_total'] == 4
    assert report['interactions'] >= 2  # the two user steps, at least
    assert 'touched' not in report['reason'] and report['min_arm_body_distance'] > 0.0
    log = (output / 'logs' / 'arm_sim.log').read_text()
    assert 'arm touching the person' not in log
    assert 'right strap threaded' in log and 'left strap on_shoulder' in log
    if person.get('heading_degrees') == 0:  # no place on the map: asked to face the robot
        assert any(re.fullmatch(r'Request 1: "I can only reach you from the front\. Please '
                                r'turn 1[6-9][0-9] degrees to your (left|right)\."', line)
                   for line in report['transcript']), report['transcript']


def test_a_strap_is_brought_over_a_hand_that_cannot_come_forward(tmp_path, maps):
    """
    The right arm cannot come 0.10 m forward (a limit): the robot puts the strap round it.

    Stopped short with the hand outside the loop, the step is done by the robot: the
    gripper goes straight above the hand, the loop round it, and the backpack is worn.
    """
    person = profile(tmp_path, name='stiff_right_arm', start=[1.2, -0.15],
                     limits=['right_arm.x > 1.10'])
    code, report, output = episode(tmp_path, maps, '--profile', person,
                                   '--template', 'backpack')
    assert code == 0 and report['success'], report
    assert report['garment_worn'] is True, report
    transcript = '\n'.join(report['transcript'])
    assert 'I will bring the strap over the right hand' in transcript, transcript
    assert 'The strap is over the right hand' in transcript, transcript
    assert 'arm touching the person' not in (output / 'logs' / 'arm_sim.log').read_text()


def test_an_episode_with_the_standard_executor_dresses(tmp_path, maps, monkeypatch):
    """BAXTER_DRESSING_EXECUTOR=single (rclpy's SingleThreadedExecutor): the hat goes on."""
    monkeypatch.setenv('BAXTER_DRESSING_EXECUTOR', 'single')
    code, report, output = episode(tmp_path, maps, '--profile', 'standing_162',
                                   '--start', '0.9,0.0', '--limits', 'none')
    assert_dressed_without_contact(code, report, output)
    # The world never runs faster than asked (a late tick's remainder is the only slack).
    assert 0.0 < report['achieved_real_time_factor'] <= report['asked_real_time_factor'] * 1.05


def test_an_arm_held_out_since_the_map_is_mapped_again_and_asked_back(tmp_path, maps):
    """
    The person reaches out with the right arm as the backpack begins, and keeps it there.

    The strap goal at that hand is out of reach at every place of the map made for the arm
    as it was (population person_016 and person_095: "gave up after 12 requests"). The map
    is asked again for the person as now seen. Held out that far the arm is in the way of
    nearly every approach: the new map has a place or two (the person is dressed there), or
    none (the person is asked to bring the arm back, and dressed on the old map), as the
    camera's noise has it.
    """
    reaching_out = [{'at': 0.5, 'action': 'forwards', 'body_part': 'right_arm', 'amount': 0.25}]
    person = profile(tmp_path, name='reaches_out', start=[1.5, 0.0], spontaneous=reaching_out,
                     spontaneous_from='episode')
    code, report, output = episode(tmp_path, maps, '--profile', person,
                                   '--template', 'backpack', '--limits', 'none')
    transcript = '\n'.join(report['transcript'])
    assert code == 0 and report['success'] and report['garment_worn'] is True, transcript
    assert 'from where it was when I mapped where I can reach: mapping again' in transcript
    assert ('Your arm is in my way. Please move your right arm' in transcript
            or 'Mapped again: ' in transcript), transcript
    log = (output / 'logs' / 'executive.log').read_text()
    assert 'asking arm_planner for the reachability map again: the right hand moved' in log
    assert 'arm touching the person' not in (output / 'logs' / 'arm_sim.log').read_text()
