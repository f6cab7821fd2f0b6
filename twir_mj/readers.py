"""Reading back what a user (or an earlier run) left on disk, within bounds.

Every file the project reads back (a scenario or sweep YAML, a sweep's `results.jsonl`, a run's
`log.npz` and `summary.json`) goes through `read_bounded`: a regular file only (a FIFO, a device, a
directory or a socket is refused at once, and opening a FIFO never blocks), at most `max_bytes`
read (nothing unbounded is ever held in memory). Failures are `errors.BadInput` built by the
caller's `fail(key, expected)`, so each file kind keeps its own one-line message.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Callable
from pathlib import Path

from twir_mj.errors import BadInput

__all__ = ["read_bounded", "file_kind", "Fail"]

Fail = Callable[[str, str], BadInput]
"""fail(key, expected) -> the error to raise; key is "(file)" for faults of the file itself."""

_KINDS = {
    stat.S_IFDIR: "a directory",
    stat.S_IFIFO: "a FIFO",
    stat.S_IFCHR: "a character device",
    stat.S_IFBLK: "a block device",
    stat.S_IFSOCK: "a socket",
}


def file_kind(mode: int) -> str:
    """What a non-regular file is, in words ("a FIFO"), from its st_mode."""
    return _KINDS.get(stat.S_IFMT(mode), "not a regular file")


def read_bounded(path: Path, max_bytes: int, fail: Fail, *, limit_text: str | None = None) -> bytes:
    """The bytes of the regular file at `path`, at most `max_bytes` of them.

    Raises fail("(file)", expected) for a missing or unreadable file, anything that is not a regular
    file, and a file larger than `max_bytes` (expected = `limit_text`, default "at most N KiB").
    """
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0)
    flags |= getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise fail("(file)", f"expected a readable file ({exc.strerror or type(exc).__name__})") from None
    except ValueError:  # an embedded NUL in the path
        raise fail("(file)", "expected a readable file (the path has a NUL character)") from None
    try:
        try:
            mode = os.fstat(fd).st_mode
        except OSError as exc:
            raise fail("(file)", f"expected a readable file ({exc.strerror})") from None
        if not stat.S_ISREG(mode):
            raise fail("(file)", f"expected a regular file (got {file_kind(mode)})")
        chunks: list[bytes] = []
        size = 0
        while size <= max_bytes:
            try:
                chunk = os.read(fd, max_bytes + 1 - size)
            except BlockingIOError:  # pragma: no cover - a regular file does not block
                break
            except OSError as exc:
                raise fail("(file)", f"expected a readable file ({exc.strerror})") from None
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        if size > max_bytes:
            raise fail("(file)", limit_text or f"expected at most {_size_text(max_bytes)}")
        return b"".join(chunks)
    finally:
        os.close(fd)


def _size_text(n: int) -> str:
    if n >= 1 << 20:
        return f"{n / (1 << 20):g} MiB"
    return f"{n / 1024:g} KiB"
