"""The physics-steps kernel (`twir_mj.plants.mujoco_steps`, twir_mj/kernels/_steps.c) against MuJoCo's own
Python calls: the same controls, pushes and mj_step2/mj_step1 give the same state bit for bit; one
step at a time (the IMU's and a subclass hook's path) equals the whole period; MuJoCo's warnings
reach the bindings' handler, and the warning counters are read as MuJoCo counts them."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from twir_mj.model.params import PAPER
from twir_mj.plants.mujoco_plant import MujocoPlant
from twir_mj.plants.mujoco_steps import steps, warned


def _plant() -> MujocoPlant:
    p = MujocoPlant(PAPER)
    p.reset(np.array([0.0, 0.05, 0.3, 0.1, -0.2, 0.1]))
    p.physics_steps(1e-3)
    return p


def _state(p: MujocoPlant) -> list[int]:
    return np.concatenate([p.data.qpos, p.data.qvel, p.data.sensordata]).view(np.uint64).tolist()


def test_the_kernels_steps_are_mujocos_python_calls_bit_for_bit():
    rng = np.random.default_rng(0)
    a, b = _plant(), _plant()
    l, r = a.actuator_ids
    for _ in range(50):
        u, d, push = rng.standard_normal(2) * 0.05, rng.standard_normal((2, 2)) * 0.01, rng.standard_normal((2, 2))
        steps(a.model._address, a.data._address, a.data.ctrl, l, r, u, d, a.data.xfrc_applied, a.chassis_id, push, 0, 2, True)
        for i in range(2):
            b.data.ctrl[l], b.data.ctrl[r] = u[0] + d[i, 0], u[1] + d[i, 1]
            b.data.xfrc_applied[b.chassis_id, :2] = push[i]
            mujoco.mj_step2(b.model, b.data)
            mujoco.mj_step1(b.model, b.data)
        assert _state(a) == _state(b)


def test_one_step_at_a_time_is_the_whole_period():
    a, b = _plant(), _plant()
    l, r = a.actuator_ids
    u, d = np.array([0.02, -0.01]), np.array([[0.001, 0.0], [0.0, 0.002]])
    for _ in range(20):
        steps(a.model._address, a.data._address, a.data.ctrl, l, r, u, d, None, 0, None, 0, 2, True)
        for i in range(2):
            steps(b.model._address, b.data._address, b.data.ctrl, l, r, u, d, None, 0, None, i, 1, False)
            mujoco.mj_step1(b.model, b.data)
        assert _state(a) == _state(b)


def test_warnings_reach_the_bindings_handler_and_the_counters():
    p = _plant()
    heard: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(heard.append)
    try:
        l, r = p.actuator_ids
        p.data.qvel[0] = np.inf  # the position it integrates to is bad: MuJoCo resets it and warns
        steps(p.model._address, p.data._address, p.data.ctrl, l, r, np.zeros(2), np.zeros((2, 2)), None, 0, None, 0, 2, True)
    finally:
        mujoco.set_mju_user_warning(previous)
    assert heard and "unstable" in heard[0]  # MuJoCo's words, through the bindings' handler
    which = np.array([int(mujoco.mjtWarning.mjWARN_BADQPOS)], dtype=np.intp)
    assert warned(p.data.warning.number, which)
    assert not warned(p.data.warning.number, np.array([int(mujoco.mjtWarning.mjWARN_BADQACC)], dtype=np.intp))


@pytest.mark.parametrize(
    "change, error, words",
    [
        ({"u": np.zeros(3)}, ValueError, "u: expected a contiguous float64 array of shape (2,)"),
        ({"d": np.zeros((2, 3))}, ValueError, "d: expected a contiguous float64 array of shape (-1, 2)"),
        ({"first": 1, "count": 2}, IndexError, "first, count: steps 1 to 2 of 2"),
        ({"left": 9}, IndexError, "left, right: actuators 9, 1 of 2"),
    ],
)
def test_bad_arguments_are_refused_before_any_step(change, error, words):
    p = _plant()
    before = _state(p)
    args = {"u": np.zeros(2), "d": np.zeros((2, 2)), "first": 0, "count": 2, "left": 0}
    args.update(change)
    with pytest.raises(error) as info:
        steps(p.model._address, p.data._address, p.data.ctrl, args["left"], 1, args["u"], args["d"], None, 0, None,
              args["first"], args["count"], True)
    assert words in str(info.value)
    assert _state(p) == before


def test_other_python_threads_run_while_mujoco_steps():
    """The steps run without the GIL, as the bindings' own mj_step2: a Python thread keeps running
    in the middle of one long call (held, it could not run there at all; 20 ms at either end of the
    call are left out, beyond Python's 5 ms switch interval)."""
    import threading
    import time

    p = _plant()
    l, r = p.actuator_ids
    d = np.zeros((12000, 2))  # ~0.1 s of physics steps
    stamps: list[float] = []
    stop = threading.Event()

    def stamp() -> None:
        while not stop.is_set():
            stamps.append(time.perf_counter())

    worker = threading.Thread(target=stamp)
    worker.start()
    try:
        t0 = time.perf_counter()
        steps(p.model._address, p.data._address, p.data.ctrl, l, r, np.zeros(2), d, None, 0, None, 0, len(d), True)
        t1 = time.perf_counter()
    finally:
        stop.set()
        worker.join()
    assert t1 - t0 > 0.05  # long enough for a middle
    assert sum(t0 + 0.02 < t < t1 - 0.02 for t in stamps) > 0
