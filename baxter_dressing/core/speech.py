# SPDX-License-Identifier: Apache-2.0
"""Plain-language sentences for requests, from the person's point of view."""

# What the executive says before a request (core/executive.py); core/phrasing.py says them in
# the person's language.
CANNOT_REACH = "I can't reach you from here."
TRY_ANOTHER_PLACE = 'Thank you. Let us try another place.'
ASK_AGAIN = 'Let me ask again.'
SAY_DIFFERENTLY = 'Let me say it differently.'
ARM_IN_THE_WAY = 'Your arm is in my way.'
FACE_ME = 'I can only reach you from the front.'

PART_NAMES = {'head': 'head', 'torso': 'body', 'left_arm': 'left arm', 'right_arm': 'right arm'}

_WHOLE_BODY = {
    'forwards': 'Please move {amount:.2f} m closer to me.',
    'backwards': 'Please move {amount:.2f} m away from me.',
    'left': 'Please move {amount:.2f} m to your left.',
    'right': 'Please move {amount:.2f} m to your right.',
    'up': 'Please sit or stand {amount:.2f} m taller.',
    'down': 'Please lower yourself by {amount:.2f} m.',
    'turn_left': 'Please turn {amount:.0f} degrees to your left.',
    'turn_right': 'Please turn {amount:.0f} degrees to your right.',
}
_ONE_ARM = {
    'forwards': 'Please move your {part} {amount:.2f} m toward me.',
    'backwards': 'Please move your {part} {amount:.2f} m back toward you.',
    'left': 'Please move your {part} {amount:.2f} m to your left.',
    'right': 'Please move your {part} {amount:.2f} m to your right.',
    'up': 'Please raise your {part} by {amount:.2f} m.',
    'down': 'Please lower your {part} by {amount:.2f} m.',
}


# The same requests in other words, for a person who did something else the first time.
_WHOLE_BODY_PLAIN = {
    'forwards': 'Please come {amount:.2f} m toward me, the robot.',
    'backwards': 'Please step {amount:.2f} m back, away from me, the robot.',
    'left': 'Please move {amount:.2f} m sideways, toward your left hand.',
    'right': 'Please move {amount:.2f} m sideways, toward your right hand.',
    'up': 'Please straighten up by {amount:.2f} m.',
    'down': 'Please bend your knees or lean down by {amount:.2f} m.',
    'turn_left': 'Please turn your body {amount:.0f} degrees, toward your left hand.',
    'turn_right': 'Please turn your body {amount:.0f} degrees, toward your right hand.',
}
_ONE_ARM_PLAIN = {
    'forwards': 'Please keep still and move only your {part}: {amount:.2f} m toward me.',
    'backwards': 'Please keep still and move only your {part}: {amount:.2f} m toward you.',
    'left': 'Please keep still and move only your {part}: {amount:.2f} m to your left.',
    'right': 'Please keep still and move only your {part}: {amount:.2f} m to your right.',
    'up': 'Please keep still and lift only your {part}, by {amount:.2f} m.',
    'down': 'Please keep still and lower only your {part}, by {amount:.2f} m.',
}


def request_sentence(request, reason='', plain=False):
    """
    Return what the robot says for ``request``, after ``reason`` if one is given.

    ``plain`` says it in other, more explicit words (for a request that was misunderstood).
    """
    whole, one_arm = (_WHOLE_BODY_PLAIN, _ONE_ARM_PLAIN) if plain else (_WHOLE_BODY, _ONE_ARM)
    if request.body_part in ('head', 'torso'):
        text = whole[request.action].format(amount=request.amount)
    else:
        text = one_arm[request.action].format(part=PART_NAMES[request.body_part],
                                              amount=request.amount)
    return f'{reason} {text}'.strip()
