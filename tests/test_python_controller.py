"""Controllers from the user (`controller: {kind: python, factory: …}`, twir_mj.controllers.python):
both return types (a law, a full controller), each observer, the bit-for-bit equality with the
built-in kinds they wrap as, every path that runs a scenario (simulate, simulate_batch per robot, a
Gymnasium episode, twir run, twir compare, a sweep), and every error path (exit 2 before anything
is written; diverged; exit 1 naming the controller and the time)."""

from __future__ import annotations

import json
import os
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml

from twir_mj.cli import main
from twir_mj.controllers.paper import PAPER_K
from twir_mj.controllers.python import ControllerError, check_signature, default_name, FactoryError
from twir_mj.errors import EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_OK, ScenarioError
from twir_mj.model.equations import linear_ab
from twir_mj.model.params import PAPER
from twir_mj.scenario.schema import load_scenario, parse_scenario, with_changes
from twir_mj.sim.loop import simulate
from twir_mj.sim.robot import nominal_params, scenario_controller

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
T_SHORT = 1.0  # [s]: long enough for the observer and the laws to act, short enough for the suite

USER_CODE = textwrap.dedent('''
    import numpy as np
    from twir_mj.controllers.paper import PAPER_K, StateFeedbackLaw

    CALLS = []

    def paper_law(*, params, control_period, A, B):
        return StateFeedbackLaw(PAPER_K)

    def recorded(*, params, control_period, A, B, gain=1.0, note="x"):
        CALLS.append(dict(params=params, control_period=control_period, A=A, B=B, gain=gain, note=note))
        return StateFeedbackLaw(gain * PAPER_K)

    class Full:
        """A full controller: u = -K x - its own estimate; counts what the motors held."""
        def __init__(self, bias):
            self.d_hat = np.array(bias, dtype=float)
            self.applied = []
        def reset(self, x0):
            self.applied = []
        def step(self, t, x, ref):
            return -PAPER_K @ (x - ref.x) - self.d_hat
        def note_applied(self, u):
            self.applied.append(np.array(u))

    def full(*, params, control_period, A, B, bias=(0.0, 0.0)):
        return Full(bias)

    class Bare:
        def reset(self, x0): pass
        def step(self, t, x, ref): return [0.0, 0.0]
    def bare(*, params, control_period, A, B): return Bare()

    class After:
        """The paper's law until t_bad [s], then: raise, or return `value`."""
        def __init__(self, t_bad, value): self.t_bad, self.value = t_bad, value
        def reset(self, x0): pass
        def command(self, t, x, ref):
            if t >= self.t_bad:
                if isinstance(self.value, str) and self.value == "raise":
                    raise ZeroDivisionError("gain blew up")
                return self.value
            return -PAPER_K @ (x - ref.x)
    def after(*, params, control_period, A, B, t_bad=0.05, value="raise"):
        if isinstance(value, list):
            value = np.array([float(v) for v in value])  # "nan" → nan
        return After(t_bad, None if isinstance(value, str) and value == "none" else value)

    def raises(*, params, control_period, A, B):
        raise RuntimeError("cannot place the poles")
    def wrong(*, params, control_period, A, B):
        return 42
    def no_B(*, params, control_period, A):
        return None
    def needs(*, params, control_period, A, B, must):
        return None
    NOT_CALLABLE = 3
''')


@pytest.fixture(scope="module")
def code(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("user")
    (folder / "mine.py").write_text(USER_CODE)
    (folder / "broken.py").write_text("import a_module_nobody_has_1234\n")
    return folder


def _python(sc, code: Path, name: str, **more):
    return with_changes(sc, controller={"kind": "python", "factory": f"{code / 'mine.py'}:{name}", **more})


def _short(name: str, duration: float = T_SHORT):
    return with_changes(load_scenario(SCENARIOS / f"{name}.yaml"), duration=duration)


def _same_logs(a, b) -> None:
    assert (a.status, a.reason, a.t_end) == (b.status, b.reason, b.t_end)
    aa, bb = a.arrays(), b.arrays()
    assert aa.keys() == bb.keys()
    for k in aa:
        assert np.array_equal(aa[k], bb[k]), k


@pytest.mark.parametrize("plant", ["analytic", "mujoco"])
@pytest.mark.parametrize("case", ["paper_case2", "paper_case3"])
def test_the_papers_law_with_observer_paper_is_lqr_dob_bit_for_bit(code: Path, case: str, plant: str) -> None:
    sc = _short(case)
    assert sc.controller.kind == "lqr_dob"
    _same_logs(simulate(_python(sc, code, "paper_law", observer="paper"), plant), simulate(sc, plant))


@pytest.mark.parametrize("observer, kind, options", [
    ("none", "lqr", {}),
    ("robust", "lqr_dob_robust", {}),
    ("robust", "lqr_dob_robust", {"q_bandwidth": 40.0, "position_error_limit": None, "estimate_limit": 0.5}),
])
def test_each_observer_wraps_a_law_as_the_builtin_kind(code: Path, observer: str, kind: str, options: dict) -> None:
    sc = _short("paper_case3")
    builtin = with_changes(sc, controller={"kind": kind, "gain": "paper_eq45", **options})
    more = {"observer_options": options} if options else {}
    mine = _python(sc, code, "paper_law", observer=observer, **more)
    _same_logs(simulate(mine, "analytic"), simulate(builtin, "analytic"))


def test_the_factory_gets_the_robots_nominal_model_and_its_options(code: Path) -> None:
    import importlib

    sc = _short("paper_case3", 0.01)  # a perturbed plant: the controller still gets the nominal robot
    mine = _python(sc, code, "recorded", options={"gain": 0.5, "note": "hello"})
    scenario_controller(mine)
    from twir_mj.controllers.python import load_factory

    calls = importlib.import_module(load_factory(mine.controller.factory).__module__).CALLS
    got = calls[-1]
    A, B = linear_ab(PAPER)
    assert got["params"] == nominal_params(mine) == PAPER and got["control_period"] == sc.control_period
    assert np.array_equal(got["A"], A) and np.array_equal(got["B"], B) and got["A"].shape == (6, 6) and got["B"].shape == (6, 2)
    assert (got["gain"], got["note"]) == (0.5, "hello")
    heavy = _python(load_scenario(SCENARIOS / "robots" / "heavy_setpoint.yaml"), code, "recorded")
    scenario_controller(heavy)
    assert calls[-1]["params"] == nominal_params(heavy) != PAPER
    assert np.array_equal(calls[-1]["A"], linear_ab(nominal_params(heavy))[0])


def test_a_full_controller_runs_as_it_is_with_its_estimate_and_the_applied_torque(code: Path) -> None:
    sc = with_changes(_short("paper_case2", 0.2), actuator={"torque_limit": 0.5})
    mine = _python(sc, code, "full", options={"bias": [0.01, -0.02]})
    controller = scenario_controller(mine)
    r = simulate(mine, "analytic", controller=controller)
    assert r.status == "completed"
    assert np.all(r.d_hat == [0.01, -0.02])  # its own d_hat, logged
    held = np.array(controller.controller.applied)
    assert np.array_equal(held, r.logs["u_applied"][: len(held)]) and np.max(np.abs(held)) <= 0.5
    assert len(held) == len(r.t)  # told at every row
    bare = simulate(_python(sc, code, "bare"), "analytic")  # no d_hat, no note_applied: zeros, and it runs
    assert bare.status in ("completed", "fell") and not bare.d_hat.any() and not bare.u.any()


def test_a_full_controller_is_refused_under_an_observer(code: Path) -> None:
    sc = _python(_short("paper_case1"), code, "full", observer="paper")
    with pytest.raises(ScenarioError, match=r"controller\.factory: expected a law \(reset, command\) for an observer"):
        scenario_controller(sc)


def test_simulate_batch_runs_a_python_controller_per_robot_beside_the_vectorised_kinds(code: Path) -> None:
    from twir_mj.batch.engine import simulate_batch

    sc = _short("paper_case2", 0.5)
    runs = [sc, _python(sc, code, "paper_law", observer="paper"), _python(sc, code, "full")]
    for got, scenario in zip(simulate_batch(runs, "analytic"), runs):
        _same_logs(got, simulate(scenario, "analytic"))


def test_a_balance_env_episode_runs_the_python_controller_as_its_base(code: Path) -> None:
    from twir_mj.envs.balance import BalanceEnv

    sc = _python(_short("paper_case2", 0.1), code, "paper_law", observer="paper")
    log = simulate(sc, "analytic")
    env = BalanceEnv(sc, "analytic", residual=True, action_repeat=1, init_noise=0)
    obs, info = env.reset()
    base = [info["u_base"]]
    while True:
        obs, _, terminated, truncated, info = env.step(np.zeros(2))
        base.append(info["u_base"])
        if terminated or truncated:
            break
    assert np.array_equal(np.array(base), log.u)


def test_the_summary_says_whether_the_controller_keeps_up_with_its_period(code: Path) -> None:
    from twir_mj.output.metrics import summarize

    r = simulate(_python(_short("paper_case1", 0.05), code, "paper_law"), "analytic")
    s = summarize(r)
    Ts = r.scenario.control_period
    assert s["compute_per_step_max_s"] >= s["compute_per_step_mean_s"] > 0
    assert s["compute_over_period"] == {"mean": s["compute_per_step_mean_s"] / Ts, "max": s["compute_per_step_max_s"] / Ts}


def _scenario_file(folder: Path, controller: dict, duration: float = 0.2) -> Path:
    path = folder / "scenario.yaml"
    path.write_text(yaml.safe_dump({"duration": duration, "initial_state": {"theta": 0.1}, "reference": {"kind": "setpoint"},
                                    "controller": controller}, sort_keys=False))
    return path


BAD_FACTORIES = [  # (factory, extra keys, the key named, words of what was expected)
    ("missing.py:make", {}, "controller.factory", "expected an existing Python file"),
    ("mine.py:nowhere", {}, "controller.factory", "expected a name 'nowhere'"),
    ("a_module_nobody_has_1234:make", {}, "controller.factory", "expected an importable module"),
    ("broken.py:make", {}, "controller.factory", "to load (ModuleNotFoundError"),
    ("mine.py", {}, "controller.factory", 'expected "pkg.module:name" or "path/file.py:name"'),
    ("mine.py:NOT_CALLABLE", {}, "controller.factory", "to be callable"),
    ("mine.py:no_B", {}, "controller.factory", "it does not take 'B'"),
    ("mine.py:raises", {}, "controller.factory", "it raised RuntimeError: cannot place the poles"),
    ("mine.py:wrong", {}, "controller.factory", "or a controller (reset, step), got int"),
    ("mine.py:recorded", {"options": {"gian": 2.0}}, "controller.options", "got 'gian' (did you mean 'gain'?)"),
    ("mine.py:recorded", {"options": {"A": 2.0}}, "controller.options", "no option named 'A'"),
    ("mine.py:needs", {}, "controller.options", "missing a required argument: 'must'"),
    ("mine.py:recorded", {"options": {"gain": float("nan")}}, "controller.options.gain", "finite number"),
    ("mine.py:recorded", {"observer_options": {"q_bandwidth": 5.0}}, "controller.observer_options", "only with observer: robust"),
]


@pytest.mark.parametrize("factory, extra, key, words", BAD_FACTORIES)
def test_a_broken_factory_is_bad_input_naming_the_file_and_key_and_nothing_is_written(
        code: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], factory: str, extra: dict, key: str, words: str) -> None:
    (tmp_path / "mine.py").write_text(USER_CODE)
    (tmp_path / "broken.py").write_text((code / "broken.py").read_text())
    path = _scenario_file(tmp_path, {"kind": "python", "factory": factory, **extra})
    out = tmp_path / "out"
    assert main(["run", str(path), "--plant", "analytic", "--out", str(out)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"twir: error: {path}: {key}: ") or err.startswith(f"twir: error: scenario.yaml: {key}: "), err
    assert words in err and "\n" not in err and "Traceback" not in err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["broken.py", "mine.py", "scenario.yaml"]


@pytest.mark.parametrize("value, words", [([1.0, 2.0, 3.0], "non-finite torque"), (["nan", 0.0], "non-finite torque"),
                                          ("none", "non-finite torque")])
def test_a_torque_of_the_wrong_shape_or_not_finite_ends_the_run_diverged_naming_the_controller_and_time(
        code: Path, value, words: str) -> None:
    sc = _python(_short("paper_case1", 0.2), code, "after", options={"t_bad": 0.05, "value": value})
    r = simulate(sc, "analytic")
    assert r.status == "diverged" and r.t_end == pytest.approx(0.05)
    assert r.reason.startswith("mine:after ") and words in r.reason and "0.05" in r.reason


def test_the_controllers_own_exception_is_exit_1_one_line_with_its_name_and_time(
        code: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    path = _scenario_file(tmp_path, {"kind": "python", "factory": f"{code / 'mine.py'}:after", "options": {"t_bad": 0.05}})
    out = tmp_path / "out"
    monkeypatch.delenv("TWIR_DEBUG", raising=False)
    assert main(["run", str(path), "--plant", "analytic", "--out", str(out)]) == EXIT_FAILURE
    err = capsys.readouterr().err.strip()
    assert err == ("twir: error: ControllerError: controller mine:after raised ZeroDivisionError: gain blew up at t = 0.05 s "
                   "(set TWIR_DEBUG=1 for a traceback)")
    assert not out.exists() and [p.name for p in tmp_path.iterdir()] == ["scenario.yaml"]
    monkeypatch.setenv("TWIR_DEBUG", "1")
    with pytest.raises(ControllerError) as caught:
        main(["run", str(path), "--plant", "analytic", "--out", str(out)])
    assert isinstance(caught.value.__cause__, ZeroDivisionError) and not out.exists()


def test_twir_run_writes_a_python_controllers_run(code: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _scenario_file(tmp_path, {"kind": "python", "factory": f"{code / 'mine.py'}:paper_law", "observer": "paper"}, 0.1)
    assert main(["run", str(path), "--plant", "analytic", "--out", str(tmp_path / "out")]) == EXIT_OK
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["controller"] == "python" and summary["status"] == "completed"
    again = load_scenario(tmp_path / "out" / "scenario.yaml")  # the run's own copy names the same factory
    assert again.controller == load_scenario(path).controller


def test_a_relative_factory_is_the_scenario_files_folder_s_and_the_command_lines_the_working_directory_s(
        code: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "ctl").mkdir()
    (tmp_path / "ctl" / "mine.py").write_text(USER_CODE)
    path = _scenario_file(tmp_path, {"kind": "python", "factory": "ctl/mine.py:paper_law"})
    monkeypatch.chdir(code)  # another folder holding a mine.py: the scenario's own is used
    assert load_scenario(path).controller.factory == f"{tmp_path / 'ctl' / 'mine.py'}:paper_law"
    from twir_mj.commands.compare import parse_kinds

    assert parse_kinds("lqr_dob, mine.py:paper_law") == ["lqr_dob", f"{code / 'mine.py'}:paper_law"]


def test_twir_compare_labels_a_factory_by_its_name(code: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(code)
    argv = ["compare", "paper_case2", "--plant", "analytic", "--duration", "0.2", "--controllers",
            "lqr_dob,mine.py:paper_law", "--out", str(tmp_path / "c")]
    assert main(argv) == EXIT_OK
    data = json.loads((tmp_path / "c" / "compare.json").read_text())
    assert list(data) == ["lqr_dob", "mine:paper_law"] and data["mine:paper_law"]["kind"] == "python"
    assert data["mine:paper_law"]["rms_error"] != data["lqr_dob"]["rms_error"]  # no observer: another loop
    capsys.readouterr()
    argv[-4:] = ["--controllers", "lqr_dob,mine.py:raises", "--out", str(tmp_path / "d")]
    assert main(argv) == EXIT_BAD_INPUT
    assert "--controllers: controller.factory: expected the factory" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()


def test_a_sweep_over_a_python_controllers_option_refuses_a_value_its_factory_rejects(
        code: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    checked = USER_CODE.replace("    return StateFeedbackLaw(gain * PAPER_K)",
                                "    assert gain > 0, 'gain must be positive'\n    return StateFeedbackLaw(gain * PAPER_K)")
    assert checked != USER_CODE
    (tmp_path / "mine.py").write_text(checked)
    _scenario_file(tmp_path, {"kind": "python", "factory": "mine.py:recorded", "observer": "paper"}, 0.05)
    (tmp_path / "sweep.yaml").write_text(yaml.safe_dump({"base": "scenario.yaml", "grid": {"controller.options.gain": [-1.0, 1.0]}}))
    assert main(["sweep", str(tmp_path / "sweep.yaml"), "--plant", "analytic", "--out", str(tmp_path / "o")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "grid.controller.options.gain: controller.options: expected the factory" in err and "gain must be positive" in err
    assert not (tmp_path / "o").exists()


def test_check_signature_accepts_keyword_catch_alls_and_names() -> None:
    check_signature(lambda **kw: None, {"anything": 1})
    check_signature(lambda *, params, control_period, A, B, **kw: None, {"k": 1})
    with pytest.raises(FactoryError, match="it does not take 'params'"):
        check_signature(lambda *, control_period, A, B: None, {})
    assert default_name("/x/y/pole_placement.py:make") == "pole_placement:make"
    assert default_name("pkg.mod:Make") == "pkg.mod:Make"


@pytest.mark.parametrize("example, options", [("pole_placement", {}), ("pole_placement", {"speed": 0.5}),
                                              ("lqr_integral", {"integral_limit": 1.0})])
def test_the_shipped_examples_balance_the_papers_robot(example: str, options: dict) -> None:
    sc = with_changes(_short("paper_case1", 2.0), controller={
        "kind": "python", "factory": f"{ROOT / 'examples' / 'controllers' / example}.py:make", "options": options})
    r = simulate(sc, "analytic")
    assert r.status == "completed" and abs(r.x[-1, 1]) < abs(r.x[0, 1]) / 2  # tilting back up, and up


def test_a_python_spec_validated_from_python_names_its_source_in_build_errors(code: Path) -> None:
    data = {"duration": 0.1, "reference": {"kind": "setpoint"},
            "controller": {"kind": "python", "factory": f"{code / 'mine.py'}:raises"}}
    sc = parse_scenario(data, "my_dict")
    with pytest.raises(ScenarioError) as caught:
        scenario_controller(sc)
    assert str(caught.value).startswith("my_dict: controller.factory: expected the factory to return")
    assert os.path.basename(caught.value.expected.rsplit("(", 1)[-1]).startswith("mine.py:raises")


class _Bare:
    """A controller as a user writes one in Python: reset and step only (no name, d_hat, note_applied)."""

    def __init__(self, K):
        self.K = K

    def reset(self, x0):
        pass

    def step(self, t, x, ref):
        return -self.K @ (x - ref.x)


def test_a_bare_controller_object_runs_through_simulate_and_simulate_batch() -> None:
    """name, d_hat and note_applied are optional for objects given in Python too (as for a
    factory's): the run equals the built-in lqr's with the same gain, bit for bit."""
    from twir_mj.controllers.paper import PAPER_K
    from twir_mj.scenario.schema import load_scenario, shortened
    from twir_mj import simulate, simulate_batch

    sc = shortened(load_scenario(ROOT / "scenarios" / "paper_case2_lqr_only.yaml"), 0.5)
    reference = simulate(sc, "analytic")
    alone = simulate(sc, "analytic", controller=_Bare(PAPER_K))
    (batched,) = simulate_batch([sc], "analytic", controllers=[_Bare(PAPER_K)])
    for result in (alone, batched):
        assert result.status == reference.status
        assert np.array_equal(result.u, reference.u) and np.array_equal(result.x, reference.x)
