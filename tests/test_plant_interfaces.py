"""The plants' public interfaces between modules (issue 18):

- `sensing.SensorLayout`, the one place where sensordata's addresses are worked out, against
  MuJoCo's own sensor table; StateSensor, MujocoPlant and both MuJoCo batches hold that layout;
- MujocoPlant's read-only accessors for what the batches need (actuator ids, chassis body, physics
  steps per period), against the model's named elements;
- no module of plants/ reads another object's private attributes (an AST scan);
- `api.BatchPlant` against the analytic and MuJoCo batches (isinstance, and advance's signature);
- the one tuple of MuJoCo engines;
- envs.spaces.reward_weights's spec classes against the registry's SPECS.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
from pathlib import Path

import numpy as np
import pytest

from twir_mj.controllers.registry import SPECS
from twir_mj.envs.spaces import GAIN_SPECS, reward_weights
from twir_mj.model.params import PAPER, Params
from twir_mj.model.state import NX
from twir_mj.plants.analytic import STAGES
from twir_mj.plants.analytic_batch import AnalyticBatch
from twir_mj.plants.api import MUJOCO_ENGINES, BatchPlant

PLANTS_DIR = Path(__file__).resolve().parent.parent / "twir_mj" / "plants"
OTHER = Params(r=0.05, d=0.3, M=1.0, l=0.12)


def _plants(params: list[Params]):
    from twir_mj.plants.mujoco_plant import MujocoPlant

    plants = [MujocoPlant(p) for p in params]
    for p in plants:
        p.reset(np.zeros(NX))
        p.physics_steps(1e-3)
    return plants


# SensorLayout ----------------------------------------------------------------------------------------
def test_sensor_layout_is_mujocos_sensor_table() -> None:
    from twir_mj.plants.mjcf import NAMES, build_model
    from twir_mj.plants.sensing import AXLE_DIM, CONTACT_DIM, GYRO_DIM, QUAT_DIM, SensorLayout

    model = build_model(PAPER)
    layout = SensorLayout.of(model)

    def adr(name: str) -> int:
        return int(model.sensor(name).adr[0])

    assert layout.quat == adr(NAMES.quat_sensor) and int(model.sensor(NAMES.quat_sensor).dim[0]) == QUAT_DIM
    assert layout.gyro == adr(NAMES.gyro_sensor) and int(model.sensor(NAMES.gyro_sensor).dim[0]) == GYRO_DIM
    assert layout.axle == adr(NAMES.axle_pos_sensor) and int(model.sensor(NAMES.axle_pos_sensor).dim[0]) == AXLE_DIM
    assert (layout.phi_l, layout.phi_r) == (adr(NAMES.left_angle_sensor), adr(NAMES.right_angle_sensor))
    assert (layout.dphi_l, layout.dphi_r) == (adr(NAMES.left_speed_sensor), adr(NAMES.right_speed_sensor))
    assert layout.contact == (adr(NAMES.left_contact_sensor), adr(NAMES.right_contact_sensor))
    assert int(model.sensor(NAMES.left_contact_sensor).dim[0]) >= CONTACT_DIM
    assert layout.nsensordata == model.nsensordata
    assert layout.quat_values == slice(layout.quat, layout.quat + QUAT_DIM)
    assert layout.gyro_values == slice(layout.gyro, layout.gyro + GYRO_DIM)
    assert layout.axle_xy_values == slice(layout.axle, layout.axle + 2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        layout.quat = 0  # type: ignore[misc]
    assert SensorLayout.of(build_model(OTHER)) == layout  # the parameters move no sensor
    assert hash(SensorLayout.of(build_model(OTHER))) == hash(layout)


def test_every_user_holds_the_one_layout() -> None:
    from twir_mj.plants.mujoco_batch import MujocoBatch, MujocoPoolBatch
    from twir_mj.plants.sensing import SensorLayout

    plants = _plants([PAPER, OTHER])
    layout = SensorLayout.of(plants[0].model)
    for p in plants:
        assert p.sensor.layout == layout and p.sensor_layout is p.sensor.layout
    from twir_mj.plants.sensing import contact_index

    assert all(np.array_equal(p._contact_index, contact_index(layout)) for p in plants)  # where each plant reads its contacts
    for engine in (MujocoBatch, MujocoPoolBatch):
        batch = engine(plants, 1)
        try:
            assert batch.layout == layout
        finally:
            batch.close()


def test_the_imu_reads_the_layouts_sensors() -> None:
    plants = _plants([PAPER])
    p = plants[0]
    p.enable_imu()
    p.reset(np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.5]))
    L, sd = p.sensor_layout, p.data.sensordata
    _, gyro, wheels = p.imu_reading()
    assert gyro.tolist() == sd[L.gyro : L.gyro + 3].tolist()
    assert wheels.tolist() == [sd[L.phi_l], sd[L.phi_r]]


# MujocoPlant's accessors -------------------------------------------------------------------------------
def test_mujoco_plant_accessors_name_the_models_elements() -> None:
    from twir_mj.plants.mjcf import NAMES

    (p,) = _plants([PAPER])
    m = p.model
    assert p.actuator_ids == (int(m.actuator(NAMES.left_wheel).id), int(m.actuator(NAMES.right_wheel).id))
    assert p.chassis_id == int(m.body(NAMES.chassis).id)
    assert p.steps_per_period == 2  # 1 ms of 0.5 ms steps (physics_steps in _plants)
    assert p.physics_steps(1.2e-3) == p.steps_per_period == 3
    for name in ("actuator_ids", "chassis_id", "steps_per_period", "sensor_layout"):
        with pytest.raises(AttributeError):
            setattr(p, name, None)


def test_steps_per_period_is_zero_before_physics_steps() -> None:
    from twir_mj.plants.mujoco_plant import MujocoPlant

    assert MujocoPlant(PAPER).steps_per_period == 0


# No private reads across objects -----------------------------------------------------------------------
FOREIGN_PUBLIC = {"_address"}
"""MuJoCo's bindings' own names that start with an underscore: `_address`, an MjModel's or MjData's
pointer, which the C kernels take (plants/mujoco_steps.py)."""


def _private_reads(path: Path) -> list[str]:
    """`obj._name` where obj is not self or cls (dunders and FOREIGN_PUBLIC aside)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
                and node.attr not in FOREIGN_PUBLIC):
            if not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")):
                found.append(f"{path.name}:{node.lineno}: {ast.unparse(node)}")
    return found


@pytest.mark.parametrize("path", sorted(PLANTS_DIR.glob("*.py")), ids=lambda p: p.name)
def test_no_plant_module_reads_anothers_private_attributes(path: Path) -> None:
    assert _private_reads(path) == []


# BatchPlant ----------------------------------------------------------------------------------------------
def test_the_batches_are_batch_plants() -> None:
    from twir_mj.plants.mujoco_batch import MujocoBatch, MujocoPoolBatch

    analytic = AnalyticBatch([PAPER, OTHER])
    assert isinstance(analytic, BatchPlant) and analytic.n == 2
    plants = _plants([PAPER, OTHER])
    for engine in (MujocoBatch, MujocoPoolBatch):
        batch = engine(plants, 1)
        try:
            assert isinstance(batch, BatchPlant) and batch.n == 2
        finally:
            batch.close()


def test_batch_plant_is_not_any_object() -> None:
    assert not isinstance(object(), BatchPlant)


def test_every_batch_advances_rows_first_and_returns_rows() -> None:
    """The static half of the protocol: advance(self, rows, …) returning the robots to re-run."""
    from twir_mj.plants.mujoco_batch import MujocoBatch, MujocoPoolBatch

    want = list(inspect.signature(BatchPlant.advance).parameters)[:2]
    assert want == ["self", "rows"]
    for cls in (AnalyticBatch, MujocoBatch, MujocoPoolBatch):
        sig = inspect.signature(cls.advance)
        params = list(sig.parameters.values())
        assert [q.name for q in params[:2]] == want, cls
        assert params[1].annotation == "Rows", cls
        assert all(q.kind is inspect.Parameter.POSITIONAL_OR_KEYWORD for q in params), cls
        assert sig.return_annotation in ("Rows", "list[int]"), cls


def _protocol_members(proto: type) -> set[str]:
    """The members a Protocol declares: its annotations and its functions (not object's)."""
    return set(proto.__annotations__) | {k for k, v in vars(proto).items() if callable(v) and not k.startswith("_")}


def test_every_batch_has_every_protocol_member_with_its_shapes() -> None:
    """Each batch implements every member of BatchPlant (no member defaulted by the Protocol),
    with the documented shapes: sense (m, 6) and (m, 2), contacts (m, 2, 3), advance's failed rows."""
    from twir_mj.plants.mujoco_batch import MujocoBatch, MujocoPoolBatch

    members = _protocol_members(BatchPlant)
    assert members == {"n", "measures_contact", "advance", "sense", "contacts", "close"}
    x0 = np.array([0.0, 0.05, 0.3, 0.1, 0.0, 0.2])
    analytic = AnalyticBatch([PAPER, OTHER], 2, np.full(2, 0.5e-3))
    analytic.set_state(0, x0, np.array([1.0, 2.0]))
    plants = _plants([PAPER, OTHER])
    batches = [(analytic, (2, STAGES, 2, 2)), *((engine(plants, 1), (2, 2, 2)) for engine in (MujocoBatch, MujocoPoolBatch))]
    rows, all_rows = np.array([1], dtype=np.intp), np.arange(2, dtype=np.intp)
    try:
        for batch, table in batches:
            cls = type(batch)
            for name in members - set(BatchPlant.__annotations__):  # the methods are the class's own
                assert getattr(cls, name) is not getattr(BatchPlant, name), (cls, name)
            assert isinstance(batch.measures_contact, bool) and batch.n == 2
            assert batch.measures_contact is (cls is not AnalyticBatch)
            x, xy = np.full((2, NX), -1.0), np.full((2, 2), -1.0)
            batch.sense(slice(None), x, xy)  # the state after the reset
            if cls is AnalyticBatch:
                assert x[0].tolist() == x0.tolist() and xy[0].tolist() == [1.0, 2.0]
            failed = batch.advance(rows, np.zeros((1, 2)), np.zeros(table), None, np.zeros(2, dtype=bool))
            assert list(failed) == []
            failed = batch.advance(all_rows, np.zeros((2, 2)), np.zeros(table), None, np.zeros(2, dtype=bool))
            assert list(failed) == []
            x1, xy1 = np.full((1, NX), np.inf), np.full((1, 2), np.inf)
            batch.sense(rows, x1, xy1)
            assert np.isfinite(x1).all() and np.isfinite(xy1).all()
            c = np.full((1, 2, 3), -1.0)
            batch.contacts(rows, c)
            if batch.measures_contact:
                assert np.isfinite(c).all() and (c[:, :, 0] > 0).all()  # standing on both wheels
            else:
                assert np.isnan(c).all()
            c2 = np.full((2, 2, 3), -1.0)
            batch.contacts(slice(None), c2)
            assert (c2 != -1.0).all()
    finally:
        for batch, _ in batches:
            batch.close()


# Engines -----------------------------------------------------------------------------------------------
def test_the_mujoco_engines_are_one_tuple() -> None:
    from twir_mj.plants import mujoco_batch

    assert mujoco_batch.ENGINES is MUJOCO_ENGINES == ("batch", "pool")


# reward_weights' spec classes ----------------------------------------------------------------------------
@pytest.mark.parametrize("spec", SPECS, ids=lambda s: s.__name__)
def test_gain_specs_are_the_specs_with_a_gain(spec: type) -> None:
    assert issubclass(spec, GAIN_SPECS) == ("gain" in spec.model_fields)


def test_an_object_that_is_no_spec_gets_the_papers_weights() -> None:
    class Lookalike:  # duck typing no longer counts
        kind = "hinf_relin"
        Q, R = (1.0,) * 6, (1.0, 1.0)

    assert reward_weights(Lookalike()).source == "paper §4 Q_c, R_c"
