"""The text overlay of a rendered frame (time, θ, ψ, d̂), drawn by Pillow with its built-in
scalable font (Pillow ≥ 10.1: no font file to ship); labels spelled out in ASCII where that font
lacks the glyphs."""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING, Sequence, Union

import numpy as np
from numpy.typing import NDArray

from twir_mj.model.state import S

if TYPE_CHECKING:
    from PIL.ImageFont import FreeTypeFont, ImageFont

__all__ = [
    "GREEK_LABELS", "overlay_font", "has_glyphs", "overlay_lines", "draw_text",
    "overlay_text_size", "draws_greek", "draw_overlay",
]

Array = NDArray[np.float64]
Image8 = NDArray[np.uint8]
Font = Union["FreeTypeFont", "ImageFont"]

GREEK_LABELS = {"theta": "θ", "psi": "ψ", "d_hat": "d\u0302"}
"""The overlay's labels as the font may draw them; spelled out when a glyph is missing."""


@functools.lru_cache(maxsize=8)
def overlay_font(size: int) -> Font:
    """Pillow's default font at `size` pixels (a FreeTypeFont; a fixed bitmap font without FreeType)."""
    from PIL import ImageFont

    return ImageFont.load_default(size=size)


def _ink(font: Font, text: str) -> bytes:
    """The pixels of `text` drawn alone with `font` (to compare glyphs)."""
    from PIL import Image, ImageDraw

    size = int(getattr(font, "size", 12))
    im = Image.new("L", (4 * size, 2 * size))
    ImageDraw.Draw(im).text((0, 0), text, font=font, fill=255)
    return im.tobytes()


@functools.lru_cache(maxsize=32)
def has_glyphs(font: Font, chars: str) -> bool:
    """True when `font` draws every character of `chars` (not as its missing-glyph box)."""
    missing = _ink(font, "\uffff")
    return all(_ink(font, c) != missing for c in chars if not c.isspace())


def overlay_text_size(height: int) -> int:
    """The overlay's font size [px] for frames `height` pixels high (12 px at 240 rows, at least 8)."""
    return max(8, round(height / 20))


def draws_greek(size: int) -> bool:
    """True when the overlay font at `size` [px] draws the Greek labels (GREEK_LABELS)."""
    return has_glyphs(overlay_font(size), "".join(GREEK_LABELS.values()))


def overlay_lines(t: float, x: Array, d_hat: Array, greek: bool = False) -> list[str]:
    """The overlay's text lines at one instant t [s] of state x and estimate d̂ [N·m]; Greek
    labels (θ, ψ, d̂) or ASCII (theta, psi, d_hat)."""
    name = (lambda k: GREEK_LABELS[k]) if greek else (lambda k: k)
    return [
        f"t {t:.2f} s",
        f"{name('theta')} {x[S.THETA]:+.3f}",
        f"{name('psi')} {x[S.PSI]:+.3f}",
        f"{name('d_hat')} L {d_hat[0]:+.2f} R {d_hat[1]:+.2f}",
    ]


def draw_text(
    img: Image8, lines: Sequence[str], x: int, y: int, size: int = 12, color: tuple[int, int, int] = (255, 255, 255)
) -> tuple[int, int, int, int] | None:
    """Draw `lines` in place at pixel (x, y) (top-left) on a darkened box, with Pillow's default font
    at `size` [px].

    What follows the first space of each line is aligned in a second column. Returns the changed
    box (x0, y0, x1, y1), clipped to the image, or None when it lies outside the image.
    """
    from PIL import Image, ImageDraw

    font = overlay_font(size)
    pad, step = max(1, size // 6), round(1.25 * size)
    cells = [(line.split(" ", 1) + [""])[:2] for line in lines]
    col = max((font.getlength(a) for a, _ in cells), default=0.0) + font.getlength("  ")
    width = int(math.ceil(max((col + font.getlength(b) if b else font.getlength(a) for a, b in cells), default=0.0)))
    x0, y0 = max(x, 0), max(y, 0)
    x1, y1 = min(x + width + 2 * pad, img.shape[1]), min(y + step * len(lines) + 2 * pad, img.shape[0])
    if x1 <= x0 or y1 <= y0:
        return None
    tile = Image.fromarray((img[y0:y1, x0:x1] * 0.35).astype(np.uint8))
    draw = ImageDraw.Draw(tile)
    for j, (a, b) in enumerate(cells):
        ty = y - y0 + pad + j * step
        draw.text((x - x0 + pad, ty), a, font=font, fill=color)
        if b:
            draw.text((x - x0 + pad + col, ty), b, font=font, fill=color)
    img[y0:y1, x0:x1] = np.asarray(tile)
    return x0, y0, x1, y1


def draw_overlay(img: Image8, t: float, x: Array, d_hat: Array, size: int, greek: bool) -> None:
    """Draw the overlay (`overlay_lines` at t [s]) in place in the frame's top-left corner, a
    third of the font size `size` [px] from its edges."""
    margin = size // 3
    draw_text(img, overlay_lines(float(t), x, d_hat, greek), margin, margin, size)
