"""Writing a run's outputs: DIR/log.npz and DIR/summary.json, atomically (never half-written)."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["write_atomic", "write_log", "write_json", "read_log", "default_file_mode"]


def default_file_mode() -> int:
    """The mode a plainly created file gets (0666 less the umask); mkstemp's 0600 is not that."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def write_atomic(path: Path, write: Any, suffix: str) -> None:
    """Create `path` by calling write(binary file) on a temporary file beside it, then renaming:
    readers never see a half-written file, and a failure leaves nothing behind."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
        os.chmod(tmp, default_file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_log(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """log.npz with the given arrays (one row per control period)."""
    write_atomic(path, lambda fh: np.savez(fh, **arrays), ".npz")


def write_json(path: Path, data: Any) -> None:
    """Pretty JSON, UTF-8."""
    text = json.dumps(data, indent=2, ensure_ascii=False) + "\n"
    write_atomic(path, lambda fh: fh.write(text.encode("utf-8")), ".json")


def read_log(path: Path) -> dict[str, np.ndarray]:
    """The arrays of a log.npz."""
    with np.load(path) as data:
        return {k: data[k] for k in data.files}
