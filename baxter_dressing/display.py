# SPDX-License-Identifier: Apache-2.0
"""What Baxter's head screen shows: the current request, large, on a 1024 x 600 image."""

import textwrap

import numpy as np
from PIL import Image, ImageDraw, ImageFont

SCREEN_SIZE = (1024, 600)
BACKGROUND = (16, 40, 72)
FOREGROUND = (255, 255, 255)


def _font(size):
    for name in ('DejaVuSans-Bold.ttf', 'DejaVuSans.ttf', 'LiberationSans-Bold.ttf'):
        try:
            return ImageFont.truetype(name, size)
        except OSError:
            continue
    try:
        return ImageFont.load_default(size=size)
    except TypeError:
        return ImageFont.load_default()


def render_screen(text, title='Baxter'):
    """Return an (600, 1024, 3) uint8 RGB image with ``title`` and ``text`` wrapped."""
    image = Image.new('RGB', SCREEN_SIZE, BACKGROUND)
    draw = ImageDraw.Draw(image)
    draw.text((40, 30), title, font=_font(40), fill=(150, 200, 255))
    font = _font(56)
    y = 130
    for line in textwrap.wrap(text, width=30)[:6]:
        draw.text((40, y), line, font=font, fill=FOREGROUND)
        y += 72
    return np.asarray(image, dtype=np.uint8)
