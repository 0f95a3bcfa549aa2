# SPDX-License-Identifier: Apache-2.0
"""The robot's voice: espeak-ng WAVs whose length fits the sentence, in the person's language."""

import json
import shutil

from baxter_dressing.caregiver.voice import (
    announcement, check_language, expected_seconds, SpeechError, spoken_words, synthesize,
    Voice, wav_seconds)
import pytest

pytestmark = pytest.mark.skipif(shutil.which('espeak-ng') is None,
                                reason='espeak-ng is not installed (scripts/bootstrap.sh)')


def test_spoken_words_read_numbers_and_metres_out():
    """0.29 m is read "zero point two nine metres"."""
    assert spoken_words('Please move 0.29 m closer to me.') == [
        'Please', 'move', '0', 'point', 'two', 'nine', 'metres', 'closer', 'to', 'me']


def test_spoken_words_of_a_decimal_comma():
    """German reads the digits after the comma one by one, French and Spanish as a number."""
    assert spoken_words('Bitte kommen Sie 0,29 Meter n\u00e4her.', 'de') == [
        'Bitte', 'kommen', 'Sie', '0', 'Komma', 'two', 'nine', 'Meter', 'n\u00e4her']
    assert spoken_words('de 0,29 m\u00e8tre, vers moi.', 'fr-FR') == [
        'de', '0', 'virgule', '29', 'm\u00e8tre', 'vers', 'moi']
    assert spoken_words('gire 25 grados', 'es') == ['gire', '25', 'grados']


def test_a_german_request_wav_fits_its_sentence(tmp_path):
    """A request said in German takes as long as its German words."""
    text = ('Von hier aus erreiche ich Sie nicht. Bitte kommen Sie 0,29 Meter '
            'n\u00e4her zu mir.')
    seconds = synthesize(text, tmp_path / 'de.wav', 'de')
    assert 0.5 < seconds / expected_seconds(text, 150, 'de') < 1.6, seconds


def test_announcements_in_the_persons_language():
    """Moving, holding still and the end; German and French when asked, English otherwise."""
    assert announcement('executing', 'en') == ('moving', 'I am going to move now.')
    assert announcement('waiting_for_still', 'de') == ('hold_still', 'Bitte halten Sie still.')
    assert announcement('succeeded', 'fr-fr')[1].startswith('C')
    assert announcement('succeeded', 'fi') == ('closing', 'All done.')
    assert announcement('planning', 'en') is None
    assert check_language('de') == 'de'
    with pytest.raises(SpeechError, match='no voice'):
        check_language('klingon')


def test_a_wav_fits_its_sentence(tmp_path):
    """A long request takes several seconds, a short announcement about one."""
    long_text = "I can't reach you from here. Please move 0.29 m closer to me."
    long_seconds = synthesize(long_text, tmp_path / 'long.wav')
    short_seconds = synthesize('All done.', tmp_path / 'short.wav')
    assert long_seconds == pytest.approx(wav_seconds(tmp_path / 'long.wav'))
    for text, seconds in ((long_text, long_seconds), ('All done.', short_seconds)):
        assert 0.5 < seconds / expected_seconds(text) < 1.6, (text, seconds)
    assert long_seconds > 3 * short_seconds


def test_voice_writes_numbered_private_wavs_and_a_manifest(tmp_path):
    """Utterances in order, each a 0600 WAV, each a line of utterances.jsonl."""
    errors = []
    voice = Voice('en', 150, tmp_path / 'speech', on_error=errors.append)
    voice.say('Please hold still.', 'hold_still')
    voice.say('Please move 0.10 m to your right.', 'request')
    voice.close(timeout=30)
    assert not errors
    lines = [json.loads(line) for line in
             (tmp_path / 'speech' / 'utterances.jsonl').read_text().splitlines()]
    assert [(line['file'], line['kind']) for line in lines] == [
        ('001-hold_still.wav', 'hold_still'), ('002-request.wav', 'request')]
    for line in lines:
        path = tmp_path / 'speech' / line['file']
        assert (path.stat().st_mode & 0o777) == 0o600
        assert wav_seconds(path) == pytest.approx(line['seconds'], abs=0.01)
