# SPDX-License-Identifier: Apache-2.0
"""
A repositioning request said in the person's language: English, German, French, Spanish.

No rclpy here. ``phrase(record, language)`` turns a ``request`` record (its action, body
part, amount, reason and ``wording``) into the sentence to say. English is the executive's
own sentence (core/speech.py), word for word; the other languages say the same thing in
their own grammar: the polite form of address (Sie, vous, usted), a decimal comma, and
units that agree with their number (``1 Meter``, ``0,3 mètre``, ``1,5 metros``,
``25 degrés``). Directions stay the person's own: "to your left" is *zu Ihrer Linken*,
*vers votre gauche*, *hacia su izquierda*.

The sentences said before or instead of a request (the reasons of core/executive.py and
the user steps of config/templates) are translated from ``KNOWN_SENTENCES``. A record this
module cannot vouch for (its text is not what its fields say, or its reason or step is not
a known sentence) gives None: the caller then says the record's own text, in English.
"""

from baxter_dressing.core.actions import MotionRequest, ROTATIONS
from baxter_dressing.core.speech import (
    ARM_IN_THE_WAY, ASK_AGAIN, CANNOT_REACH, FACE_ME, request_sentence, SAY_DIFFERENTLY,
    TRY_ANOTHER_PLACE)

LANGUAGES = ('en', 'de', 'fr', 'es')

# The sentences the executive and the shipped templates say around a request.
KNOWN_SENTENCES = {
    CANNOT_REACH: {'de': 'Von hier aus erreiche ich Sie nicht.',
                   'fr': 'Je ne peux pas vous atteindre d\u2019ici.',
                   'es': 'Desde aqu\u00ed no le alcanzo.'},
    TRY_ANOTHER_PLACE: {'de': 'Danke. Versuchen wir es an einer anderen Stelle.',
                        'fr': 'Merci. Essayons un autre endroit.',
                        'es': 'Gracias. Probemos en otro lugar.'},
    ASK_AGAIN: {'de': 'Ich frage noch einmal.', 'fr': 'Je vous le redemande.',
                'es': 'Se lo pido otra vez.'},
    SAY_DIFFERENTLY: {'de': 'Ich sage es anders.', 'fr': 'Je vais le dire autrement.',
                      'es': 'Se lo dir\u00e9 de otra manera.'},
    ARM_IN_THE_WAY: {'de': 'Ihr Arm ist mir im Weg.', 'fr': 'Votre bras me g\u00eane.',
                     'es': 'Su brazo me estorba.'},
    FACE_ME: {'de': 'Ich erreiche Sie nur von vorn.',
              'fr': 'Je ne peux vous atteindre que de face.',
              'es': 'Solo le alcanzo de frente.'},
    'Please put your right hand through the strap I am holding.': {
        'de': 'Bitte stecken Sie Ihre rechte Hand durch den Riemen, den ich halte.',
        'fr': 'Veuillez passer votre main droite dans la bretelle que je tiens.',
        'es': 'Por favor, pase su mano derecha por la correa que sostengo.'},
    'Please put your left hand through the strap I am holding.': {
        'de': 'Bitte stecken Sie Ihre linke Hand durch den Riemen, den ich halte.',
        'fr': 'Veuillez passer votre main gauche dans la bretelle que je tiens.',
        'es': 'Por favor, pase su mano izquierda por la correa que sostengo.'},
}

# An arm as the object of the sentence: German accusative, French and Spanish with their
# possessive (votre, su) in the sentence itself.
_ARMS = {
    'de': {'left_arm': 'linken Arm', 'right_arm': 'rechten Arm'},
    'fr': {'left_arm': 'bras gauche', 'right_arm': 'bras droit'},
    'es': {'left_arm': 'brazo izquierdo', 'right_arm': 'brazo derecho'},
}
# {a}: the amount with its unit; {p}: the arm. Directions are the person's own.
_WHOLE_BODY = {
    'de': {
        'forwards': 'Bitte kommen Sie {a} n\u00e4her zu mir.',
        'backwards': 'Bitte bewegen Sie sich {a} von mir weg.',
        'left': 'Bitte bewegen Sie sich {a} zu Ihrer Linken.',
        'right': 'Bitte bewegen Sie sich {a} zu Ihrer Rechten.',
        'up': 'Bitte richten Sie sich um {a} h\u00f6her auf.',
        'down': 'Bitte senken Sie Ihren K\u00f6rper um {a} ab.',
        'turn_left': 'Bitte drehen Sie sich um {a} zu Ihrer Linken.',
        'turn_right': 'Bitte drehen Sie sich um {a} zu Ihrer Rechten.'},
    'fr': {
        'forwards': 'Veuillez vous rapprocher de moi de {a}.',
        'backwards': 'Veuillez vous \u00e9loigner de moi de {a}.',
        'left': 'Veuillez vous d\u00e9placer de {a} vers votre gauche.',
        'right': 'Veuillez vous d\u00e9placer de {a} vers votre droite.',
        'up': 'Veuillez vous redresser de {a}.',
        'down': 'Veuillez vous abaisser de {a}.',
        'turn_left': 'Veuillez tourner de {a} vers votre gauche.',
        'turn_right': 'Veuillez tourner de {a} vers votre droite.'},
    'es': {
        'forwards': 'Por favor, ac\u00e9rquese {a} a m\u00ed.',
        'backwards': 'Por favor, al\u00e9jese {a} de m\u00ed.',
        'left': 'Por favor, mu\u00e9vase {a} hacia su izquierda.',
        'right': 'Por favor, mu\u00e9vase {a} hacia su derecha.',
        'up': 'Por favor, ender\u00e9cese {a}.',
        'down': 'Por favor, baje el cuerpo {a}.',
        'turn_left': 'Por favor, gire {a} hacia su izquierda.',
        'turn_right': 'Por favor, gire {a} hacia su derecha.'},
}
_ONE_ARM = {
    'de': {
        'forwards': 'Bitte bewegen Sie Ihren {p} {a} zu mir hin.',
        'backwards': 'Bitte ziehen Sie Ihren {p} {a} zu sich zur\u00fcck.',
        'left': 'Bitte bewegen Sie Ihren {p} {a} zu Ihrer Linken.',
        'right': 'Bitte bewegen Sie Ihren {p} {a} zu Ihrer Rechten.',
        'up': 'Bitte heben Sie Ihren {p} um {a} an.',
        'down': 'Bitte senken Sie Ihren {p} um {a} ab.'},
    'fr': {
        'forwards': 'Veuillez avancer votre {p} de {a} vers moi.',
        'backwards': 'Veuillez ramener votre {p} de {a} vers vous.',
        'left': 'Veuillez d\u00e9placer votre {p} de {a} vers votre gauche.',
        'right': 'Veuillez d\u00e9placer votre {p} de {a} vers votre droite.',
        'up': 'Veuillez lever votre {p} de {a}.',
        'down': 'Veuillez baisser votre {p} de {a}.'},
    'es': {
        'forwards': 'Por favor, mueva su {p} {a} hacia m\u00ed.',
        'backwards': 'Por favor, retire su {p} {a} hacia usted.',
        'left': 'Por favor, mueva su {p} {a} hacia su izquierda.',
        'right': 'Por favor, mueva su {p} {a} hacia su derecha.',
        'up': 'Por favor, levante su {p} {a}.',
        'down': 'Por favor, baje su {p} {a}.'},
}
# In other, more explicit words, for a person who did something else the first time.
_WHOLE_BODY_PLAIN = {
    'de': {
        'forwards': 'Bitte kommen Sie {a} auf mich, den Roboter, zu.',
        'backwards': 'Bitte treten Sie {a} zur\u00fcck, weg von mir, dem Roboter.',
        'left': 'Bitte bewegen Sie sich {a} seitw\u00e4rts, in Richtung Ihrer linken Hand.',
        'right': 'Bitte bewegen Sie sich {a} seitw\u00e4rts, in Richtung Ihrer rechten Hand.',
        'up': 'Bitte strecken Sie sich um {a} nach oben.',
        'down': 'Bitte beugen Sie die Knie oder lehnen Sie sich um {a} nach unten.',
        'turn_left': 'Bitte drehen Sie Ihren K\u00f6rper um {a}, in Richtung Ihrer linken '
                     'Hand.',
        'turn_right': 'Bitte drehen Sie Ihren K\u00f6rper um {a}, in Richtung Ihrer rechten '
                      'Hand.'},
    'fr': {
        'forwards': 'Veuillez avancer de {a} vers moi, le robot.',
        'backwards': 'Veuillez reculer de {a}, loin de moi, le robot.',
        'left': 'Veuillez vous d\u00e9caler de {a} sur le c\u00f4t\u00e9, vers votre main '
                'gauche.',
        'right': 'Veuillez vous d\u00e9caler de {a} sur le c\u00f4t\u00e9, vers votre main '
                 'droite.',
        'up': 'Veuillez vous \u00e9tirer vers le haut de {a}.',
        'down': 'Veuillez plier les genoux ou vous pencher de {a} vers le bas.',
        'turn_left': 'Veuillez tourner votre corps de {a}, vers votre main gauche.',
        'turn_right': 'Veuillez tourner votre corps de {a}, vers votre main droite.'},
    'es': {
        'forwards': 'Por favor, avance {a} hacia m\u00ed, el robot.',
        'backwards': 'Por favor, retroceda {a}, alej\u00e1ndose de m\u00ed, el robot.',
        'left': 'Por favor, despl\u00e1cese {a} de lado, hacia su mano izquierda.',
        'right': 'Por favor, despl\u00e1cese {a} de lado, hacia su mano derecha.',
        'up': 'Por favor, est\u00edrese hacia arriba {a}.',
        'down': 'Por favor, doble las rodillas o incl\u00ednese {a} hacia abajo.',
        'turn_left': 'Por favor, gire su cuerpo {a}, hacia su mano izquierda.',
        'turn_right': 'Por favor, gire su cuerpo {a}, hacia su mano derecha.'},
}
_ONE_ARM_PLAIN = {
    'de': {
        'forwards': 'Bitte halten Sie still und bewegen Sie nur Ihren {p}: {a} zu mir hin.',
        'backwards': 'Bitte halten Sie still und bewegen Sie nur Ihren {p}: {a} zu sich hin.',
        'left': 'Bitte halten Sie still und bewegen Sie nur Ihren {p}: {a} zu Ihrer Linken.',
        'right': 'Bitte halten Sie still und bewegen Sie nur Ihren {p}: {a} zu Ihrer '
                 'Rechten.',
        'up': 'Bitte halten Sie still und heben Sie nur Ihren {p} an, um {a}.',
        'down': 'Bitte halten Sie still und senken Sie nur Ihren {p} ab, um {a}.'},
    'fr': {
        'forwards': 'Veuillez rester immobile et ne bouger que votre {p} : {a} vers moi.',
        'backwards': 'Veuillez rester immobile et ne bouger que votre {p} : {a} vers vous.',
        'left': 'Veuillez rester immobile et ne bouger que votre {p} : {a} vers votre '
                'gauche.',
        'right': 'Veuillez rester immobile et ne bouger que votre {p} : {a} vers votre '
                 'droite.',
        'up': 'Veuillez rester immobile et ne lever que votre {p}, de {a}.',
        'down': 'Veuillez rester immobile et ne baisser que votre {p}, de {a}.'},
    'es': {
        'forwards': 'Por favor, mantenga el cuerpo quieto y mueva solo su {p}: {a} hacia '
                    'm\u00ed.',
        'backwards': 'Por favor, mantenga el cuerpo quieto y mueva solo su {p}: {a} hacia '
                     'usted.',
        'left': 'Por favor, mantenga el cuerpo quieto y mueva solo su {p}: {a} hacia su '
                'izquierda.',
        'right': 'Por favor, mantenga el cuerpo quieto y mueva solo su {p}: {a} hacia su '
                 'derecha.',
        'up': 'Por favor, mantenga el cuerpo quieto y levante solo su {p}, {a}.',
        'down': 'Por favor, mantenga el cuerpo quieto y baje solo su {p}, {a}.'},
}
# Units: (singular, plural).
_METRES = {'de': ('Meter', 'Meter'), 'fr': ('m\u00e8tre', 'm\u00e8tres'),
           'es': ('metro', 'metros')}
_DEGREES = {'de': ('Grad', 'Grad'), 'fr': ('degr\u00e9', 'degr\u00e9s'),
            'es': ('grado', 'grados')}


def base_language(language):
    """Return the language of an espeak-ng voice name: ``de`` for ``de``, ``de-DE``."""
    return str(language).split('-')[0].split('_')[0].lower()


def has_phrasing(language):
    """Return True when requests can be said in ``language`` (its base language)."""
    return base_language(language) in LANGUAGES


def amount_text(amount, unit, language):
    """
    Return ``amount`` with its unit as said in ``language`` (not English): ``0,3 Meter``.

    ``unit`` is ``m`` (two decimals, as the screen shows them, a trailing zero dropped) or
    ``degrees`` (whole degrees). The unit agrees with the number: French takes the singular
    below 2 (``1,5 mètre``), Spanish only for exactly 1 (``1 metro``, ``0,5 metros``);
    German's Meter and Grad do not change.
    """
    language = base_language(language)
    if unit == 'm':
        number = f'{amount:.2f}'.rstrip('0').rstrip('.')
        singular, plural = _METRES[language]
    elif unit == 'degrees':
        number = f'{amount:.0f}'
        singular, plural = _DEGREES[language]
    else:
        raise ValueError(f'unknown unit {unit!r}; expected m or degrees')
    value = float(number)
    one = value < 2.0 if language == 'fr' else value == 1.0
    return f'{number.replace(".", ",")} {singular if one else plural}'


def english_sentence(record):
    """Return the executive's English sentence for ``record`` (core/executive.py's _ask)."""
    request = MotionRequest(record.action, record.body_part, record.amount)
    if record.wording == 'step':
        return record.reason
    if record.wording == 'plain':
        return request_sentence(request, SAY_DIFFERENTLY, plain=True)
    if record.wording == 'again':
        return request_sentence(request, ASK_AGAIN)
    return request_sentence(request, record.reason)


def known_sentence(text, language):
    """Return ``text`` (a reason or a user step) in ``language``, or None if not known."""
    language = base_language(language)
    if language == 'en' or not text:
        return text
    return KNOWN_SENTENCES.get(text, {}).get(language)


def request_text(request, language, plain=False):
    """Return the request alone (no reason) in ``language`` (not English)."""
    language = base_language(language)
    unit = 'degrees' if request.action in ROTATIONS else 'm'
    amount = amount_text(request.amount, unit, language)
    if request.body_part in ('head', 'torso'):
        table = _WHOLE_BODY_PLAIN if plain else _WHOLE_BODY
        return table[language][request.action].format(a=amount)
    table = _ONE_ARM_PLAIN if plain else _ONE_ARM
    return table[language][request.action].format(a=amount,
                                                  p=_ARMS[language][request.body_part])


def phrase(record, language):
    """
    Return what to say for the request ``record`` in ``language``, or None if it cannot.

    English gives the record's own text. None when the record's text is not the sentence
    its fields make (a publisher other than the executive), when the language has no
    phrasing, or when its reason or user step is not among ``KNOWN_SENTENCES``.
    """
    language = base_language(language)
    if language not in LANGUAGES:
        return None
    try:
        english = english_sentence(record)
    except (ValueError, KeyError):
        return None
    if english != record.text:
        return None
    if language == 'en':
        return english
    request = MotionRequest(record.action, record.body_part, record.amount)
    if record.wording == 'step':
        return known_sentence(record.reason, language)
    if record.wording == 'plain':
        before, plain = SAY_DIFFERENTLY, True
    elif record.wording == 'again':
        before, plain = ASK_AGAIN, False
    else:
        before, plain = record.reason, False
    said_before = known_sentence(before, language)
    if said_before is None:
        return None
    return f'{said_before} {request_text(request, language, plain)}'.strip()


def shown_text(record, language):
    """
    Return the words a screen or page shows for a request: its phrasing in ``language``.

    Where there is none (an unknown language, a record this module cannot vouch for), the
    record's own (English) text, as the voice then says it too.
    """
    phrased = phrase(record, language) if has_phrasing(language) else None
    return phrased or record.text
