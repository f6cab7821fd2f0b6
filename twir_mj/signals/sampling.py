"""A run's time signals sampled on arrays of times, for the batched engine (`twir_mj.batch.engine`).

The input disturbances d(t), the pushes and the reference x_d(t), ẋ_d(t) are functions of
continuous time that the single run (`twir_mj.sim.loop.simulate`) calls once per physics step or RK4
stage on a Python float. Here they are evaluated on whole arrays of sample times with the same
floating-point operations, element by element, so every value equals the scalar call bit for bit:
- `Sinusoid`, `Constant`, `Step`, `Ramp`, `Push` and their sums (`Sum`, `PushSum`, in the order of
  their parts, from zeros as the scalar sums start) and the references `Setpoint` and `Circle`
  are vectorised; sin uses numpy's only where it equals `math.sin` on this machine
  (`SIN_IS_MATH`, checked at import), else `math.sin` element by element;
- any other kind is called once per sample time (exact, slower).
This module imports no MuJoCo.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from twir_mj.signals import disturbances as dist
from twir_mj.signals import references as refs
from twir_mj.model.state import NU, NX, S

__all__ = ["SIN_IS_MATH", "sin", "cos", "sample_inputs", "sample_reference"]

Array = NDArray[np.float64]


def _matches_math() -> bool:
    """Whether np.sin and np.cos give math.sin's and math.cos's bits (numpy may use SIMD kernels)."""
    probe = np.concatenate([np.linspace(-40.0, 40.0, 4001), np.geomspace(1e-12, 1e6, 400), -np.geomspace(1e-12, 1e6, 400)])
    values = probe.tolist()
    return bool(
        np.array_equal(np.sin(probe), np.array([math.sin(v) for v in values]))
        and np.array_equal(np.cos(probe), np.array([math.cos(v) for v in values]))
    )


SIN_IS_MATH = _matches_math()
"""np.sin and np.cos equal math.sin and math.cos bit for bit here (numpy 2 calls libm for float64)."""


def _elementwise(fn: Callable[[float], float]) -> Callable[[Array], Array]:
    def apply(a: Array) -> Array:
        a = np.asarray(a, dtype=np.float64)
        return np.array([fn(v) for v in a.ravel().tolist()], dtype=np.float64).reshape(a.shape)

    return apply


sin: Callable[[Array], Array] = np.sin if SIN_IS_MATH else _elementwise(math.sin)
"""sin on an array, equal to math.sin element by element."""
cos: Callable[[Array], Array] = np.cos if SIN_IS_MATH else _elementwise(math.cos)
"""cos on an array, equal to math.cos element by element."""


def _per_sample(fn: Callable[[float], Array], t: Array) -> Array:
    """fn(t) [N·m or N] (2,) at every time of t (any shape): t.shape + (2,), one call each."""
    flat = [np.asarray(fn(v), dtype=np.float64) for v in t.ravel().tolist()]
    return np.array(flat, dtype=np.float64).reshape(t.shape + (NU,))


def _part(part: object, t: Array) -> Array:
    """One disturbance or push at the times t: t.shape + (2,) (see the module docstring)."""
    out = np.zeros(t.shape + (NU,))
    if isinstance(part, dist.Sinusoid):
        a, w, p, o = part.amplitude, part.frequency, part.phase, part.offset
        for i in range(NU):  # a_i sin(w_i t + p_i) + o_i, as Sinusoid.__call__ (eq. 46's form)
            out[..., i] = a[i] * sin(w[i] * t + p[i]) + o[i]
        return out
    if isinstance(part, dist.Constant):
        out[...] = np.array(part.value, dtype=float)
        return out
    if isinstance(part, dist.Step):
        on = (part.t_on <= t) & (t < part.t_off)
        out[on] = np.array(part.value, dtype=float)
        return out
    if isinstance(part, dist.Push):
        on = (part.t_on <= t) & (t < part.t_on + part.duration)
        out[on] = np.array(part.force, dtype=float)
        return out
    if isinstance(part, dist.Ramp):
        on = ~((t < part.t_on) | (t >= part.t_off))
        frac = np.minimum(1.0, (t[on] - part.t_on) / part.rise_time)  # Python's min(1.0, ·): same value
        out[on] = frac[:, None] * np.array(part.value, dtype=float)
        return out
    return _per_sample(part, t)  # type: ignore[arg-type]


def sample_inputs(signal: object | None, t: Array) -> Array:
    """d(t) [N·m] or a push (F_x, F_y) [N] at the times t (any shape): t.shape + (2,).

    `signal` is a `disturbances.Sum`, a `disturbances.PushSum`, None (zeros) or any callable of
    t → (2,); sums add their parts in order onto zeros, as their __call__ does."""
    if signal is None:
        return np.zeros(t.shape + (NU,))
    if isinstance(signal, (dist.Sum, dist.PushSum)):
        total = np.zeros(t.shape + (NU,))
        for part in signal.parts:
            total += _part(part, t)
        return total
    return _part(signal, t)


def sample_reference(reference: object, t: Array) -> tuple[Array, Array]:
    """x_d(t), ẋ_d(t) at the times t (m,): two (m, 6) arrays, equal to reference(t) row by row."""
    m = len(t)
    xd, dxd = np.zeros((m, NX)), np.zeros((m, NX))
    if isinstance(reference, refs.Setpoint):
        xd[:, S.X], xd[:, S.THETA], xd[:, S.PSI] = reference.x, reference.theta, reference.psi
        return xd, dxd
    if isinstance(reference, refs.Circle):
        xd[:, S.X] = reference.x0 + reference.speed * t
        xd[:, S.PSI] = reference.psi0 + reference.yaw_rate * t
        xd[:, S.DX] = reference.speed
        xd[:, S.DPSI] = reference.yaw_rate
        dxd[:, S.X], dxd[:, S.PSI] = reference.speed, reference.yaw_rate
        return xd, dxd
    for j, tj in enumerate(t.tolist()):
        sample = reference(tj)  # type: ignore[operator]
        xd[j], dxd[j] = sample.x, sample.dx
    return xd, dxd
