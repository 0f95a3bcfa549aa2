# SPDX-License-Identifier: Apache-2.0
"""
The speech node in the person's language: German request WAVs that fit their sentences.

The node runs as its own process; the test publishes the records the executive's own
``_ask`` makes (every wording: first, again, plain, a user step) and the states it passes
through, and reads the WAVs and ``utterances.jsonl`` the node writes.
"""

import json
import shutil
import time

from baxter_dressing.caregiver.voice import check_language, expected_seconds, wav_seconds
from baxter_dressing.core.actions import MotionRequest
from baxter_dressing.core.phrasing import phrase
from baxter_dressing.core.records import encode, RequestRecord
from baxter_dressing.core.speech import CANNOT_REACH, TRY_ANOTHER_PLACE
from baxter_dressing.nodes.common import LATCHED, RELIABLE
import pytest
from ros_harness import Client, NodeProcess
from std_msgs.msg import String
from test_phrasing import asked

pytestmark = [pytest.mark.ros, pytest.mark.skipif(
    shutil.which('espeak-ng') is None, reason='espeak-ng is not installed (scripts/bootstrap.sh)')]
STEP = 'Please put your right hand through the strap I am holding.'


def requests():
    """Return the records of one episode's requests, as the executive words them."""
    return [asked(MotionRequest('forwards', 'torso', 0.29), CANNOT_REACH, False, False, False),
            asked(MotionRequest('left', 'torso', 0.12), '', False, False, False),
            asked(MotionRequest('up', 'right_arm', 0.15), TRY_ANOTHER_PLACE, False, True,
                  False),
            asked(MotionRequest('turn_left', 'torso', 25.0), '', False, False, True),
            asked(MotionRequest('forwards', 'right_arm', 0.1), STEP, True, False, False)]


def speak(tmp_path, language, records, states=('executing', 'succeeded')):
    """Run the speech node in ``language``; publish; return (utterances, log)."""
    folder = tmp_path / 'speech'
    node = NodeProcess('speech', {'language': language, 'output': 'wav',
                                  'output_directory': str(folder)}, tmp_path)
    client = Client('speech_test')
    try:
        request_out = client.node.create_publisher(String, 'user/request', RELIABLE)
        state_out = client.node.create_publisher(String, 'dressing/state', LATCHED)
        assert client.spin_until(lambda: request_out.get_subscription_count() > 0
                                 and state_out.get_subscription_count() > 0, 30), node.log()
        state_out.publish(String(data='idle'))  # the latched state at start-up: no news
        client.spin_for(0.5)
        for record in records:
            request_out.publish(String(data=encode(record)))
            client.spin_for(0.1)
        for state in states:
            state_out.publish(String(data=state))
            client.spin_for(0.3)
        manifest = folder / 'utterances.jsonl'
        expected = len(records) + len(states)

        def lines():
            if not manifest.exists():
                return []
            return [json.loads(line) for line in manifest.read_text().splitlines()]
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(lines()) < expected:
            client.spin_for(0.2)
        return lines(), folder, node.log()
    finally:
        client.close()
        node.stop()


def test_a_german_run_says_every_request_in_german_with_wavs_that_fit(tmp_path):
    """Each request's WAV says its German sentence; its length fits that sentence."""
    records = requests()
    said, folder, log = speak(tmp_path, 'de', records)
    assert [entry['kind'] for entry in said] == ['request'] * len(records) + [
        'moving', 'closing'], log
    assert 'speaking de' in log and 'no phrasing' not in log
    for entry, record in zip(said, records):
        assert entry['language'] == 'de' and entry['text'] == phrase(record, 'de')
        assert entry['text'] != record.text
        seconds = wav_seconds(folder / entry['file'])
        assert seconds == pytest.approx(entry['seconds'], abs=0.01)
        ratio = seconds / expected_seconds(entry['text'], 150, 'de')
        assert 0.5 < ratio < 1.6, (entry, seconds)
    assert said[0]['text'] == ('Von hier aus erreiche ich Sie nicht. Bitte kommen Sie '
                               '0,29 Meter n\u00e4her zu mir.')
    assert said[2]['text'].startswith('Ich frage noch einmal. Bitte heben Sie Ihren rechten')
    assert said[3]['text'].startswith('Ich sage es anders.')
    assert said[4]['text'].startswith('Bitte stecken Sie Ihre rechte Hand')
    assert [entry['text'] for entry in said[-2:]] == ['Ich bewege mich jetzt.', 'Fertig.']
    # A long request takes longer to say than a short one.
    assert said[0]['seconds'] > said[1]['seconds'] > said[-1]['seconds']


def test_a_record_that_cannot_be_phrased_is_said_in_its_own_english_words(tmp_path):
    """A text its fields do not make is not guessed at: it is said as it is, in English."""
    forged = RequestRecord('other-r1', 'up', 'torso', 0.1, 'Please stand on one leg.', '')
    said, _, log = speak(tmp_path, 'de', [forged], states=())
    assert [(entry['text'], entry['language']) for entry in said] == [
        ('Please stand on one leg.', 'en')], log
    assert 'cannot be phrased in de' in log


def test_a_language_without_phrasing_falls_back_to_english_and_says_so_once(tmp_path):
    """Italian has a voice but no phrasing: one log line at start-up, then English."""
    try:
        check_language('it')
    except Exception:  # noqa: B902 (no Italian voice: nothing to test)
        pytest.skip('espeak-ng has no Italian voice')
    records = requests()[:2]
    said, _, log = speak(tmp_path, 'it', records, states=('executing',))
    assert log.count('no phrasing of requests') == 1, log
    assert "no phrasing of requests in 'it'" in log and 'said in English' in log
    assert [(entry['text'], entry['language']) for entry in said] == [
        (records[0].text, 'en'), (records[1].text, 'en'), ('I am going to move now.', 'en')]
