"""`twir view SCENARIO [--set K=V] [--seed N] [--duration S] [--speed S] [--paused]`: the run in MuJoCo's interactive viewer.

Live at `--speed` × real time (1: real time; 0.25: four times slower), the reference and the
observer's estimate drawn in the scene; Space pauses, → steps one control period while paused,
↑/↓ push the robot, -/= halve/double the speed (twir_mj.envs.viewer). The MuJoCo plant only (the
viewer shows MuJoCo's own simulation). Without a display: exit 2 with one line that suggests
`twir render SCENARIO -o clip.mp4`.
"""

from __future__ import annotations

import argparse

from twir_mj.commands.options import add_scenario
from twir_mj.commands.options import load_scenario_arg
from twir_mj.errors import EXIT_OK

__all__ = ["add_parser"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("view", help="watch a scenario live in MuJoCo's interactive viewer (needs a display)")
    add_scenario(p, duration_help="set the scenario's duration [s] (the same as --set duration=S)")
    p.add_argument("--speed", type=float, default=1.0, help="simulated seconds per second (default 1: real time)")
    p.add_argument("--paused", action="store_true", help="start paused (Space runs, → steps)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from twir_mj.envs.viewer import check_speed, require_display, run_viewer

    check_speed(args.speed)
    scenario = load_scenario_arg(args)  # the file or shipped name, with --set, --seed and --duration applied
    require_display(args.scenario)  # before MuJoCo's viewer is loaded
    ended = run_viewer(scenario, speed=args.speed, paused=args.paused, scenario_arg=args.scenario)
    print(f"{scenario.name}: {ended or 'window closed'}")
    return EXIT_OK
