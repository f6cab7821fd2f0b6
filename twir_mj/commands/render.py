"""`twir render SCENARIO -o FILE.mp4 [--camera NAME] [--width W] [--height H] [--fps F]`."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from twir_mj.commands.options import add_plant, add_scenario, add_video_options, video_options
from twir_mj.commands.options import load_scenario_arg
from twir_mj.errors import EXIT_OK

__all__ = ["add_parser"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("render", help="run a scenario and render it off-screen to an mp4 video")
    add_scenario(p)
    p.add_argument("-o", "--output", required=True, help="output video file (.mp4)")
    add_plant(p)
    p.add_argument("--duration", type=float, default=None, help="render only the first SECONDS of the run")
    add_video_options(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from twir_mj.outputs import check_output_file
    from twir_mj.progress import progress_bar
    from twir_mj.render import check_video, render_result, select_backend
    from twir_mj.scenario import shortened
    from twir_mj.sim import simulate

    out = Path(args.output)
    check_output_file(out, (".mp4",), option="-o")  # before the run: a bad name, a folder, an unwritable place
    options = video_options(args)
    check_video(options)
    scenario = load_scenario_arg(args)  # the file or shipped name, with --set (and --duration) applied
    if args.duration is not None:
        scenario = shortened(scenario, args.duration, "--duration")
    update, close = progress_bar(f"{scenario.name} [{args.plant}]")
    try:
        result = simulate(scenario, args.plant, progress=update)
    finally:
        close()
    start = time.perf_counter()
    n = render_result(result, out, options, label=f"render {out.name}")
    wall = time.perf_counter() - start
    print(
        f"{out}: {n} frames {options.width}×{options.height} at {options.fps:g} fps "
        f"({result.status}, {result.t_end:.2f} s simulated), rendered in {wall:.1f} s "
        f"({n / max(wall, 1e-9):.1f} frames/s, backend {select_backend()}), {out.stat().st_size / 1e6:.2f} MB"
    )
    return EXIT_OK
