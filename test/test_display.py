# SPDX-License-Identifier: Apache-2.0
"""Baxter's screen image."""

from baxter_dressing.display import BACKGROUND, render_screen


def test_screen_is_1024_by_600_with_text_drawn():
    """The image has the screen's size and the text changes pixels from the background."""
    blank = render_screen('', title='')
    image = render_screen('Please move 0.30 m closer to me.')
    assert image.shape == (600, 1024, 3)
    assert (blank == BACKGROUND).all()
    assert (image != blank).any(axis=2).sum() > 2000
