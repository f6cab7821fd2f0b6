"""`twir run SCENARIO --out DIR [--plant P] [--video [--camera C --width W ...]] [--plots]`: one closed-loop run.

Writes DIR/log.npz and DIR/summary.json (and DIR/video.mp4, DIR/*.png when asked), and the files
that make DIR describe itself: DIR/scenario.yaml (the scenario as run, after --set, --seed and
--duration: `twir run DIR/scenario.yaml --out DIR2` gives the same log), DIR/provenance.json
(versions, machine, command line, start time, git commit; collected when the command starts) and,
last, DIR/index.html (a page of everything in DIR). Prints a short summary. Options that cannot
work (a bad camera, no GL backend, an --out that cannot be written) are found before the run; the
outputs are written into a hidden folder beside DIR and moved into place whole at the end
(`outputs.RunDirectory`), so DIR holds one complete run or, after an interruption, what it held
before.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from twir_mj.commands.options import add_out, add_plant, add_scenario, add_video_options, deprecated_flag
from twir_mj.commands.options import load_scenario_arg, video_options
from twir_mj.errors import EXIT_OK, UsageError

__all__ = ["add_parser", "print_summary", "VIDEO_FLAGS"]

VIDEO_FLAGS = {"camera": str, "width": int, "height": int, "fps": float, "quality": str}
"""The video options (as `twir render` has them) → their type; `--video-NAME` is their old spelling."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    run = sub.add_parser("run", help="run one scenario headless: log.npz, summary.json, scenario.yaml, "
                                     "provenance.json, index.html")
    add_scenario(run, duration_help="set the scenario's duration [s] (the same as --set duration=S)")
    add_out(run, help="output directory (written whole at the end; an earlier run there is replaced)")
    add_plant(run)
    g = run.add_argument_group("video (--video)")
    g.add_argument("--video", action="store_true", help="also render DIR/video.mp4")
    add_video_options(g)
    for name, type_ in VIDEO_FLAGS.items():  # the spellings before `twir render`'s, for one release
        extra = {"choices": ("high", "fast")} if name == "quality" else {}
        deprecated_flag(g, f"--video-{name}", f"--{name}", dest=name, type=type_, **extra)
    run.add_argument("--plots", action="store_true", help="also write DIR/*.png plots")
    run.set_defaults(func=_run)


def _video_flags_without_video(args: argparse.Namespace) -> list[str]:
    """The video flags given a value other than their default while --video is not given."""
    from twir_mj.output.render import VideoOptions

    default = VideoOptions()
    return [f"--{k}" for k in VIDEO_FLAGS if getattr(args, k) != getattr(default, k)]


def _run(args: argparse.Namespace) -> int:
    from twir_mj.output import provenance
    from twir_mj.output.metrics import summarize
    from twir_mj.output.files import RunDirectory, write_json, write_log
    from twir_mj.progress import progress_bar
    from twir_mj.output.report_html import write_index
    from twir_mj.sim.loop import simulate

    started = provenance.collect()  # at the start: the command line, versions, the time it began
    scenario = load_scenario_arg(args)  # the file or shipped name, with --set (and --duration) applied
    from twir_mj.sim.robot import robot_warnings

    for warning in robot_warnings(scenario):  # also in summary.json's robot.warnings
        print(f"twir: warning: {scenario.robot.mjcf}: {warning}", file=sys.stderr)
    options = None
    if args.video:
        from twir_mj.output.render import check_video

        options = video_options(args)
        check_video(options)
    elif unused := _video_flags_without_video(args):
        raise UsageError(f"{unused[0]}: a video option; add --video to render DIR/video.mp4")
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
            from twir_mj.output.render import render_result

            n = render_result(result, tmp / "video.mp4", options, label="video")
            notes.append(f"  video: {out / 'video.mp4'} ({n} frames)")
        if args.plots:
            from twir_mj.output.plots import plot_run

            paths = plot_run(result.arrays(), summary, tmp)
            notes.append(f"  plots: {', '.join(p.name for p in paths)}")
        provenance.write_scenario(tmp, scenario)
        provenance.write(tmp, started)
        write_index(tmp, kind="run")  # last: a page of everything above
        notes.append(f"  page: {out / 'index.html'}")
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
