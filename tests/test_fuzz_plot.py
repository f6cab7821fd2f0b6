"""Property-based fuzz of `twir plot DIR` inputs (hypothesis, derandomized: the same examples every run).

Whatever DIR/log.npz and DIR/summary.json hold — arrays of random shapes and dtypes (strings,
complex, objects, structured, datetimes, 0-d), missing or extra keys, extreme values (±1e308, inf,
NaN, subnormals), archives cut short or with bytes flipped, any JSON or any bytes as the summary —
`twir plot` exits 0 with its PNGs, or 2 with one line `twir: error: DIR/FILE: …` and DIR exactly as
it was (no PNG, no temporary folder beside it). Never 1, never a traceback.
"""

from __future__ import annotations

import io
import json
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from twir_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main
from twir_mj.output.plots import LOG_SHAPES, OPTIONAL_SHAPES, PLOT_FILES

FUZZ = settings(
    max_examples=90,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture, HealthCheck.data_too_large],
)

DTYPES = ["<f8", "<f4", "<f2", ">f8", "<i8", "|i1", "|u1", "|b1", "<c16", "<U3", "|S2", "<M8[s]", "O",
          [("a", "<f8"), ("b", "<i4")]]
"""What an array may be stored as: the real kinds plot draws, and every other kind it must refuse."""

EXTREMES = [0.0, -0.0, 1.0, -1.0, 1e308, -1e308, 5e-324, np.inf, -np.inf, np.nan, 1e-3, 1e15]


@pytest.fixture(scope="module")
def workdir():
    with tempfile.TemporaryDirectory(prefix="twir-fuzz-plot-") as d:
        yield Path(d)


REAL_DTYPES = DTYPES[:8]


@st.composite
def arrays(draw, n: int, row: tuple[int, ...], quiet: bool) -> np.ndarray:
    """An array for a log key of row shape `row` over `n` rows: mostly the right shape (so the
    plots are reached), else any shape of 0–3 dimensions; of any dtype; of ordinary or extreme
    values. `quiet`: the right shape and a real dtype, only the values free."""
    if quiet or draw(st.integers(0, 3)) > 0:
        shape = (n, *row)
    else:
        shape = tuple(draw(st.lists(st.sampled_from([0, 1, 2, 3, 5, 6, n]), max_size=3)))
    if quiet:
        dtype = np.dtype(draw(st.sampled_from(REAL_DTYPES)))
    else:
        dtype = np.dtype(draw(st.sampled_from(DTYPES)) if draw(st.integers(0, 2)) == 0 else "<f8")
    size = int(np.prod(shape))
    if draw(st.booleans()):
        values = np.cumsum(np.full(size, draw(st.sampled_from(EXTREMES[:4] + EXTREMES[10:]))))
    else:
        values = np.array(draw(st.lists(st.sampled_from(EXTREMES), min_size=size, max_size=size)), dtype=float)
    if dtype.hasobject:
        return np.array(list(values), dtype=object).reshape(shape)
    if dtype.names:
        return np.zeros(shape, dtype)
    with np.errstate(all="ignore"):
        try:
            return values.astype(dtype).reshape(shape)
        except (ValueError, OverflowError):
            return np.zeros(shape, dtype)


@st.composite
def log_bytes(draw) -> bytes:
    """log.npz's bytes: an archive of generated arrays (keys dropped or added at times), sometimes
    compressed, cut short or with a byte changed; or any bytes."""
    if draw(st.integers(0, 9)) == 0:
        event("log: random bytes")
        return draw(st.binary(max_size=300))
    quiet = draw(st.integers(0, 2)) == 0  # a third of the logs: every array usable, only the values free
    n = draw(st.sampled_from([2, 3, 40] if quiet else [1, 2, 3, 40]))
    log = {}
    for key, row in {**LOG_SHAPES, **OPTIONAL_SHAPES}.items():
        if key in OPTIONAL_SHAPES and draw(st.booleans()):
            continue
        if not quiet and draw(st.integers(0, 15)) == 0:
            continue  # a missing key
        log[key] = draw(arrays(n, row, quiet))
    if draw(st.integers(0, 5)) == 0:
        log["extra"] = np.zeros(3)
    buf = io.BytesIO()
    (np.savez_compressed if draw(st.booleans()) else np.savez)(buf, **log)
    data = buf.getvalue()
    damage = draw(st.integers(0, 7)) if not quiet else 2
    if damage == 0:
        event("log: cut short")
        return data[: draw(st.integers(0, len(data)))]
    if damage == 1:
        event("log: a byte changed")
        at = draw(st.integers(0, len(data) - 1))
        return data[:at] + bytes([data[at] ^ draw(st.integers(1, 255))]) + data[at + 1:]
    return data


JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)


@st.composite
def summary_bytes(draw) -> bytes:
    """summary.json's bytes: a plausible summary with values replaced by any JSON, any JSON, or any bytes."""
    kind = draw(st.integers(0, 9))
    if kind == 0:
        return draw(st.binary(max_size=200))
    if kind == 1:
        return json.dumps(draw(JSON)).encode()
    summary = {"scenario": "fuzz", "plant": "analytic", "controller": "lqr_dob", "status": "completed", "t_end": 0.04}
    for key in draw(st.lists(st.sampled_from([*summary, "other"]), max_size=3)) if kind < 6 else []:
        summary[key] = draw(JSON | st.sampled_from(["diverged", "fell", "a $\\frac{$ b", "\x00\n"]))
    return json.dumps(summary).encode()


@FUZZ
@given(log=log_bytes(), summary=summary_bytes())
def test_plot_on_any_input_is_0_or_2_never_1(workdir: Path, log: bytes, summary: bytes, capsys) -> None:
    tmp = Path(tempfile.mkdtemp(dir=workdir))
    try:
        d = tmp / "run"
        d.mkdir()
        (d / "log.npz").write_bytes(log)
        (d / "summary.json").write_bytes(summary)
        capsys.readouterr()
        rc = main(["plot", str(d)])
        err = capsys.readouterr().err
        if rc == EXIT_OK:
            event("exit 0")
            assert {p.name for p in d.glob("*.png")} >= set(PLOT_FILES)
        else:
            assert rc == EXIT_BAD_INPUT, err
            lines = err.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith(f"twir: error: {d}/"), err
            event("exit 2 at " + lines[0].removeprefix(f"twir: error: {d}/").split(": ")[1][:20])
            assert sorted(p.name for p in d.iterdir()) == ["log.npz", "summary.json"]  # no PNG left
            assert (d / "log.npz").read_bytes() == log and (d / "summary.json").read_bytes() == summary
        assert sorted(p.name for p in tmp.iterdir()) == ["run"]  # no temporary folder left beside
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
