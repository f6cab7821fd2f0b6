"""`twir run SCENARIO --out DIR [--plant P] [--video] [--plots]`: one closed-loop run.

Writes DIR/log.npz and DIR/summary.json (and DIR/video.mp4, DIR/*.png when asked) and prints a
short summary. Options that cannot work (a bad camera, no GL backend, an --out that cannot be
written) are found before the run; the outputs are written into a hidden folder beside DIR and
moved into place whole at the end (`outputs.RunDirectory`), so DIR holds one complete run or,
after an interruption, what it held before.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from twir_mj.commands.options import add_plant, add_scenario, add_video_options, video_options
from twir_mj.commands.options import load_scenario_arg
from twir_mj.errors import EXIT_OK

__all__ = ["add_parser", "print_summary"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    run = sub.add_parser("run", help="run one scenario headless, write log.npz and summary.json")
    add_scenario(run, duration_help="set the scenario's duration [s] (the same as --set duration=S)")
    run.add_argument("--out", required=True, help="output directory")
    add_plant(run)
    g = run.add_argument_group("video (--video)")
    g.add_argument("--video", action="store_true", help="also render DIR/video.mp4")
    add_video_options(g, prefix="video-")
    run.add_argument("--plots", action="store_true", help="also write DIR/*.png plots")
    run.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from twir_mj.metrics import summarize
    from twir_mj.outputs import RunDirectory, write_json, write_log
    from twir_mj.progress import progress_bar
    from twir_mj.sim import simulate

    scenario = load_scenario_arg(args)  # the file or shipped name, with --set (and --duration) applied
    options = None
    if args.video:
        from twir_mj.render import check_video

        options = video_options(args, "video_")
        check_video(options, flag="--video-")
    out = Path(args.out)
    with RunDirectory(out) as tmp:  # checked before the run; moved into place whole at the end
        update, close = progress_bar(f"{scenario.name} [{args.plant}]")
        try:
            result = simulate(scenario, args.plant, progress=update)
        finally:
            close()
        summary = summarize(result)
        write_log(tmp / "log.npz", result.arrays())
        write_json(tmp / "summary.json", summary)
        notes = []
        if options is not None:
            from twir_mj.render import render_result

            n = render_result(result, tmp / "video.mp4", options, label="video")
            notes.append(f"  video: {out / 'video.mp4'} ({n} frames)")
        if args.plots:
            from twir_mj.plots import plot_run

            paths = plot_run(result.arrays(), summary, tmp)
            notes.append(f"  plots: {', '.join(p.name for p in paths)}")
    for note in notes:
        print(note)
    print_summary(summary, out)
    return EXIT_OK


def _num(v: float | None, spec: str) -> str:
    return format(v if v is not None else float("nan"), spec)


def print_summary(s: dict[str, Any], out: Path) -> None:
    """The run's status and errors, as printed by `twir run` (null figures print as nan)."""
    status = s["status"] if s["status"] == "completed" else f"{s['status'].upper()} at t = {s['t_end']:.3f} s ({s['reason']})"
    print(f"{s['scenario']} on {s['plant']} ({s['controller']}): {status}")
    print(f"  {'':8s}{'rms':>10s}{'final':>10s}")
    for k in ("x", "theta", "psi"):
        print(f"  {k:8s}{_num(s['rms_error'][k], '10.4g')}{_num(s['final_error'][k], '10.4g')}")
    print(f"  max |u| = {_num(s['max_abs_torque'], '.4g')} N·m, wall time {s['wall_time_s']:.2f} s → {out}")
