"""`gymnasium.make("twir_mj/Balance-v0")` without importing twir_mj first: the start-up hook the
wheel installs (twir_mj/envs/registration.py), in fresh interpreters. The hook imports nothing at
start-up, registers the ids when gymnasium is imported without loading twir_mj or MuJoCo, and is
inert where gymnasium is missing; "twir_mj.envs:twir_mj/Balance-v0" works without it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

from twir_mj.envs import gymnasium_hook, registration
from twir_mj.envs._build_hook import hook_files

ROOT = Path(__file__).resolve().parent.parent

_AFTER_HOOK = r"""
import json, sys
before = sorted(m for m in ("gymnasium", "twir_mj", "mujoco", "numpy") if m in sys.modules)
import gymnasium
from gymnasium.envs.registration import registry
ids = sorted(i for i in registry if i.startswith("twir_mj/"))
loaded = sorted(m for m in ("twir_mj", "twir_mj.envs", "mujoco") if m in sys.modules)
spec = registry["twir_mj/Balance-v0"]
steps = {i: registry[i].max_episode_steps for i in ids}
print(json.dumps({"before": before, "ids": ids, "loaded": loaded, "entry_point": spec.entry_point,
                  "vector_entry_point": spec.vector_entry_point, "kwargs": spec.kwargs, "max_episode_steps": steps}))
"""


def _python(code: str, *, cwd: Path, env: dict[str, str] | None = None, py: str = sys.executable) -> subprocess.CompletedProcess[str]:
    return subprocess.run([py, "-c", code], cwd=cwd, capture_output=True, text=True, timeout=300, env=env)


def _clean_env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONSTARTUP")}


def _site(tmp_path: Path) -> str:
    """The hook's files in a folder, and the lines that load them as `site` would: a prelude."""
    for name, text in hook_files().items():
        (tmp_path / name).write_text(text)
    return f"import sys; sys.path.append({str(tmp_path)!r})\n{registration.pth_line()}\n"


def test_the_hook_files_agree() -> None:
    files = hook_files()
    assert files[registration.PTH_NAME] == f"import {registration.HOOK_MODULE}\n"
    assert files[f"{registration.HOOK_MODULE}.py"] == Path(gymnasium_hook.__file__).read_text()
    assert f'__name__ == "{registration.HOOK_MODULE}"' in files[f"{registration.HOOK_MODULE}.py"]


def test_hook_registers_on_import_of_gymnasium_only(tmp_path: Path) -> None:
    """The hook as `site` loads it: nothing imported at start-up, the ids registered when
    gymnasium is, with twir_mj.envs's own spec, without loading twir_mj or MuJoCo."""
    done = _python(_site(tmp_path) + _AFTER_HOOK, cwd=tmp_path, env=_clean_env())
    assert done.returncode == 0, done.stderr[-3000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out["before"] == []  # the hook imports nothing at start-up
    assert out["ids"] == sorted(registration.ENV_IDS)
    assert out["loaded"] == []  # registering loads neither twir_mj nor MuJoCo
    assert out["entry_point"] == registration.ENTRY_POINT and out["kwargs"] == {"scenario": "paper_case3"}
    assert out["vector_entry_point"] == registration.VECTOR_ENTRY_POINT
    assert out["max_episode_steps"] == registration.MAX_EPISODE_STEPS == {i: 2000 for i in registration.ENV_IDS}
    assert "Warning" not in done.stderr, done.stderr


def test_hook_survives_a_probe_and_twir_mj_envs_registers_once(tmp_path: Path) -> None:
    """A find_spec('gymnasium') probe before the import does not use the hook up; hook then
    `import twir_mj.envs`, or the other order: one spec per id, no override warning."""
    orders = (
        "import importlib.util; assert importlib.util.find_spec('gymnasium'); import gymnasium; import twir_mj.envs",
        "import twir_mj.envs; import gymnasium",
    )
    for order in orders:
        code = _site(tmp_path) + order + "\nimport gymnasium as g\nprint(g.spec('twir_mj/Balance-v0').kwargs, sys.meta_path[0])"
        done = _python(code, cwd=tmp_path, env=_clean_env())
        assert done.returncode == 0, done.stderr[-3000:]
        assert "{'scenario': 'paper_case3'}" in done.stdout and "GymnasiumHook" not in done.stdout  # it removed itself
        assert "Overriding" not in done.stderr and "Warning" not in done.stderr, done.stderr


def test_a_failed_registration_warns_and_gymnasium_still_imports(tmp_path: Path) -> None:
    code = _site(tmp_path) + (
        "import importlib.util\n"
        "importlib.util.find_spec = lambda name, *a: (_ for _ in ()).throw(OSError('simulated'))\n"
        "import gymnasium\nprint('imported', 'twir_mj/Balance-v0' in gymnasium.registry)"
    )
    done = _python(code, cwd=tmp_path, env=_clean_env())
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.strip() == "imported False"
    assert "RuntimeWarning" in done.stderr and "twir_mj.envs:twir_mj/Balance-v0" in done.stderr


def test_module_prefixed_id_always_works_without_the_hook(tmp_path: Path) -> None:
    """`python -S` (no site, so no .pth hook), twir_mj from the path: the documented fallback."""
    paths = [sysconfig.get_paths()["purelib"], str(ROOT)]
    code = (
        "import sys; sys.path[:0] = " + repr(paths) + "\n"
        "import gymnasium\n"
        "env = gymnasium.make('twir_mj.envs:twir_mj/Balance-v0', plant='analytic', duration=0.01)\n"
        "obs, info = env.reset(seed=0); print(obs.shape)"
    )
    done = subprocess.run([sys.executable, "-S", "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300, env=_clean_env())
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.strip().endswith("(14,)")


def _run(cmd: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    done = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=300, env=_clean_env())
    assert done.returncode == 0, f"{' '.join(cmd)}\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
    return done


@pytest.fixture(scope="module")
def installed_wheel(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(the wheel, a fresh venv with it installed, not editable), as tests/test_wheel.py builds them."""
    tmp = tmp_path_factory.mktemp("gym_wheel")
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp / "dist"), str(ROOT)], tmp)
    (wheel,) = (tmp / "dist").glob("twir_mj-*.whl")
    env_dir = tmp / "venv"
    venv.create(env_dir, with_pip=False)
    py = env_dir / "bin" / "python"
    _run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "-q", str(wheel)], tmp)
    return wheel, env_dir


def _purelib(py: Path, cwd: Path) -> Path:
    return Path(_run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd).stdout.strip())


def test_wheel_ships_the_hook_at_its_root(installed_wheel: tuple[Path, Path]) -> None:
    wheel, env_dir = installed_wheel
    with zipfile.ZipFile(wheel) as z:
        (record,) = [n for n in z.namelist() if n.endswith(".dist-info/RECORD")]
        listed = {line.split(",")[0] for line in z.read(record).decode().splitlines()}
        for name, text in hook_files().items():
            assert z.read(name).decode() == text
            assert name in listed  # so pip uninstall removes it
    purelib = _purelib(env_dir / "bin" / "python", env_dir)
    assert all((purelib / name).is_file() for name in hook_files())


def test_fresh_install_without_gymnasium_starts_and_imports_twir_mj(installed_wheel: tuple[Path, Path], tmp_path: Path) -> None:
    """The wheel alone, no dependencies on the path (so no gymnasium): Python starts, the hook is
    inert, and a module of twir_mj that needs none of them imports."""
    _, env_dir = installed_wheel
    py = env_dir / "bin" / "python"
    done = _python(
        "import importlib.util, sys\n"
        "hooks = [f.__name__ for f in sys.meta_path if getattr(f, '__name__', '') == 'GymnasiumHook']\n"
        "assert importlib.util.find_spec('gymnasium') is None\n"
        "import twir_mj.model.state\n"
        "print(hooks)",
        cwd=tmp_path, py=str(py), env=_clean_env(),
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.strip() == "['GymnasiumHook']" and done.stderr == ""


def test_the_hook_imports_nothing_at_start_up(installed_wheel: tuple[Path, Path], tmp_path: Path) -> None:
    """`python -X importtime`: the hook's module is imported by site and has no imports of its own."""
    _, env_dir = installed_wheel
    done = subprocess.run([str(env_dir / "bin" / "python"), "-X", "importtime", "-c", "pass"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=60, env=_clean_env())
    assert done.returncode == 0, done.stderr[-3000:]
    rows = [line.rsplit("|", 1)[-1] for line in done.stderr.splitlines() if line.startswith("import time:")][1:]
    names = [r.strip() for r in rows]
    i = names.index(registration.HOOK_MODULE)
    depth = len(rows[i]) - len(rows[i].lstrip())
    assert i == 0 or len(rows[i - 1]) - len(rows[i - 1].lstrip()) <= depth, rows[max(0, i - 5): i + 1]  # no children


def test_gymnasium_make_works_in_a_fresh_interpreter_of_the_installed_wheel(
    installed_wheel: tuple[Path, Path], tmp_path: Path
) -> None:
    """The issue's check: `python -c "import gymnasium; gymnasium.make('twir_mj/Balance-v0')"`
    with the wheel installed (not editable), from outside the checkout."""
    _, env_dir = installed_wheel
    py = env_dir / "bin" / "python"
    purelib = _purelib(py, tmp_path)
    # the dependencies from this interpreter's site-packages, as a plain path (its .pth files,
    # the checkout's editable finder among them, are not processed there)
    (purelib / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    try:
        done = _python(
            "import gymnasium, twir_mj\n"
            "env = gymnasium.make('twir_mj/Balance-v0', duration=0.02)\n"
            "obs, info = env.reset(seed=0)\n"
            "obs, r, term, trunc, info = env.step(env.action_space.sample())\n"
            "print(type(env.unwrapped).__name__, obs.shape, twir_mj.__file__)",
            cwd=tmp_path, py=str(py), env=_clean_env(),
        )
        assert done.returncode == 0, done.stderr[-3000:]
        line = done.stdout.strip().splitlines()[-1]
        assert line.startswith("BalanceEnv (14,) ")
        assert Path(line.split()[-1]).is_relative_to(purelib), line  # the installed copy, not the checkout
        plain = _python(_AFTER_HOOK, cwd=tmp_path, py=str(py), env=_clean_env())  # the .pth's hook, as installed
        assert plain.returncode == 0, plain.stderr[-3000:]
        out = json.loads(plain.stdout.strip().splitlines()[-1])
        assert out["before"] == [] and out["loaded"] == [] and out["ids"] == sorted(registration.ENV_IDS)
        assert out["max_episode_steps"] == registration.MAX_EPISODE_STEPS
    finally:
        (purelib / "deps.pth").unlink()
