"""Gymnasium's conventions on twir_mj's environments (docs/gymnasium.md): the initial-state
distribution drawn from the reset seed, max_episode_steps, the default policy rate, the reward's
terms in info, pickle and deepcopy (a copy steps as the original, bit for bit), Gymnasium's and
Stable-Baselines3's env checkers."""

from __future__ import annotations

import copy
import math
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
import yaml
from gymnasium.envs.registration import registry
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import twir_mj.envs  # noqa: F401 - registers the environments
from twir_mj.envs import ENV_IDS, BalanceEnv, BalanceVectorEnv
from twir_mj.envs.initial import DEFAULT_INIT_NOISE, init_rng
from twir_mj.envs.registration import MAX_EPISODE_STEPS
from twir_mj.envs.spaces import REWARD_TERMS, period_cost_terms
from twir_mj.errors import UsageError
from twir_mj.resources import resolve_scenario
from twir_mj.scenario.schema import Scenario, parse_scenario
from twir_mj.model.state import STATE_NAMES, S

DEFAULT_SCALES = np.array([DEFAULT_INIT_NOISE[n] for n in STATE_NAMES])
ALLOWED_WARNINGS = ("observation space minimum value is -infinity", "observation space maximum value is infinity")


def _x0(env: BalanceEnv) -> np.ndarray:
    return env.scenario.initial_state.vector()


# --------------------------------------------------------------------------------------------
# The start drawn from the reset seed


@pytest.mark.parametrize("plant", ["analytic", "mujoco"])
def test_reset_seed_draws_the_start_within_the_default_scales(plant: str) -> None:
    env = BalanceEnv("paper_case3", plant, duration=0.1)  # a scenario without sensor noise
    o1, i1 = env.reset(seed=1)
    o1b, i1b = env.reset(seed=1)
    o2, i2 = env.reset(seed=2)
    assert np.array_equal(o1, o1b) and np.array_equal(i1["x_true"], i1b["x_true"])
    assert not np.array_equal(o1, o2)
    for info in (i1, i2):
        delta = info["x_true"] - _x0(env)
        # the plant's sensing of the placed state rounds (MuJoCo: quaternion, odometry): 1e-9 of slack
        assert np.all(np.abs(delta) <= DEFAULT_SCALES + 1e-9), delta
        assert np.any(np.abs(delta) > 1e-4)
    # the offsets are the documented draw: x0 + U(−1, 1) · scale from init_rng(seed)
    want = _x0(env) + init_rng(2).uniform(-1.0, 1.0, 6) * DEFAULT_SCALES
    np.testing.assert_allclose(i2["x_true"], want, rtol=0, atol=1e-9)


def test_init_noise_zero_is_the_exact_start_whatever_the_seed() -> None:
    env = BalanceEnv("paper_case3", "analytic", duration=0.1, init_noise=0)
    o1, i1 = env.reset(seed=1)
    o2, i2 = env.reset(seed=2)
    assert np.array_equal(i1["x_true"], _x0(env)) and np.array_equal(o1, o2)
    on = BalanceEnv("paper_case3", "analytic", duration=0.1)
    _, i = on.reset(seed=1, options={"init_noise": 0})  # for one episode only
    assert np.array_equal(i["x_true"], _x0(on))
    _, i = on.reset(seed=1)
    assert not np.array_equal(i["x_true"], _x0(on))


def test_the_start_and_the_sensor_noise_are_independent_streams() -> None:
    """With the start drawn, the sensor noise of a seed is what it was without: x − x_true at t_0."""
    kw = dict(scenario="sensor_noise", plant="analytic", duration=0.05)
    _, off = BalanceEnv(**kw, init_noise=0).reset(seed=4)
    on_env = BalanceEnv(**kw)
    obs, on = on_env.reset(seed=4)
    off_obs, _ = BalanceEnv(**kw, init_noise=0).reset(seed=4)
    assert not np.array_equal(on["x_true"], off["x_true"])
    np.testing.assert_allclose(obs[:6] - on["x_true"], off_obs[:6] - off["x_true"], rtol=0, atol=1e-15)
    assert np.any(off_obs[:6] - off["x_true"] != 0)  # there is sensor noise to compare


def test_scales_distributions_and_per_state_names() -> None:
    seeds = range(300)
    uni = BalanceEnv("paper_case3", "analytic", duration=0.01, init_noise={"theta": 0.004})
    d = np.array([uni.reset(seed=s)[1]["x_true"] - _x0(uni) for s in seeds])
    assert np.all(d[:, [S.X, S.PSI, S.DX, S.DTHETA, S.DPSI]] == 0)  # names left out: 0
    assert np.max(np.abs(d[:, S.THETA])) <= 0.004 and np.max(np.abs(d[:, S.THETA])) > 0.0038
    gauss = BalanceEnv("paper_case3", "analytic", duration=0.01, init_noise=0.002, init_distribution="gaussian")
    g = np.array([gauss.reset(seed=s)[1]["x_true"] - _x0(gauss) for s in seeds])
    assert np.all(np.abs(g.std(axis=0) / 0.002 - 1) < 0.15), g.std(axis=0)  # 300 draws: ~4 % spread
    assert np.max(np.abs(g)) > 0.002  # beyond one σ: not the uniform
    six = BalanceEnv("paper_case3", "analytic", duration=0.01, init_noise=[0, 0, 0.1, 0, 0, 0])
    d6 = six.reset(seed=3)[1]["x_true"] - _x0(six)
    assert d6[S.PSI] != 0 and np.count_nonzero(d6) == 1


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(init_noise=-0.1), r"init_noise: x: expected a finite number ≥ 0"),
        (dict(init_noise=float("nan")), r"init_noise: x: expected a finite number ≥ 0"),
        (dict(init_noise="big"), r"init_noise: expected a number ≥ 0, 6 of them"),
        (dict(init_noise=[0.1, 0.2]), r"init_noise: .*\(got 2 numbers\)"),
        (dict(init_noise={"pitch": 0.1}), r"init_noise: unknown state names \['pitch'\]"),
        (dict(init_noise=[0, "a", 0, 0, 0, 0]), r"init_noise: theta: expected a number"),
        (dict(init_distribution="normal"), r"init_distribution: expected one of uniform, gaussian"),
        (dict(action_repeat=0), r"action_repeat: expected a positive integer"),
    ],
)
def test_bad_options_name_the_option(kwargs: dict, match: str) -> None:
    with pytest.raises(UsageError, match=match):
        BalanceEnv("paper_case3", "analytic", duration=0.01, **kwargs)
    with pytest.raises(UsageError, match=match):
        BalanceVectorEnv(2, "paper_case3", "analytic", duration=0.01, **kwargs)


def test_bad_reset_options_name_the_option() -> None:
    env = BalanceEnv("paper_case3", "analytic", duration=0.01)
    with pytest.raises(UsageError, match=r"options: unknown keys \['noise'\]; expected only init_noise"):
        env.reset(options={"noise": 0})
    with pytest.raises(UsageError, match=r"options\['init_noise'\]: x: expected a finite number ≥ 0"):
        env.reset(options={"init_noise": -1})
    vec = BalanceVectorEnv(2, "paper_case3", "analytic", duration=0.01)
    with pytest.raises(UsageError, match=r"unknown keys \['mask'\]; expected only reset_mask, init_noise"):
        vec.reset(options={"mask": np.ones(2, bool)})
    with pytest.raises(UsageError, match="max_episode_steps: expected None or a positive integer"):
        BalanceVectorEnv(2, "paper_case3", "analytic", duration=0.01, max_episode_steps=0)


def test_vector_env_draws_each_robots_start_from_its_own_seed() -> None:
    n = 3
    vec = BalanceVectorEnv(n, "paper_case3", "analytic", duration=0.03, autoreset_mode=AutoresetMode.NEXT_STEP)
    _, info = vec.reset(seed=5)
    single = BalanceEnv("paper_case3", "analytic", duration=0.03)
    for i in range(n):
        assert np.array_equal(info["x_true"][i], single.reset(seed=5 + i)[1]["x_true"])
    assert len({tuple(x) for x in info["x_true"]}) == n  # three robots, three starts
    starts = [info["x_true"].copy()]
    for _ in range(4):  # 3 steps an episode (action_repeat 10): an autoreset, from each robot's own stream
        _, _, _, _, info = vec.step(np.zeros((n, 2)))
    assert np.all(info["t"] == 0.0)
    starts.append(info["x_true"].copy())
    assert not np.any(np.all(starts[0] == starts[1], axis=1))
    sync = SyncVectorEnv([lambda: BalanceEnv("paper_case3", "analytic", duration=0.03) for _ in range(n)])
    sync.reset(seed=5)
    for _ in range(4):
        *_, sync_info = sync.step(np.zeros((n, 2)))
    assert np.array_equal(sync_info["x_true"], starts[1])


# --------------------------------------------------------------------------------------------
# max_episode_steps, the policy's rate


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_max_episode_steps_is_registered_as_the_scenarios_duration_over_the_policy_period(env_id: str) -> None:
    spec = registry[env_id]
    env = gym.make(env_id, plant="analytic")
    base = env.unwrapped
    assert base.action_repeat == 10 and base.scenario.control_period == 0.001
    steps = base.scenario.duration / (base.action_repeat * base.scenario.control_period)
    assert spec.max_episode_steps == MAX_EPISODE_STEPS[env_id] == base.episode_steps == round(steps) == 2000
    assert env.spec.max_episode_steps == 2000
    vec = gym.make_vec(env_id, num_envs=2, plant="analytic")
    assert vec.unwrapped.max_episode_steps == 2000 == vec.unwrapped.episode_steps


def test_policy_rate_default_and_render_fps() -> None:
    env = BalanceEnv("paper_case3", "analytic", duration=0.1)
    assert env.action_repeat == 10 and env.metadata["render_fps"] == pytest.approx(100.0)
    assert BalanceEnv.metadata["render_fps"] == 100.0
    fast = BalanceEnv("paper_case3", "analytic", duration=0.1, action_repeat=1)
    assert fast.metadata["render_fps"] == pytest.approx(1000.0) and fast.episode_steps == 100
    vec = BalanceVectorEnv(2, "paper_case3", "analytic", duration=0.1)
    assert vec.metadata["render_fps"] == pytest.approx(100.0) and vec.episode_steps == 10
    slow = parse_case(control_period=0.002)
    assert BalanceEnv(slow, "analytic").action_repeat == 5  # 100 Hz at T_s = 2 ms


def parse_case(name: str = "paper_case3", **changes) -> Scenario:
    """Shipped scenario `name`'s first 0.1 s with `changes`."""
    data = yaml.safe_load(resolve_scenario(name).read_text()) | {"name": name, "duration": 0.1} | changes
    return parse_scenario(data)


def noisy_pushed_case3(duration: float) -> Scenario:
    """Case 3 (eq. 46) with sensor noise and a push: every stream and sampler a copy must carry."""
    return parse_case(
        duration=duration,
        sensor={"noise_std": {"dtheta": 0.01, "dx": 0.001}, "bias": {"theta": 0.002}},
        disturbances=[
            *yaml.safe_load(resolve_scenario("paper_case3").read_text())["disturbances"],
            {"kind": "push", "force": [15.0, 5.0], "t_on": 0.08, "duration": 0.05},
        ],
    )


@pytest.mark.parametrize("plant", ["analytic", "mujoco"])
def test_the_law_still_runs_every_period_under_a_10_period_action(plant: str) -> None:
    """Zero residual at action_repeat 10 = action_repeat 1 sampled every 10th instant, bit for bit."""
    kw = dict(scenario="paper_case3", plant=plant, residual=True, duration=0.2, init_noise=0)
    every, policy = BalanceEnv(**kw, action_repeat=1), BalanceEnv(**kw)
    every.reset(seed=0)
    policy.reset(seed=0)
    fine = [every.step(np.zeros(2)) for _ in range(200)]
    coarse = [policy.step(np.zeros(2)) for _ in range(20)]
    for j, (obs, reward, *_rest, info) in enumerate(coarse):
        k = 10 * j + 9
        assert np.array_equal(obs, fine[k][0]) and np.array_equal(info["u_base"], fine[k][4]["u_base"])
        assert reward == pytest.approx(sum(f[1] for f in fine[10 * j : k + 1]), rel=1e-12)
    assert coarse[-1][3] and not coarse[-1][2]  # truncated at 20 steps: 0.2 s


def test_time_limit_and_vector_max_episode_steps_agree() -> None:
    kw = dict(plant="analytic", residual=True, duration=0.1)
    sync = SyncVectorEnv([lambda: gym.make("twir_mj/Balance-v0", max_episode_steps=4, **kw) for _ in range(2)])
    with pytest.warns(UserWarning, match="max_episode_steps=4 ends episodes before the scenario's 10 steps"):
        vec = BalanceVectorEnv(2, "paper_case3", max_episode_steps=4, **kw)
    a, b = sync.reset(seed=0), vec.reset(seed=0)
    assert np.array_equal(a[0], b[0])
    for k in range(9):
        got, want = vec.step(np.zeros((2, 2))), sync.step(np.zeros((2, 2)))
        for j in range(4):
            assert np.array_equal(got[j], want[j]), (k, j)
        assert got[3].all() == (k % 5 == 3)  # 4 steps, then the autoreset step


def test_a_registered_limit_shorter_than_the_episode_warns() -> None:
    env = gym.make("twir_mj/Balance-v0", plant="analytic", action_repeat=1)  # 20 000 steps, limit 2000
    with pytest.warns(UserWarning, match=r"max_episode_steps=2000 is fewer than this environment's 20000 steps"):
        env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym.make("twir_mj/Balance-v0", plant="analytic").unwrapped.reset(seed=0)


# --------------------------------------------------------------------------------------------
# The reward's terms


def _terms(info: dict) -> list[float]:
    return [float(info[name]) for name in REWARD_TERMS]


@pytest.mark.parametrize("action_repeat", [1, 10])
def test_reward_terms_in_info_sum_to_the_reward(action_repeat: int) -> None:
    env = BalanceEnv("paper_case3", "analytic", duration=2.0, action_repeat=action_repeat)  # torque mode
    _, info = env.reset(seed=0)
    assert _terms(info) == [0.0] * len(REWARD_TERMS)
    rewards, fell = 0, False
    while True:
        _, reward, terminated, truncated, info = env.step(np.ones(2))  # full torque: it falls
        assert math.fsum(_terms(info)) == pytest.approx(reward, rel=1e-12, abs=1e-15)
        assert all(t <= 0 for t in _terms(info))
        rewards += 1
        if terminated or truncated:
            fell = info["fell"]
            break
    assert fell and info["reward_fall"] == -env.weights.fall_penalty and rewards > 3
    one = BalanceEnv("paper_case3", "analytic", duration=0.01, action_repeat=1, init_noise=0)
    one.reset(seed=0)
    _, reward, *_, info = one.step(np.array([0.3, -0.2]))
    want = -period_cost_terms((info["x_true"] - info["x_ref"])[None], info["u_applied"][None], one.weights, 0.001)[0]
    assert _terms(info)[:-1] == want.tolist() and info["reward_fall"] == 0.0
    assert info["reward_theta"] < 0 and info["reward_tau_L"] < 0


def test_vector_reward_terms_sum_to_the_rewards() -> None:
    vec = BalanceVectorEnv(3, "paper_case3", "analytic", duration=0.5, fall_penalty=7.0)
    vec.reset(seed=0)
    falls = 0
    for k in range(40):
        actions = np.ones((3, 2)) * np.array([[1.0], [0.0], [-1.0]])
        _, rewards, term, trunc, info = vec.step(actions)
        total = np.sum([info[name] for name in REWARD_TERMS], axis=0)
        np.testing.assert_allclose(total, rewards, rtol=1e-12, atol=1e-15)
        assert all(info[f"_{name}"].all() for name in REWARD_TERMS)
        falls += int(np.sum(info["reward_fall"] == -7.0))
    assert falls >= 2


# --------------------------------------------------------------------------------------------
# Pickle and deepcopy: a copy steps as the original, bit for bit


def _same(a, b, where: str) -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            _same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b), where
        for j, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{j}]")
    elif isinstance(a, np.ndarray) and a.dtype != object:
        assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), f"{where}: {a} != {b}"
    elif isinstance(a, np.ndarray):
        for j, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{j}]")
    else:
        assert a == b or (a is None and b is None), f"{where}: {a!r} != {b!r}"


COPIES = {"pickle": lambda e: pickle.loads(pickle.dumps(e)), "deepcopy": copy.deepcopy}


@pytest.mark.parametrize("how", sorted(COPIES))
@pytest.mark.parametrize("plant", ["analytic", "mujoco"])
def test_single_env_copies_step_as_the_original(plant: str, how: str) -> None:
    env = gym.make("twir_mj/Balance-v0", scenario=noisy_pushed_case3(0.5), plant=plant, residual=True)
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    # small residuals: with sensor noise, large ones make case 3's observer loop run away (docs/gymnasium.md)
    for _ in range(5):
        env.step(rng.uniform(-0.1, 0.1, 2))
    twin = COPIES[how](env)
    assert twin.unwrapped.environment.plant is not env.unwrapped.environment.plant
    ends = 0
    for k, a in enumerate(rng.uniform(-0.1, 0.1, (60, 2))):  # through the episode's end (50 steps) and on
        got, want = twin.step(a), env.step(a)
        _same(got, want, f"step {k}")
        if got[2] or got[3]:
            ends += 1
            _same(twin.reset(), env.reset(), f"reset after {k}")  # unseeded: np_random carried over
    assert ends == 1


@pytest.mark.parametrize("how", sorted(COPIES))
@pytest.mark.parametrize("plant, threads", [("analytic", 0), ("mujoco", 0), ("mujoco", 2)])
def test_vector_env_copies_step_as_the_original(plant: str, threads: int, how: str) -> None:
    vec = BalanceVectorEnv(3, noisy_pushed_case3(0.1), plant, residual=True, threads=threads)
    vec.reset(seed=1)
    rng = np.random.default_rng(1)
    vec.step(rng.uniform(-0.1, 0.1, (3, 2)))
    twin = COPIES[how](vec)
    for k in range(25):  # 10 steps an episode: autoresets
        a = rng.uniform(-0.1, 0.1, (3, 2))
        _same(twin.step(a), vec.step(a), f"step {k}")
    twin.close()
    vec.close()


def test_mujoco_model_and_data_pickle_and_step_bit_for_bit() -> None:
    """mujoco (4.x here) pickles MjModel and MjData whole: a copy steps as the original."""
    import mujoco

    from twir_mj.plants.mjcf import build_model
    from twir_mj.model.params import PAPER

    model = build_model(PAPER)
    data = mujoco.MjData(model)
    data.qvel[:] = 0.1
    for _ in range(5):
        mujoco.mj_step(model, data)
    m2, d2 = pickle.loads(pickle.dumps((model, data)))
    for _ in range(20):
        mujoco.mj_step(model, data)
        mujoco.mj_step(m2, d2)
    assert np.array_equal(data.qpos, d2.qpos) and np.array_equal(data.qvel, d2.qvel) and data.time == d2.time


# --------------------------------------------------------------------------------------------
# The env checkers, on every registered env as a new user makes it


@pytest.mark.parametrize("plant", ["analytic", "mujoco"])
@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_gymnasium_check_env_on_the_registered_defaults(env_id: str, plant: str) -> None:
    env = gym.make(env_id, plant=plant)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)  # the render check: tests/test_envs.py
    unexpected = [str(w.message) for w in caught if not any(a in str(w.message) for a in ALLOWED_WARNINGS)]
    assert not unexpected, unexpected


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_stable_baselines3_check_env(env_id: str) -> None:
    pytest.importorskip(
        "stable_baselines3", reason="stable_baselines3 is not installed (the optional [rl] extra; the suite does not install it)"
    )
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    for plant in ("analytic", "mujoco"):
        sb3_check_env(gym.make(env_id, plant=plant).unwrapped, warn=True)
