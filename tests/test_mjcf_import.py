"""The MJCF importer (plants.mjcf_import): parameters read back from the project's own MJCF and from the
same robot written in users' style, the imported model run by MujocoPlant against build_model's,
perturbations written in, every refusal, the shipped boxbot and `twir robot`."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from fixtures.mjcf_variants import USER_NAMES, boxbot_cylinders, cylinder_wheels, project_xml, users_style
from twir_mj.cli import main
from twir_mj.controllers.paper import PAPER_QC, PAPER_RC, lqr_gain
from twir_mj.errors import ScenarioError
from twir_mj.model.equations import linear_ab
from twir_mj.model.params import PAPER, Params, perturbed
from twir_mj.plants.mjcf_extract import Parts, extract
from twir_mj.plants.mjcf_import import PARAMETER_ORDER, import_robot
from twir_mj.plants.mujoco_plant import MujocoPlant
from twir_mj.scenario.schema import parse_scenario
from twir_mj.sim.loop import simulate
from twir_mj.plants.analytic import AnalyticPlant
from twir_mj.studies.validation.checks import (CLOSED_LOOP_DHAT_TOL, CLOSED_LOOP_PSI_TOL, CLOSED_LOOP_THETA_TOL,
                                               CLOSED_LOOP_X_TOL)

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
EXTRACT_RTOL = 1e-9
"""Relative error of a parameter read back: the inertias are sums of rotated tensors (a few ulp)."""
LOG_ATOL = 1e-9
"""Closed-loop logs of the imported and the project's model: the same physics with the chassis frame
rotated (quaternion products reorder the floating-point sums: ~1e-14 per step), amplified by a
stable loop over 2 s: far below 1e-9, while any modelling difference (a wrong sign, inertia, contact)
shows at 1e-4 or more."""

CASES = {
    "paper": PAPER,
    "case3": perturbed("case3"),
    "light_short": Params(M=0.3, m=0.01, l=0.04, d=0.12, r=0.02, C=0.001),
    "heavy_tall": Params(M=4.0, m=0.3, l=0.35, d=0.4, r=0.1, C=0.03),
}


def _write(tmp_path: Path, name: str, xml: str) -> Path:
    path = tmp_path / name
    path.write_text(xml)
    return path


def _assert_params(got: Params, want: Params) -> None:
    for name in PARAMETER_ORDER:
        assert getattr(got, name) == pytest.approx(getattr(want, name), rel=EXTRACT_RTOL), name


@pytest.mark.parametrize("case", CASES)
def test_round_trip_of_the_projects_mjcf_and_of_it_in_users_style(tmp_path: Path, case: str) -> None:
    p = CASES[case]
    plain = import_robot(_write(tmp_path, "plain.xml", project_xml(p)))
    _assert_params(plain.params, p)
    assert set(plain.sources) == set(PARAMETER_ORDER)
    assert plain.params.derived == ()  # every inertia explicit
    users = import_robot(_write(tmp_path, "users.xml", users_style(project_xml(p))), **USER_NAMES)
    _assert_params(users.params, p)
    assert "#1 (unnamed)" in users.sources["M"] and "tyre_l" in users.sources["r"]
    # the prepared model reads back the same parameters (its parts now carry the project's names)
    model = users.model()
    _assert_params(extract(model, Parts(model.body("chassis").id, model.joint("left_wheel").id,
                                        model.joint("right_wheel").id)).params, p)


def test_users_style_file_is_prepared_like_the_projects_model(tmp_path: Path) -> None:
    text = users_style(project_xml(PAPER), floor_z=0.1)
    robot = import_robot(_write(tmp_path, "users.xml", text), **USER_NAMES)
    model = robot.model(friction=3.0)
    assert model.nu == 2 and model.actuator("left_wheel").gainprm[0] == 1.0 and model.actuator_biastype[0] == 0
    assert model.geom("floor").pos[2] == 0.0  # the file's floor, the world shifted to put it at z = 0
    assert model.npair == 2 and np.all(model.pair_friction[:, :2] == 3.0)
    assert np.allclose(model.site("imu").quat, [np.sqrt(0.5), 0, 0, np.sqrt(0.5)])  # the chassis faces +y
    assert np.allclose(model.site("imu").pos, 0.0)  # the chassis origin moved to the axle midpoint
    plant = MujocoPlant(PAPER, model)
    plant.set_friction(0.7)
    assert np.all(plant.model.pair_friction[:, :2] == 0.7)
    plant.reset(np.zeros(6))
    assert np.all(plant.model.pair_friction[:, :2] == 3.0)
    x0 = np.array([0.2, 0.1, 1.0, 0.3, -0.2, 0.5])
    plant.reset(x0)
    np.testing.assert_allclose(plant.sense(), x0, atol=1e-12)  # embed_state through the imu frame
    assert (tmp_path / "users.xml").read_text() == text  # the user's file is not written


def _case2(duration: float = 2.0):
    data = yaml.safe_load((Path(__file__).resolve().parents[1] / "scenarios" / "paper_case2.yaml").read_text())
    return parse_scenario(data | {"duration": duration})


@pytest.mark.parametrize("style", ["plain", "users"])
def test_imported_model_closed_loop_equals_build_models(tmp_path: Path, style: str) -> None:
    xml = project_xml(PAPER) if style == "plain" else users_style(project_xml(PAPER))
    robot = import_robot(_write(tmp_path, f"{style}.xml", xml), **(USER_NAMES if style == "users" else {}))
    scenario = _case2()
    base = simulate(scenario, MujocoPlant(PAPER))
    imported = simulate(scenario, MujocoPlant(PAPER, robot.model()))
    assert base.status == imported.status == "completed"
    for name in ("x", "u", "d_hat"):
        np.testing.assert_allclose(getattr(imported, name), getattr(base, name), rtol=0, atol=LOG_ATOL, err_msg=name)


def test_perturbations_are_written_into_the_imported_model(tmp_path: Path) -> None:
    robot = import_robot(_write(tmp_path, "users.xml", users_style(project_xml(PAPER))), **USER_NAMES)
    want = robot.params.changed(M=1.2, m=0.05, l=0.15, d=0.25, r=0.04, C=0.01)
    model = robot.model(want)
    got = extract(model, Parts(model.body("chassis").id, model.joint("left_wheel").id, model.joint("right_wheel").id))
    _assert_params(got.params, want)
    # explicit inertias scale with their mass (a heavier body of the same shape), not with a length
    assert want.I1 == robot.params.I1 * (1.2 / robot.params.M) and want.J == robot.params.J * (0.05 / robot.params.m)


def test_a_mass_perturbation_is_physical_on_a_chassis_whose_main_body_carries_little_inertia(tmp_path: Path) -> None:
    """Several bodies under the chassis, the main one nearly massless: ±ΔM scales every chassis
    body alike, so no body's inertia is driven negative (it was, when explicit inertias stayed as
    given and the difference was taken off the main body)."""
    del tmp_path
    robot = import_robot(ROBOTS / "boxbot.xml", left_wheel="wheel_left_joint", right_wheel="wheel_right_joint")
    for scale in (0.5, 1.05, 3.0):
        want = robot.params.changed(M=robot.params.M * scale)
        model = robot.model(want)
        got = extract(model, Parts(model.body("chassis").id, model.joint("left_wheel").id, model.joint("right_wheel").id))
        _assert_params(got.params, want)


def _refusal(tmp_path: Path, xml: str, **names) -> str:
    path = _write(tmp_path, f"bad{len(list(tmp_path.iterdir()))}.xml", xml)
    with pytest.raises(ScenarioError) as info:
        import_robot(path, **names).model()
    message = str(info.value)
    assert "\n" not in message and message.startswith(str(path))
    return message


def test_refusals_name_the_file_and_what_is_missing(tmp_path: Path) -> None:
    good = project_xml(PAPER)
    assert "no joint named 'wl'" in _refusal(tmp_path, good, left_wheel="wl")
    assert "expected a hinge" in _refusal(tmp_path, good.replace('name="left_wheel" class="wheel"', 'name="left_wheel" class="wheel" type="slide"'))
    assert "no free-jointed body" in _refusal(tmp_path, good.replace('<joint name="root" type="free" />', ""))
    assert "no body or free joint named 'base'" in _refusal(tmp_path, good, chassis="base")
    left_collider = re.compile(r'(name="left_wheel_collision" class="wheel_collision") size="[^"]*"')
    no_round = left_collider.sub(r'\1 type="box" size="0.03 0.01 0.03"', good)
    assert "left_wheel: no round collision geom" in _refusal(tmp_path, no_round)
    sideways = left_collider.sub(r'\1 type="cylinder" size="0.033 0.01"', good)
    assert "no round collision geom" in _refusal(tmp_path, sideways)  # a cylinder standing on its end
    tilted = re.sub(r'<body name="right_wheel" pos="[^"]*"', '<body name="right_wheel" pos="0.02 -0.0975 0"', good)
    assert "wheels not on a common axis" in _refusal(tmp_path, tilted)
    assert "MuJoCo cannot" in _refusal(tmp_path, good.replace('material="hub"', 'material="nowhere"', 1))
    assert "no such file" in str(pytest.raises(ScenarioError, import_robot, tmp_path / "missing.xml").value)


def test_a_source_names_the_file_that_refers_to_the_mjcf(tmp_path: Path) -> None:
    path = _write(tmp_path, "r.xml", project_xml(PAPER))
    with pytest.raises(ScenarioError) as info:
        import_robot(path, left_wheel="nope", source="robots/mine.yaml")
    assert str(info.value).startswith("robots/mine.yaml: left_wheel:")


def test_boxbot_imports_and_the_papers_lqr_weights_balance_it() -> None:
    robot = import_robot(ROBOTS / "boxbot.xml", left_wheel="wheel_left_joint", right_wheel="wheel_right_joint")
    p = robot.params
    assert p.M == pytest.approx(1.1) and p.m == pytest.approx(0.06) and p.d == pytest.approx(0.17) and p.r == 0.04
    assert p.l == pytest.approx((0.8 * 0.12 + 0.25 * 0.03 + 0.05 * 0.235) / 1.1)
    assert "2 subtree bodies" in robot.sources["M"] and robot.warnings == ()
    A, B = linear_ab(p)
    assert np.all(np.linalg.eigvals(A - B @ lqr_gain(A, B, PAPER_QC, PAPER_RC)).real < 0)
    model = robot.model()
    assert model.geom("floor").pos[2] == 0.0 and model.npair == 2  # its scene's floor (2 cm up), its pairs


def test_twir_robot_prints_every_parameter_with_its_source(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robot", str(ROBOTS / "boxbot.yaml")]) == 0
    out = capsys.readouterr().out
    for name in PARAMETER_ORDER:
        assert any(line.split()[:1] == [name] for line in out.splitlines()), name
    assert "cylinder" not in out and "sphere geoms 'tyre_left', 'tyre_right'" in out
    assert main(["robot", str(ROBOTS / "boxbot.yaml"), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["parameters"]["M"]["unit"] == "kg" and data["parameters"]["M"]["value"] == pytest.approx(1.1)
    assert main(["robot", str(ROBOTS / "boxbot.xml")]) == 2
    assert "left_wheel: no joint named 'left_wheel'" in capsys.readouterr().err


BOXBOT_WHEELS = {"left_wheel": "wheel_left_joint", "right_wheel": "wheel_right_joint"}


def _boxbot_with_cylinders(tmp_path: Path) -> Path:
    (tmp_path / "boxbot_scene.xml").write_text((ROBOTS / "boxbot_scene.xml").read_text())
    return _write(tmp_path, "boxbot_cyl.xml", boxbot_cylinders((ROBOTS / "boxbot.xml").read_text()))


@pytest.mark.parametrize("pairs", [True, False])
def test_cylinder_wheels_touch_the_floor_through_same_radius_spheres(tmp_path: Path, pairs: bool) -> None:
    p = PAPER
    robot = import_robot(_write(tmp_path, "cyl.xml", cylinder_wheels(users_style(project_xml(p), pairs=pairs))), **USER_NAMES)
    _assert_params(robot.params, p)
    assert "radius of cylinder geoms 'tyre_l', 'tyre_r' (touching the floor through same-radius spheres)" == robot.sources["r"]
    assert any("cylinders (16 mm wide)" in w and "sphere of its radius" in w for w in robot.warnings)
    model = robot.model()
    for side, cylinder in (("left", "tyre_l"), ("right", "tyre_r")):
        sphere = model.geom(f"{side}_wheel_collision")
        cyl = model.geom(cylinder)
        assert sphere.type[0] == 2 and sphere.size[0] == p.r and sphere.bodyid == cyl.bodyid  # mjGEOM_SPHERE
        np.testing.assert_array_equal(sphere.pos, cyl.pos)
        assert cyl.type[0] == 5 and cyl.contype == cyl.conaffinity == 0  # mjGEOM_CYLINDER, kept, not colliding
        assert sphere.priority == 1 and np.all(sphere.solref == cyl.solref) and sphere.friction[0] == 20.0
        assert cyl.id not in model.pair_geom1 and cyl.id not in model.pair_geom2
    assert model.npair == (2 if pairs else 0)
    plant = MujocoPlant(p, model)
    plant.reset(np.zeros(6))
    assert plant.data.ncon == 2  # one contact per wheel, as models/twir.xml's
    # the prepared model reads back the same parameters, the sphere now being the collider
    _assert_params(extract(model, Parts(model.body("chassis").id, model.joint("left_wheel").id,
                                        model.joint("right_wheel").id)).params, p)


def test_a_cylinder_wheeled_users_file_balances_like_its_sphere_twin_and_the_analytic_plant(tmp_path: Path) -> None:
    sphere = import_robot(_write(tmp_path, "users.xml", users_style(project_xml(PAPER))), **USER_NAMES)
    cylinder = import_robot(_write(tmp_path, "cyl.xml", cylinder_wheels(users_style(project_xml(PAPER)))), **USER_NAMES)
    scenario = _case2()
    twin = simulate(scenario, MujocoPlant(PAPER, sphere.model()))
    got = simulate(scenario, MujocoPlant(PAPER, cylinder.model()))
    analytic = simulate(scenario, AnalyticPlant(PAPER))
    assert got.status == twin.status == analytic.status == "completed"
    for name in ("x", "u", "d_hat"):  # the same physics: the sphere is the same collider, appended to the body
        np.testing.assert_allclose(getattr(got, name), getattr(twin, name), rtol=0, atol=LOG_ATOL, err_msg=name)
    dx = np.abs(got.x - analytic.x).max(axis=0)
    assert dx[0] <= CLOSED_LOOP_X_TOL and dx[1] <= CLOSED_LOOP_THETA_TOL and dx[2] <= CLOSED_LOOP_PSI_TOL
    assert np.abs(got.d_hat - analytic.d_hat).max() <= CLOSED_LOOP_DHAT_TOL


def _turn_probe(robot, torque: float = 1.0, duration: float = 0.02) -> tuple[float, float | None, float]:
    """Upright at rest, ±torque [N·m] on the wheels (a pure turn): the largest normal force per wheel
    over its weight share, when both wheels left the floor (None: never), ψ̇ at the end over eq. (13)'s."""
    import mujoco

    p = robot.params
    model = robot.model()
    plant = MujocoPlant(p, model)
    plant.reset(np.zeros(6))
    data, share = plant.data, (p.M + 2 * p.m) * p.g / 2
    most, airborne, force = 0.0, None, np.zeros(6)
    for _ in range(int(round(duration / model.opt.timestep))):
        data.ctrl[:] = [torque, -torque]
        mujoco.mj_step(model, data)
        normal = 0.0
        for i in range(data.ncon):
            mujoco.mj_contactForce(model, data, i, force)
            normal += force[0]
        most = max(most, normal / 2 / share)
        airborne = data.time if airborne is None and data.ncon == 0 else airborne
    A, B = linear_ab(p)
    expected = float(B[5] @ [torque, -torque]) * (1 - np.exp(A[5, 5] * duration)) / -A[5, 5]
    return most, airborne, plant.sense()[5] / expected


def test_why_cylinder_contacts_are_replaced_their_rim_contacts_scrub_and_lift_the_wheels(tmp_path: Path) -> None:
    path = _boxbot_with_cylinders(tmp_path)
    kept = import_robot(path, **BOXBOT_WHEELS, sphere_contact=False)
    replaced = import_robot(path, **BOXBOT_WHEELS)
    assert any("sphere_contact=False" in w and "can lift the wheels" in w for w in kept.warnings)
    most, airborne, yaw = _turn_probe(kept)
    # 1 N·m of turn: 2 rim contacts per wheel, 24 mm apart, slide sideways; MuJoCo's soft contact
    # turns that into normal force (1.36 × the weight measured) and the robot leaves the floor (16 ms)
    assert most > 1.3 and airborne is not None and airborne < 0.02 and yaw < 0.2
    most, airborne, yaw = _turn_probe(replaced)
    assert most == pytest.approx(1.0, abs=1e-3) and airborne is None and yaw == pytest.approx(1.0, abs=0.02)


def test_boxbot_with_cylinder_colliders_keeps_their_mass_and_balances_like_boxbot(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    boxbot = import_robot(ROBOTS / "boxbot.xml", **BOXBOT_WHEELS)
    cylinders = import_robot(_boxbot_with_cylinders(tmp_path), **BOXBOT_WHEELS)
    assert cylinders.params == boxbot.params  # m, J, K from the tyre cylinders (inertiafromgeom)
    assert cylinders.params.J == pytest.approx(0.5 * 0.06 * 0.04**2, rel=1e-12)
    a, b = boxbot.model(), cylinders.model()
    np.testing.assert_array_equal(a.body_mass, b.body_mass)
    np.testing.assert_array_equal(a.body_inertia, b.body_inertia)
    np.testing.assert_array_equal(a.geom("left_wheel_collision").size, b.geom("left_wheel_collision").size)
    scenario = parse_scenario({"robot": "boxbot", "duration": 1.0, "initial_state": {"theta": 0.1}, "reference": {"kind": "setpoint", "x": 1.0, "psi": 0.4},
                               "controller": {"kind": "lqr_dob", "gain": {"lqr": {"Q": [4.0, 3.0, 20.0, 3.5, 0.001, 0.9],
                                                                                  "R": [1.0, 1.0]}}}})
    p = boxbot.params
    twin = simulate(scenario, MujocoPlant(p, a))
    got = simulate(scenario, MujocoPlant(p, b))
    analytic = simulate(scenario, AnalyticPlant(p))
    assert got.status == twin.status == analytic.status == "completed"  # the paper's weights: it fell in 15 ms
    np.testing.assert_allclose(got.x, twin.x, rtol=0, atol=LOG_ATOL)
    dx = np.abs(got.x - analytic.x).max(axis=0)
    assert dx[0] <= CLOSED_LOOP_X_TOL and dx[1] <= CLOSED_LOOP_THETA_TOL and dx[2] <= CLOSED_LOOP_PSI_TOL
    names = ["--left-wheel", "wheel_left_joint", "--right-wheel", "wheel_right_joint"]
    assert main(["robot", str(tmp_path / "boxbot_cyl.xml"), *names]) == 0
    out = capsys.readouterr().out
    assert "warning: r: the wheel colliders 'tyre_left', 'tyre_right' are cylinders (24 mm wide): each touches the floor " \
           "through a sphere of its radius" in out and "(touching the floor through same-radius spheres)" in out
    assert main(["robot", str(tmp_path / "boxbot_cyl.xml"), *names, "--cylinder-contact"]) == 0
    assert "touch the floor as such" in capsys.readouterr().out


def test_twir_run_says_what_the_import_approximated(tmp_path: Path, capsys) -> None:
    """The importer's warnings reach the user of twir run (stderr, one line each, naming the MJCF)
    and summary.json's robot.warnings, not only twir robot."""
    xml = _write(tmp_path, "cyl.xml", cylinder_wheels(users_style(project_xml(PAPER))))
    (tmp_path / "s.yaml").write_text(yaml.safe_dump({
        "duration": 0.05, "robot": {"mjcf": "cyl.xml", **USER_NAMES},
        "reference": {"kind": "setpoint"}, "controller": {"kind": "lqr"}}))
    assert main(["run", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "run"), "--quiet"]) == 0
    err = capsys.readouterr().err
    warned = [line for line in err.splitlines() if line.startswith(f"twir: warning: {xml}: ")]
    assert warned and any("cylinder" in line for line in warned)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert len(summary["robot"]["warnings"]) == len(warned)
