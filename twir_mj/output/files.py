"""Writing outputs atomically: each file via a temporary file and a rename, and a run's whole
folder via a temporary folder moved into place (`RunDirectory`): never half-written, never mixed."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "write_atomic", "write_log", "write_json", "read_log", "default_file_mode", "RunDirectory",
    "check_output_folder", "check_output_file", "foreign_entry", "is_twir_summary", "RUN_OUTPUT_NAMES",
]


def default_file_mode() -> int:
    """The mode a plainly created file gets (0666 less the umask); mkstemp's 0600 is not that."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def default_dir_mode() -> int:
    """The mode a plainly created folder gets (0777 less the umask)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o777 & ~mask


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


RUN_FILES = ("log.npz", "summary.json")
"""What a folder must hold to be taken as a twir run's (`twir plot DIR`; see RUN_OUTPUT_NAMES for
what `twir run` may replace whole)."""

RUN_OUTPUT_NAMES = frozenset({
    "log.npz", "summary.json",  # commands/run.py
    "scenario.yaml", "provenance.json",  # provenance.SCENARIO_YAML, provenance.PROVENANCE_JSON
    "index.html",  # report_html.INDEX_HTML
    "video.mp4",  # --video (commands/run.py)
    "state.png", "errors.png", "torques.png", "disturbance.png", "traction.png", "path.png",  # plots.plot_run
})
"""Every name `twir run` (and `twir plot DIR`, into a run's folder) writes. `RunDirectory(whole=True)`
replaces a folder whole only if it holds nothing else: only regular files of these names (no
sub-folder, no link), log.npz among them and a summary.json of twir's (`is_twir_summary`)."""

SUMMARY_KEYS = ("scenario", "plant", "controller", "status", "steps")
"""Keys `metrics.summarize` always writes: a summary.json without them is not twir's."""

MAX_SUMMARY_BYTES = 1 << 20
"""Bound on a summary.json read back [bytes]: a run's is under 2 KB, so a larger one is not twir's
(`is_twir_summary` here, `plots.read_run_summary`)."""


PARTIAL_MARK = ".partial-"
"""Infix of the hidden temporary folder a run's outputs are written into: .<DIR name>.partial-<pid>-…"""


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    return True


def _remove_stale_partials(out: Path) -> None:
    """Temporary folders of runs into `out` whose process is gone (killed with SIGKILL)."""
    for tmp in out.parent.glob(f".{out.name}{PARTIAL_MARK}*"):
        pid = tmp.name.removeprefix(f".{out.name}{PARTIAL_MARK}").split("-", 1)[0]
        if pid.isdigit() and not _pid_alive(int(pid)):
            shutil.rmtree(tmp, ignore_errors=True)


_INTERRUPTS = {signal.SIGINT, signal.SIGTERM}


@contextlib.contextmanager
def _held_interrupts() -> Iterator[None]:
    """Hold SIGINT/SIGTERM back over a short critical section, then act on them as their handlers
    would have. Python runs signal handlers in the main thread whichever thread the signal was
    delivered to, so this holds in a process with other threads too (a thread mask would not:
    the kernel would hand the signal to a thread that does not block it). Outside the main thread
    (where no handler can be set) it holds nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []
    before = {s: signal.getsignal(s) for s in _INTERRUPTS}
    for s in _INTERRUPTS:
        signal.signal(s, lambda signum, frame: held.append(signum))
    try:
        yield
    finally:
        for s, handler in before.items():
            signal.signal(s, handler if handler is not None else signal.SIG_DFL)
        if held:
            handler = before[held[0]]
            if callable(handler):
                handler(held[0], None)  # e.g. KeyboardInterrupt, or the command's SIGTERM handler
            elif handler in (signal.SIG_DFL, None):
                signal.raise_signal(held[0])  # the default action: end the process by the signal


class RunDirectory:
    """A command's output folder, written whole or not at all.

    `prepare()` checks `out` before anything runs (`check_output_folder` with this command's
    `marker_files`: not an existing file, not the user's folder, writable) and makes a hidden
    temporary folder beside it; the outputs are written there (`path`); `commit()` moves them into
    place; `discard()` (or leaving a `with` block by an exception, Ctrl-C or SIGTERM) removes them,
    so a failure leaves `out` as it was.

    `whole=True` (`twir run`): `commit()` replaces an earlier run's folder at `out` whole (no old
    plot stays beside a new log; two runs into one `out` leave one complete run). Only a folder
    holding nothing but a run's files (`foreign_entry`: names of RUN_OUTPUT_NAMES, no sub-folder,
    a summary.json of twir's) is replaced; any other is refused in `prepare()`, naming an entry that
    is not a run's, and nothing in it is touched. The current folder and those above it are refused
    too (they cannot be replaced). `whole=False` (`compare`,
    `plot`, `reproduce`, `validate`, whose folders may hold other things: `renders/` holds videos
    and sweeps too): each file written is moved into place by a rename, replacing the file of the
    same name, and nothing else in `out` is touched.
    """

    def __init__(self, out: Path, marker_files: tuple[str, ...] = RUN_FILES, *, what: str = "a twir run",
                 option: str = "--out", whole: bool = True) -> None:
        self.given = Path(out)
        self.out = Path(os.path.abspath(out))  # "." and ".." have no name to make a sibling of
        self.marker_files, self.what, self.option, self.whole = tuple(marker_files), what, option, whole
        self.path: Path | None = None
        self._made: list[Path] = []  # parent folders prepare() created (removed again by discard)

    def prepare(self) -> Path:
        """Check `out` (UsageError, exit 2, nothing written) and make the temporary folder; its path."""
        from twir_mj.errors import UsageError

        out = self.out
        _remove_stale_partials(out)
        cwd = Path(os.path.abspath(os.getcwd()))
        if self.whole and (out == cwd or out in cwd.parents):
            raise UsageError(f"{self.option}: {self.given} is the current folder or one above it; "
                             "choose a new folder (e.g. runs/NAME)")
        check_output_folder(self.given, self.marker_files, option=self.option, what=self.what)
        if self.whole and out.is_dir():  # replaced whole at commit(): only if nothing in it is the user's
            foreign = foreign_entry(out)
            if foreign is not None:
                raise UsageError(f"{self.option}: {self.given} holds files twir run did not write ({foreign}); "
                                 "choose a new or empty folder")
        try:
            missing = [d for d in (out.parent, *out.parent.parents) if not d.exists()]
            out.parent.mkdir(parents=True, exist_ok=True)
            self._made = missing
            self.path = Path(tempfile.mkdtemp(prefix=f".{out.name}{PARTIAL_MARK}{os.getpid()}-", dir=out.parent))
        except OSError as exc:
            self._remove_made()
            raise UsageError(f"{self.option}: cannot write {self.given} ({exc.strerror or exc})") from None
        os.chmod(self.path, default_dir_mode())  # mkdtemp's 0700 is not what a plain mkdir gives
        return self.path

    def commit(self) -> None:
        """Move the finished outputs into place (replacing an earlier run's folder at `out` whole)."""
        assert self.path is not None, "prepare() first"
        if not self.whole and self.out.is_dir():
            try:
                _merge_into(self.path, self.out)
            except BaseException:
                self.discard()
                raise
            self._made = []  # `out` existed, so did its parents: nothing of prepare()'s to remove
            self.discard()  # the emptied temporary folder
            return
        olds: list[Path] = []
        with _held_interrupts():  # a signal between the renames would leave `out` missing: it acts after
            try:
                while True:
                    try:
                        os.rename(self.path, self.out)
                        break
                    except OSError:  # `out` exists (and is not empty): set it aside, then try again
                        if not is_replaceable(self.out, self.marker_files, whole=True):  # filled meanwhile
                            raise
                        old = Path(tempfile.mkdtemp(prefix=f".{self.out.name}.old-", dir=self.out.parent))
                        olds.append(old)
                        try:
                            os.rename(self.out, old / self.out.name)
                        except FileNotFoundError:  # another run moved it first
                            pass
                for old in olds:  # the earlier run, set aside (removed before a held signal acts)
                    shutil.rmtree(old, ignore_errors=True)
            except BaseException:
                self.discard()
                raise
        self.path = None
        self._made = []

    def discard(self) -> None:
        """Remove the temporary folder (and the parent folders prepare() created, if still empty)."""
        if self.path is not None:
            shutil.rmtree(self.path, ignore_errors=True)
            self.path = None
        self._remove_made()

    def _remove_made(self) -> None:
        for d in self._made:  # deepest first
            try:
                d.rmdir()
            except OSError:
                break
        self._made = []

    def __enter__(self) -> Path:
        return self.prepare()

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()


def is_replaceable(out: Path, marker_files: tuple[str, ...] = RUN_FILES, *, whole: bool = False) -> bool:
    """Whether outputs may be written to `out`: it does not exist, is empty (a temporary folder of
    a run in flight aside), or holds an earlier output of the kind (all of `marker_files`; with
    `whole`, for a folder to be replaced whole: nothing but a twir run's files, `foreign_entry`).
    Any other folder is the user's: a command never deletes it."""
    if not out.is_dir():
        return True
    names = _own_names(out)
    if whole:
        return foreign_entry(out) is None
    return not names or all(f in names for f in marker_files)


def foreign_entry(folder: Path) -> str | None:
    """The first entry of `folder` (by name) that `twir run` did not write, as shown to the user
    (`NAME/` for a folder); None when the folder holds only a run's files (RUN_OUTPUT_NAMES, regular
    files, log.npz and a twir summary.json among them) or nothing at all. Such a folder alone may be
    replaced whole. Hidden entries count (a .git, a temporary folder of another run writing into a
    folder inside it); an unreadable folder is foreign."""
    try:
        entries = sorted(os.scandir(folder), key=lambda e: e.name)
    except OSError:
        return "(unreadable)"
    if not entries:
        return None
    for e in entries:
        try:
            is_dir, is_file = e.is_dir(follow_symlinks=False), e.is_file(follow_symlinks=False)
        except OSError:
            return e.name
        if is_dir:
            return e.name + "/"
        if e.name not in RUN_OUTPUT_NAMES or not is_file:
            return e.name
    names = {e.name for e in entries}
    for marker in RUN_FILES:
        if marker not in names:
            return f"no {marker}"
    if not is_twir_summary(Path(folder) / "summary.json"):
        return "summary.json, not a twir run's summary"
    return None


def is_twir_summary(path: Path) -> bool:
    """Whether `path` reads (within MAX_SUMMARY_BYTES, `readers.read_bounded`) as a summary.json
    that `twir run` wrote: UTF-8 JSON, an object with SUMMARY_KEYS, "status" a string and "steps"
    a whole number."""
    from twir_mj.errors import BadInput
    from twir_mj.readers import read_bounded

    try:
        raw = read_bounded(Path(path), MAX_SUMMARY_BYTES, lambda key, expected: BadInput(f"{key}: {expected}"))
        summary = json.loads(raw.decode("utf-8"))
    except (BadInput, UnicodeDecodeError, ValueError, RecursionError):
        return False
    return (isinstance(summary, dict) and all(k in summary for k in SUMMARY_KEYS)
            and isinstance(summary["status"], str)
            and isinstance(summary["steps"], int) and not isinstance(summary["steps"], bool))


def _own_names(folder: Path) -> set[str]:
    """The names in `folder`, less the hidden temporary folders of twir's writes in flight."""
    return {p.name for p in folder.iterdir() if not (p.name.startswith(".") and PARTIAL_MARK in p.name)}


def _merge_into(src: Path, dst: Path) -> None:
    """Move every file under `src` to the same relative place under `dst` (each by a rename, which
    replaces a file of that name whole; folders are created as needed; nothing else is touched)."""
    for path in sorted(src.rglob("*")):
        if path.is_dir():
            continue
        target = dst / path.relative_to(src)
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(path, target)


def _nearest_existing(path: Path) -> Path:
    for p in (path, *path.parents):
        if p.exists():
            return p
    return Path(path.anchor or ".")  # pragma: no cover - the root exists


def _probe_writable(folder: Path, option: str, target: Path) -> None:
    """Create and remove a hidden folder in `folder`: the one test of writability that holds as root
    and on a read-only file system alike (os.access does not)."""
    try:
        Path(tempfile.mkdtemp(prefix=".twir-probe-", dir=folder)).rmdir()
    except OSError as exc:
        from twir_mj.errors import UsageError

        raise UsageError(f"{option}: cannot write {target} ({exc.strerror or exc})") from None


def check_output_folder(out: Path, marker_files: tuple[str, ...] = RUN_FILES, *, option: str = "--out",
                        what: str = "a twir run") -> Path:
    """Check, before any work, that the folder `out` can receive a command's outputs; return it resolved.

    Refused (UsageError, exit 2, nothing written): `out` exists and is not a folder; `out` holds
    files and is not an earlier output of the same kind (all of `marker_files` present) — the
    user's folder (their own `summary.md`, the current directory of a checkout) is never
    overwritten; the nearest existing folder on the way to `out` cannot be written.
    """
    from twir_mj.errors import UsageError

    resolved = Path(os.path.abspath(out))
    if resolved.exists() and not resolved.is_dir():
        raise UsageError(f"{option}: {out} exists and is not a directory")
    if resolved.is_dir():
        try:
            names = _own_names(resolved)
        except OSError as exc:
            raise UsageError(f"{option}: cannot read {out} ({exc.strerror or exc})") from None
        if names and not all(f in names for f in marker_files):
            raise UsageError(f"{option}: {out} holds files that are not {what} (no {' and '.join(marker_files)}); "
                             "choose a new or empty folder")
    _probe_writable(_nearest_existing(resolved), option, Path(out))
    return resolved


def check_output_file(path: Path, suffixes: tuple[str, ...], *, option: str = "-o") -> Path:
    """Check, before any work, that the file `path` can be written (a suffix of `suffixes`, not a
    folder, its folder writable or creatable); return it resolved. UsageError (exit 2) otherwise."""
    from twir_mj.errors import UsageError

    resolved = Path(os.path.abspath(path))
    if resolved.suffix.lower() not in suffixes:
        raise UsageError(f"{option}: expected a file name ending in {' or '.join(suffixes)} (got {path})")
    if resolved.is_dir():
        raise UsageError(f"{option}: {path} is a directory; expected a file name")
    if resolved.parent.exists() and not resolved.parent.is_dir():
        raise UsageError(f"{option}: {resolved.parent} exists and is not a directory")
    _probe_writable(_nearest_existing(resolved.parent), option, Path(path))
    return resolved
