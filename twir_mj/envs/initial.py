"""The environments' initial-state distribution: each episode starts near the scenario's x0.

`reset(seed=s)` draws the start x0 + δ, δ from `InitNoise` (uniform in ±scale, or Gaussian of
standard deviation scale, per state component, in the paper state's units), from a stream of its
own, `init_rng(s)` (numpy's SeedSequence(s, spawn_key=(INIT_STREAM,))): independent of the
sensor noise, which `twir_mj.sim.environment.Environment.reset` draws from default_rng(s), so with the noise
off (`init_noise=0`) every episode is what it was without it, `simulate`'s run bit for bit.

The default (DEFAULT_INIT_NOISE, uniform): 1 cm, 5 mrad of pitch, 10 mrad of heading and 0.01 in
each rate [m/s, rad/s] — the size of Gymnasium's MuJoCo environments' `reset_noise_scale` (5e-3 to
1e-2, uniform on qpos and qvel), small against the scenarios' own starts (paper_case3 starts at
θ = 0.3 rad, 60 times the pitch half-width) so the task stays the scenario's, and enough that
no two seeds give the same episode, even on a scenario without sensor noise (a policy cannot
memorise one trajectory).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal, Union

import numpy as np
from numpy.typing import NDArray

from twir_mj.errors import UsageError
from twir_mj.scenario.schema import InitialState, Scenario
from twir_mj.model.state import NX, STATE_NAMES

__all__ = [
    "DEFAULT_INIT_NOISE",
    "DISTRIBUTIONS",
    "INIT_STREAM",
    "InitNoise",
    "InitNoiseArg",
    "init_noise",
    "init_rng",
    "episode_scenario",
]

Array = NDArray[np.float64]

DEFAULT_INIT_NOISE: Mapping[str, float] = {
    "x": 0.01,  # [m]
    "theta": 0.005,  # [rad]: 5 mrad, 0.29°
    "psi": 0.01,  # [rad]
    "dx": 0.01,  # [m/s]
    "dtheta": 0.01,  # [rad/s]
    "dpsi": 0.01,  # [rad/s]
}
"""Default half-widths of the uniform start around the scenario's x0, per state (see the module docstring)."""

DISTRIBUTIONS = ("uniform", "gaussian")
"""`init_distribution`: δ uniform in [−scale, scale], or Gaussian with standard deviation scale."""

INIT_STREAM = 1
"""spawn_key of the start's stream under the reset seed (the sensor noise uses the seed itself)."""

InitNoiseArg = Union[float, Sequence[float], Mapping[str, float], "InitNoise", None]
"""What `init_noise=` takes: one scale for every component, 6 scales (state order), a mapping by
state name (names left out: 0), an InitNoise, or None (the default)."""


@dataclass(frozen=True)
class InitNoise:
    """Per-state scales (6,) of the start's offset [m, rad, rad, m/s, rad/s, rad/s] and its law."""

    scales: tuple[float, ...]
    distribution: Literal["uniform", "gaussian"] = "uniform"

    @property
    def active(self) -> bool:
        """Any scale above zero (else every start is the scenario's x0 exactly, and nothing is drawn)."""
        return any(s > 0 for s in self.scales)

    def draw(self, x0: Array, rng: np.random.Generator) -> Array:
        """x0 + δ (6,), δ drawn from `rng` (uniform: one draw of 6; gaussian: one draw of 6)."""
        scale = np.array(self.scales)
        if self.distribution == "uniform":
            return x0 + rng.uniform(-1.0, 1.0, NX) * scale
        return x0 + rng.standard_normal(NX) * scale


def init_noise(value: InitNoiseArg, distribution: str = "uniform", option: str = "init_noise") -> InitNoise:
    """The InitNoise `value` and `distribution` name (see InitNoiseArg; None: DEFAULT_INIT_NOISE).

    Raises UsageError naming `option` (or init_distribution) and what was expected."""
    if distribution not in DISTRIBUTIONS:
        raise UsageError(f"init_distribution: expected one of {', '.join(DISTRIBUTIONS)} (got {distribution!r})")
    if isinstance(value, InitNoise):
        return value
    expected = f"expected a number ≥ 0, {NX} of them (state order {', '.join(STATE_NAMES)}) or a mapping of state names to numbers"
    if value is None:
        value = DEFAULT_INIT_NOISE
    if isinstance(value, Mapping):
        unknown = sorted(set(map(str, value)) - set(STATE_NAMES))
        if unknown:
            raise UsageError(f"{option}: unknown state names {unknown}; {expected}")
        raw: list[Any] = [value.get(name, 0.0) for name in STATE_NAMES]
    elif isinstance(value, (bool, str, bytes)):
        raise UsageError(f"{option}: {expected} (got {value!r})")
    elif isinstance(value, (int, float, np.integer, np.floating)):
        raw = [value] * NX
    else:
        try:
            raw = list(value)
        except TypeError:
            raise UsageError(f"{option}: {expected} (got {value!r})") from None
        if len(raw) != NX:
            raise UsageError(f"{option}: {expected} (got {len(raw)} numbers)")
    scales = []
    for name, v in zip(STATE_NAMES, raw):
        if isinstance(v, (bool, str, bytes)) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise UsageError(f"{option}: {name}: expected a number ≥ 0 (got {v!r})")
        if not (math.isfinite(float(v)) and float(v) >= 0):
            raise UsageError(f"{option}: {name}: expected a finite number ≥ 0 (got {v!r})")
        scales.append(float(v))
    return InitNoise(tuple(scales), distribution)  # type: ignore[arg-type]


def init_rng(seed: int) -> np.random.Generator:
    """The start's generator under reset seed `seed`: independent of default_rng(seed) (the sensor's)."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(INIT_STREAM,)))


def episode_scenario(base: Scenario, noise: InitNoise | None, seed: int | None) -> Scenario:
    """`base` with its initial state drawn for the episode of reset seed `seed` (None: the
    scenario's seed); `base` itself when the noise is off. The start is not re-validated: an
    offset that passes |θ| = π/2 is an episode that has fallen at t_0 (it terminates at once)."""
    if noise is None or not noise.active:
        return base
    x0 = noise.draw(base.initial_state.vector(), init_rng(base.seed if seed is None else seed))
    start = InitialState.model_construct(**dict(zip(STATE_NAMES, map(float, x0))))
    return base.model_copy(update={"initial_state": start})
