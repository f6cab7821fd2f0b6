"""Command-line options several commands share: the plant, the scenario, the video options."""

from __future__ import annotations

import argparse

from twir_mj.plant_api import PLANTS

__all__ = ["add_plant", "add_scenario", "add_video_options", "video_options", "FOLLOW_CAMERA"]

FOLLOW_CAMERA = "follow"
"""The default camera: follows the robot (twir_mj.render)."""


def add_plant(parser: argparse.ArgumentParser, default: str | None = "mujoco") -> None:
    """--plant mujoco|analytic."""
    help_ = f"plant to simulate (default: {default})" if default else "only this plant (default: all)"
    parser.add_argument("--plant", choices=PLANTS, default=default, help=help_)


def add_scenario(parser: argparse.ArgumentParser) -> None:
    """The positional scenario: a YAML file, or the name of a shipped scenario (e.g. paper_case3)."""
    parser.add_argument("scenario", help="scenario YAML file, or the name of a shipped scenario (e.g. paper_case3)")


def add_video_options(p: argparse.ArgumentParser | argparse._ArgumentGroup, prefix: str = "") -> None:
    """--camera, --width, --height, --fps, --quality (each with `prefix`, e.g. video-)."""
    p.add_argument(f"--{prefix}camera", default=FOLLOW_CAMERA, help="camera: follow (default), track or side")
    p.add_argument(f"--{prefix}width", type=int, default=640, help="frame width [px] (default 640)")
    p.add_argument(f"--{prefix}height", type=int, default=480, help="frame height [px] (default 480)")
    p.add_argument(f"--{prefix}fps", type=float, default=30.0, help="frames per second (default 30)")
    p.add_argument(f"--{prefix}quality", choices=("high", "fast"), default="high", help="fast: no shadows/MSAA")


def video_options(args: argparse.Namespace, prefix: str = ""):
    """The VideoOptions the video flags (with `prefix`, e.g. video_) describe, not yet validated."""
    from twir_mj.render import VideoOptions

    g = lambda k: getattr(args, prefix + k)  # noqa: E731
    return VideoOptions(camera=g("camera"), width=g("width"), height=g("height"), fps=g("fps"), quality=g("quality"))
