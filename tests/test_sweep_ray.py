"""The Ray executor: the same sweep on a local 2-CPU Ray gives the same results.jsonl as the
local executor (every field but the wall time), resumes the same way, records failed runs, and
refuses a missing Ray or an unreachable cluster with one line (exit 2) before writing anything.

Ray is the optional extra `twir_mj[cluster]`; `scripts/setup.sh --dev` installs it, so CI runs
these tests (no silent skip). The local Ray is small: 2 CPUs, an 80 MB object store, no
dashboard, no usage report, bound to the loopback address.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import ray  # not importorskip: scripts/setup.sh --dev installs the cluster extra, so CI runs these
import yaml

from twir_mj.cli import EXIT_BAD_INPUT, main
from twir_mj.studies.sweep import RESULTS_FILE, read_results, run_sweep
from twir_mj.studies.sweep.executors import runtime_env

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def local_ray():
    """A local Ray of 2 CPUs for this module, shipping the package as a cluster would."""
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    ray.init(num_cpus=2, include_dashboard=False, object_store_memory=80 * 1024**2, log_to_driver=False,
             _node_ip_address="127.0.0.1", runtime_env=runtime_env(), logging_level="warning")
    yield ray
    ray.shutdown()


def sweep_file(tmp_path: Path) -> Path:
    data = {
        "base": str(ROOT / "scenarios" / "paper_case3.yaml"),
        "controllers": ["lqr_dob", "lqr"],
        # 10.5 ms is no whole number of 1 ms periods (7 of 1.5 ms): that combination is a failed run
        "grid": {"duration": [0.3, 0.0105], "control_period": [0.001, 0.0015]},
    }
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def strip(rows: list[dict]) -> dict[str, dict]:
    return {r["id"]: {k: v for k, v in r.items() if k != "wall_time_s"} for r in rows}


def test_ray_and_local_executors_give_the_same_results_and_resume_alike(tmp_path: Path, local_ray) -> None:
    path = sweep_file(tmp_path)
    local = run_sweep(path, tmp_path / "local", plant="mujoco", workers=1)
    on_ray = run_sweep(path, tmp_path / "ray", plant="mujoco", executor="ray")
    assert len(local) == 8 and strip(on_ray) == strip(local)
    assert sum(r["status"] == "failed" for r in on_ray) == 2 and {r["status"] for r in on_ray} >= {"completed"}
    assert all("whole number of control periods" in r["reason"] for r in on_ray if r["status"] == "failed")
    lines = (tmp_path / "ray" / RESULTS_FILE).read_text().splitlines()
    assert len(lines) == 8 and all(json.loads(line)["plant"] == "mujoco" for line in lines)
    # a kill mid-write: a torn last line and two runs lost; the resume on Ray redoes just those
    (tmp_path / "ray" / RESULTS_FILE).write_text("\n".join(lines[:6]) + "\n" + lines[6][:30])
    again = run_sweep(path, tmp_path / "ray", plant="mujoco", executor="ray", workers=1)
    assert strip(again) == strip(local) and len(read_results(tmp_path / "ray")) == 8
    whole = [json.loads(line)["id"] for line in (tmp_path / "ray" / RESULTS_FILE).read_text().splitlines()
             if line.endswith("}")]
    assert sorted(whole) == sorted(strip(local))  # every run exactly once

    @ray.remote
    def shipped() -> list[str]:  # the package as Ray shipped it (a worker on this machine may
        import os  # still import the checkout first: the driver's sys.path comes along)

        roots = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if "runtime_resources" in p]
        return [str(Path(p) / "twir_mj" / "models" / "twir.xml") for p in roots if (Path(p) / "twir_mj").is_dir()]

    copies = ray.get(shipped.remote())
    assert copies and all(Path(c).is_file() for c in copies)  # the model files came too (links followed)


def test_an_unreachable_cluster_or_a_missing_ray_is_one_line_and_exit_2(tmp_path: Path, capsys, monkeypatch) -> None:
    path = sweep_file(tmp_path)
    proc = subprocess.run([sys.executable, "-m", "twir_mj", "sweep", str(path), "--out", str(tmp_path / "o"),
                           "--executor", "ray", "--address", "127.0.0.1:1"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == EXIT_BAD_INPUT and not (tmp_path / "o").exists()
    assert len(proc.stderr.strip().splitlines()) == 1 and "--address" in proc.stderr
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` fails as if it were not installed
    assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--executor", "ray"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "twir_mj[cluster]" in err and not (tmp_path / "o").exists()
    assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--address", "x:1"]) == EXIT_BAD_INPUT
    assert "--executor ray" in capsys.readouterr().err
