# SPDX-License-Identifier: Apache-2.0
"""Requests said in the person's language (core/phrasing.py), without ROS."""

import pathlib

from baxter_dressing.core.actions import ACTIONS, MotionRequest, ROTATIONS
from baxter_dressing.core.executive import AskUser, Executive
from baxter_dressing.core.phrasing import (
    amount_text, base_language, has_phrasing, KNOWN_SENTENCES, LANGUAGES, phrase, shown_text)
from baxter_dressing.core.records import decode, encode, RequestRecord
from baxter_dressing.core.speech import (
    ASK_AGAIN, CANNOT_REACH, SAY_DIFFERENTLY, TRY_ANOTHER_PLACE)
from baxter_dressing.core.templates import load_template
from helpers import person_parts
import pytest
from test_misunderstanding import Misunderstands

ROOT = pathlib.Path(__file__).resolve().parents[1]
PARTS = ('head', 'torso', 'left_arm', 'right_arm')
# (reason, is_step, again, plain) of each way the executive's _ask words a request.
VARIANTS = {
    'first': (CANNOT_REACH, False, False, False),
    'first, another place': (TRY_ANOTHER_PLACE, False, False, False),
    'first, no reason': ('', False, False, False),
    'again': (CANNOT_REACH, False, True, False),
    'plain': (TRY_ANOTHER_PLACE, False, False, True),
    'step': ('Please put your right hand through the strap I am holding.', True, False,
             False),
    'step again': ('Please put your left hand through the strap I am holding.', True, True,
                   False),
    'step plain': ('Please put your left hand through the strap I am holding.', True, True,
                   True),
}


def requests():
    """Yield every action on every body part that may be asked, at a few amounts."""
    for action in ACTIONS:
        for part in PARTS:
            if action in ROTATIONS and part not in ('head', 'torso'):
                continue
            for amount in ((1.0, 25.0, 90.0) if action in ROTATIONS else (0.05, 0.3, 1.0)):
                yield MotionRequest(action, part, amount)


def asked(request, reason, is_step, again, plain):
    """Return the RequestRecord the executive's own _ask publishes for ``request``."""
    executive = Executive()
    executive.parts = person_parts(1.2, 0.0)
    executive.clock = 0.0
    executive.episode_id = 'e1'
    executive.plain_words = plain
    commands = []
    executive._ask(commands, request, reason, is_step, again)
    record = next(command.request for command in commands if isinstance(command, AskUser))
    return decode(encode(record), RequestRecord)  # as the speech node receives it


@pytest.mark.parametrize('variant', sorted(VARIANTS))
def test_english_is_the_executives_own_sentence_for_every_action_and_variant(variant):
    """phrase(record, 'en') is word for word the text the executive put in the record."""
    reason, is_step, again, plain = VARIANTS[variant]
    for request in requests():
        record = asked(request, reason, is_step, again, plain)
        assert phrase(record, 'en') == record.text, (variant, request)
        assert phrase(record, 'en-GB') == record.text


@pytest.mark.parametrize('language', ['de', 'fr', 'es'])
def test_every_request_and_variant_is_phrased_in_the_other_languages(language):
    """Every action, part and variant gets its own sentence, never the English one."""
    for variant, (reason, is_step, again, plain) in VARIANTS.items():
        sentences, english = set(), set()
        for request in requests():
            record = asked(request, reason, is_step, again, plain)
            text = phrase(record, language)
            assert text and text != record.text and '{' not in text, (variant, request, text)
            assert ' m ' not in text and '.' not in text[:-1].replace('. ', ''), text
            sentences.add(text)
            english.add(record.text)
        assert len(sentences) == len(english), variant  # as many different sentences


def test_german_french_and_spanish_sentences():
    """The person's own directions, polite address, decimal comma and units that agree."""
    closer = asked(MotionRequest('forwards', 'torso', 0.3), CANNOT_REACH, False, False, False)
    assert closer.text == "I can't reach you from here. Please move 0.30 m closer to me."
    assert phrase(closer, 'de') == ('Von hier aus erreiche ich Sie nicht. '
                                    'Bitte kommen Sie 0,3 Meter n\u00e4her zu mir.')
    assert phrase(closer, 'fr') == ('Je ne peux pas vous atteindre d\u2019ici. '
                                    'Veuillez vous rapprocher de moi de 0,3 m\u00e8tre.')
    assert phrase(closer, 'es-ES') == ('Desde aqu\u00ed no le alcanzo. '
                                       'Por favor, ac\u00e9rquese 0,3 metros a m\u00ed.')
    arm = asked(MotionRequest('left', 'right_arm', 0.15), '', False, True, False)
    assert phrase(arm, 'de') == ('Ich frage noch einmal. Bitte bewegen Sie Ihren rechten '
                                 'Arm 0,15 Meter zu Ihrer Linken.')
    assert phrase(arm, 'fr') == ('Je vous le redemande. Veuillez d\u00e9placer votre bras '
                                 'droit de 0,15 m\u00e8tre vers votre gauche.')
    turn = asked(MotionRequest('turn_right', 'torso', 25.0), '', False, False, True)
    assert turn.text.startswith(SAY_DIFFERENTLY)
    assert phrase(turn, 'es') == ('Se lo dir\u00e9 de otra manera. Por favor, gire su cuerpo '
                                  '25 grados, hacia su mano derecha.')
    assert phrase(turn, 'de').endswith('um 25 Grad, in Richtung Ihrer rechten Hand.')
    step = asked(MotionRequest('forwards', 'right_arm', 0.1),
                 'Please put your right hand through the strap I am holding.', True, False,
                 False)
    assert phrase(step, 'de') == ('Bitte stecken Sie Ihre rechte Hand durch den Riemen, den '
                                  'ich halte.')


def test_amounts_agree_with_their_units():
    """German units do not change; French singular below 2; Spanish singular for 1 only."""
    assert amount_text(1.0, 'm', 'de') == '1 Meter' and amount_text(0.3, 'm', 'de') == '0,3 Meter'
    assert amount_text(0.29, 'm', 'de') == '0,29 Meter'
    assert amount_text(1.5, 'm', 'fr') == '1,5 m\u00e8tre'
    assert amount_text(2.0, 'm', 'fr') == '2 m\u00e8tres'
    assert amount_text(1.0, 'degrees', 'fr') == '1 degr\u00e9'
    assert amount_text(25.0, 'degrees', 'fr') == '25 degr\u00e9s'
    assert amount_text(1.0, 'm', 'es') == '1 metro' and amount_text(0.5, 'm', 'es') == '0,5 metros'
    assert amount_text(1.0, 'degrees', 'es') == '1 grado'
    assert amount_text(30.0, 'degrees', 'de') == '30 Grad'
    with pytest.raises(ValueError):
        amount_text(1.0, 'feet', 'de')


def test_what_cannot_be_phrased_gives_none():
    """A text its fields do not make, an unknown reason or step, an unknown language."""
    record = asked(MotionRequest('up', 'torso', 0.1), CANNOT_REACH, False, False, False)
    assert phrase(record, 'it') is None and not has_phrasing('it')
    assert has_phrasing('de-DE') and base_language('fr_FR') == 'fr'
    forged = RequestRecord('x', 'up', 'torso', 0.1, 'Please jump.', '')
    assert phrase(forged, 'de') is None and phrase(forged, 'en') is None
    odd = asked(MotionRequest('up', 'torso', 0.1), 'The sun is in my eyes.', False, False,
                False)
    assert phrase(odd, 'en') == odd.text and phrase(odd, 'de') is None
    step = asked(MotionRequest('up', 'left_arm', 0.1), 'Please wave.', True, False, False)
    assert phrase(step, 'en') == 'Please wave.' and phrase(step, 'fr') is None


def test_the_executives_and_the_templates_sentences_are_all_known():
    """Every reason and every shipped template's user step has a sentence in each language."""
    steps = []
    for path in sorted((ROOT / 'config' / 'templates').glob('*.yaml')):
        template = load_template(path)
        steps += [goal.user_step_text for goal in template.goals if goal.user_step_text]
    assert steps
    for text in [CANNOT_REACH, TRY_ANOTHER_PLACE, ASK_AGAIN, SAY_DIFFERENTLY] + steps:
        assert set(KNOWN_SENTENCES[text]) == set(LANGUAGES) - {'en'}, text


def test_an_episode_with_a_misunderstanding_is_phrased_throughout():
    """The requests of a real (fake-world) episode, said differently once, in every language."""
    world = Misunderstands(1.5, 0.0)
    report = world.run(Executive())
    assert report.success
    records = [command.request for command in world.log if isinstance(command, AskUser)]
    assert [record.wording for record in records][:2] == ['first', 'plain']
    for record in records:
        assert phrase(record, 'en') == record.text
        for language in ('de', 'fr', 'es'):
            assert phrase(record, language) not in (None, record.text)


def test_the_screen_and_the_page_show_what_the_voice_says():
    """shown_text: the phrasing in the person's language, else the record's own words."""
    record = decode(encode(RequestRecord(
        id='r1', action='forwards', body_part='head', amount=0.3,
        text='Please move 0.30 m closer to me.')), RequestRecord)
    assert shown_text(record, 'de') == phrase(record, 'de') != record.text
    assert shown_text(record, 'en') == record.text
    assert shown_text(record, 'it') == record.text  # no phrasing: English, as the voice
    odd = decode(encode(RequestRecord(
        id='r2', action='forwards', body_part='head', amount=0.3,
        text='Something the fields do not say.')), RequestRecord)
    assert shown_text(odd, 'fr') == odd.text
