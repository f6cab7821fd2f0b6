"""Build step, not run by the library: setuptools' `build_py` that also writes the Gymnasium
start-up hook at the root of the wheel — `twir_mj_gymnasium.pth` (`registration.pth_line()`)
and `_twir_mj_gymnasium_hook.py` (a copy of gymnasium_hook.py); twir_mj/envs/registration.py
says why.

Named in pyproject.toml (`[tool.setuptools] cmdclass`). setuptools loads this file by its path,
without importing twir_mj (whose dependencies the isolated build environment lacks), so it reads
registration.py by path too.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

from setuptools.command.build_py import build_py

__all__ = ["BuildPyWithGymnasiumHook", "hook_files"]

_HERE = Path(__file__).resolve().parent


def _registration() -> ModuleType:
    """twir_mj/envs/registration.py, loaded alone (it imports nothing)."""
    spec = importlib.util.spec_from_file_location("_twir_mj_build_registration", _HERE / "registration.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def hook_files() -> dict[str, str]:
    """The files at the root of the wheel: name → text."""
    reg = _registration()
    return {
        reg.PTH_NAME: reg.pth_line() + "\n",
        f"{reg.HOOK_MODULE}.py": (_HERE / "gymnasium_hook.py").read_text(encoding="utf-8"),
    }


class BuildPyWithGymnasiumHook(build_py):
    """build_py, plus hook_files() at the root of build_lib (so in the wheel and its RECORD)."""

    def run(self) -> None:
        super().run()
        root = Path(self.build_lib)
        root.mkdir(parents=True, exist_ok=True)
        for name, text in hook_files().items():
            (root / name).write_text(text, encoding="utf-8")

    def get_outputs(self, include_bytecode: bool = True) -> list[str]:
        return [*super().get_outputs(include_bytecode), *(str(Path(self.build_lib) / name) for name in hook_files())]
