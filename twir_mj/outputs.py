"""Writing a run's outputs: DIR/log.npz and DIR/summary.json, atomically (never half-written)."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["write_log", "write_json", "read_log"]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _atomic(path: Path, write: Any, suffix: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp creates 0600; give the file the usual mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_log(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """log.npz with the given arrays (one row per control period)."""
    _atomic(path, lambda fh: np.savez(fh, **arrays), ".npz")


def write_json(path: Path, data: Any) -> None:
    """Pretty JSON, UTF-8."""
    text = json.dumps(data, indent=2, ensure_ascii=False) + "\n"
    _atomic(path, lambda fh: fh.write(text.encode("utf-8")), ".json")


def read_log(path: Path) -> dict[str, np.ndarray]:
    """The arrays of a log.npz."""
    with np.load(path) as data:
        return {k: data[k] for k in data.files}
