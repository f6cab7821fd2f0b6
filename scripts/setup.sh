#!/usr/bin/env bash
# Set up twir_mj on a fresh machine: the system libraries off-screen rendering needs (Mesa's EGL
# and OSMesa, when apt-get is available and we may use it) and a virtual environment in .venv
# with the project installed. `--dev` adds the test tools (and Debian's chromium). Safe to run again.
set -euo pipefail
cd "$(dirname "$0")/.."

extra=""
dev=""
[ "${1:-}" = "--dev" ] && extra="[dev,cluster]" && dev=1

if command -v apt-get >/dev/null 2>&1; then
  sudo=""
  [ "$(id -u)" -ne 0 ] && command -v sudo >/dev/null 2>&1 && sudo="sudo"
  if [ "$(id -u)" -eq 0 ] || [ -n "$sudo" ]; then
    pkgs="libegl1 libegl-mesa0 libgl1 libgles2 libosmesa6"
    # a C compiler for the package's sensordata kernel (twir_mj/plants/_sensordata.c)
    command -v cc >/dev/null 2>&1 || pkgs="$pkgs gcc libc6-dev"
    # --dev: a headless browser for tests/test_report_html.py's real-browser check of index.html
    [ -n "$dev" ] && pkgs="$pkgs chromium"
    missing=""
    for p in $pkgs; do dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"; done
    if [ -n "$missing" ]; then
      echo "setup: installing system packages:$missing"
      $sudo apt-get update -qq
      DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq $missing >/dev/null
    fi
  fi
fi

python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip >/dev/null 2>&1 || true
.venv/bin/python -m pip install -q -e ".${extra}" 2>&1 | grep -v "^WARNING: Location" || true
# An editable install leaves out the wheel's Gymnasium start-up hook (twir_mj/envs/registration.py):
# put it in the venv too, so gymnasium.make("twir_mj/Balance-v0") works here as after `pip install .`
.venv/bin/python - <<'PY'
import importlib.util, pathlib, sysconfig
envs = pathlib.Path("twir_mj/envs")
spec = importlib.util.spec_from_file_location("_twir_mj_registration", envs / "registration.py")
reg = importlib.util.module_from_spec(spec)
spec.loader.exec_module(reg)
site = pathlib.Path(sysconfig.get_paths()["purelib"])
(site / reg.PTH_NAME).write_text(reg.pth_line() + "\n", encoding="utf-8")
(site / f"{reg.HOOK_MODULE}.py").write_text((envs / "gymnasium_hook.py").read_text(encoding="utf-8"), encoding="utf-8")
PY
.venv/bin/python -c "import twir_mj, mujoco; print('setup: twir_mj ready (mujoco', mujoco.__version__ + ')')"
