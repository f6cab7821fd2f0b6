"""The Gymnasium environments (twir_mj.envs): Gymnasium's own checker, the zero-residual episode
against `twir run`'s log (bit for bit), the vector environment against Gymnasium's
SyncVectorEnv of the single one (bit for bit), seeding, reward, termination, registration."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import twir_mj.envs  # noqa: F401 - registers the environments
from twir_mj.cli import main as twir_main
from twir_mj.envs import ENV_IDS, BalanceEnv, BalanceVectorEnv
from twir_mj.envs.spaces import OBS_DIM, OBS_NAMES, RewardWeights, period_cost, reward_weights
from twir_mj.errors import UsageError
from twir_mj.resources import resolve_scenario
from twir_mj.scenario.schema import load_scenario, parse_scenario, shortened
from twir_mj.model.state import S

ROOT = Path(__file__).resolve().parent.parent

# check_env's warnings that are the documented, honest choice (spaces.py): an unbounded observation.
ALLOWED_WARNINGS = ("observation space minimum value is -infinity", "observation space maximum value is infinity")


def _check(env: gym.Env, **kwargs) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, **kwargs)
    unexpected = [str(w.message) for w in caught if not any(a in str(w.message) for a in ALLOWED_WARNINGS)]
    assert not unexpected, unexpected


@pytest.mark.parametrize("plant", ["analytic", "mujoco"])
@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_check_env_passes_for_each_registered_env(env_id: str, plant: str) -> None:
    env = gym.make(env_id, plant=plant, duration=0.05)
    _check(env.unwrapped, skip_render_check=True)  # the render check: test_check_env_with_rendering
    env.close()


def test_check_env_passes_in_residual_mode_with_action_repeat() -> None:
    env = gym.make("twir_mj/Balance-v0", plant="analytic", residual=True, duration=0.05, action_repeat=5)
    _check(env.unwrapped, skip_render_check=True)


_RENDER_SCRIPT = r"""
import json, sys, warnings
from twir_mj.output.render import select_backend
backend = select_backend()          # before mujoco is imported
import gymnasium as gym, numpy as np
import twir_mj.envs
from gymnasium.utils.env_checker import check_env
out = {"backend": backend}
for plant in ("analytic", "mujoco"):
    env = gym.make("twir_mj/Balance-v0", plant=plant, duration=0.05, width=96, height=64)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)      # with the render check: env.spec.make(render_mode="rgb_array")
    r = gym.make("twir_mj/Balance-v0", plant=plant, duration=0.05, width=96, height=64, render_mode="rgb_array",
                 action_repeat=1)  # 30 steps of 1 ms below
    r.reset(seed=0)
    first = r.render()
    for _ in range(30):
        r.step(np.ones(2))
    last = r.render()
    out[plant] = {"shape": list(first.shape), "dtype": str(first.dtype), "std": float(first.std()),
                  "changed": float(np.abs(first.astype(int) - last.astype(int)).mean()),
                  "warnings": [str(w.message) for w in caught]}
vec = twir_mj.envs.BalanceVectorEnv(2, plant="mujoco", duration=0.05, width=96, height=64, render_mode="rgb_array")
vec.reset(seed=0)
frames = vec.render()
out["vector"] = [list(f.shape) for f in frames]
print(json.dumps(out))
"""


def test_check_env_with_rendering(tmp_path: Path) -> None:
    """check_env with its render check, and rgb_array frames, for both plants (a fresh interpreter:
    MuJoCo's GL backend is chosen when mujoco is first imported)."""
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    done = subprocess.run([sys.executable, "-c", _RENDER_SCRIPT], capture_output=True, text=True, env=env, timeout=300)
    if done.returncode != 0 and "BackendError" in done.stderr:
        pytest.skip(f"no headless GL backend here: {done.stderr.strip().splitlines()[-1]}")
    assert done.returncode == 0, done.stderr[-3000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    for plant in ("analytic", "mujoco"):
        o = out[plant]
        assert o["shape"] == [64, 96, 3] and o["dtype"] == "uint8"
        assert o["std"] > 5  # not a blank frame
        assert o["changed"] > 0.5  # the robot moved (full torque for 30 ms) and the clock ticked
        assert not [w for w in o["warnings"] if not any(a in w for a in ALLOWED_WARNINGS)], o["warnings"]
    assert out["vector"] == [[64, 96, 3], [64, 96, 3]]


# --------------------------------------------------------------------------------------------
# The zero-residual episode is `twir run`'s log


def _episode(env: BalanceEnv, action=None, seed=None):
    obs, info = env.reset(seed=seed)
    rows, rewards, ends = [(obs, info)], [], None
    while True:
        a = np.zeros(2) if action is None else action
        obs, reward, terminated, truncated, info = env.step(a)
        rows.append((obs, info))
        rewards.append(reward)
        if terminated or truncated:
            ends = (terminated, truncated)
            break
    return rows, np.array(rewards), ends


def _twir_run(scenario_data: dict, plant: str, tmp_path: Path) -> dict[str, np.ndarray]:
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(scenario_data, sort_keys=False))
    out = tmp_path / "run"
    assert twir_main(["run", str(path), "--out", str(out), "--plant", plant]) == 0
    with np.load(out / "log.npz") as log:
        return {k: log[k] for k in log.files} | {"status": json.loads((out / "summary.json").read_text())["status"]}


def _case(name: str, duration: float, **changes) -> dict:
    data = yaml.safe_load(resolve_scenario(name).read_text())
    return data | {"name": name, "duration": duration} | changes


REPRODUCED = {
    "case3-analytic": (_case("paper_case3", 0.5), "analytic"),
    "case3-mujoco": (_case("paper_case3", 0.5), "mujoco"),
    "circle-mujoco": (_case("paper_case4_tracking", 0.3), "mujoco"),
    # noise (seeded), bias, latency, a torque limit and a push; the PD baseline (per-robot controllers)
    "conditions-mujoco": (
        _case(
            "sensor_noise",
            0.4,
            actuator={"torque_limit": 0.6, "latency_periods": 2},
            disturbances=[{"kind": "push", "force": [15.0, 5.0], "t_on": 0.1, "duration": 0.05}],
        ),
        "mujoco",
    ),
    "pd-analytic": (_case("paper_case3", 0.3, controller={"kind": "pd_cascade_dob"}), "analytic"),
    "falls-analytic": (_case("paper_case3", 0.5, initial_state={"theta": 1.45, "dtheta": 3.0}), "analytic"),
}


@pytest.mark.parametrize("case", sorted(REPRODUCED))
def test_zero_residual_episode_reproduces_twir_run_log(case: str, tmp_path: Path) -> None:
    data, plant = REPRODUCED[case]
    log = _twir_run(data, plant, tmp_path)
    env = BalanceEnv(parse_scenario(data), plant, residual=True, action_repeat=1, init_noise=0)  # every row, the exact x0
    rows, rewards, (terminated, truncated) = _episode(env)
    n = len(log["t"])
    assert len(rows) == n
    assert (terminated, truncated) == ((True, False) if log["status"] == "fell" else (False, True))
    obs = np.array([o for o, _ in rows])
    info = {k: np.array([i[k] for _, i in rows]) for k in ("t", "x_true", "x_ref", "d_true", "d_hat", "u_base", "f_push", "pos_xy")}
    exact = {
        "t": (info["t"], log["t"]),
        "x": (obs[:, :6], log["x"]),
        "x_true": (info["x_true"], log["x_true"]),
        "x_ref": (info["x_ref"], log["x_ref"]),
        "e": (obs[:, 6:12], log["x"] - log["x_ref"]),
        "d_true": (info["d_true"], log["d_true"]),
        "d_hat": (info["d_hat"], log["d_hat"]),
        "d_hat in obs": (obs[:, 12:14], log["d_hat"]),
        "u": (info["u_base"], log["u"]),  # a zero residual commands the scenario's torque
        "u_applied": (np.array([i["u_applied"] for _, i in rows[1:]]), log["u_applied"][: n - 1]),
        "f_push": (info["f_push"], log["f_push"]),
        "pos_xy": (info["pos_xy"], log["pos_xy"]),
    }
    for key, (got, want) in exact.items():
        assert np.array_equal(got, want), f"{case}: {key} differs (max {np.max(np.abs(got - want)):.3g})"
    if log["status"] == "fell":
        assert rows[-1][1]["fell"] and abs(rows[-1][1]["x_true"][S.THETA]) > math.pi / 2
        assert rewards[-1] < -env.weights.fall_penalty


def test_fresh_reset_is_the_scenarios_seed_and_seeds_reproduce() -> None:
    sc = shortened(load_scenario(resolve_scenario("sensor_noise")), 0.05)
    env = BalanceEnv(sc, "analytic", residual=True)
    first, _, _ = _episode(env)
    same, _, _ = _episode(env, seed=sc.seed)
    a, _, _ = _episode(env, seed=11)
    b, _, _ = _episode(env, seed=11)
    c, _, _ = _episode(env, seed=12)
    stack = lambda rows: np.array([o for o, _ in rows])  # noqa: E731
    assert np.array_equal(stack(first), stack(same))
    assert np.array_equal(stack(a), stack(b))
    assert not np.array_equal(stack(a), stack(c))
    u1, _, _ = _episode(env)  # unseeded resets after seed 12: drawn from np_random, reproducibly
    env.reset(seed=12)
    _episode(env, seed=12)
    u2, _, _ = _episode(env)
    assert np.array_equal(stack(u1), stack(u2))


# --------------------------------------------------------------------------------------------
# Reward, termination, spaces


def test_reward_is_the_documented_quadratic_cost() -> None:
    env = BalanceEnv("paper_case3", "analytic", duration=0.02, action_repeat=1)  # one period a step
    obs, info = env.reset()
    action = np.array([0.3, -0.2])
    obs, reward, *_ , info = env.step(action)
    e = info["x_true"] - info["x_ref"]
    u = info["u_applied"]
    np.testing.assert_array_equal(u, env.scale * action)
    W = env.weights
    expected = -0.5 * env.scenario.control_period * (np.sum(np.array(W.Q) * e * e) + np.sum(np.array(W.R) * u * u))
    assert reward == pytest.approx(expected, rel=1e-14)
    assert W.source.startswith("paper") and W.Q == (4.0, 3.0, 20.0, 3.5, 0.001, 0.9) and W.R == (1.0, 1.0)
    assert period_cost(e[None], u[None], W, env.scenario.control_period)[0] == pytest.approx(-reward, rel=1e-14)


def test_reward_weights_come_from_the_scenarios_design() -> None:
    data = _case("paper_case3", 0.1, controller={"kind": "lqr_dob", "gain": {"lqr": {"Q": [1, 2, 3, 4, 5, 6], "R": [7, 8]}}})
    w = reward_weights(parse_scenario(data).controller)
    assert (w.Q, w.R) == ((1, 2, 3, 4, 5, 6), (7, 8)) and "lqr" in w.source
    hinf = reward_weights(parse_scenario(_case("paper_case3", 0.1, controller={"kind": "hinf_relin"})).controller)
    assert hinf.source.startswith("controller Q, R")
    given = BalanceEnv("paper_case3", "analytic", duration=0.01, reward_weights=([0] * 6, [1, 1]), fall_penalty=3.0)
    assert given.weights == RewardWeights((0,) * 6, (1, 1), 3.0)
    with pytest.raises(ValueError, match="reward weights"):
        RewardWeights((1, 2), (1, 1))


def test_a_fall_terminates_with_the_penalty_and_truncation_is_at_the_duration() -> None:
    env = BalanceEnv("paper_case3", "analytic", duration=2.0)  # torque mode: full torque forwards
    rows, rewards, (terminated, truncated) = _episode(env, action=np.ones(2))
    assert terminated and not truncated and rows[-1][1]["fell"] and not rows[-1][1]["diverged"]
    assert rewards[-1] <= -env.weights.fall_penalty and np.all(rewards[:-1] > -env.weights.fall_penalty)
    assert rows[-1][0] in env.observation_space
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))
    env = BalanceEnv("paper_case3", "analytic", residual=True, duration=0.05, action_repeat=7)
    rows, rewards, (terminated, truncated) = _episode(env)
    assert truncated and not terminated and len(rewards) == math.ceil(50 / 7)
    assert rows[-1][1]["t"] == pytest.approx(0.05)


def test_observation_layout_and_spaces() -> None:
    env = BalanceEnv("paper_case4_tracking", "analytic", duration=0.01)
    assert env.observation_space.shape == (OBS_DIM,) == (14,) and len(OBS_NAMES) == 14
    assert np.all(np.isinf(env.observation_space.low)) and np.all(np.isinf(env.observation_space.high))
    assert env.action_space.low.tolist() == [-1, -1] and env.action_space.high.tolist() == [1, 1]
    obs, info = env.reset()
    np.testing.assert_array_equal(obs[6:12], obs[:6] - info["x_ref"])
    assert info["x_ref"][S.DX] == pytest.approx(1.125) and info["traction"] is None
    assert env.scale == 5.0  # no torque limit in the scenario: spaces.DEFAULT_MAX_TORQUE
    limited = BalanceEnv("saturation_case3", "analytic", duration=0.01)
    assert limited.scale == limited.scenario.actuator.torque_limit


def test_bad_arguments_are_one_line_errors() -> None:
    with pytest.raises(UsageError, match="render_mode"):
        BalanceEnv("paper_case3", "analytic", render_mode="human")
    with pytest.raises(UsageError, match="plant"):
        BalanceEnv("paper_case3", "bullet")
    env = BalanceEnv("paper_case3", "analytic", duration=0.01)
    env.reset()
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0]))


def test_mujoco_info_has_traction_and_slip() -> None:
    from twir_mj.sim.conditions import odometry_drift

    from twir_mj.sim.conditions import LIFT_FORCE

    env = BalanceEnv(parse_scenario(_case("paper_case3", 0.3, plant={"friction": 0.05})), "mujoco", action_repeat=1)
    obs, info = env.reset()
    assert np.all(np.array(info["wheel_load"]) > LIFT_FORCE) and info["slip"] == 0.0  # the contact at rest
    assert np.all(np.isfinite(info["traction"]))
    rows, _, _ = _episode(env, action=np.array([1.0, 1.0]))  # full torque on a slippery floor
    traction = np.array([i["traction"] for _, i in rows[1:]])
    load = np.array([i["wheel_load"] for _, i in rows[1:]])
    slip = np.array([i["slip"] for _, i in rows[1:]])
    mu = env.scenario.plant.friction
    assert np.all(np.isfinite(traction)) and np.all(traction[load <= LIFT_FORCE] == 0.0)  # no load: 0, never NaN
    ok = load > LIFT_FORCE
    assert ok.any() and np.all(traction[ok] <= mu * (1 + 1e-6)) and np.max(traction[ok]) > 0.99 * mu  # sliding
    assert np.max(np.abs(slip)) > 1e-3  # the wheels spin: odometry runs ahead of the path
    x_true, pos = np.array([i["x_true"] for _, i in rows]), np.array([i["pos_xy"] for _, i in rows])
    assert abs(slip[-1]) == pytest.approx(odometry_drift(x_true, pos), rel=1e-9, abs=1e-12)  # summary.json's odometry_drift
    calm = BalanceEnv("paper_case3", "mujoco", residual=True, duration=0.3)
    rows, _, _ = _episode(calm)
    assert abs(rows[-1][1]["slip"]) < 1e-3 and np.all(np.array(rows[-1][1]["traction"]) < 1.0)
    analytic = BalanceEnv("paper_case3", "analytic", residual=True, duration=0.3)
    rows, _, _ = _episode(analytic)
    assert rows[-1][1]["traction"] is None and rows[-1][1]["wheel_load"] is None and abs(rows[-1][1]["slip"]) < 1e-8


# --------------------------------------------------------------------------------------------
# The vector environment equals N single environments


def _same(a, b, where: str) -> None:
    if isinstance(a, tuple):
        assert isinstance(b, tuple) and len(a) == len(b), where
        for j, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{j}]")
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), f"{where}: keys {sorted(a)} != {sorted(b)}"
        for k in a:
            _same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, np.ndarray) and a.dtype == object:
        assert a.shape == b.shape, where
        for j, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{j}]")
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape, f"{where}: {a.dtype}{a.shape} != {b.dtype}{b.shape}"
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), f"{where}: {a} != {b}"
    else:
        assert a == b or (a is None and b is None), f"{where}: {a} != {b}"


@pytest.mark.parametrize(
    "scenario, plant, mode, residual",
    [
        ("sensor_noise", "mujoco", AutoresetMode.NEXT_STEP, False),
        ("sensor_noise", "analytic", AutoresetMode.SAME_STEP, True),
        ("paper_case4_tracking", "analytic", AutoresetMode.NEXT_STEP, True),  # tracking law (39)
        ("pd", "analytic", AutoresetMode.NEXT_STEP, True),  # a baseline: one controller object per robot
    ],
)
def test_vector_env_equals_sync_vector_env_of_single_envs(scenario: str, plant: str, mode: AutoresetMode, residual: bool) -> None:
    if scenario == "pd":
        scenario = parse_scenario(_case("sensor_noise", 3.0, controller={"kind": "pd_cascade_dob"}))
    kwargs = dict(scenario=scenario, plant=plant, residual=residual, duration=0.03, fall_penalty=7.0, action_repeat=1)
    n = 3
    vec = BalanceVectorEnv(n, autoreset_mode=mode, **kwargs)
    sync = SyncVectorEnv([lambda: BalanceEnv(**kwargs) for _ in range(n)], autoreset_mode=mode)
    rng = np.random.default_rng(0)
    _same(vec.reset(seed=5), sync.reset(seed=5), "reset")
    ended = 0
    for k in range(75):  # 30 periods an episode: several autoresets; big actions make some fall
        actions = rng.uniform(-1, 1, (n, 2)) * (1.0 if k % 20 < 10 else 0.05)
        actions[1] = 1.0 if k < 25 else actions[1]
        got, want = vec.step(actions), sync.step(actions)
        _same(got, want, f"step {k}")
        ended += int(np.sum(got[2] | got[3]))
    assert ended >= 6
    mask = np.array([True, False, True])
    _same(vec.reset(options={"reset_mask": mask}), sync.reset(options={"reset_mask": mask}), "masked reset")
    _same(vec.step(np.zeros((n, 2))), sync.step(np.zeros((n, 2))), "after masked reset")


def test_vector_env_threads_and_make_vec() -> None:
    kwargs = dict(scenario="paper_case3", plant="mujoco", residual=True, duration=0.02)
    plain, threaded = BalanceVectorEnv(4, **kwargs), BalanceVectorEnv(4, threads=2, **kwargs)
    _same(plain.reset(seed=1), threaded.reset(seed=1), "reset")
    actions = np.random.default_rng(1).uniform(-1, 1, (25, 4, 2))
    for k, a in enumerate(actions):
        _same(plain.step(a), threaded.step(a), f"step {k}")
    threaded.close()
    vec = gym.make_vec("twir_mj/TrackCircle-v0", num_envs=2, plant="analytic", duration=0.01)
    assert isinstance(vec.unwrapped, BalanceVectorEnv) and vec.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, info = vec.reset(seed=0)
    assert obs.shape == (2, 14) and info["x_true"].shape == (2, 6) and info["_x_true"].all()
    sync = gym.make_vec("twir_mj/TrackCircle-v0", num_envs=2, vectorization_mode="sync", plant="analytic", duration=0.01)
    assert isinstance(sync, SyncVectorEnv)


# --------------------------------------------------------------------------------------------
# Registration, from a fresh interpreter


def test_registered_from_a_fresh_interpreter() -> None:
    code = (
        "import gymnasium, numpy as np\n"
        "env = gymnasium.make('twir_mj.envs:twir_mj/Balance-v0', plant='analytic', duration=0.01)\n"  # no import first
        "obs, info = env.reset(seed=0)\n"
        "import twir_mj.envs\n"
        "env2 = gymnasium.make('twir_mj/Balance-v0', plant='analytic', duration=0.01)\n"
        "assert np.array_equal(env2.reset(seed=0)[0], obs)\n"
        "print(env.spec.id, env.unwrapped.scenario.name, sorted(twir_mj.envs.ENV_IDS))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd="/")
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split()[:2] == ["twir_mj/Balance-v0", "paper_case3"]


# --------------------------------------------------------------------------------------------
# examples/train_residual.py's helpers (the training itself is not run in CI: docs/gymnasium.md)


def _example():
    import importlib.util

    spec = importlib.util.spec_from_file_location("train_residual", ROOT / "examples" / "train_residual.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_residual_example_task_and_evaluation() -> None:
    ex = _example()
    kwargs = ex.task_kwargs(ex.BASE, plant="analytic", duration=1.0, action_repeat=10, residual_scale=0.5)
    env = BalanceEnv(**kwargs)
    assert env.scenario.controller.kind == "lqr" and env.residual and env.scale == 0.5
    assert not env.init_noise.active and ex.init_noise_arg("default") is None  # case 3's x0, as the recorded run
    assert BalanceEnv(**(kwargs | {"init_noise": ex.init_noise_arg("0.01")})).init_noise.scales == (0.01,) * 6
    base = ex.evaluate(env, (1, 2, 3))
    assert base[2] == 0 and base[1] > 0  # all upright; the sensor noise makes the seeds differ
    assert ex.evaluate(env, (1, 2, 3), lambda obs: np.zeros(2)) == base  # zero residual = the base law
    # a constant residual against eq. (46)'s offset (+0.2, −0.2 N·m) does better: there is something to learn
    assert ex.evaluate(env, (1, 2, 3), lambda obs: np.array([-0.4, 0.4]))[0] > base[0] + 0.1
    paper = BalanceEnv(**ex.task_kwargs(ex.PAPER, plant="analytic", duration=1.0, action_repeat=10, residual_scale=0.5))
    assert paper.scenario.controller.kind == "lqr_dob" and paper.weights == env.weights  # the same reward


def test_residual_example_untrained_policy_is_the_base_law() -> None:
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    ex = _example()
    env = BalanceEnv(**ex.task_kwargs(ex.BASE, plant="analytic", duration=0.2, action_repeat=10, residual_scale=0.5))
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=64, seed=0, device="cpu")
    ex.zero_last_layer(model)
    obs, _ = env.reset(seed=0)
    assert np.array_equal(model.predict(obs, deterministic=True)[0], np.zeros(2))


@pytest.mark.parametrize("vector", [False, True])
def test_a_non_finite_first_torque_starts_the_episode_diverged_as_simulate_ends_it(vector: bool) -> None:
    """A gain of 1e308 overflows the torque at t_0: `simulate` ends the run there, diverged in the
    controller's words; the gym engines (one period, sim.period.Loop) say the same at reset."""
    from twir_mj.sim.loop import simulate

    data = _case("paper_case3", 0.05, controller={"kind": "lqr", "gain": {"K": [[1e308] * 6] * 2}})
    sc = parse_scenario(data)
    with np.errstate(over="ignore", invalid="ignore"):
        run = simulate(sc, "analytic")
        if vector:
            env = BalanceVectorEnv(2, sc, "analytic", residual=True)
            _, info = env.reset(seed=0)
            diverged = bool(info["diverged"].all())
        else:
            env = BalanceEnv(sc, "analytic", residual=True)
            _, info = env.reset(seed=0)
            diverged = info["diverged"]
    assert (run.status, run.t_end, run.reason) == ("diverged", 0.0, "lqr returned a non-finite torque at t = 0 s")
    assert diverged
    env.close()
