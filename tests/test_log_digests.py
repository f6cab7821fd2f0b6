"""Every shipped scenario's full log, bit for bit: the oracle of the one-loop restructuring
(docs/one_loop.md §7).

tests/golden/log_digests.json holds, for each scenario of scenarios/*.yaml and
scenarios/realistic/*.yaml on each plant that can run it (durations as shipped), the sha256 of
every log array's bytes (with its shape and dtype), the status, the reason and the row count of
`simulate`; the same for `simulate_batch` of all of them together (analytic; MuJoCo on both
engines); and of zero-residual Gymnasium episodes (three `BalanceEnv`, one `BalanceVectorEnv`).
It was recorded on the tree before the period had one implementation; a run that changes one
bit of one array of one of them fails here, naming the run and the array.

Floating-point libraries differ between CPUs in the last bit, so the comparison only means
something on a machine that reproduces the recording: a short reference run is digested first
and the test skips, saying so, where it differs. Record anew (after a declared change) with
`.venv/bin/python tests/test_log_digests.py --record`.
"""

from __future__ import annotations

import hashlib
import json
import sys
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = Path(__file__).resolve().parent / "golden" / "log_digests.json"
SCENARIO_FILES = sorted((ROOT / "scenarios").glob("*.yaml")) + sorted((ROOT / "scenarios" / "realistic").glob("*.yaml"))
GYM_EPISODES = (("paper_case3", "analytic"), ("push", "mujoco"), ("sensor_noise", "mujoco"))
"""(scenario, plant) of the BalanceEnv zero-residual episodes (durations as shipped)."""
VECTOR_EPISODE = ("latency", "mujoco", 3)
"""(scenario, plant, num_envs) of the BalanceVectorEnv zero-residual episode."""


def _name(path: Path) -> str:
    return str(path.relative_to(ROOT / "scenarios").with_suffix(""))


def _sha(a: Any) -> str:
    arr = np.ascontiguousarray(np.asarray(a))
    return f"{arr.dtype.str}{list(arr.shape)}:{hashlib.sha256(arr.tobytes()).hexdigest()}"


def result_digest(r: Any) -> dict[str, Any]:
    """Digest of a SimResult: every log array, status, reason, rows (not the timing fields)."""
    return {"status": r.status, "reason": r.reason, "rows": len(r.t), "t_end": r.t_end} | {
        name: _sha(a) for name, a in sorted(r.arrays().items())
    }


@lru_cache(maxsize=None)
def scenarios() -> dict[str, Any]:
    from twir_mj.scenario.schema import load_scenario

    return {_name(p): load_scenario(p) for p in SCENARIO_FILES}


def runnable(plant: str) -> list[str]:
    """The shipped scenarios `plant` can run (check_plant_conditions)."""
    from twir_mj.errors import ScenarioError
    from twir_mj.plants.api import check_plant_conditions

    names = []
    for name, sc in scenarios().items():
        try:
            check_plant_conditions(sc, plant)
        except ScenarioError:
            continue
        names.append(name)
    return names


def single_digests() -> dict[str, Any]:
    from twir_mj.sim.loop import simulate

    return {f"{name}@{plant}": result_digest(simulate(scenarios()[name], plant))
            for plant in ("analytic", "mujoco") for name in runnable(plant)}


def batch_digests() -> dict[str, Any]:
    from twir_mj.batch.engine import simulate_batch

    out: dict[str, Any] = {}
    for plant, engine in (("analytic", "batch"), ("mujoco", "batch"), ("mujoco", "pool")):
        names = runnable(plant)
        results = simulate_batch([scenarios()[n] for n in names], plant, mujoco_engine=engine)
        for name, r in zip(names, results):
            out[f"{name}@{plant}/{engine}"] = result_digest(r)
    return out


def _episode_digest(obs: list[Any], infos: list[dict[str, Any]], rewards: list[Any], ends: list[Any]) -> dict[str, Any]:
    keys = sorted(k for k, v in infos[0].items() if v is not None and not isinstance(v, dict))
    return {"steps": len(rewards), "obs": _sha(np.array(obs)), "reward": _sha(np.array(rewards)),
            "ends": _sha(np.array(ends))} | {f"info.{k}": _sha(np.array([i[k] for i in infos])) for k in keys}


def gym_digests() -> dict[str, Any]:
    from twir_mj.envs.balance import BalanceEnv
    from twir_mj.envs.vector import BalanceVectorEnv

    out: dict[str, Any] = {}
    for name, plant in GYM_EPISODES:
        env = BalanceEnv(scenarios()[name], plant, residual=True, action_repeat=1, init_noise=0)
        o, info = env.reset()
        obs, infos, rewards, ends = [o], [info], [], []
        while True:
            o, reward, terminated, truncated, info = env.step(np.zeros(2))
            obs.append(o), infos.append(info), rewards.append(reward), ends.append((terminated, truncated))
            if terminated or truncated:
                break
        env.close()
        out[f"gym/{name}@{plant}"] = _episode_digest(obs, infos, rewards, ends)
    name, plant, n = VECTOR_EPISODE
    venv = BalanceVectorEnv(n, scenarios()[name], plant, residual=True, action_repeat=1, init_noise=0)
    o, info = venv.reset(seed=0)
    obs, rewards, ends, x_true = [o], [], [], [info["x_true"]]
    for _ in range(scenarios()[name].steps):
        o, reward, terminated, truncated, info = venv.step(np.zeros((n, 2)))
        obs.append(o), rewards.append(reward), ends.append((terminated, truncated)), x_true.append(info["x_true"])
    venv.close()
    out[f"vector/{name}@{plant}x{n}"] = {"obs": _sha(np.array(obs)), "reward": _sha(np.array(rewards)),
                                          "ends": _sha(np.array(ends)), "x_true": _sha(np.array(x_true))}
    return out


def reference_digest() -> dict[str, Any]:
    """A short run that tells whether this machine's floating point is the recording one's."""
    from twir_mj.sim.loop import simulate

    sc = scenarios()["paper_case3"]
    return result_digest(simulate(sc.model_copy(update={"duration": 0.5}), "analytic"))


def _golden() -> dict[str, Any]:
    return json.loads(GOLDEN.read_text())


def _same_machine() -> None:
    if reference_digest() != _golden()["reference"]:
        pytest.skip("this machine's floating point differs from the recording machine's (the reference run's "
                    "digest is not the recorded one): bit-for-bit digests mean nothing here")


def _compare(kind: str, got: dict[str, Any]) -> None:
    want = _golden()[kind]
    assert sorted(got) == sorted(want), "the set of runs changed: record anew (see the module docstring)"
    diffs = [f"{run}: {key} {want[run].get(key)!r} -> {got[run].get(key)!r}"
             for run in sorted(want) for key in sorted(set(want[run]) | set(got[run])) if want[run].get(key) != got[run].get(key)]
    assert not diffs, "logs changed:\n" + "\n".join(diffs[:40])


@pytest.mark.slow
def test_every_shipped_scenario_log_is_unchanged() -> None:
    _same_machine()
    _compare("single", single_digests())


@pytest.mark.slow
def test_every_shipped_scenario_batch_log_is_unchanged() -> None:
    _same_machine()
    _compare("batch", batch_digests())


@pytest.mark.slow
def test_gym_zero_residual_episodes_are_unchanged() -> None:
    _same_machine()
    _compare("gym", gym_digests())


if __name__ == "__main__":
    if sys.argv[1:] != ["--record"]:
        sys.exit("usage: test_log_digests.py --record")
    import warnings

    warnings.simplefilter("ignore")
    record = {"reference": reference_digest(), "single": single_digests(), "batch": batch_digests(), "gym": gym_digests()}
    GOLDEN.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
    print(f"{GOLDEN}: {sum(len(v) for k, v in record.items() if k != 'reference')} runs")
