"""What a plant cannot represent is refused, by one rule set (`plant_api.check_plant_conditions`)
that the closed loop (`env.Environment`, so `twir run`) and a sweep's up-front validation share:
a friction or a friction change on a plant that never slips, an IMU on a plant without one."""

from __future__ import annotations

from pathlib import Path

import pytest

from twir_mj.plants.analytic import AnalyticPlant
from twir_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main
from twir_mj.sim.environment import Environment
from twir_mj.errors import ScenarioError
from twir_mj.model.params import DEFAULT_FRICTION, PAPER
from twir_mj.plants.api import PLANT_CAPS, PLANTS, PlantCaps, check_plant_conditions
from twir_mj.resources import shipped_scenarios
from twir_mj.scenario.schema import load_scenario, with_changes

ROOT = Path(__file__).resolve().parent.parent
CASE1 = load_scenario(ROOT / "scenarios" / "paper_case1.yaml")


def test_the_capabilities_by_name_are_the_plant_classes_own() -> None:
    from twir_mj.plants.mujoco_plant import MujocoPlant

    assert set(PLANT_CAPS) == set(PLANTS)
    for name, cls in (("mujoco", MujocoPlant), ("analytic", AnalyticPlant)):
        assert PLANT_CAPS[name] == PlantCaps(cls.can_slip, cls.measures_contact, cls.has_imu), name


@pytest.mark.parametrize(("changes", "key", "words"), [
    ({"plant": {"friction": 0.01}}, "plant.friction", "expected --plant mujoco, or no friction (the analytic plant never slips"),
    ({"plant": {"friction": 100.0}}, "plant.friction", "a friction of 100 would change nothing"),
    ({"environment": {"friction_change": {"t": 0.1, "friction": 0.5}}}, "environment.friction_change",
     "expected --plant mujoco (the analytic plant never slips)"),
    ({"sensor": {"model": "imu"}}, "sensor.model", "expected --plant mujoco for imu (the analytic plant has no IMU)"),
])
def test_each_condition_is_refused_on_the_analytic_plant_and_accepted_on_mujoco(changes: dict, key: str, words: str) -> None:
    sc = with_changes(CASE1, **changes)
    for plant in ("analytic", AnalyticPlant(PAPER), PLANT_CAPS["analytic"]):
        with pytest.raises(ScenarioError) as info:
            check_plant_conditions(sc, plant)
        assert info.value.key == key
        assert (words if plant == "analytic" else words.split(" (the ")[0]) in info.value.expected
    with pytest.raises(ScenarioError, match=key):
        Environment(sc, "analytic")
    check_plant_conditions(sc, "mujoco")


def test_a_friction_only_the_default_gives_or_none_at_all_is_accepted() -> None:
    """Unset (every scenario has the default) or written as the default: the resolved scenario.yaml
    of every run writes plant.friction back, and `twir run DIR/scenario.yaml --plant analytic` reruns it."""
    assert "friction" not in CASE1.plant.model_fields_set
    check_plant_conditions(CASE1, "analytic")
    written = with_changes(CASE1, plant={"friction": DEFAULT_FRICTION})
    assert "friction" in written.plant.model_fields_set
    check_plant_conditions(written, "analytic")
    Environment(written, "analytic")


def test_twir_run_refuses_a_friction_on_the_analytic_plant_in_one_line_writing_nothing(tmp_path: Path, capsys) -> None:
    for mu in ("0.01", "100"):
        out = tmp_path / f"F{mu}"
        rc = main(["run", "paper_case1", "--duration", "0.05", "--plant", "analytic", "--set", f"plant.friction={mu}",
                   "--out", str(out)])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == EXIT_BAD_INPUT and len(err) == 1 and err[0].startswith("twir: error: "), err
        assert "plant.friction: expected --plant mujoco" in err[0] and not out.exists()
    first = tmp_path / "A"
    assert main(["run", "paper_case1", "--duration", "0.05", "--plant", "analytic", "--out", str(first)]) == EXIT_OK
    assert main(["run", str(first / "scenario.yaml"), "--plant", "analytic", "--out", str(tmp_path / "B")]) == EXIT_OK


def test_the_shipped_scenarios_run_on_the_plants_they_ran_on() -> None:
    """Only those with a friction change (low_friction) or an IMU (realistic/*) need MuJoCo, as before;
    the realistic ones' plant.friction (0.8) is refused after their IMU."""
    needs_mujoco = {}
    for name, path in shipped_scenarios().items():
        sc = load_scenario(path)
        check_plant_conditions(sc, "mujoco")
        try:
            check_plant_conditions(sc, "analytic")
        except ScenarioError as exc:
            needs_mujoco[name] = exc.key
    assert needs_mujoco == {"low_friction": "environment.friction_change", "realistic/case1": "sensor.model",
                            "realistic/case2": "sensor.model", "realistic/case3": "sensor.model",
                            "realistic/case4_tracking": "sensor.model"}
    ideal = with_changes(load_scenario(shipped_scenarios()["realistic/case1"]), sensor={"model": "ideal"})
    with pytest.raises(ScenarioError, match="plant.friction"):
        check_plant_conditions(ideal, "analytic")
