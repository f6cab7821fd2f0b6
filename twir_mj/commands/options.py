"""Command-line options several commands share, so that a flag means the same in every subcommand:
the plant (`--plant`), the scenario with its overrides (`SCENARIO --set KEY=VALUE --duration S`), the
output (`--out/-o`), workers (`--workers`), the seed (`--seed`), the camera and video options; and
old spellings kept for one release (`deprecated_flag`), which still work and warn on stderr."""

from __future__ import annotations

import argparse

from twir_mj.plants.api import PLANTS

__all__ = [
    "add_plant", "add_scenario", "load_scenario_arg", "add_out", "add_workers", "add_seed", "deprecated_flag",
    "add_video_options", "video_options", "FOLLOW_CAMERA",
]

FOLLOW_CAMERA = "follow"
"""The default camera: follows the robot (twir_mj.output.render)."""


def add_plant(parser: argparse.ArgumentParser, default: str | None = "mujoco") -> None:
    """--plant mujoco|analytic."""
    help_ = f"plant to simulate (default: {default})" if default else "only this plant (default: all)"
    parser.add_argument("--plant", choices=PLANTS, default=default, help=help_)


def add_scenario(parser: argparse.ArgumentParser, *, duration_help: str | None = None) -> None:
    """The positional scenario (a YAML file, or a shipped scenario's name such as paper_case3 or
    realistic/case1) and its overrides: --set KEY=VALUE (repeatable), --seed N and, with
    `duration_help` (e.g. "set the scenario's duration [s]"), --duration S."""
    parser.add_argument("scenario", help="scenario YAML file, or a shipped scenario's name (e.g. paper_case3, realistic/case1; `twir list`)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="change one key of the scenario (dotted, a YAML value), e.g. --set plant.friction=1.0; repeatable")
    if duration_help:
        parser.add_argument("--duration", type=float, default=None, metavar="S", help=duration_help)
    add_seed(parser)


def load_scenario_arg(args: argparse.Namespace):
    """The Scenario that `add_scenario`'s arguments name: the file or shipped name, with --set,
    --seed and --duration applied and validated like the file (ScenarioError: exit 2, one line)."""
    from twir_mj.scenario.overrides import load_with_overrides
    from twir_mj.resources import resolve_scenario

    return load_with_overrides(resolve_scenario(args.scenario), args.overrides, duration=getattr(args, "duration", None),
                               seed=getattr(args, "seed", None))


def add_out(parser: argparse.ArgumentParser, *, required: bool = True, help: str = "output directory") -> None:
    """-o/--out: where the command writes (checked before any work)."""
    parser.add_argument("-o", "--out", required=required, help=help)


def add_workers(parser: argparse.ArgumentParser, default: int | None = None, *, help: str | None = None) -> None:
    """--workers N: processes running in parallel (capped at the machine's cores by the command)."""
    parser.add_argument("--workers", type=int, default=default, metavar="N",
                        help=help or f"parallel worker processes (default: {default if default is not None else 'the cores'})")


def add_seed(parser: argparse.ArgumentParser) -> None:
    """--seed N: the random seed (default: the scenario's own `seed`)."""
    parser.add_argument("--seed", type=int, default=None, metavar="N", help="random seed (default: the scenario's seed)")


class _Deprecated(argparse.Action):
    """An old spelling of a flag: stores into the new flag's destination and warns once on stderr."""

    def __init__(self, option_strings: list[str], dest: str, new: str = "", **kwargs: object) -> None:
        self.new = new
        super().__init__(option_strings, dest, **kwargs)  # type: ignore[arg-type]

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: object,
                 option_string: str | None = None) -> None:
        import sys

        print(f"twir: warning: {option_string} is deprecated and will be removed in the next release; use {self.new}",
              file=sys.stderr)
        setattr(namespace, self.dest, True if self.nargs == 0 else values)


def deprecated_flag(parser: argparse.ArgumentParser | argparse._ArgumentGroup, old: str, new: str, dest: str, **kwargs: object) -> None:
    """`old` (e.g. --jobs) as a hidden alias of `new` (--workers, storing into `dest`) that warns when used."""
    parser.add_argument(old, dest=dest, action=_Deprecated, new=new, help=argparse.SUPPRESS, default=argparse.SUPPRESS, **kwargs)


def add_video_options(p: argparse.ArgumentParser | argparse._ArgumentGroup, prefix: str = "") -> None:
    """--camera, --width, --height, --fps, --quality (each with `prefix`, e.g. video-)."""
    p.add_argument(f"--{prefix}camera", default=FOLLOW_CAMERA, help="camera: follow (default), track or side")
    p.add_argument(f"--{prefix}width", type=int, default=640, help="frame width [px] (default 640)")
    p.add_argument(f"--{prefix}height", type=int, default=480, help="frame height [px] (default 480)")
    p.add_argument(f"--{prefix}fps", type=float, default=30.0, help="frames per second (default 30)")
    p.add_argument(f"--{prefix}quality", choices=("high", "fast"), default="high", help="fast: no shadows/MSAA")


def video_options(args: argparse.Namespace, prefix: str = ""):
    """The VideoOptions the video flags (with `prefix`, e.g. video_) describe, not yet validated."""
    from twir_mj.output.render import VideoOptions

    g = lambda k: getattr(args, prefix + k)  # noqa: E731
    return VideoOptions(camera=g("camera"), width=g("width"), height=g("height"), fps=g("fps"), quality=g("quality"))
