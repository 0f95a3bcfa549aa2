# SPDX-License-Identifier: Apache-2.0
"""
The robot's voice: espeak-ng (Debian's package) speaks, or writes WAVs where nothing plays.

No rclpy here. ``Voice`` takes sentences from any thread and says them one after another
on a worker thread, so a node's callback never waits for the synthesizer. Where there is
no audio device (simulation, CI) each utterance becomes ``NNN-kind.wav`` in the output
folder, and a line ``{"file", "text", "kind", "seconds", "language"}`` is appended to its
``utterances.jsonl``, the list the episode report gives.
"""

import glob
import json
import os
import pathlib
import queue
import re
import shutil
import subprocess
import threading
import wave

from baxter_dressing.core.phrasing import base_language
from baxter_dressing.storage.private_files import private_directory

ESPEAK = 'espeak-ng'
SYNTHESIS_TIMEOUT = 20.0  # s for one sentence
# The few announcements a person needs, per state of /dressing/state, in a few languages
# (requests are said in the same languages by core/phrasing.py).
ANNOUNCEMENTS = {
    'executing': ('moving', {'en': 'I am going to move now.',
                             'de': 'Ich bewege mich jetzt.',
                             'fr': 'Je vais bouger maintenant.',
                             'es': 'Ahora me voy a mover.'}),
    'waiting_for_still': ('hold_still', {'en': 'Please hold still.',
                                         'de': 'Bitte halten Sie still.',
                                         'fr': 'Ne bougez pas, s\u2019il vous pla\u00eet.',
                                         'es': 'Por favor, no se mueva.'}),
    'succeeded': ('closing', {'en': 'All done.', 'de': 'Fertig.', 'fr': 'C\u2019est fini.',
                              'es': 'Listo.'}),
}


class SpeechError(RuntimeError):
    """espeak-ng is missing or failed; the message says what to do."""


def announcement(state, language):
    """Return (kind, sentence) to say when the episode enters ``state``, or None."""
    if state not in ANNOUNCEMENTS:
        return None
    kind, sentences = ANNOUNCEMENTS[state]
    return kind, sentences.get(base_language(language), sentences['en'])


_DIGITS = ('zero', 'one', 'two', 'three', 'four', 'five', 'six', 'seven', 'eight', 'nine')
_DECIMAL_POINT = {'en': 'point', 'de': 'Komma', 'fr': 'virgule', 'es': 'coma'}


def spoken_words(text, language='en'):
    """
    Return the words of ``text`` as espeak-ng reads them out: ``0.29 m`` is six words.

    In English a decimal number is read digit by digit after the point ("zero point two
    nine"), a lone ``m`` as "metres". German, French and Spanish write a decimal comma;
    German reads the digits after it one by one ("null Komma zwei neun"), French and
    Spanish as one number ("zéro virgule vingt-neuf"). For judging a WAV's length against
    its sentence.
    """
    language = base_language(language)
    point = _DECIMAL_POINT.get(language, 'point')
    if language != 'en':
        text = re.sub(r'(?<=[0-9]),(?=[0-9])', '.', text)
    words = []
    for word in text.replace(',', ' ').split():
        token = word.strip('.!?:;')
        if token.replace('.', '', 1).isdigit():
            whole, _, fraction = token.partition('.')
            if language in ('fr', 'es'):
                digits = [fraction] if fraction else []
            else:
                digits = [_DIGITS[int(d)] for d in fraction]
            words += [whole] + ([point] + digits if fraction else [])
        elif token:
            words.append('metres' if token == 'm' and language == 'en' else token)
    return words


def expected_seconds(text, words_per_minute=150, language='en'):
    """Return about how long espeak-ng takes to say ``text`` (in ``language``) at that rate."""
    return len(spoken_words(text, language)) * 60.0 / words_per_minute


def audio_device_present():
    """Return True when ALSA has a playback device and aplay is installed."""
    return bool(glob.glob('/dev/snd/pcmC*D*p')) and shutil.which('aplay') is not None


def check_language(language):
    """Return ``language`` if espeak-ng has that voice; raise SpeechError otherwise."""
    if shutil.which(ESPEAK) is None:
        raise SpeechError(f'{ESPEAK} is not installed: apt-get install espeak-ng')
    # espeak-ng falls back to its default voice for a name it does not know, silently;
    # --voices=<language> lists the voices of a language (only a header when it has none).
    listed = subprocess.run([ESPEAK, f'--voices={language}'], capture_output=True,
                            text=True, timeout=SYNTHESIS_TIMEOUT).stdout.strip().splitlines()
    if not language or len(listed) < 2:
        raise SpeechError(f'espeak-ng has no voice {language!r} (espeak-ng --voices lists '
                          f'them)')
    return language


def synthesize(text, path, language='en', words_per_minute=150):
    """Write ``text`` spoken as a WAV at ``path``; return its length in seconds."""
    command = [ESPEAK, '-v', language, '-s', str(int(words_per_minute)), '-w', str(path),
               '--', text]
    try:
        completed = subprocess.run(command, capture_output=True, text=True,
                                   timeout=SYNTHESIS_TIMEOUT)
    except (OSError, subprocess.TimeoutExpired) as error:
        raise SpeechError(f'{ESPEAK} failed: {error}') from None
    if completed.returncode != 0 or not pathlib.Path(path).is_file():
        raise SpeechError(f'{ESPEAK} failed ({completed.returncode}): '
                          f'{completed.stderr.strip()[:200]}')
    return wav_seconds(path)


def wav_seconds(path):
    """Return the length of a WAV file in seconds."""
    with wave.open(str(path), 'rb') as audio:
        return audio.getnframes() / float(audio.getframerate())


def play(text, language='en', words_per_minute=150):
    """Speak ``text`` on the audio device (blocks until said)."""
    try:
        subprocess.run([ESPEAK, '-v', language, '-s', str(int(words_per_minute)), '--', text],
                       capture_output=True, timeout=SYNTHESIS_TIMEOUT + 60.0, check=True)
    except (OSError, subprocess.SubprocessError) as error:
        raise SpeechError(f'{ESPEAK} failed: {error}') from None


class Voice:
    """Say sentences in order on a worker thread: on the audio device or as WAV files."""

    def __init__(self, language, words_per_minute, folder=None, on_error=None):
        """Play on the audio device when ``folder`` is None, else write WAVs into it."""
        self.language = language
        self.words_per_minute = words_per_minute
        self.folder = private_directory(folder) if folder is not None else None
        self.on_error = on_error or (lambda text: None)
        self.count = len(list(self.folder.glob('*.wav'))) if self.folder else 0
        self.said = []  # entries of the manifest, in order
        self._queue = queue.Queue()
        self._thread = threading.Thread(target=self._work, name='voice', daemon=True)
        self._thread.start()

    def say(self, text, kind, language=None):
        """
        Queue one utterance (``kind``: request, moving, hold_still, closing).

        ``language`` names the voice of this utterance when it is not the Voice's own (an
        English sentence that could not be said in the person's language).
        """
        self._queue.put((text, kind, language or self.language))

    def close(self, timeout=5.0):
        """Finish what is queued (within ``timeout``) and stop the worker."""
        self._queue.put(None)
        self._thread.join(timeout)

    def _work(self):
        while True:
            item = self._queue.get()
            if item is None:
                return
            text, kind, language = item
            try:
                self._say(text, kind, language)
            except (SpeechError, OSError, wave.Error) as error:
                self.on_error(f'could not say {text[:60]!r}: {error}')

    def _say(self, text, kind, language):
        if self.folder is None:
            play(text, language, self.words_per_minute)
            self.said.append({'text': text, 'kind': kind, 'language': language})
            return
        self.count += 1
        name = f'{self.count:03d}-{kind}.wav'
        path = self.folder / name
        old_umask = os.umask(0o077)
        try:
            seconds = synthesize(text, path, language, self.words_per_minute)
        finally:
            os.umask(old_umask)
        entry = {'file': name, 'text': text, 'kind': kind, 'seconds': round(seconds, 3),
                 'language': language}
        self.said.append(entry)
        with open(self.folder / 'utterances.jsonl', 'a', encoding='utf-8') as manifest:
            manifest.write(json.dumps(entry) + '\n')
