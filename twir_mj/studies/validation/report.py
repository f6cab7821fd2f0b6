"""The whole report: validation.json, validation.md and the PNGs, written from a Validation."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from twir_mj.output.files import write_atomic, write_json
from twir_mj.studies.validation.report_json import to_json
from twir_mj.studies.validation.report_markdown import to_markdown
from twir_mj.studies.validation.report_plots import write_plots
from twir_mj.studies.validation.run import Validation

__all__ = ["write_report", "REPORT_FILES"]

REPORT_FILES = ("validation.json", "validation.md")
"""What makes a folder a validation report's (renders/validation holds one)."""


def write_report(v: Validation, out: Path, command: str = "twir validate") -> dict[str, Any]:
    """Write out/validation.json, out/validation.md and the PNGs; returns the JSON content."""
    out.mkdir(parents=True, exist_ok=True)
    data = to_json(v)
    data["command"] = command
    write_plots(v, out)
    write_json(out / "validation.json", data)
    text = to_markdown(data, command) + "\n"
    write_atomic(out / "validation.md", lambda fh: fh.write(text.encode("utf-8")), ".md")
    return data
