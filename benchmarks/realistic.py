"""The realistic scenarios' table and the nearby-start grid (docs/realistic.md).

    python benchmarks/realistic.py table [--duration S] [--jobs N]
    python benchmarks/realistic.py grid  [--duration S] [--jobs N]
    python benchmarks/realistic.py limits [--duration S] [--jobs N]
    python benchmarks/realistic.py ablation [--duration S] [--jobs N]
    python benchmarks/realistic.py imu [--duration S] [--jobs N]
    python benchmarks/realistic.py class [--duration S] [--jobs N]

`table`: scenarios/realistic/case1–3, case4_tracking on MuJoCo, each with the paper's controller
(lqr_dob / tracking_dob), plain LQR (lqr / tracking) and the robust kind of the file; final errors
are the mean |error| of the TRUE state over the last second. `grid`: realistic case 3 with its
robust kind from θ0 ∈ {0.25, 0.30, 0.35} rad on μ ∈ {0.6, 0.8, 1.0}. `limits`: realistic case 3
with its robust kind where it stops working: lower μ, longer latency, sensor noise on the rates.
`imu`: the four realistic cases with the exact state instead of their sensor.model imu, and imu
variants: coarser encoders, a heading filter leaning on odometry, an uncalibrated gyro bias, speeds
from one-period differences. `class`: the accelerating references of issue 20's class (speed
profile, figure-eight, rounded square) under realistic case 3's conditions at the robust tracking
kind's defaults, on both robots, μ 0.6 and 1.0 (the circles and turns: scenarios/sweeps/realistic_class.yaml).
`ablation`: realistic cases 1, 3 and 4 with one part of the robust kind switched off at a time
(and the paper's scenarios at μ = 0.8 without the motor model or latency). Prints Markdown tables.
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
CASES = ("case1", "case2", "case3", "case4_tracking")


def run(args: tuple[str, dict, float]) -> dict:
    from twir_mj.controllers.registry import controller_spec
    from twir_mj.output.metrics import summarize
    from twir_mj.scenario.schema import load_scenario, with_changes
    from twir_mj.sim.loop import simulate

    name, changes, duration = args
    sc = load_scenario(ROOT / "scenarios" / "realistic" / f"{name}.yaml")
    upd: dict = {"duration": duration}
    if "controller" in changes:
        own = sc.controller.model_dump() if changes["controller"].get("kind") is None else {}
        upd["controller"] = controller_spec(**(own | {k: v for k, v in changes["controller"].items() if k != "kind" or v}))
    if changes.get("ideal_actuator"):
        upd["actuator"] = {}
    if "theta0" in changes:
        upd["initial_state"] = sc.initial_state.model_dump() | {"theta": changes["theta0"]}
    if "mu" in changes:
        upd["plant"] = sc.plant.model_dump() | {"friction": changes["mu"]}
    if "latency" in changes:
        upd["actuator"] = sc.actuator.model_dump() | {"latency_periods": changes["latency"]}
    if "noise" in changes:
        upd["sensor"] = {"noise_std": changes["noise"]}
    if "sensor" in changes:
        upd["sensor"] = changes["sensor"]
    if "reference" in changes:  # a moving reference, started from rest
        upd["reference"] = changes["reference"]
        upd["controller"] = controller_spec(kind="tracking_dob_robust")
    if "robot" in changes:
        upd["plant"] = (upd.get("plant") or sc.plant.model_dump()) | {"perturbation": changes["robot"]}
    sc = with_changes(sc, f"{name} {changes}", **upd)
    r = simulate(sc, "mujoco")
    s = summarize(r)
    tail = r.t >= r.t_end - 1.0
    fin = np.mean(np.abs(r.logs["x_true"][tail] - r.x_ref[tail]), axis=0)
    return {
        "case": name,
        "changes": changes,
        "controller": sc.controller.kind,
        "status": r.status,
        "t_end": r.t_end,
        "final_x": float(fin[0]),
        "final_theta": float(fin[1]),
        "final_psi": float(fin[2]),
        "ratio": s["max_traction_ratio"],
        "ratio50": s["max_traction_ratio_after_50ms"],
        "lift": s["wheel_lift_time"],
        "slip": s["slip_distance"],
        "slip_time": s["slip_time"],
        "max_u": s["max_abs_torque"],
    }


def _fmt(v: float | None, f: str = ".2e") -> str:
    return "—" if v is None else format(v, f)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=("table", "grid", "limits", "ablation", "imu", "class"))
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args(argv)
    jobs: list[tuple[str, dict, float]] = []
    if a.what == "table":
        for case in CASES:
            paper, plain = ("tracking_dob", "tracking") if "tracking" in case else ("lqr_dob", "lqr")
            for kind in (plain, paper, None):
                jobs.append((case, {} if kind is None else {"controller": {"kind": kind}}, a.duration))
    elif a.what == "imu":
        for case in CASES:  # the shipped set senses with sensor.model imu; here the exact state instead
            jobs.append((case, {"sensor": {"model": "ideal"}}, a.duration))
        for case in ("case1", "case2"):  # coarser encoders (12 CPR × 30:1 × 4), a heading filter leaning on odometry
            jobs.append((case, {"sensor": {"model": "imu", "imu": {"encoder_counts": 1440}}}, a.duration))
            jobs.append((case, {"sensor": {"model": "imu", "imu": {"heading_time_constant": 1.0}}}, a.duration))
        jobs.append(("case3", {"sensor": {"model": "imu", "imu": {"encoder_counts": 360}}}, a.duration))
        jobs.append(("case3", {"sensor": {"model": "imu", "imu": {"gyro_calibration_time": 0.0}}}, a.duration))
        jobs.append(("case3", {"sensor": {"model": "imu", "imu": {"gyro_bias": [0.005, -0.005, 0.005], "gyro_calibration_time": 0.0}}}, a.duration))
        jobs.append(("case3", {"sensor": {"model": "imu", "imu": {"speed_window": 1}}}, a.duration))
    elif a.what == "class":
        refs = (
            {"kind": "speed_profile", "distance": 2.0, "max_speed": 0.8, "max_accel": 0.5},
            {"kind": "figure_eight", "speed": 0.6, "period": 20.0},
            {"kind": "rounded_square", "speed": 0.6, "side": 1.0, "radius": 0.3},
            {"kind": "rounded_square", "speed": 0.8, "side": 1.0, "radius": 0.5},
        )
        for ref in refs:
            for robot in ("none", "case3"):
                for mu in (0.6, 1.0):
                    jobs.append(("case3", {"reference": ref, "robot": robot, "mu": mu}, a.duration))
    elif a.what == "ablation":
        for case in ("case1", "case3", "case4_tracking"):
            paper = "tracking_dob" if "tracking" in case else "lqr_dob"
            jobs.append((case, {"controller": {"kind": paper}, "ideal_actuator": True}, a.duration))
            for off in ("q_bandwidth", "estimate_limit", "traction_mu", "position_error_limit", "heading_error_limit"):
                jobs.append((case, {"controller": {"kind": None, off: None}}, a.duration))
    elif a.what == "limits":
        for mu in (0.2, 0.3, 0.4, 0.5):
            jobs.append(("case3", {"mu": mu}, a.duration))
        for lat in (2, 3, 5, 8):
            jobs.append(("case3", {"latency": lat}, a.duration))
        for sd in (0.01, 0.03, 0.1):  # rad/s on θ̇, ψ̇; m/s on ẋ; a tenth of it on x, θ, ψ
            noise = {"x": sd / 10, "theta": sd / 10, "psi": sd / 10, "dx": sd, "dtheta": sd, "dpsi": sd}
            jobs.append(("case3", {"noise": noise}, a.duration))
        for mu in (0.3, 0.4, 0.5):
            jobs.append(("case1", {"mu": mu}, a.duration))
    else:
        for th in (0.25, 0.30, 0.35):
            for mu in (0.6, 0.8, 1.0):
                jobs.append(("case3", {"theta0": th, "mu": mu}, a.duration))
    with ProcessPoolExecutor(a.jobs) as ex:
        rows = list(ex.map(run, jobs))
    print("| scenario | changes | controller | status | t_end [s] | final x [m] | final θ [rad] | final ψ [rad] "
          "| max T/N | max T/N after 50 ms | lift [s] | slip [m] | slip time [s] | max abs u [N·m] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        items = [(k, v) for k, v in r["changes"].items() if k not in ("controller", "reference")]
        if "reference" in r["changes"]:
            ref = r["changes"]["reference"]
            items.insert(0, ("", " ".join(f"{v}" for v in ref.values())))
        items += [(k, v) for k, v in r["changes"].get("controller", {}).items() if k != "kind"]
        ch = ", ".join(f"{k} {'off' if v is None else v}" for k, v in items) or "—"
        print(f"| {r['case']} | {ch} | {r['controller']} | {r['status']} | {r['t_end']:.3f} | {_fmt(r['final_x'])} "
              f"| {_fmt(r['final_theta'])} | {_fmt(r['final_psi'])} | {_fmt(r['ratio'], '.3f')} | {_fmt(r['ratio50'], '.3f')} "
              f"| {_fmt(r['lift'], '.3f')} | {_fmt(r['slip'], '.4f')} | {_fmt(r['slip_time'], '.3f')} | {_fmt(r['max_u'], '.3f')} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
