"""`twir render SCENARIO -o FILE.mp4|FILE.gif [--frames N -o FILE.png] [--camera NAME] [--width W] [--height H] [--fps F]`.

Runs the scenario (either plant) and renders its log off-screen (`twir_mj.output.render`): an H.264
mp4, a GIF (one palette for the clip; at most 50 frames/s), or with `--frames N` a PNG contact
sheet of N frames evenly spaced from t = 0 to the end of the run, each showing its time. The
output (name, suffix, folder) and the video options are checked before the run.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from twir_mj.commands.options import add_out, add_plant, add_scenario, add_video_options, deprecated_flag
from twir_mj.commands.options import load_scenario_arg, video_options
from twir_mj.errors import EXIT_OK, UsageError

__all__ = ["add_parser"]

OUT_HELP = "output file: FILE.mp4 (H.264), FILE.gif, or FILE.png with --frames N (a contact sheet)"


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("render", help="run a scenario and render it off-screen: mp4 or GIF video, or a PNG sheet of stills")
    add_scenario(p, duration_help="set the scenario's duration [s] (the same as --set duration=S): what is run and rendered")
    add_out(p, required=False, help=OUT_HELP + " (required)")
    deprecated_flag(p, "--output", "-o/--out", dest="out")
    add_plant(p)
    p.add_argument("--frames", type=int, default=None, metavar="N",
                   help="write a PNG contact sheet of N frames (1-48) evenly spaced from t = 0 to the end, each with its time")
    add_video_options(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from twir_mj.progress import progress_bar
    from twir_mj.output.render import check_render_output, check_video, render_result, select_backend, sheet_times
    from twir_mj.sim.loop import simulate

    if args.out is None:
        raise UsageError(f"-o/--out: required: the {OUT_HELP}")
    out = Path(args.out)
    options = video_options(args)
    check_render_output(out, options, args.frames)  # before the run: a bad name, a folder, an unwritable place
    check_video(options)
    scenario = load_scenario_arg(args)  # the file or shipped name, with --set, --seed and --duration applied
    update, close = progress_bar(f"{scenario.name} [{args.plant}]")
    try:
        result = simulate(scenario, args.plant, progress=update)
    finally:
        close()
    start = time.perf_counter()
    n = render_result(result, out, options, label=f"render {out.name}", frames=args.frames)
    wall = time.perf_counter() - start
    if args.frames is not None:
        times = ", ".join(f"{t:.2f}" for t in sheet_times(result.t_end, args.frames))
        what = f"contact sheet of {n} frames {options.width}×{options.height} at t = {times} s"
    else:
        what = f"{n} frames {options.width}×{options.height} at {options.fps:g} fps"
    print(
        f"{out}: {what} ({result.status}, {result.t_end:.2f} s simulated), rendered in {wall:.1f} s "
        f"({n / max(wall, 1e-9):.1f} frames/s, backend {select_backend()}), {out.stat().st_size / 1e6:.2f} MB"
    )
    return EXIT_OK
