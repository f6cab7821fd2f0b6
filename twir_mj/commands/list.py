"""`twir list [scenarios|sweeps|controllers|robots]`: what ships with twir_mj, one line each (name and
description), so that a name can be given to `twir run`, `twir compare --controllers` or a scenario."""

from __future__ import annotations

import argparse

from twir_mj.errors import EXIT_OK

__all__ = ["add_parser", "TOPICS", "entries"]

TOPICS = ("scenarios", "sweeps", "controllers", "robots")
"""What `twir list` can list (default: all of them)."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("list", help="list the shipped scenarios, sweeps, controller kinds and robots")
    p.add_argument("topic", nargs="?", choices=TOPICS, help="only this (default: all)")
    p.set_defaults(func=_run)


def _first_line(text: str | None, limit: int = 110) -> str:
    """The first sentence of `text`'s first paragraph, on one line, cut to `limit` characters.

    A sentence ends at a full stop followed by a space, outside parentheses and not after a short
    abbreviation (`Eq. (31)`, `(ref. [20])`)."""
    para = " ".join((text or "").strip().split("\n\n")[0].split())
    depth, end = 0, len(para)
    for i, c in enumerate(para):
        depth += (c in "([") - (c in ")]")
        if c == "." and depth == 0 and para[i + 1 : i + 2] == " ":
            word = para[:i].rsplit(" ", 1)[-1]
            if len(word) > 2 or not word.isalpha():
                end = i + 1
                break
    sentence = para[:end]
    return sentence if len(sentence) <= limit else sentence[: limit - 1] + "…"


def entries(topic: str) -> list[tuple[str, str]]:
    """(name, one-line description) of everything of `topic` (one of TOPICS), sorted by name."""
    if topic in ("scenarios", "sweeps"):
        from twir_mj.errors import BadInput
        from twir_mj.resources import shipped_scenarios, shipped_sweeps
        from twir_mj.scenario.yaml_input import read_yaml

        found = shipped_scenarios() if topic == "scenarios" else shipped_sweeps()
        rows = []
        for name, path in found.items():
            try:
                data = read_yaml(path)  # the bounded reader every scenario and sweep file goes through
                text = data.get("description", "") if isinstance(data, dict) else ""
            except BadInput:  # a listing names what it cannot describe
                text = "(unreadable)"
            rows.append((name, _first_line(str(text))))
        return rows
    if topic == "controllers":
        from twir_mj.controllers.registry import CONTROLLER_KINDS, SPECS

        return sorted((kind, _first_line(spec.__doc__)) for kind, spec in zip(CONTROLLER_KINDS, SPECS))
    if topic == "robots":
        return _robots()
    raise ValueError(f"unknown topic {topic!r}")


def _robots() -> list[tuple[str, str]]:
    """The shipped robots (robots/*.yaml, `paper` first) with their parameters (or their MJCF),
    and the named perturbations a scenario's plant.perturbation adds to any of them."""
    from twir_mj.errors import BadInput
    from twir_mj.model.params import PERTURBATIONS
    from twir_mj.resources import shipped_robots
    from twir_mj.scenario.robot_spec import read_robot_file

    rows = []
    for name, path in shipped_robots().items():
        try:
            robot = read_robot_file(path, given=name)
        except BadInput:  # a listing names what it cannot describe
            rows.append((name, "(unreadable)"))
            continue
        if robot.kind == "mjcf":
            figures = f"MJCF {path.parent.name}/{robot.mjcf.rsplit('/', 1)[-1]} (`twir validate --robot {name}` states its parameters)"
        else:
            p = robot.params()
            given = f"; {', '.join(p.explicit_inertias)} given" if p.explicit_inertias else ""
            figures = f"M = {p.M:g} kg, m = {p.m:g} kg, l = {p.l:g} m, d = {p.d:g} m, r = {p.r:g} m, C = {p.C:g}{given}"
        rows.append((name, figures))
    for name, dp in PERTURBATIONS.items():
        if name != "none":
            rows.append((f"plant.perturbation {name}", f"adds ΔM = {dp.dM:g} kg, Δm = {dp.dm:g} kg, Δl = {dp.dl:g} m, "
                                                        f"Δd = {dp.dd:g} m, Δr = {dp.dr:g} m to any robot"))
    return rows


def _run(args: argparse.Namespace) -> int:
    topics = (args.topic,) if args.topic else TOPICS
    for topic in topics:
        rows = entries(topic)
        if len(topics) > 1:
            print(f"{topic}:")
        width = max((len(n) for n, _ in rows), default=0)
        for name, text in rows:
            print(f"{'  ' if len(topics) > 1 else ''}{name:<{width}}  {text}".rstrip())
    return EXIT_OK
