"""Text drawn on a rendered image: a two-column block at the top left, a title at the top right.

Pillow draws it on the finished image (about 4x cheaper than MuJoCo's ``mjr_overlay`` on a
software OpenGL), on a translucent dark box so that it reads on the sky and on the floor.
"""

import functools
from collections.abc import Sequence

import numpy as np

WHITE, BOX = (255, 255, 255), (0, 0, 0, 150)
MARGIN, PAD, GAP = 6, 3, 10


@functools.cache
def _font(size: int):
    from PIL import ImageFont

    return ImageFont.load_default(size=size)


def draw_text(image: np.ndarray, rows: Sequence[tuple[str, str]], title: str = "",
              size: int = 13) -> np.ndarray:
    """``image`` with ``rows`` (label, value) at the top left and ``title`` at the top right.

    Args:
        image: RGB image, shape (H, W, 3), uint8.
        rows: one (label, value) pair per line.
        title: one line, right-aligned.
        size: font size in [px].

    Returns:
        a new image of the same shape.
    """
    from PIL import Image, ImageDraw

    canvas = Image.fromarray(image)
    draw = ImageDraw.Draw(canvas, "RGBA")
    font = _font(size)
    if rows:
        labels = "\n".join(label for label, _ in rows)
        values = "\n".join(value for _, value in rows)
        x0, y0 = MARGIN, MARGIN
        box = draw.multiline_textbbox((x0, y0), labels, font=font)
        x1 = box[2] + GAP
        box_v = draw.multiline_textbbox((x1, y0), values, font=font)
        draw.rectangle((x0 - PAD, y0 - PAD, max(box[2], box_v[2]) + PAD,
                        max(box[3], box_v[3]) + PAD), fill=BOX)
        draw.multiline_text((x0, y0), labels, font=font, fill=WHITE)
        draw.multiline_text((x1, y0), values, font=font, fill=WHITE)
    if title:
        box = draw.textbbox((0, 0), title, font=font)
        x = image.shape[1] - MARGIN - (box[2] - box[0])
        draw.rectangle((x - PAD, MARGIN - PAD, image.shape[1] - MARGIN + PAD,
                        MARGIN + box[3] + PAD), fill=BOX)
        draw.text((x, MARGIN), title, font=font, fill=WHITE)
    return np.asarray(canvas).copy()
