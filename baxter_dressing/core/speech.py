# SPDX-License-Identifier: Apache-2.0
"""Plain-language sentences for requests, from the person's point of view."""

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


def request_sentence(request, reason=''):
    """Return what the robot says for ``request``, after ``reason`` if one is given."""
    if request.body_part in ('head', 'torso'):
        text = _WHOLE_BODY[request.action].format(amount=request.amount)
    else:
        text = _ONE_ARM[request.action].format(part=PART_NAMES[request.body_part],
                                               amount=request.amount)
    return f'{reason} {text}'.strip()
