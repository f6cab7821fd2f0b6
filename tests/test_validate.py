"""Cross-validation (twir_mj.studies.validation, `twir validate`): MuJoCo against the paper's analytic model.

Every bound is a named tolerance of twir_mj.studies.validation (twir_mj/studies/validation/checks.py; its docstring derives it from the physics);
the mutation tests show the checks catch a 20 % error in the wheel damping or the body inertia.
Expensive runs are shared through module-scoped fixtures; closed-loop runs are shortened to the
start transient (1 s), where the largest differences between the plants occur.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Sequence

import mujoco
import numpy as np
import pytest
from conftest import assert_page_shows_its_figures

from twir_mj.studies import validation as V
from twir_mj.cli import EXIT_BAD_INPUT, main
from twir_mj.plants.mjcf import NAMES, build_model, build_spec
from twir_mj.model.equations import linear_ab
from twir_mj.model.params import PAPER, perturbed
from twir_mj.plants import MujocoPlant, zero_disturbance
from twir_mj.scenario.schema import load_scenario, shortened
from twir_mj.model.state import S

PARAM_SETS = ("none", "case3")
MUTATION = 1.2
"""The deliberate model error the validation must catch: ×1.2 (20 %)."""
SHORT_CLOSED_LOOP = 1.0
"""Closed-loop runs in these tests [s]: the start transient (θ0 = 0.3 rad) holds the largest
differences; after it the feedback keeps both plants together (the full runs are in the report)."""


def failed(checks: Sequence[V.Check]) -> list[str]:
    return [f"{c.case}/{c.name}: {c.measured} vs {c.expected} (tol {c.tol})" for c in checks if not c.ok]


@pytest.fixture(scope="module", params=PARAM_SETS)
def lin(request) -> V.Linearisation:
    return V.compare_linearization(perturbed(request.param), case=request.param)


def mutated_model(p, *, damping: float = 1.0, inertia: float = 1.0) -> mujoco.MjModel:
    """build_spec(p) with the wheel damping and/or the body inertia scaled (a wrong MJCF)."""
    spec = build_spec(p)
    for w in (NAMES.left_wheel, NAMES.right_wheel):
        joint = spec.joint(w)
        joint.damping = [joint.damping[0] * damping, *joint.damping[1:]]
    chassis = spec.body(NAMES.chassis)
    chassis.inertia = [v * inertia for v in chassis.inertia]
    return spec.compile()


# 1. Parameters -------------------------------------------------------------------------------


@pytest.mark.parametrize("name", PARAM_SETS)
def test_compiled_model_carries_the_parameters_exactly(name: str) -> None:
    p = perturbed(name)
    checks = V.check_parameters(build_model(p), p, case=name)
    assert not failed(checks)
    got = V.model_parameters(build_model(p))
    # About the right points and axes: CoM l above the axle, J about the axle, K about x and z.
    assert got["l"] == pytest.approx(p.l, rel=V.PARAM_REL_TOL)
    assert got["I2"] == pytest.approx(p.M * p.l**2 / 2, rel=V.PARAM_REL_TOL)
    assert got["J_L"] == pytest.approx(p.m * p.r**2 / 2, rel=V.PARAM_REL_TOL)
    assert got["K1_R"] == got["K2_R"] == pytest.approx(p.m * p.r**2 / 4, rel=V.PARAM_REL_TOL)
    assert got["d"] == pytest.approx(p.d, rel=V.PARAM_REL_TOL)


@pytest.mark.parametrize(
    ("kwargs", "wrong"),
    [({"damping": MUTATION}, {"C_L (axle damping)", "C_R (axle damping)"}),
     ({"inertia": MUTATION}, {"I1 (body roll, about CoM)", "I2 (body pitch, about CoM)", "I3 (body yaw, about CoM)"})],
    ids=["damping", "inertia"],
)
def test_parameter_check_catches_a_20_percent_error(kwargs: dict, wrong: set[str]) -> None:
    checks = V.check_parameters(mutated_model(PAPER, **kwargs), PAPER)
    assert {c.name for c in checks if not c.ok} == wrong


# 2. Linearisation ----------------------------------------------------------------------------


def test_linearisation_entries_within_the_contact_tolerance(lin: V.Linearisation) -> None:
    assert not failed(lin.checks)
    for row in lin.entries:
        assert abs(row.rel_diff_damping_part) <= V.LIN_REL_TOL, row


def test_closed_forms_reproduce_the_printed_eq_43_44() -> None:
    A, B = linear_ab(PAPER)
    assert np.all(np.abs(A[S.DX :] - V.PRINTED_A2) <= V.PRINTED_A_DIGIT)
    assert np.all(np.abs(B[S.DX :] - V.PRINTED_B2) <= V.PRINTED_B_DIGIT)


def test_contact_term_is_the_only_large_residual_of_a44() -> None:
    """Raw a44 differs by ≈ 1 % (measured −32.17 vs −32.47); the C = 0 linearisation explains it."""
    out = V.compare_linearization(PAPER, printed=False)
    a44 = next(r for r in out.entries if r.entry == "a44")
    assert 0 < a44.contact_term < 0.02 * abs(a44.closed_form)  # soft contact: small, anti-damping
    assert abs(a44.rel_diff_damping_part) < abs(a44.rel_diff)


def test_eigenvalues_within_their_propagated_bands(lin: V.Linearisation) -> None:
    for key, ev in lin.eigenvalues.items():
        assert np.all(np.abs(ev.mujoco - ev.closed_form) <= ev.tol), key
    # The printed eq. (43)–(45) closed loop is stable, on both models.
    assert np.all(lin.eigenvalues["A-BK"].mujoco.real < 0)


@pytest.mark.parametrize("kwargs", [{"damping": MUTATION}, {"inertia": MUTATION}], ids=["damping", "inertia"])
def test_linearisation_check_catches_a_20_percent_error(kwargs: dict) -> None:
    out = V.compare_linearization(PAPER, model=mutated_model(PAPER, **kwargs), printed=False)
    bad = {c.name.split()[0] for c in out.checks if not c.ok and c.section == "linearisation"}
    if "damping" in kwargs:
        assert {"a44", "a45", "a54", "a55", "a66"} <= bad
    else:  # I2 enters Λ (pitch and forward entries), I1 = I3 the yaw inertia (a66 via C, b6)
        assert {"b6", "a52"} <= bad


# 3. Open loop --------------------------------------------------------------------------------


def test_contact_recorder_steps_exactly_like_the_plain_plant() -> None:
    plain, rec = MujocoPlant(PAPER), V.ContactRecorder(PAPER)
    x0 = np.array([0.0, 0.05, 0.0, 0.0, 0.0, 0.0])
    plain.reset(x0)
    rec.reset(x0)
    for k in range(100):
        u = np.array([0.01 * math.sin(0.1 * k), -0.02])
        plain.advance(u, zero_disturbance, k * 1e-3, 1e-3)
        rec.advance(u, zero_disturbance, k * 1e-3, 1e-3)
    assert np.array_equal(plain.sense(), rec.sense())
    assert len(rec.log().t) == 100


@pytest.fixture(scope="module")
def open_loop_runs() -> dict[tuple[str, str], V.OpenLoopRun]:
    return {(name, e.name): V.open_loop(perturbed(name), e, case=name) for name in PARAM_SETS for e in V.OPEN_LOOP_INPUTS}


def test_open_loop_plants_agree_over_their_valid_horizon(open_loop_runs: dict) -> None:
    for key, run in open_loop_runs.items():
        assert not failed(run.checks), key
        assert run.horizon > 0.3, key  # at least 0.3 s compared before a fall
        diff = run.x_mujoco - run.x_analytic
        assert np.max(np.abs(diff[:, S.THETA])) <= V.OPEN_LOOP_ANGLE_TOL


def test_open_loop_fall_time_agrees(open_loop_runs: dict) -> None:
    for name in PARAM_SETS:
        tf = open_loop_runs[(name, "tilt_zero_torque")].t_fall
        assert tf.mujoco == pytest.approx(tf.analytic, rel=V.OPEN_LOOP_TFALL_TOL)


def test_open_loop_catches_a_wrong_body_inertia() -> None:
    """With I2 20 % too large the MuJoCo robot falls measurably later than the analytic one."""
    exp = V.OPEN_LOOP_INPUTS[0]
    run = V.open_loop(PAPER, exp, model=mutated_model(PAPER, inertia=MUTATION))
    assert failed(run.checks)


# 4–5. Closed loop and contact -----------------------------------------------------------------


@pytest.fixture(scope="module")
def closed_loop_runs() -> dict[str, V.ClosedLoopRun]:
    out = {}
    for f in V.paper_cases():
        sc = shortened(load_scenario(f), SHORT_CLOSED_LOOP)
        out[sc.name] = V.closed_loop(sc)
    return out


def test_closed_loop_paper_cases_agree_on_both_plants(closed_loop_runs: dict) -> None:
    assert len(closed_loop_runs) == 7
    for name, cl in closed_loop_runs.items():
        assert cl.status == V.ByPlant(mujoco="completed", analytic="completed"), name
        assert not failed(cl.checks), name
        assert cl.diffs.psi.max <= V.CLOSED_LOOP_PSI_TOL, name
        if cl.contact.events.event_duration == 0:  # rolling throughout: nominal bounds
            assert cl.diffs.theta.max <= V.CLOSED_LOOP_THETA_TOL, name
            assert cl.diffs.x.max <= V.CLOSED_LOOP_X_TOL, name
            assert cl.diffs.d_hat.max <= V.CLOSED_LOOP_DHAT_TOL, name


def test_no_paper_case_lifts_a_wheel_so_no_tolerance_is_widened(closed_loop_runs: dict) -> None:
    """With the adopted contact (solref 16 ms, solimp 0.9125 0.96) no paper case lifts a wheel;
    case 3's first compensation only holds friction at its limit for a few ms (measured), so every
    closed-loop check passes with the nominal bounds."""
    widened = {name for name, cl in closed_loop_runs.items() if any(c.widened for c in cl.checks)}
    assert widened == set()
    assert all(cl.contact.events.liftoff_periods == 0 for cl in closed_loop_runs.values())
    ev = closed_loop_runs["paper_case3"].contact.events
    assert ev.saturated_periods > 0 and ev.t_last_event is not None and ev.t_last_event <= V.CONTACT_EVENT_WINDOW


def test_the_previous_stiffer_contact_lifts_a_wheel_in_case_3() -> None:
    """The options experiment's "solref0.012" contact (the default before the comparison):
    case 3's start lifts a wheel, and only that contact event widens the closed-loop bounds."""
    sc = shortened(load_scenario(V.paper_cases()[3]), SHORT_CLOSED_LOOP)
    assert sc.name == "paper_case3"
    cl = V.closed_loop(sc, model=V.variant_model("solref0.012", sc.plant.params()))
    ev = cl.contact.events
    assert ev.liftoff_periods > 0 and ev.saturated_periods > 0
    theta = next(c for c in cl.checks if c.name == "max |Δθ|")
    assert theta.measured > V.CLOSED_LOOP_THETA_TOL and theta.widened and "lifted off" in theta.cause
    assert not failed(cl.checks)


def test_contact_diagnostics_are_physical(closed_loop_runs: dict) -> None:
    for name, cl in closed_loop_runs.items():
        c = cl.contact.summary
        p = cl.result_mujoco.scenario.plant.params()
        assert c.ncon_max == 2, name  # one point per sphere wheel, the chassis never touches
        assert 0 < c.max_penetration < 0.1 * p.r, name
        assert 0.0 <= c.left_share_min <= c.left_share_mean <= c.left_share_max <= 1.0, name
        assert c.max_friction_ratio <= V.FRICTION_RATIO_LIMIT * (1 + 1e-6), name
        assert cl.contact.max_friction_ratio_after_window < V.SATURATION_FRACTION * V.FRICTION_RATIO_LIMIT, name
        assert c.max_slip_speed_after_50ms <= V.SLIP_SPEED_TOL, name


def test_odometry_over_reads_by_the_rolling_radius_deficit() -> None:
    """Rolling without slip on a soft contact: the path is r − δ/2 per radian, odometry reads r."""
    sc = shortened(load_scenario(V.paper_cases()[0]), 6.0)
    p = sc.plant.params()
    sc_plant = V.ContactRecorder(p)
    from twir_mj.sim.loop import simulate

    res = simulate(sc, sc_plant)
    odo = V.odometry_vs_path(res.t, res.x, res.pos_xy)
    delta = V.rest_penetration(build_model(p), p)
    predicted = delta / (2 * p.r)
    assert odo.path_length > 1.0
    assert odo.final_error / odo.path_length == pytest.approx(predicted, rel=0.25)
    assert odo.rel_error <= V.ODOMETRY_REL_TOL


# CLI -----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv",
    [["--perturbation", "case9"], ["--duration", "-1"], ["--duration", "nan"]],
    ids=["perturbation", "negative-duration", "nan-duration"],
)
def test_cli_bad_input_exits_2_and_writes_nothing(tmp_path: Path, argv: list[str], capsys) -> None:
    out = tmp_path / "out"
    assert main(["validate", "--out", str(out), *argv]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--" in err
    assert not out.exists()


def test_cli_writes_the_report(tmp_path: Path, capsys, monkeypatch) -> None:
    """The report, and the folder describing itself (issue 21): provenance.json, collected as the
    command started, and index.html, written last, whose every figure loads in Chromium."""
    out = tmp_path / "val"
    argv = ["validate", "-o", str(out), "--perturbation", "none", "--duration", "0.3"]
    monkeypatch.setattr(sys, "argv", ["twir", *argv])
    rc = main(argv)
    data = json.loads((out / "validation.json").read_text())
    assert rc == (0 if data["passed"] else 1)
    assert data["passed"], data["failed"]
    assert {cl["scenario"] for cl in data["closed_loop"]} >= {"paper_case1", "paper_case2"}
    md = (out / "validation.md").read_text()
    assert "do not edit by hand" in md and "## 5. Contact diagnostics" in md
    pngs = sorted(out.glob("*.png"))
    assert len(pngs) >= 4 and all(p.stat().st_size < 100_000 for p in pngs)
    assert "validation: PASSED" in capsys.readouterr().out
    assert json.loads((out / "provenance.json").read_text())["command"] == ["twir", *argv]
    assert sorted(p.name for p in out.iterdir() if p.suffix != ".png") == [
        "index.html", "provenance.json", "validation.json", "validation.md"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["val"]  # no staging folder left beside
    page = (out / "index.html").read_text(encoding="utf-8")
    assert 'data-kind="validate"' in page and f"PASSED: {data['n_checks']} of {data['n_checks']} checks" in page
    assert page.count("<img ") == len(pngs)  # every figure on the page, once
    work = tmp_path / "browser"
    work.mkdir()
    assert_page_shows_its_figures(out / "index.html", work)


def test_contact_uses_the_wheel_colliders_parameters() -> None:
    """Priority 1 on the wheel colliders: the contact's solref/solimp are the ones in twir.xml."""
    plant = MujocoPlant(PAPER)
    plant.reset(np.zeros(6))
    model, data = plant.model, plant.data
    geom = model.geom(NAMES.wheel_collision(NAMES.left_wheel))
    assert data.ncon == 2
    for i in range(data.ncon):
        assert np.array_equal(data.contact[i].solref, geom.solref)
        assert np.array_equal(data.contact[i].solimp, geom.solimp)


def test_every_options_variant_builds_and_keeps_the_parameters() -> None:
    for name in V.VARIANTS:
        model = V.variant_model(name, PAPER)
        assert not failed(V.check_parameters(model, PAPER)), name


def test_the_contact_table_shows_a_dash_where_a_fallen_run_has_no_figure() -> None:
    """A closed-loop check run that fell in its first 50 ms has no after-50-ms figures (None): the
    report says "—" there instead of failing to format it (twir validate exited 1 on such a robot)."""
    from twir_mj.studies.validation.report_markdown import _contact_figure

    f = _contact_figure({"max_slip_speed": 65.3, "max_slip_speed_after_50ms": None, "x": float("nan")})
    assert (f("max_slip_speed", ".3g"), f("max_slip_speed_after_50ms", ".3g"), f("x", ".2f"), f("absent", ".2f")) == (
        "65.3", "—", "—", "—")
    assert f("max_slip_speed", ".0f", 1e3) == "65300"
