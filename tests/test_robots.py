"""A user's robot: `robot:` by name, file or inline mapping; `plant.perturbation` by name or Δ.

The class of robots, not the shipped ones: light to heavy, short to tall, inertias given or by
the paper's formulas; the controllers are designed on the robot's nominal parameters and the
plants built on the perturbed ones; every error path names the file and the key; MuJoCo agrees
with the analytic plant on them within the validation's closed-loop tolerances.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from twir_mj.cli import main
from twir_mj.controllers.registry import build_controller
from twir_mj.errors import EXIT_BAD_INPUT, EXIT_OK, ScenarioError
from twir_mj.model.params import PAPER, PERTURBATIONS, Params
from twir_mj.model.state import S
from twir_mj.resources import robots_dir, shipped_robots
from twir_mj.scenario.schema import load_scenario, parse_scenario, shortened, with_changes
from twir_mj.sim.loop import simulate
from twir_mj.sim.robot import nominal_params, robot_record, scenario_controller, scenario_model, scenario_plant, true_params

ROOT = Path(__file__).resolve().parent.parent
ROBOT_SCENARIOS = sorted((ROOT / "scenarios" / "robots").glob("*.yaml"))

LQR = {"lqr": {"Q": [1.0, 10.0, 1.0, 0.1, 0.1, 0.1], "R": [10.0, 10.0]}}
"""One LQR weighting, designed anew on each robot's own A, B (eq. 13). R = 10 keeps the fastest
closed-loop pole of every robot below (1 ms)⁻¹ × 0.4 (the light one's is −384 /s): a
continuous design held over T_s = 1 ms needs |λ| T_s well below 1."""
BASE = {
    "duration": 1.0,
    "initial_state": {"theta": 0.05},
    "reference": {"kind": "setpoint", "x": 0.2, "psi": 0.2},
    "controller": {"kind": "lqr_dob", "gain": LQR},
}
TALL_BOX = (0.1, 0.2, 0.8)
"""The tall robot's body as a box, depth × width × height [m]: its inertias are the box's (the
paper's formulas would give I2 = M l²/2 > I1 + I3 = M d², not a rigid body)."""


def _box(M: float, a: float, b: float, c: float) -> dict[str, float]:
    return {"I1": M * (b**2 + c**2) / 12, "I2": M * (a**2 + c**2) / 12, "I3": M * (a**2 + b**2) / 12}


ROBOTS: dict[str, dict[str, float]] = {
    "light": {"M": 0.4, "m": 0.03, "l": 0.06, "d": 0.15, "r": 0.03, "C": 0.003},
    "paper-like": {"M": 0.765, "m": 0.03, "l": 0.1, "d": 0.195, "r": 0.033, "C": 0.005},
    "short-wide": {"M": 1.5, "m": 0.15, "l": 0.03, "d": 0.4, "r": 0.1, "C": 0.01},
    "tall": {"M": 2.0, "m": 0.1, "l": 0.4, "d": 0.2, "r": 0.05, "C": 0.01, **_box(2.0, *TALL_BOX)},
    "heavy-wheels": {"M": 3.0, "m": 0.6, "l": 0.15, "d": 0.3, "r": 0.08, "C": 0.02, "J": 0.0019, "K": 0.001},
}
"""Robots across the class: masses 0.4–3 kg, CoM 0.03–0.4 m above the axle, wheels 0.02–0.1 m,
inertias by the paper's formulas or given (the tall body's, the heavy wheels')."""


def scenario(robot, **changes) -> object:
    return parse_scenario(BASE | {"robot": robot} | changes, "test.yaml")


def write(path: Path, data) -> Path:
    path.write_text(yaml.safe_dump(data) if not isinstance(data, str) else data)
    return path


# The paper's robot is the default, exactly ---------------------------------------------------------------
def test_the_shipped_paper_robot_is_the_papers_table_exactly() -> None:
    sc = parse_scenario(BASE, "test.yaml")
    assert sc.robot.label == "paper" and nominal_params(sc) is PAPER
    assert scenario(str(robots_dir() / "paper.yaml")).robot.params() == PAPER  # the file itself, as a path
    named = scenario("paper")
    assert nominal_params(named) == PAPER and true_params(named) == PAPER
    assert "robot" not in sc.model_dump(exclude_unset=True)  # nothing added to a file that names none


def test_robot_paper_or_none_gives_the_same_log_bit_for_bit() -> None:
    a = simulate(parse_scenario(BASE | {"duration": 0.2}, "a.yaml"), "analytic")
    b = simulate(scenario("paper", duration=0.2), "analytic")
    for name, arr in a.arrays().items():
        assert np.array_equal(arr, b.arrays()[name]), name


def test_shipped_robots_are_listed_and_each_reads() -> None:
    names = shipped_robots()
    assert list(names)[0] == "paper" and "heavy" in names
    for name in names:
        sc = scenario(name)
        assert sc.robot.label == name and sc.model_dump(exclude_unset=True)["robot"] == name
    assert main(["list", "robots"]) == EXIT_OK


# Name, file and inline mapping mean the same robot -------------------------------------------------------
@pytest.mark.parametrize("kind", sorted(ROBOTS))
def test_a_robot_inline_or_in_a_file_gives_its_parameters(tmp_path: Path, kind: str) -> None:
    numbers = ROBOTS[kind]
    inline = scenario({"name": kind, **numbers})
    path = write(tmp_path / "robot.yaml", {"name": kind, **numbers})
    from_file = scenario(str(path))
    expected = Params(**numbers)
    assert nominal_params(inline) == nominal_params(from_file) == expected
    assert from_file.robot.source == str(path) and inline.robot.source is None
    assert from_file.model_dump()["robot"] == str(path)  # written back as the scenario wrote it
    assert with_changes(from_file, duration=0.5).robot == from_file.robot
    assert set(expected.explicit_inertias) == {k for k in ("J", "K", "I1", "I2", "I3") if k in numbers}


def test_a_relative_robot_file_is_relative_to_the_scenario_file(tmp_path: Path) -> None:
    (tmp_path / "robots").mkdir()
    write(tmp_path / "robots" / "mine.yaml", {"name": "mine", **ROBOTS["light"]})
    sc_path = write(tmp_path / "run.yaml", BASE | {"robot": "robots/mine.yaml"})
    sc = load_scenario(sc_path)
    assert sc.robot.label == "mine" and nominal_params(sc) == Params(**ROBOTS["light"])


# Nominal for the controller, true for the plants ---------------------------------------------------------
@pytest.mark.parametrize("kind", sorted(ROBOTS))
def test_plants_use_the_true_parameters_and_the_controller_the_nominal(kind: str) -> None:
    from twir_mj.studies.validation.parameters import model_parameters

    sc = scenario(ROBOTS[kind], plant={"perturbation": {"M": 0.2, "l": 0.01}})
    nominal, true = nominal_params(sc), true_params(sc)
    assert true.M == pytest.approx(nominal.M + 0.2) and true.l == pytest.approx(nominal.l + 0.01)
    assert scenario_plant(sc, "analytic").params == true
    measured = model_parameters(scenario_model(sc))  # build_model writes the true robot
    for key in ("M", "l", "d", "I1", "I2", "I3"):
        assert measured[key] == pytest.approx(getattr(true, key), rel=1e-9), key
    assert measured["r_L"] == pytest.approx(true.r, rel=1e-9) and measured["J_L"] == pytest.approx(true.J, rel=1e-9)
    x = np.array([0.01, 0.03, 0.0, 0.1, -0.2, 0.0])
    ref = sc.reference.build()(0.0)
    got = scenario_controller(sc)
    on_nominal = build_controller(sc.controller, sc.control_period, nominal)
    on_true = build_controller(sc.controller, sc.control_period, true)
    for c in (got, on_nominal, on_true):
        c.reset(x)
    u = got.step(0.0, x, ref)
    assert np.array_equal(u, on_nominal.step(0.0, x, ref))
    assert not np.allclose(u, on_true.step(0.0, x, ref))  # the truth differs, and it is not what it sees


@pytest.mark.parametrize("kind", sorted(ROBOTS))
def test_an_lqr_designed_for_the_robot_balances_it_on_the_analytic_plant(kind: str) -> None:
    result = simulate(scenario(ROBOTS[kind], duration=6.0), "analytic")
    assert result.status == "completed"
    assert np.max(np.abs(result.x[:, S.THETA])) <= 2 * BASE["initial_state"]["theta"]  # no swing beyond twice the start
    assert abs(result.x[-1, S.THETA]) < 0.2 * BASE["initial_state"]["theta"]  # upright again (the x pole is slow)
    assert abs(result.x[-1, S.PSI] - BASE["reference"]["psi"]) < 1e-3  # turned to the heading asked


# Perturbations: by name, by mapping, scaled --------------------------------------------------------------
def test_a_mapping_of_case3s_deltas_is_case3() -> None:
    d = PERTURBATIONS["case3"]
    mapping = {"M": d.dM, "m": d.dm, "l": d.dl, "d": d.dd, "r": d.dr, "C": d.dC}
    for robot in ("paper", ROBOTS["tall"]):
        by_name = scenario(robot, plant={"perturbation": "case3", "perturbation_scale": {"M": 0.5}})
        by_map = scenario(robot, plant={"perturbation": mapping, "perturbation_scale": {"M": 0.5}})
        assert true_params(by_name) == true_params(by_map)
        assert true_params(by_map).M == pytest.approx(nominal_params(by_map).M + 0.5 * d.dM)
    tall = scenario(ROBOTS["tall"], plant={"perturbation": mapping})
    # explicit inertias scale with their mass (a heavier body of the same shape), not with a length
    true, spec = true_params(tall), ROBOTS["tall"]
    assert true.I2 == pytest.approx(spec["I2"] * (spec["M"] + d.dM) / spec["M"], rel=1e-15)
    wheels = ROBOTS["heavy-wheels"]
    assert true_params(scenario(wheels, plant={"perturbation": mapping})).J == pytest.approx(
        wheels["J"] * (wheels["m"] + d.dm) / wheels["m"], rel=1e-15)
    length_only = scenario(ROBOTS["tall"], plant={"perturbation": {"l": 0.1, "d": 0.05, "r": 0.01}})
    assert true_params(length_only).I1 == spec["I1"]
    assert scenario("paper", plant={"perturbation": "case3"}).plant.perturbation_record() == "case3"
    assert by_map.plant.perturbation_record() == mapping


# Errors: one line naming the file and the key ------------------------------------------------------------
def _error(robot, tmp_path: Path | None = None, **changes) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        scenario(robot, **changes)
    assert "\n" not in str(info.value)
    return info.value


@pytest.mark.parametrize(
    "robot, key, words",
    [
        ("heavvy", "robot", ["did you mean 'heavy'", "paper"]),
        ("robt.yaml", "robot", ["no file 'robt.yaml'"]),
        (5, "robot", ["a shipped robot's name"]),
        ({"M": 1.0}, "robot.m", ["required", "wheel"]),
        ({**ROBOTS["light"], "M": -1.0}, "robot.M", ["greater than 0"]),
        ({**ROBOTS["light"], "M": float("nan")}, "robot.M", ["finite"]),
        ({**ROBOTS["light"], "r": 50.0}, "robot.r", ["less than or equal to 10"]),
        ({**ROBOTS["light"], "mass": 1.0}, "robot.mass", ["unknown key"]),
        ({k: v for k, v in ROBOTS["tall"].items() if not k.startswith("I")}, "robot.I2", ["l > √2 d", "I1, I2, I3"]),
        ({**ROBOTS["light"], "J": 1.0}, "robot.J", ["rigid wheel"]),
        ({"mjcf": "x.xml", "M": 1.0}, "robot.M", ["not with mjcf"]),
        ({**ROBOTS["light"], "chassis": "base"}, "robot.chassis", ["only with mjcf"]),
    ],
    ids=lambda v: None if not isinstance(v, str) else v[:20],
)
def test_a_bad_robot_names_the_scenario_and_the_key(robot, key: str, words: list[str]) -> None:
    err = _error(robot)
    assert err.source == "test.yaml" and err.key == key
    for w in words:
        assert w in err.expected, (w, err.expected)


def test_a_missing_robot_file_suggests_the_closest_file(tmp_path: Path) -> None:
    write(tmp_path / "robot.yaml", ROBOTS["light"])
    err = _error(str(tmp_path / "robt.yaml"))
    assert err.key == "robot" and "no file 'robt.yaml'" in err.expected and "did you mean 'robot.yaml'" in err.expected


@pytest.mark.parametrize(
    "content, key, words",
    [
        ({**ROBOTS["light"], "M": 0.0}, "M", ["greater than 0"]),
        ({**ROBOTS["light"], "Mass": 1.0}, "Mass", ["unknown key"]),
        ({k: v for k, v in ROBOTS["light"].items() if k != "C"}, "C", ["required"]),
        ("M: [1, 2", "line", ["YAML"]),
        ("- 1\n", "(top level)", ["mapping"]),
    ],
    ids=["zero-mass", "unknown-key", "missing-C", "bad-yaml", "not-a-mapping"],
)
def test_a_bad_robot_file_names_that_file_and_its_key(tmp_path: Path, capsys, content, key: str, words: list[str]) -> None:
    robot = write(tmp_path / "bad_robot.yaml", content)
    sc_path = write(tmp_path / "run.yaml", BASE | {"robot": "bad_robot.yaml"})
    with pytest.raises(ScenarioError) as info:
        load_scenario(sc_path)
    assert Path(info.value.source).name == robot.name and info.value.key.startswith(key)
    for w in words:
        assert w in info.value.expected
    out = tmp_path / "out"
    assert main(["run", str(sc_path), "--plant", "analytic", "--out", str(out)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err and robot.name in err
    assert not out.exists()


@pytest.mark.parametrize(
    "plant, key, words",
    [
        ({"perturbation": "case9"}, "plant.perturbation", ["did you mean 'case3'", "mapping of Δ"]),
        ({"perturbation": {"Q": 1.0}}, "plant.perturbation.Q", ["unknown key"]),
        ({"perturbation": {"M": "1"}}, "plant.perturbation.M", ["valid number"]),
        ({"perturbation": {"M": -0.5}}, "plant.perturbation", ["stay physical", "light"]),
        ({"perturbation": {"M": -0.1}, "perturbation_scale": {"M": 4.0}}, "plant.perturbation_scale", ["stay physical"]),
        ({"perturbation": {"l": 0.5}}, "plant.perturbation", ["rigid bodies", "I2"]),
    ],
    ids=["unknown-name", "unknown-delta", "string-delta", "negative-mass", "scaled", "not-rigid"],
)
def test_a_bad_perturbation_names_its_key(plant: dict, key: str, words: list[str]) -> None:
    err = _error({"name": "light", **ROBOTS["light"]}, plant=plant)
    assert err.key == key
    for w in words:
        assert w in err.expected, (w, err.expected)


# summary.json's robot ------------------------------------------------------------------------------------
def test_summary_records_the_robot(tmp_path: Path) -> None:
    robot = write(tmp_path / "tall.yaml", {"name": "tall", **ROBOTS["tall"]})
    sc_path = write(tmp_path / "run.yaml", BASE | {"duration": 0.05, "robot": "tall.yaml", "plant": {"perturbation": {"M": 0.1}}})
    out = tmp_path / "out"
    assert main(["run", str(sc_path), "--plant", "analytic", "--out", str(out), "--quiet"]) == EXIT_OK
    summary = json.loads((out / "summary.json").read_text())
    rec = summary["robot"]
    assert rec["name"] == "tall" and rec["kind"] == "parameters" and rec["source"] == str(robot)
    assert rec["nominal"] == Params(**ROBOTS["tall"]).as_dict() and set(rec["derived_inertias"]) == {"J", "K"}
    assert summary["perturbation"] == {"M": 0.1, "m": 0.0, "l": 0.0, "d": 0.0, "r": 0.0, "C": 0.0}
    again = load_scenario(out / "scenario.yaml")  # the resolved scenario names the same file
    assert again.robot == load_scenario(sc_path).robot


# MuJoCo against the analytic plant on the class ---------------------------------------------------------
AGREEMENT_DURATION = 2.0
"""[s] of each closed-loop comparison: the start transient and the approach, where the plants
differ most (the validation's closed-loop tolerances are for the whole run)."""


def _agree(sc) -> None:
    from twir_mj.studies.validation.checks import CLOSED_LOOP_PSI_TOL, CLOSED_LOOP_THETA_TOL, CLOSED_LOOP_X_TOL

    mj, an = simulate(sc, "mujoco"), simulate(sc, "analytic")
    assert mj.status == an.status == "completed"
    diff = np.abs(mj.x - an.x).max(axis=0)
    assert diff[S.THETA] <= CLOSED_LOOP_THETA_TOL and diff[S.X] <= CLOSED_LOOP_X_TOL and diff[S.PSI] <= CLOSED_LOOP_PSI_TOL, diff


@pytest.mark.parametrize("path", ROBOT_SCENARIOS, ids=lambda p: p.stem)
def test_the_shipped_robots_scenarios_agree_on_both_plants(path: Path) -> None:
    """scenarios/robots/*: MuJoCo and the analytic plant within the validation's closed-loop
    tolerances (studies.validation.checks: soft-contact creep and rolling radius, O(δ/r))."""
    _agree(shortened(load_scenario(path), AGREEMENT_DURATION))


@pytest.mark.parametrize("kind", ["light", "tall"])
def test_described_robots_agree_on_both_plants(kind: str) -> None:
    _agree(scenario(ROBOTS[kind], duration=AGREEMENT_DURATION))


# An MJCF robot --------------------------------------------------------------------------------------------
XML_DIGITS_REL = 5e-6
"""MjSpec.to_xml writes 6 significant digits (0.113333 for 0.11333…): a parameter read back from
the written file is off by at most half a unit of its 6th digit, 5e-6 relative; the extraction
itself adds only round-off."""


def test_an_mjcf_robot_runs_on_its_own_model_with_its_extracted_parameters(tmp_path: Path) -> None:
    """The MJCF that build_model writes for a robot, given as the user's file: its extracted
    parameters are the robot's, the MuJoCo plant is that file's model and both plants agree."""
    pytest.importorskip("twir_mj.plants.mjcf_import")
    from twir_mj.plants.mjcf import build_spec

    described = Params(**ROBOTS["tall"])
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "tall.xml").write_text(build_spec(described).to_xml())
    write(tmp_path / "tall.yaml", {"name": "tall_mjcf", "mjcf": "models/tall.xml"})  # relative to the robot file
    sc_path = write(tmp_path / "run.yaml", BASE | {"robot": "tall.yaml", "duration": AGREEMENT_DURATION})
    sc = load_scenario(sc_path)
    got = nominal_params(sc)
    for key, value in described.as_dict().items():
        assert getattr(got, key) == pytest.approx(value, rel=XML_DIGITS_REL), key
    rec = robot_record(sc)
    assert rec["kind"] == "mjcf" and rec["mjcf"] == str(tmp_path / "models" / "tall.xml")
    assert set(rec["parameter_sources"]) >= {"M", "m", "l", "d", "r", "C", "I1", "I2", "I3", "J", "K"}
    _agree(sc)
    perturbed = with_changes(sc, plant={"perturbation": {"M": 0.5}})
    assert true_params(perturbed).M == pytest.approx(got.M + 0.5)
    assert scenario_plant(perturbed, "mujoco").model.body_mass.sum() == pytest.approx(
        scenario_plant(sc, "mujoco").model.body_mass.sum() + 0.5)


def test_a_broken_mjcf_is_bad_input_naming_it(tmp_path: Path, capsys) -> None:
    pytest.importorskip("twir_mj.plants.mjcf_import")
    broken = tmp_path / "broken.xml"
    broken.write_text("<mujoco><worldbody><body name='b'><geom size='0.1'/></body></worldbody>")
    sc_path = write(tmp_path / "run.yaml", BASE | {"robot": "broken.xml"})
    out = tmp_path / "out"
    assert main(["run", str(sc_path), "--plant", "analytic", "--out", str(out)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "broken.xml" in err and "Traceback" not in err
    assert not out.exists()


# twir validate --robot ------------------------------------------------------------------------------------
def test_validate_a_robot_file_states_its_parameters_and_passes(tmp_path: Path, capsys) -> None:
    robot = write(tmp_path / "small.yaml", {"name": "small", **ROBOTS["tall"]})
    out = tmp_path / "val"
    assert main(["validate", "--robot", str(robot), "--duration", "0.2", "--out", str(out), "--quiet"]) == EXIT_OK
    data = json.loads((out / "validation.json").read_text())
    assert data["passed"] and data["perturbations"] == ["small"]
    assert data["robot"]["nominal"] == Params(**ROBOTS["tall"]).as_dict()
    assert data["robot"]["parameter_sources"]["J"] == "the paper's m r²/2"
    sections = {c["section"] for c in data["checks"]}
    assert {"linearisation", "eigenvalues", "open_loop", "closed_loop"} <= sections
    assert len(data["parameters"]["small"]["checks"]) > 0 and all(c["ok"] for c in data["parameters"]["small"]["checks"])
    text = capsys.readouterr().out
    assert "robot small" in text and "I2 = " in text and "given in small.yaml" in text
    assert "## The robot: small" in (out / "validation.md").read_text()


@pytest.mark.parametrize("robot, words", [("heavvy", "did you mean 'heavy'"), ("nowhere/robot.yaml", "no file 'robot.yaml'")])
def test_validate_an_unknown_robot_is_bad_input(tmp_path: Path, capsys, robot: str, words: str) -> None:
    out = tmp_path / "val"
    assert main(["validate", "--robot", robot, "--out", str(out)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--robot" in err and words in err
    assert not out.exists()


def test_the_default_gain_is_designed_on_the_robot_and_eq45_only_when_written() -> None:
    """gain left out: eq. (45) on the paper's robot, the LQR of the paper's weights (Q_c, R_c) on
    any other robot's own A, B; `gain: paper_eq45` written is eq. (45) on any robot."""
    import numpy as np

    from twir_mj.controllers import paper as control
    from twir_mj.controllers.registry import build_controller, controller_spec
    from twir_mj.model.equations import linear_ab
    from twir_mj.model.params import PAPER, Params

    def gain(spec, nominal):
        return build_controller(spec, 0.001, nominal).law.K

    default, eq45 = controller_spec(kind="lqr_dob"), controller_spec(kind="lqr_dob", gain="paper_eq45")
    assert np.array_equal(gain(default, PAPER), control.PAPER_K)
    for name, values in ROBOTS.items():
        nominal = Params(**values)
        A, B = linear_ab(nominal)
        K = gain(default, nominal)
        designed = control.PAPER_K if nominal == PAPER else control.lqr_gain(A, B, control.PAPER_QC, control.PAPER_RC)
        assert np.array_equal(K, designed), name  # "paper-like" is the paper's robot, number for number
        assert np.max(np.linalg.eigvals(A - B @ K).real) < 0, name
        assert np.array_equal(gain(eq45, nominal), control.PAPER_K), name
