"""Analogues of the paper's Figures 2–6 from one plant's runs of `twir reproduce` (PNG files).

Fig. 2–3: d and d̂ per wheel for cases 1–3 (first 0.5 s, full run); Fig. 4: x, θ, ψ of cases 1–3
and case 3 without observer; Fig. 5: case-4 errors of x, θ, ẋ, θ̇; Fig. 6: case-4 floor paths,
ψ and ψ̇ errors and the tracking controller's torques. Labels with accents or subscripts use
matplotlib mathtext (`$\\hat{d}_L$`): a combining accent (d̂) renders as a plain d.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from twir_mj.model.state import S, U

__all__ = ["write_figures", "FIG_FILES", "FIG_CAPTIONS", "ZOOM_S"]

FIG_FILES = {
    "fig2": "fig2_left_disturbance.png",
    "fig3": "fig3_right_disturbance.png",
    "fig4": "fig4_states.png",
    "fig5": "fig5_case4_errors.png",
    "fig6": "fig6_case4_trajectory.png",
}
FIG_CAPTIONS = {
    "fig2": "Fig. 2 analogue, left wheel disturbance d_L and its estimate, cases 1–3",
    "fig3": "Fig. 3 analogue, right wheel disturbance d_R and its estimate, cases 1–3",
    "fig4": "Fig. 4 analogue, x, θ, ψ of cases 1–3 and of case 3 without the observer",
    "fig5": "Fig. 5 analogue, case-4 errors of x, θ, ẋ, θ̇",
    "fig6": "Fig. 6 analogue, case-4 floor paths, ψ and ψ̇ errors, torques",
}
"""One line per figure of FIG_FILES (report.md's image captions)."""
CASES_SETPOINT = ("paper_case1", "paper_case2", "paper_case3")
ZOOM_S = 0.5
"""[s] The "first short interval" of Figures 2(a), 3(a)."""

_WHEEL = {U.LEFT: ("Left", "L"), U.RIGHT: ("Right", "R")}


def _case(name: str) -> str:
    """'paper_case3_lqr_only' → 'case 3 without observer'."""
    return name.removeprefix("paper_").replace("case", "case ", 1).replace("_lqr_only", " without observer")


def _case4(name: str) -> str:
    """'paper_case4_state_feedback' → 'state feedback'."""
    return name.removeprefix("paper_case4_").replace("_", " ")


def _ok(rs: Mapping[str, Any], names: Any) -> list[tuple[str, Any]]:
    """(name, SimResult) of the runs in `names` that exist and did not raise."""
    return [(n, rs[n]) for n in names if n in rs and not isinstance(rs[n], Exception)]


def _disturbance(rs: Mapping[str, Any], out: Path) -> list[Path]:
    """Figures 2 and 3: d and d̂ of one wheel, cases 1–3."""
    from twir_mj.output.plots import new_figure, save_figure

    written = []
    runs = _ok(rs, CASES_SETPOINT)
    for key, wheel in (("fig2", U.LEFT), ("fig3", U.RIGHT)):
        side, sub = _WHEEL[wheel]
        fig, ax = new_figure(1, 2, size=(11.0, 4.5))
        for col, span in ((0, ZOOM_S), (1, None)):
            a = ax[0, col]
            for n, r in runs:
                sel = r.t <= span if span else slice(None)
                (line,) = a.plot(r.t[sel], r.d_true[sel, wheel], lw=1.0, label=f"{_case(n)}: $d_{sub}$")
                a.plot(r.t[sel], r.d_hat[sel, wheel], "--", color=line.get_color(), lw=1.2,
                       label=f"{_case(n)}: $\\hat{{d}}_{sub}$")
            a.set_xlabel("t [s]")
            a.set_ylabel(f"{side.lower()} wheel disturbance [N·m]")
            a.set_title(f"({'a' if col == 0 else 'b'}) {f'first {ZOOM_S:g} s' if span else 'full simulation time'}")
            a.grid(alpha=0.3)
        ax[0, 1].legend(fontsize=8, ncol=2)
        fig.suptitle(f"Fig. {key[-1]} analogue: {side} wheel disturbance and its estimate, cases 1–3")
        written.append(save_figure(fig, out / FIG_FILES[key]))
    return written


def _states(rs: Mapping[str, Any], out: Path) -> Path:
    """Figure 4: x, θ, ψ of cases 1–3 and of case 3 without the observer."""
    from twir_mj.output.plots import new_figure, save_figure

    fig, ax = new_figure(3, 1, size=(9.0, 8.0))
    runs = _ok(rs, (*CASES_SETPOINT, "paper_case3_lqr_only"))
    rows = ((S.X, "(a) position x [m]"), (S.THETA, "(b) tilt θ [rad]"), (S.PSI, "(c) heading ψ [rad]"))
    for row, (i, label) in enumerate(rows):
        a = ax[row, 0]
        for n, r in runs:
            a.plot(r.t, r.x[:, i], lw=1.2, label=_case(n))
        if runs:
            a.plot(runs[0][1].t, runs[0][1].x_ref[:, i], "k:", lw=1.0, label="setpoint")
        a.set_ylabel(label)
        a.grid(alpha=0.3)
    ax[0, 0].legend(fontsize=8, ncol=3)
    ax[-1, 0].set_xlabel("t [s]")
    fig.suptitle("Fig. 4 analogue: position, tilt and heading")
    return save_figure(fig, out / FIG_FILES["fig4"])


def _case4_errors(c4: list[tuple[str, Any]], out: Path) -> Path:
    """Figure 5: case-4 errors of x, θ, ẋ, θ̇ for each case-4 controller."""
    from twir_mj.output.plots import new_figure, save_figure

    fig, ax = new_figure(2, 2, size=(11.0, 7.0))
    panels = ((S.X, "(a) position error [m]"), (S.THETA, "(b) tilt error [rad]"),
              (S.DX, "(c) velocity error [m/s]"), (S.DTHETA, "(d) pitch rate error [rad/s]"))
    for a, (i, label) in zip(ax.ravel(), panels):
        for n, r in c4:
            a.plot(r.t, r.x[:, i] - r.x_ref[:, i], lw=1.0, label=_case4(n))
        a.set_title(label)
        a.set_xlabel("t [s]")
        a.grid(alpha=0.3)
    ax[0, 0].legend(fontsize=8)
    fig.suptitle("Fig. 5 analogue: case 4 (circle) errors")
    return save_figure(fig, out / FIG_FILES["fig5"])


def _case4_trajectory(rs: Mapping[str, Any], c4: list[tuple[str, Any]], out: Path) -> Path:
    """Figure 6: floor paths, ψ and ψ̇ errors, and the tracking controller's torques."""
    from twir_mj.output.plots import new_figure, reference_path_xy, save_figure

    fig, ax = new_figure(2, 2, size=(11.0, 9.0))
    a = ax[0, 0]
    for n, r in c4:
        a.plot(r.pos_xy[:, 0], r.pos_xy[:, 1], lw=1.2, label=_case4(n))
    if c4:
        r = c4[0][1]
        ref = reference_path_xy(r.t, r.x_ref, r.dx_ref, r.pos_xy[0])
        a.plot(ref[:, 0], ref[:, 1], "k:", label="desired")
    a.set_aspect("equal", adjustable="datalim")
    a.set_title("(a) trajectories (floor, world frame) [m]")
    a.legend(fontsize=8)
    a.grid(alpha=0.3)
    for a, i, label in ((ax[0, 1], S.PSI, "(b) heading error [rad]"), (ax[1, 1], S.DPSI, "(d) yaw rate error [rad/s]")):
        for n, r in c4:
            a.plot(r.t, r.x[:, i] - r.x_ref[:, i], lw=1.0, label=_case4(n))
        a.set_title(label)
        a.set_xlabel("t [s]")
        a.grid(alpha=0.3)
    a = ax[1, 0]
    for n, r in _ok(rs, ("paper_case4_tracking",)):
        a.plot(r.t, r.u[:, U.LEFT], label="$\\tau_L$")
        a.plot(r.t, r.u[:, U.RIGHT], label="$\\tau_R$")
        a.legend(fontsize=8)
    a.set_title("(c) control signals of the tracking controller [N·m]")
    a.set_xlabel("t [s]")
    a.grid(alpha=0.3)
    fig.suptitle("Fig. 6 analogue: case 4 trajectory, heading and control")
    return save_figure(fig, out / FIG_FILES["fig6"])


def write_figures(rs: Mapping[str, Any], out: Path) -> list[Path]:
    """Figures 2–6 of one plant's runs ({scenario name: SimResult or exception}) into `out`."""
    c4 = _ok(rs, [n for n in rs if n.startswith("paper_case4")])
    return [*_disturbance(rs, out), _states(rs, out), _case4_errors(c4, out), _case4_trajectory(rs, c4, out)]
