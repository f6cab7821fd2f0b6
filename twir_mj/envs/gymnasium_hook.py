"""The start-up hook that registers twir_mj's Gymnasium ids when gymnasium is imported.

The wheel installs a copy of this file as `_twir_mj_gymnasium_hook` at the root of site-packages,
imported at start-up by the one line of `twir_mj_gymnasium.pth` (twir_mj/envs/registration.py
has the why; twir_mj/envs/_build_hook.py writes both). It imports only `sys`, which is loaded
already (not even `typing`, whose import alone costs ~10 ms: hence no `from __future__` or
`typing` here), and puts `GymnasiumHook` first on `sys.meta_path`. The finder answers None to every import but
gymnasium's; for that one it gives the spec the other finders find a loader that, once
gymnasium's module has run, removes the finder and runs twir_mj/envs/registration.py alone (by
its path, so that neither the `twir_mj` package nor MuJoCo is imported) to register the ids.
A failure there warns and never breaks `import gymnasium`.

Imported as `twir_mj.envs.gymnasium_hook` (the tests), it installs nothing by itself.
"""

import sys

__all__ = ["GymnasiumHook", "register_from_file", "install"]

_FALLBACK = "gymnasium.make('twir_mj.envs:twir_mj/Balance-v0')"


def register_from_file() -> None:
    """Run twir_mj/envs/registration.py alone (found without importing twir_mj) and register its ids."""
    try:
        import importlib.util
        import os

        pkg = importlib.util.find_spec("twir_mj")  # finds the package; does not import it
        if pkg is None or not pkg.submodule_search_locations:
            return  # twir_mj is gone (a stale start-up file): nothing to register
        path = os.path.join(next(iter(pkg.submodule_search_locations)), "envs", "registration.py")
        spec = importlib.util.spec_from_file_location("_twir_mj_gymnasium_registration", path)
        assert spec is not None and spec.loader is not None, path
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        module.register_envs()
    except Exception as exc:  # noqa: BLE001 - never break `import gymnasium`
        import warnings

        warnings.warn(f"twir_mj: its Gymnasium ids were not registered ({exc!r}); use {_FALLBACK}", RuntimeWarning)


class GymnasiumHook:
    """A meta-path finder, there until gymnasium has been imported (see the module docstring)."""

    @classmethod
    def find_spec(cls, name: str, path: object = None, target: object = None) -> object:
        if name != "gymnasium":
            return None
        for finder in [f for f in sys.meta_path if f is not cls]:
            find = getattr(finder, "find_spec", None)
            spec = find(name, path, target) if find is not None else None
            if spec is not None:
                break
        else:
            return None  # no gymnasium here
        run = getattr(spec.loader, "exec_module", None)
        if run is None:
            return spec

        def exec_module(module: object) -> None:
            run(module)
            if cls in sys.meta_path:
                sys.meta_path.remove(cls)
            register_from_file()

        spec.loader.exec_module = exec_module  # this spec's own loader object (a new one per find)
        return spec


def install() -> None:
    """Put GymnasiumHook on sys.meta_path once (or register now, if gymnasium is already loaded)."""
    if "gymnasium" in sys.modules:
        register_from_file()
    elif not any(getattr(f, "__name__", "") == GymnasiumHook.__name__ for f in sys.meta_path):
        sys.meta_path.insert(0, GymnasiumHook)


if __name__ == "_twir_mj_gymnasium_hook":  # the copy the .pth file imports
    install()
