"""Controllers written by the user in Python: `controller: {kind: python, factory: …}`.

A scenario names a *factory*, "pkg.module:name" (imported) or "path/file.py:name" (loaded from the
file; a relative path is relative to the scenario file's folder, `twir_mj.scenario.paths`). The
factory is called once per built controller with keyword arguments only:

    factory(params=…, control_period=…, A=…, B=…, **options)

- `params`: the robot's nominal `twir_mj.model.params.Params` (never the plant's perturbed ones);
- `control_period`: T_s [s];
- `A` (6×6), `B` (6×2): eq. (13)'s continuous linearisation at upright of that robot
  (`twir_mj.model.equations.linear_ab`), fresh numpy arrays of the paper state x = [x, θ, ψ, ẋ, θ̇, ψ̇];
- `options`: the scenario's `controller.options`, each as its own keyword argument.

It returns either a *law* — `reset(x0)` and `command(t, x, ref) -> [τ_L, τ_R]` [N·m], with `ref.x`,
`ref.dx` the reference state and its derivative (`controllers.paper.Law`) — which the scenario's
`observer: none | paper | robust` wraps exactly as the built-in kinds are wrapped, or a full
*controller* — `reset(x0)`, `step(t, x, ref)`, optional `note_applied(u_applied)` and `d_hat`
(`controllers.paper.Controller`) — run as it is (observer: none).

Running a scenario that names Python code runs that code, with the user's rights.

What is checked, and when:
- as the scenario is validated (`load_factory`, `check_signature`): the reference's form, the
  module or file (imported, or loaded by path under a unique module name), the name in it, that
  it is callable and that its signature takes params, control_period, A, B and the options given;
- as the controller is built (`call_factory`, `adapt`): the factory's own exception and what it
  returns (a law or a controller);
- while it runs (`CheckedLaw`, `CheckedController`): a torque that is not 2 finite numbers becomes a
  non-finite torque (the loop ends the run `diverged`, naming the controller); an exception of the
  user's code becomes a `ControllerError` naming the controller and the time t [s].

This module does not import MuJoCo.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import math
import os
import sys
from pathlib import Path
from types import ModuleType
from typing import Any, Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from twir_mj.errors import did_you_mean
from twir_mj.model.equations import linear_ab
from twir_mj.model.params import Params
from twir_mj.model.state import NU

__all__ = [
    "FACTORY_ARGUMENTS",
    "FactoryError",
    "ControllerError",
    "load_factory",
    "check_signature",
    "default_name",
    "call_factory",
    "adapt",
    "CheckedLaw",
    "CheckedController",
    "is_factory_reference",
]

Vector = NDArray[np.float64]

FACTORY_ARGUMENTS = ("params", "control_period", "A", "B")
"""The keyword arguments every factory is called with (besides its options)."""

FORMS = '"pkg.module:name" or "path/file.py:name"'


class FactoryError(ValueError):
    """A factory that cannot be used: `expected` is the one-line explanation (what was expected)."""

    def __init__(self, expected: str) -> None:
        self.expected = expected
        super().__init__(expected)


class ControllerError(RuntimeError):
    """The user's controller raised while the loop ran it (exit 1): names the controller and t [s]."""


def _one_line(text: str, limit: int = 200) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _why(exc: BaseException) -> str:
    """An exception as one line, `Type: message`."""
    msg = _one_line(str(exc))
    return f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__


def is_factory_reference(text: str) -> bool:
    """Whether a name (a `--controllers` item) is a factory reference rather than a built-in kind."""
    return ":" in text or text.endswith(".py")


def _split(reference: str) -> tuple[str, str, bool]:
    """(module or file, attribute path, is_file); the name is what follows the last colon."""
    where, sep, name = reference.rpartition(":")
    if not sep or not where or not name:
        raise FactoryError(f"expected {FORMS}")
    if not all(part.isidentifier() for part in name.split(".")):
        raise FactoryError(f"expected a Python name after the colon of {FORMS} (got {name!r})")
    return where, name, where.endswith(".py")


_FILE_MODULES: dict[str, tuple[tuple[int, int], ModuleType]] = {}
"""Files loaded so far: absolute path → ((mtime_ns, size), module); a file changed since is reloaded."""


def _module_name(path: str) -> str:
    """A module name unique to the file at `path` (absolute): its stem and a digest of the path."""
    stem = "".join(c if c.isalnum() else "_" for c in Path(path).stem)
    return f"twir_user_{stem}_{hashlib.sha1(path.encode()).hexdigest()[:12]}"


def _load_file(where: str) -> ModuleType:
    """The module of a .py file, loaded by path (importlib) under a unique name in sys.modules (so
    that classes defined in it pickle and compare as one); loaded once while the file is unchanged."""
    path = os.path.abspath(os.path.expanduser(where))
    try:
        st = os.stat(path)
    except OSError as exc:
        raise FactoryError(f"expected an existing Python file ({path}: {exc.strerror or exc})") from None
    if not os.path.isfile(path):
        raise FactoryError(f"expected a Python file ({path} is not a regular file)")
    key = (st.st_mtime_ns, st.st_size)
    known = _FILE_MODULES.get(path)
    if known is not None and known[0] == key:
        return known[1]
    name = _module_name(path)
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise FactoryError(f"expected a Python file importlib can load ({path})")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # noqa: BLE001 - the user's file failed: bad input, said in one line
        sys.modules.pop(name, None)
        raise FactoryError(f"expected {path} to load ({_why(exc)})") from None
    _FILE_MODULES[path] = (key, module)
    return module


def _import(where: str) -> ModuleType:
    try:
        return importlib.import_module(where)
    except ModuleNotFoundError as exc:
        missing = f"no module named {exc.name!r}" if exc.name else _why(exc)
        raise FactoryError(f"expected an importable module {where!r} ({missing}; a file is written as path/file.py:name)") from None
    except Exception as exc:  # noqa: BLE001 - the user's module failed as it was imported
        raise FactoryError(f"expected module {where!r} to import ({_why(exc)})") from None


def load_factory(reference: str) -> Callable[..., Any]:
    """The callable a factory reference names. Raises FactoryError (form, module, file, name)."""
    where, name, is_file = _split(reference)
    module = _load_file(where) if is_file else _import(where)
    obj: Any = module
    for i, part in enumerate(name.split(".")):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            whose = where if i == 0 else ".".join(name.split(".")[:i])
            raise FactoryError(f"expected a name {part!r} in {whose}") from None
    if not callable(obj):
        raise FactoryError(f"expected {name} to be callable (a function or a class), got {type(obj).__name__}")
    return obj


def check_signature(factory: Callable[..., Any], options: Mapping[str, Any]) -> None:
    """That `factory` can be called with FACTORY_ARGUMENTS and `options` as keyword arguments.

    Raises FactoryError: a FACTORY_ARGUMENTS it does not take; an option that is one of them, that
    it does not take, or an argument of it that no option gives (expected texts of the options
    start with "options:"). A callable without a signature passes."""
    clash = [k for k in options if k in FACTORY_ARGUMENTS]
    if clash:
        raise FactoryError(f"options: expected no option named {clash[0]!r} (the factory is given it)")
    try:
        sig = inspect.signature(factory)
    except (TypeError, ValueError):
        return
    kinds = inspect.Parameter
    named = {n: p for n, p in sig.parameters.items() if p.kind in (kinds.POSITIONAL_OR_KEYWORD, kinds.KEYWORD_ONLY)}
    any_keyword = any(p.kind is kinds.VAR_KEYWORD for p in sig.parameters.values())
    lacking = [n for n in FACTORY_ARGUMENTS if n not in named and not any_keyword]
    if lacking:
        raise FactoryError(f"expected a factory taking the keyword arguments {', '.join(FACTORY_ARGUMENTS)} "
                           f"(it does not take {lacking[0]!r})")
    takes = [n for n in named if n not in FACTORY_ARGUMENTS]
    unknown = [k for k in options if k not in named and not any_keyword]
    if unknown:
        listed = ", ".join(takes) if takes else "none"
        raise FactoryError(f"options: expected the factory's own options ({listed}; got {unknown[0]!r}"
                           f"{did_you_mean(unknown[0], takes)})")
    try:
        sig.bind(**dict.fromkeys(FACTORY_ARGUMENTS), **options)
    except TypeError as exc:
        raise FactoryError(f"options: expected the options the factory needs ({_one_line(str(exc))})") from None


def default_name(reference: str) -> str:
    """A controller's name from its factory reference: "file:name" for path/file.py:name,
    "pkg.module:name" for a module (what logs, tables and reasons call it)."""
    where, _, name = reference.rpartition(":")
    if where.endswith(".py"):
        where = Path(where).stem
    return f"{where}:{name}" if where else reference


def call_factory(reference: str, params: Params, control_period: float, options: Mapping[str, Any]) -> Any:
    """What the factory returns, called with params, control_period, A, B (eq. 13 at upright on
    `params`) and `options`. Raises FactoryError (it cannot be loaded, it raises)."""
    factory = load_factory(reference)
    A, B = linear_ab(params)
    try:
        return factory(params=params, control_period=control_period, A=A, B=B, **dict(options))
    except Exception as exc:  # noqa: BLE001 - the user's factory failed: bad input, said in one line
        raise FactoryError(f"expected the factory to return a law or a controller; it raised {_why(exc)}") from None


def _has(obj: Any, *methods: str) -> bool:
    return all(callable(getattr(obj, m, None)) for m in methods)


def adapt(obj: Any, name: str, *, law_only: bool = False) -> "CheckedLaw | CheckedController":
    """The factory's result checked at run time: a `CheckedController` for a controller (reset,
    step), a `CheckedLaw` for a law (reset, command). `law_only`: a controller is refused (an
    observer wraps a law). Raises FactoryError for anything else."""
    if _has(obj, "reset", "step") and not law_only:
        return CheckedController(obj, name)
    if _has(obj, "reset", "command"):
        return CheckedLaw(obj, name)
    if _has(obj, "reset", "step"):
        raise FactoryError("expected a law (reset, command) for an observer to wrap, got a controller (reset, step): "
                           "use observer: none, or return the law")
    raise FactoryError(f"expected the factory to return a law (reset, command) or a controller (reset, step), "
                       f"got {type(obj).__name__}")


def as_controller(obj: Any) -> Any:
    """A controller object given in Python (`simulate(..., controller=obj)`,
    `simulate_batch(..., controllers=[...])`) ready for the loop: as it is when it has everything
    `controllers.paper.Controller` says (name, d_hat, reset, step, note_applied), else checked as a
    factory's controller is (`CheckedController`: named after its class, d_hat zeros and
    note_applied a no-op where it has none). FactoryError (a ValueError) for an object that is no
    controller."""
    name = getattr(obj, "name", None)  # a user's object: the documented members are optional
    complete = _has(obj, "reset", "step", "note_applied") and isinstance(name, str) and getattr(obj, "d_hat", None) is not None
    if isinstance(obj, (CheckedController, CheckedLaw)) or complete:
        return obj
    if not _has(obj, "reset", "step"):
        raise FactoryError(f"expected a controller object (reset(x0), step(t, x, ref) -> 2 torques), got {type(obj).__name__}")
    return CheckedController(obj, name if isinstance(name, str) else type(obj).__name__)


_NAN_TORQUE = np.full(NU, np.nan)


def _torque(u: Any) -> Vector:
    """`u` as the (2,) float torque it must be; a value of another shape or kind → NaN torques
    (the loop ends the run `diverged`, naming the controller). A float64 (2,) array passes as it is."""
    if type(u) is np.ndarray and u.dtype == np.float64 and u.shape == (NU,):
        return u
    try:
        v = np.asarray(u, dtype=float)
    except (TypeError, ValueError):
        return _NAN_TORQUE.copy()
    return v if v.shape == (NU,) else _NAN_TORQUE.copy()


def _raised(name: str, exc: Exception, where: str) -> ControllerError:
    return ControllerError(f"controller {name} raised {_why(exc)} {where}")


def _at(t: float) -> str:
    return f"at t = {t:.6g} s" if math.isfinite(t) else f"at t = {t}"


class CheckedLaw:
    """A user's law: its torque checked (`_torque`), its exceptions a `ControllerError` with t [s]."""

    def __init__(self, law: Any, name: str) -> None:
        self.law, self.name = law, name

    def reset(self, x0: Vector) -> None:
        try:
            self.law.reset(x0)
        except Exception as exc:  # noqa: BLE001 - the user's code: named, with the time
            raise _raised(self.name, exc, "in reset(x0) at t = 0") from exc

    def command(self, t: float, x: Vector, ref: Any) -> Vector:
        try:
            u = self.law.command(t, x, ref)
        except Exception as exc:  # noqa: BLE001
            raise _raised(self.name, exc, _at(t)) from exc
        return _torque(u)


class CheckedController:
    """A user's full controller (reset, step; optional note_applied and d_hat [N·m] (2,)), checked
    as `CheckedLaw` checks a law; `d_hat` is zeros where the controller has none."""

    observer = None

    def __init__(self, controller: Any, name: str) -> None:
        self.controller, self.name = controller, name
        self._note = getattr(controller, "note_applied", None)
        self._t = 0.0

    @property
    def d_hat(self) -> Vector:
        """The controller's disturbance estimate [N·m] (2,): its own `d_hat`, else zeros."""
        d = getattr(self.controller, "d_hat", None)
        if d is None:
            return np.zeros(NU)
        v = _torque(d)
        if not np.all(np.isfinite(v)) and np.shape(d) != (NU,):
            raise ControllerError(f"controller {self.name}: d_hat of shape {np.shape(d)}, expected ({NU},) {_at(self._t)}")
        return v

    def reset(self, x0: Vector) -> None:
        self._t = 0.0
        try:
            self.controller.reset(x0)
        except Exception as exc:  # noqa: BLE001
            raise _raised(self.name, exc, "in reset(x0) at t = 0") from exc

    def step(self, t: float, x: Vector, ref: Any) -> Vector:
        self._t = t
        try:
            u = self.controller.step(t, x, ref)
        except Exception as exc:  # noqa: BLE001
            raise _raised(self.name, exc, _at(t)) from exc
        return _torque(u)

    def note_applied(self, u_applied: Vector) -> None:
        if self._note is None:
            return
        try:
            self._note(u_applied)
        except Exception as exc:  # noqa: BLE001
            raise _raised(self.name, exc, f"in note_applied {_at(self._t)}") from exc
