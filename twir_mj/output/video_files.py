"""The files `twir render` writes from rendered frames: an H.264 mp4 or a GIF (imageio-ffmpeg's
ffmpeg, no system ffmpeg), or a PNG contact sheet of stills; each written atomically."""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "OUTPUT_SUFFIXES", "MAX_SHEET_FRAMES", "MAX_SHEET_PIXELS", "GIF_MAX_FPS", "SHEET_MAX_COLUMNS",
    "write_video", "sheet_times", "sheet_columns", "contact_sheet", "write_sheet",
]

Array = NDArray[np.float64]
Image8 = NDArray[np.uint8]

OUTPUT_SUFFIXES = (".mp4", ".gif", ".png")
"""What `twir render -o` writes: an H.264 video, a GIF, or (with --frames N) a PNG contact sheet."""
MAX_SHEET_FRAMES = 48
"""Most frames on one contact sheet."""
MAX_SHEET_PIXELS = 50_000_000
"""Largest contact sheet [pixels] (about 150 MB while it is assembled)."""
GIF_MAX_FPS = 50.0
"""Highest GIF frame rate [1/s]: a GIF's frame delays are whole 1/100 s, and browsers play a delay
under 2/100 s as 1/10 s."""
SHEET_MAX_COLUMNS = 4
"""Most frames side by side on a contact sheet (more go on further rows)."""


def write_video(path: Path, frames: Iterator[NDArray[np.uint8]], fps: float, size: tuple[int, int]) -> int:
    """Write an H.264 mp4 (or, for a path ending in .gif, a GIF with one palette for the whole clip)
    of frames `size` = (height, width) [px] at `fps` [1/s], atomically, with imageio-ffmpeg's
    ffmpeg (no system ffmpeg). Returns frames written."""
    import imageio_ffmpeg
    import mediapy

    from twir_mj.output.files import default_file_mode

    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix or ".mp4")
    os.close(fd)
    n = 0
    codec = {"codec": "gif"} if path.suffix.lower() == ".gif" else {"crf": 28}
    try:
        with mediapy.VideoWriter(tmp, shape=size, fps=fps, **codec) as writer:
            for frame in frames:
                writer.add_image(frame)
                n += 1
        os.chmod(tmp, default_file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return n


def sheet_times(t_end: float, n: int) -> Array:
    """The instants [s] of a contact sheet's `n` frames: evenly spaced from 0 to `t_end` (0 alone for n = 1)."""
    return np.linspace(0.0, float(t_end), int(n))


def sheet_columns(n: int) -> int:
    """Frames side by side on a sheet of `n`: all of them up to SHEET_MAX_COLUMNS, else as few rows
    of at most SHEET_MAX_COLUMNS as hold them, filled evenly (6 → 2 rows of 3, 9 → 3 of 3)."""
    rows = math.ceil(n / SHEET_MAX_COLUMNS)
    return math.ceil(n / rows)


def contact_sheet(frames: Sequence[Image8], columns: int, fill: int = 255) -> Image8:
    """The frames (each H×W×3 uint8, all of one size) on one image, row by row, `columns` to a row;
    the cells after the last frame are `fill`."""
    h, w, c = frames[0].shape
    rows = math.ceil(len(frames) / columns)
    sheet = np.full((rows * h, columns * w, c), fill, np.uint8)
    for i, frame in enumerate(frames):
        r, k = divmod(i, columns)
        sheet[r * h : (r + 1) * h, k * w : (k + 1) * w] = frame
    return sheet


def write_sheet(path: Path, frames: Iterator[Image8], columns: int) -> int:
    """Write the frames as one PNG contact sheet (`contact_sheet`), atomically. Returns frames on it."""
    from PIL import Image

    from twir_mj.output.files import write_atomic

    images = list(frames)
    sheet = Image.fromarray(contact_sheet(images, columns))
    write_atomic(Path(path), lambda fh: sheet.save(fh, format="PNG"), ".png")
    return len(images)
