"""The figures of docs/your_controller.md: the two example controllers on the paper's cases and the
shipped robots, on both plants, and the example scenarios of this folder.

    python examples/controllers/figures.py            # prints a Markdown table (a few minutes)
"""

from __future__ import annotations

from pathlib import Path

import twir_mj
from twir_mj.scenario.schema import with_changes

HERE = Path(__file__).resolve().parent
CONTROLLERS = {
    "pole_placement + observer: paper": {"kind": "python", "factory": f"{HERE / 'pole_placement.py'}:make", "observer": "paper"},
    "lqr_integral (observer: none)": {"kind": "python", "factory": f"{HERE / 'lqr_integral.py'}:make"},
}
CASES = ["paper_case1", "paper_case2", "paper_case3", "robots/heavy_setpoint", "robots/heavy_uncertain"]
EXAMPLES = sorted(p.name for p in HERE.glob("*.yaml") if not p.name.startswith("sweep"))
MUJOCO_ONLY = ("pole_placement_realistic.yaml",)  # an IMU: the analytic plant has none


def _row(label: str, where: str, r) -> str:
    e = r.x[-1] - r.x_ref[-1]
    return (f"| {label} | {where} | {r.plant} | {r.status} | {e[0]:+.3f} | {e[1]:+.4f} | {e[2]:+.3f} | "
            f"{abs(r.u).max():.2f} |")


def main() -> None:
    from twir_mj.resources import resolve_scenario

    print("| controller | scenario | plant | status | final x − x_d [m] | final θ [rad] | final ψ − ψ_d [rad] | max abs u [N·m] |")
    print("|---|---|---|---|---|---|---|---|")
    for plant in ("mujoco", "analytic"):
        for label, controller in CONTROLLERS.items():
            runs = [with_changes(twir_mj.load_scenario(resolve_scenario(c)), controller=controller) for c in CASES]
            for case, r in zip(CASES, twir_mj.simulate_batch(runs, plant)):
                print(_row(label, case, r), flush=True)
    for plant in ("mujoco", "analytic"):
        names = [n for n in EXAMPLES if plant == "mujoco" or n not in MUJOCO_ONLY]
        runs = [twir_mj.load_scenario(HERE / name) for name in names]
        for name, r in zip(names, twir_mj.simulate_batch(runs, plant)):
            print(_row(r.scenario.controller.label, f"examples/controllers/{name}", r), flush=True)


if __name__ == "__main__":
    main()
