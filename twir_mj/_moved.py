"""Old dotted names of twir_mj's modules, kept for one release (issue 18: the house of wings).

`import twir_mj.control`, `from twir_mj.control import lqr_gain` and `twir_mj.sim.LoopStepper`
still work and warn (DeprecationWarning) naming the new place. The old module name is an alias
of the new module object (sys.modules), so monkeypatching either name patches the same module.
Installed by twir_mj/__init__.py; imports nothing but the standard library.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings
from typing import Any, Callable

REMOVED_IN = "0.3.0"

MOVED: dict[str, str] = {
    "twir_mj.analytic_plant": "twir_mj.plants.analytic",
    "twir_mj.baselines": "twir_mj.controllers.baselines",
    "twir_mj.batch_analytic": "twir_mj.plants.analytic_batch",
    "twir_mj.batch_control": "twir_mj.controllers.batched",
    "twir_mj.batch_mujoco": "twir_mj.plants.mujoco_batch",
    "twir_mj.batch_signals": "twir_mj.signals.sampling",
    "twir_mj.claims": "twir_mj.studies.reproduce.claims",
    "twir_mj.compare": "twir_mj.studies.compare",
    "twir_mj.conditions": "twir_mj.sim.conditions",
    "twir_mj.control": "twir_mj.controllers.paper",
    "twir_mj.controller_specs": "twir_mj.controllers.registry",
    "twir_mj.disturbances": "twir_mj.signals.disturbances",
    "twir_mj.env": "twir_mj.sim.environment",
    "twir_mj.envs.frames": "twir_mj.output.frames",
    "twir_mj.linearize": "twir_mj.plants.linearize",
    "twir_mj.metrics": "twir_mj.output.metrics",
    "twir_mj.mjcf": "twir_mj.plants.mjcf",
    "twir_mj.mujoco_plant": "twir_mj.plants.mujoco_plant",
    "twir_mj.outputs": "twir_mj.output.files",
    "twir_mj.overrides": "twir_mj.scenario.overrides",
    "twir_mj.params": "twir_mj.model.params",
    "twir_mj.plant_api": "twir_mj.plants.api",
    "twir_mj.plots": "twir_mj.output.plots",
    "twir_mj.provenance": "twir_mj.output.provenance",
    "twir_mj.references": "twir_mj.signals.references",
    "twir_mj.render": "twir_mj.output.render",
    "twir_mj.report_html": "twir_mj.output.report_html",
    "twir_mj.reproduce": "twir_mj.studies.reproduce.run",
    "twir_mj.reproduce_figures": "twir_mj.studies.reproduce.figures",
    "twir_mj.reproduce_report": "twir_mj.studies.reproduce.report",
    "twir_mj.sensing": "twir_mj.plants.sensing",
    "twir_mj.stability": "twir_mj.model.stability",
    "twir_mj.state": "twir_mj.model.state",
    "twir_mj.sweep": "twir_mj.studies.sweep",
    "twir_mj.sweep_exec": "twir_mj.studies.sweep.executors",
    "twir_mj.sweep_report": "twir_mj.studies.sweep.report",
    "twir_mj.validation": "twir_mj.studies.validation",
    "twir_mj.validation.checks": "twir_mj.studies.validation.checks",
    "twir_mj.validation.closed_loop": "twir_mj.studies.validation.closed_loop",
    "twir_mj.validation.contacts": "twir_mj.studies.validation.contacts",
    "twir_mj.validation.linearisation": "twir_mj.studies.validation.linearisation",
    "twir_mj.validation.open_loop": "twir_mj.studies.validation.open_loop",
    "twir_mj.validation.parameters": "twir_mj.studies.validation.parameters",
    "twir_mj.validation.report": "twir_mj.studies.validation.report",
    "twir_mj.validation.report_json": "twir_mj.studies.validation.report_json",
    "twir_mj.validation.report_markdown": "twir_mj.studies.validation.report_markdown",
    "twir_mj.validation.report_plots": "twir_mj.studies.validation.report_plots",
    "twir_mj.validation.report_summary": "twir_mj.studies.validation.report_summary",
    "twir_mj.validation.run": "twir_mj.studies.validation.run",
    "twir_mj.validation.variants": "twir_mj.studies.validation.variants",
    "twir_mj.viewer": "twir_mj.envs.viewer",
    "twir_mj.yaml_input": "twir_mj.scenario.yaml_input",
}
"""Old module → new module (full dotted names), for the modules whose name changed."""


def warn_moved(old: str, new: str) -> None:
    """DeprecationWarning `old` moved to `new`, attributed to the first frame outside the import
    machinery and twir_mj's shims (so that it shows where the old name is written)."""
    frame, level = sys._getframe(0), 1
    while frame is not None:
        name = frame.f_code.co_filename
        internal = "importlib" in name and "_bootstrap" in name  # warnings.warn skips these itself
        ours = name == __file__ or frame.f_globals.get("__name__", "").startswith("importlib") or (
            frame.f_code.co_name == "__getattr__" and frame.f_globals.get("__name__", "").startswith("twir_mj"))
        if not (internal or ours):
            break
        frame = frame.f_back
        level += 0 if internal else 1
    warnings.warn(f"{old} moved to {new}; the old name goes in twir_mj {REMOVED_IN}", DeprecationWarning, stacklevel=level)


class _Alias(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds an old dotted module name; loads it as the new module object (after the path finders)."""

    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> Any:
        if fullname not in MOVED:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec: Any) -> Any:
        new = MOVED[spec.name]
        warn_moved(spec.name, new)
        module = importlib.import_module(new)
        self._real_spec = getattr(self, "_real_spec", {})
        self._real_spec[spec.name] = module.__spec__
        return module

    def exec_module(self, module: Any) -> None:
        # module_from_spec set the alias's spec on the shared module object: give it back its own
        real = getattr(self, "_real_spec", {}).get(module.__spec__.name if module.__spec__ else "")
        if real is not None:
            module.__spec__ = real


_ALIAS = _Alias()


def install() -> None:
    """Put the alias finder first on sys.meta_path: it answers only old names, which no file
    holds any more, and must answer before the path finder, which would otherwise load
    twir_mj/studies/validation/checks.py a second time as twir_mj.validation.checks."""
    if not any(isinstance(f, _Alias) for f in sys.meta_path):
        sys.meta_path.insert(0, _ALIAS)


def package_face(
    package: str, face: dict[str, str], forward: str | None = None
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """A package's module-level __getattr__ and __dir__: its public names `face` (name → module,
    imported on first use, no warning), its submodules, and, where the package replaced a module of
    the same name, that module's other names from `forward` with a DeprecationWarning."""

    def __getattr__(name: str) -> Any:
        if name in face:
            value = getattr(importlib.import_module(face[name]), name)
            setattr(sys.modules[package], name, value)
            return value
        if not name.startswith("__") and importlib.util.find_spec(f"{package}.{name}") is not None:
            return importlib.import_module(f"{package}.{name}")
        if forward is not None and not name.startswith("__"):
            module = importlib.import_module(forward)
            if hasattr(module, name):
                warn_moved(f"{package}.{name}", f"{forward}.{name}")
                return getattr(module, name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(set(face) | set(vars(sys.modules[package])))

    return __getattr__, __dir__
