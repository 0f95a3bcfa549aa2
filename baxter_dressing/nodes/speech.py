# SPDX-License-Identifier: Apache-2.0
"""
speech: every request, and the few announcements a person needs, said aloud (espeak-ng).

Each request on /user/request is said in the person's language (parameter ``language``:
en, de, fr or es, phrased by baxter_dressing.core.phrasing; in English, the words the
screen shows); on /dressing/state entering ``executing`` it says "I am going to move now.",
entering ``waiting_for_still`` "Please hold still." and entering ``succeeded`` "All done.",
in that language too. A language espeak-ng speaks but that has no phrasing falls back to
English (said so once at start-up); a request that cannot be phrased (its text is not what
its fields say) is said in its own English words, with a warning. Where there is no audio
device (simulation, CI) every utterance is written as a WAV in ``output_directory`` and
listed, with the sentence actually said, in its ``utterances.jsonl``. The synthesizer runs
on a worker thread (baxter_dressing.caregiver.voice), never in a callback.
"""

import pathlib

from baxter_dressing.caregiver.voice import (
    announcement, audio_device_present, check_language, SpeechError, Voice)
from baxter_dressing.core.phrasing import base_language, has_phrasing, LANGUAGES, phrase
from baxter_dressing.core.records import decode, RecordError, RequestRecord
from baxter_dressing.nodes.common import (
    declare, GuardedNode, LATCHED, RateLimitedLog, RELIABLE, run, StartupError)
from baxter_dressing.storage.constraint_store import default_database_path
from diagnostic_msgs.msg import DiagnosticStatus
from std_msgs.msg import String


class SpeechNode(GuardedNode):
    """Say requests and announcements."""

    NODE_NAME = 'speech'

    def __init__(self):
        """Check espeak-ng and the voice, choose the audio device or WAVs, subscribe."""
        super().__init__(self.NODE_NAME)
        language = declare(self, 'language', 'en',
                           'espeak-ng voice in the language of the person (en, de, fr, ...)')
        output = declare(self, 'output', 'auto',
                         'auto: the audio device if there is one, else WAV files; wav; audio',
                         choices=('auto', 'wav', 'audio'))
        folder = declare(self, 'output_directory', '',
                         'Folder of the WAV files; empty: $ROS_HOME/baxter_dressing/speech')
        words_per_minute = declare(self, 'words_per_minute', 150, 'Speaking rate',
                                   low=80, high=450)
        try:
            check_language(language)
        except (SpeechError, OSError) as error:
            raise StartupError(f'speech not started: {error}') from None
        if not has_phrasing(language):
            self.get_logger().warning(
                f'no phrasing of requests in {language!r} (there is for '
                f'{", ".join(LANGUAGES)}): requests and announcements are said in English '
                f'(voice en)')
            language = 'en'
        self.language = base_language(language)
        to_wav = output == 'wav' or (output == 'auto' and not audio_device_present())
        folder = pathlib.Path(folder) if folder else default_database_path().parent / 'speech'
        self._complaints = RateLimitedLog(self.get_logger())
        self.voice = Voice(language, words_per_minute, folder if to_wav else None,
                           on_error=lambda text: self._complaints.error('voice', text))
        self.state = None
        self.create_subscription(String, 'user/request', self.on_request, RELIABLE)
        self.create_subscription(String, 'dressing/state', self.on_state, LATCHED)
        self.get_logger().info(f'speaking {language} ' + (f'into WAV files in {folder}'
                                                          if to_wav else 'aloud'))

    def destroy_node(self):
        """Finish what is being said, then stop."""
        voice = getattr(self, 'voice', None)
        if voice is not None:
            voice.close()
        return super().destroy_node()

    def diagnostics(self):
        """Return how much was said."""
        return DiagnosticStatus.OK, f'{len(self.voice.said)} utterances', {
            'language': self.voice.language,
            'output': str(self.voice.folder) if self.voice.folder else 'audio device'}

    def on_request(self, message):
        """Say a request in the person's language."""
        try:
            record = decode(message.data, RequestRecord)
        except RecordError as error:
            self._complaints.warn('request', f'dropped a request: {error}')
            return
        text = phrase(record, self.language)
        if text is None and record.text:
            self._complaints.warn('phrasing', f'request {record.id} said in its own English '
                                              f'words: it cannot be phrased in {self.language}')
            self.voice.say(record.text, 'request', None if self.language == 'en' else 'en')
        elif text:
            self.voice.say(text, 'request')

    def on_state(self, message):
        """Announce moving, holding still and the end, once per change of state."""
        state = message.data[:40]
        previous, self.state = self.state, state
        if previous is None or state == previous:
            return  # the latched state at start-up is no news
        said = announcement(state, self.voice.language)
        if said is not None:
            self.voice.say(said[1], said[0])


def main(args=None):
    """Run the speech node."""
    run(SpeechNode, args)


if __name__ == '__main__':
    main()
