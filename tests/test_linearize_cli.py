"""`twir linearize`: the labelled A, B, eigenvalues of A and A − BK, controllability rank; --json with
names and eigenvalues as [re, im] pairs; --plant as every command (mujoco by default), --source
deprecated; bad options in one line."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from twir_mj.cli import EXIT_BAD_INPUT, main
from twir_mj.commands.linearize import format_eigenvalues, format_number
from twir_mj.controllers.paper import PAPER_K, PAPER_QC, PAPER_RC, lqr_gain
from twir_mj.model.equations import linear_ab
from twir_mj.model.params import PAPER
from twir_mj.model.state import INPUT_NAMES, STATE_NAMES


def _json(capsys, *argv: str) -> dict:
    assert main(["linearize", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_json_has_names_eigenvalues_as_pairs_and_the_rank(capsys) -> None:
    data = _json(capsys, "--plant", "analytic")
    assert data["states"] == list(STATE_NAMES) and data["inputs"] == list(INPUT_NAMES)
    assert (data["plant"], data["perturbation"], data["gain"]) == ("analytic", "none", "paper_eq45")
    A, B = linear_ab(PAPER)
    np.testing.assert_array_equal(data["A"], A)
    np.testing.assert_array_equal(data["B"], B)
    np.testing.assert_array_equal(data["K"], PAPER_K)
    assert data["controllability_rank"] == 6
    for key, M in (("eig_A", A), ("eig_closed_loop", A - B @ PAPER_K)):
        pairs = np.array(data[key])
        assert pairs.shape == (6, 2)  # [re, im] for each eigenvalue
        got = np.sort_complex(pairs[:, 0] + 1j * pairs[:, 1])
        np.testing.assert_allclose(got, np.sort_complex(np.linalg.eigvals(M)), rtol=1e-9, atol=1e-9)
    closed = np.array(data["eig_closed_loop"])
    assert closed[:, 0].max() < 0 and np.abs(closed[:, 1]).max() > 0.1  # stable, with one oscillating pair
    assert np.array(data["eig_A"])[:, 0].max() > 7  # the inverted pendulum's unstable mode


def test_gain_lqr_is_the_stated_weights_design_on_the_model_shown(capsys) -> None:
    data = _json(capsys, "--plant", "analytic", "--gain", "lqr")
    A, B = linear_ab(PAPER)
    np.testing.assert_allclose(data["K"], lqr_gain(A, B, PAPER_QC, PAPER_RC), rtol=1e-12)
    assert not np.allclose(data["K"], PAPER_K, atol=0.05)  # §4's Q_c, R_c do not give eq. (45)
    assert np.array(data["eig_closed_loop"])[:, 0].max() < 0


def _assert_close_entrywise(got, want, name: str, *, rtol: float, zero_atol: float) -> None:
    """Each entry of `got` within `rtol` of the analytic entry where that is non-zero; within
    `zero_atol` of 0 where the analytic entry is structurally zero (a kinematic row, a decoupled yaw)."""
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    assert got.shape == want.shape, (name, got.shape)
    zero = want == 0
    np.testing.assert_allclose(got[~zero], want[~zero], rtol=rtol, atol=0, err_msg=f"{name}: non-zero entries")
    np.testing.assert_allclose(got[zero], 0.0, rtol=0, atol=zero_atol, err_msg=f"{name}: structurally zero entries")


def test_the_default_plant_is_mujoco_as_in_every_command(capsys) -> None:
    """MuJoCo's A, B are finite differences of the MJCF model, whose wheel-ground contact is soft
    (solref/solimp: the wheel sinks a little and the contact adds compliance and damping), so they are
    close to eq. (7)'s, not equal: measured 0.19-0.34 % off on B's entries and at most 1.1 % on A's
    (d/dt dx by dx, the contact damping), hence rtol 2 % per entry. What eq. (7) has as 0 stays
    ~0 (|A| <= 4e-7 there from the differencing, B's kinematic rows exactly 0): atol 1e-5, six
    orders below the smallest non-zero entry (~1.07)."""
    data = _json(capsys)
    assert data["plant"] == "mujoco"
    A, B = linear_ab(PAPER)
    _assert_close_entrywise(data["B"], B, "B", rtol=0.02, zero_atol=1e-5)
    _assert_close_entrywise(data["A"], A, "A", rtol=0.02, zero_atol=1e-5)
    assert not np.array_equal(data["B"], B)  # soft contacts: not exact


def test_text_is_labelled_and_has_no_negative_zero(capsys) -> None:
    assert main(["linearize", "--plant", "mujoco"]) == 0  # MuJoCo's A holds ±1e-17 entries
    out = capsys.readouterr().out
    assert not re.search(r"-0(\.0*)?(?![.\d])", out), out  # no "-0", "-0.0000"
    lines = out.splitlines()
    start = lines.index("A (row i: d/dt of state i; SI units, rad):") + 1
    assert lines[start].split() == list(STATE_NAMES)  # A's columns
    block = [line.split() for line in lines[start + 1 : start + 1 + len(STATE_NAMES)]]
    assert [row[0] for row in block] == list(STATE_NAMES)  # A's rows
    assert block[0][1:] == ["0", "0", "0", "1.0000", "0", "0"]  # d/dt x = dx (eq. 7)
    assert any(line.split() == list(INPUT_NAMES) for line in lines)  # B's columns
    assert any(line.startswith("tau_L") for line in lines)  # K's rows
    assert "eigenvalues of A (open loop) [1/s]: " in out and "eigenvalues of A - BK (closed loop) [1/s]: " in out
    assert "controllability rank: 6 of 6" in out
    assert "±" in out.split("closed loop")[-1]  # the conjugate pair shown once, as re ± im j


def test_source_still_works_for_one_release_and_warns_once(capsys) -> None:
    assert main(["linearize", "--source", "analytic", "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["plant"] == "analytic"
    warnings = captured.err.strip().splitlines()
    assert warnings == ["twir: warning: --source is deprecated and will be removed in the next release; use --plant"]


@pytest.mark.parametrize("argv, says", [
    (["--perturbation", "case9"], "--perturbation: expected one of"),
    (["--gain", "hinf"], "--gain: invalid choice"),
    (["--plant", "gazebo"], "--plant: invalid choice"),
    (["--source", "gazebo"], "--source: invalid choice"),
])
def test_bad_options_exit_2_in_one_line(argv, says, capsys) -> None:
    try:
        code = main(["linearize", *argv])
    except SystemExit as exc:  # argparse's own errors (cli's parser: one line, exit 2)
        code = exc.code
    assert code == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0], err


def test_number_and_eigenvalue_formats() -> None:
    assert [format_number(v) for v in (-1e-17, -0.0, 0.0, 1.0, -14.50174)] == ["0", "0", "0", "1.0000", "-14.5017"]
    assert format_number(-0.00004, strip=True) == "0" and format_number(2.50, strip=True) == "2.5"
    assert format_eigenvalues([-4 - 2.5j, -4 + 2.5j, -1.0, 0.0]) == "-4 ± 2.5j, -1, 0"
    assert format_eigenvalues([1j]) == "0 ± 1j"  # a lone complex value is still shown
