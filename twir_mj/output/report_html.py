"""One self-contained `index.html` for any output folder the project writes (a run, a compare, a
sweep, a reproduce, a validate): a page a person opens, offline, and reads.

    report_html.write_index(folder)                      # → folder/index.html
    report_html.write_index(folder, title="…", kind="run", intro="one line of result")

It takes what the folder holds; no command has to pass anything:

- tables of `summary.json` (a run's figures), `compare.json` (metrics × controllers) and
  `provenance.json`;
- the folder's Markdown reports (`summary.md`, `report.md`, `validation.md`, then any other
  `*.md`), rendered (headings, tables, lists, emphasis, code), each `![…](fig.png)` there shown
  in place;
- every figure (PNG, SVG, JPEG) of the folder and its subfolders not already shown by a report, in
  FIGURE_ORDER then by path (the folder's own first, then each subfolder's, alphabetically), as
  base64 `data:` URIs;
- each video (`*.mp4`, `*.webm`) as a `<video>` with a `data:` URI when at most
  VIDEO_EMBED_LIMIT bytes, else a relative link, which the page says;
- `scenario.yaml` (and any other top-level YAML) in a `<pre>`; a list of the folder's files.

Plain HTML and one inline style sheet. The page fetches nothing from anywhere (a Content Security
Policy of `default-src 'none'` says so to the browser); its one script, a few lines, only counts
the images and videos that loaded into `<body data-images-loaded="n/N" data-videos-loaded="n/N">`
(what the headless-browser test reads). Everything from the folder is escaped (`html.escape`);
links from Markdown are kept only when relative (never a scheme such as `http:` or `javascript:`).

This module assembles the page; its parts, whose public names it also provides: the folder's
figures and videos, embedded once each (`twir_mj.output.report_media`), and the small Markdown
renderer (`twir_mj.output.report_markdown`).
"""

from __future__ import annotations

import base64
import hashlib
import json
import math
from collections.abc import Mapping
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from twir_mj.output.files import PARTIAL_MARK, write_atomic
from twir_mj.output.report_markdown import markdown_html
from twir_mj.output.report_media import (
    FIGURE_ORDER, IMAGE_EMBED_LIMIT, INDEX_HTML, VIDEO_EMBED_LIMIT, FolderMedia, escape as _e, relative_href, slug,
)

__all__ = [
    "write_index", "render_index", "detect_kind", "INDEX_HTML", "VIDEO_EMBED_LIMIT", "IMAGE_EMBED_LIMIT",
    "FIGURE_ORDER", "MARKDOWN_ORDER", "markdown_html",
]

MAX_FILES_LISTED = 200
"""Most entries in the page's list of files (a sweep holds one results.jsonl, not one file a run)."""
MARKDOWN_ORDER = ("summary.md", "report.md", "validation.md")
"""Markdown reports rendered first, in this order; other top-level `*.md` follow by name."""

_KIND_MARKERS = (
    ("compare", ("compare.json",)),
    ("sweep", ("results.jsonl",)),
    ("validate", ("validation.json",)),
    ("reproduce", ("results.json", "report.md")),
    ("run", ("summary.json",)),
)

_SCRIPT = """addEventListener("load", function () {
  function count(list, ok) { var n = 0; for (var i = 0; i < list.length; i++) if (ok(list[i])) n++; return n + "/" + list.length; }
  function mark() {
    document.body.setAttribute("data-images-loaded", count(document.images, function (e) { return e.complete && e.naturalWidth > 0; }));
    var v = document.getElementsByTagName("video");
    document.body.setAttribute("data-videos-loaded", count(v, function (e) { return e.readyState >= 1 && e.videoWidth > 0; }));
  }
  mark();
  var v = document.getElementsByTagName("video");
  for (var i = 0; i < v.length; i++) v[i].addEventListener("loadedmetadata", mark);
});"""

_STYLE = """body { font: 15px/1.45 system-ui, sans-serif; margin: 0 auto; max-width: 1100px; padding: 1em 1.5em 3em; color: #222; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { border-bottom: 1px solid #ccc; margin-top: 2em; }
.meta { color: #666; margin-top: 0; } nav a { margin-right: 1em; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.92em; display: block; overflow-x: auto; max-width: 100%; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #f2f2f2; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
pre { background: #f6f6f6; border: 1px solid #ddd; padding: 0.8em; overflow-x: auto; font-size: 0.88em; }
code { background: #f2f2f2; padding: 0 0.2em; }
figure { margin: 1.2em 0; } figure img, video { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { color: #555; font-size: 0.9em; } .note { color: #555; font-style: italic; }"""


def _csp_hash(text: str) -> str:
    return "'sha256-" + base64.b64encode(hashlib.sha256(text.encode("utf-8")).digest()).decode("ascii") + "'"


_CSP = (
    f"default-src 'none'; img-src data:; media-src data:; style-src {_csp_hash(_STYLE)}; "
    f"script-src {_csp_hash(_SCRIPT)}; base-uri 'none'; form-action 'none'"
)
"""Nothing may be fetched: images and media from data: URIs only, the one style sheet and script by hash."""


def detect_kind(folder: Path) -> str:
    """What wrote `folder`, from the files it holds: compare, sweep, validate, reproduce, run, or
    "folder" when none of their marker files is there."""
    names = {p.name for p in Path(folder).iterdir()} if Path(folder).is_dir() else set()
    for kind, markers in _KIND_MARKERS:
        if all(m in names for m in markers):
            return kind
    return "folder"


def _fmt(value: Any) -> str:
    """A table cell's text: floats to 6 significant digits, null as —, lists as compact JSON."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return format(value, ".6g") if math.isfinite(value) else str(value)
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value, ensure_ascii=False, separators=(", ", ": "))
    return str(value)


def _flatten(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mappings as one level of dotted keys ({"rms_error": {"x": 1}} → {"rms_error.x": 1})."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping) and value:
            out |= _flatten(value, name + ".")
        else:
            out[name] = value
    return out


def _cell(value: Any) -> str:
    numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
    return f'<td class="num">{_e(_fmt(value))}</td>' if numeric else f"<td>{_e(_fmt(value))}</td>"


def _kv_table(data: Mapping[str, Any]) -> str:
    rows = "".join(f"<tr><th>{_e(k)}</th>{_cell(v)}</tr>" for k, v in _flatten(data).items())
    return f'<table class="kv">{rows}</table>'


def _columns_table(data: Mapping[str, Mapping[str, Any]]) -> str:
    """One column per entry of `data` (a controller), one row per flattened key of their union."""
    flat = {name: _flatten(m) if isinstance(m, Mapping) else {"value": m} for name, m in data.items()}
    keys: list[str] = []
    for m in flat.values():
        keys += [k for k in m if k not in keys]
    head = "<tr><th></th>" + "".join(f"<th>{_e(n)}</th>" for n in flat) + "</tr>"
    body = "".join(
        f"<tr><th>{_e(k)}</th>" + "".join(_cell(m.get(k)) for m in flat.values()) + "</tr>" for k in keys
    )
    return f'<table class="columns">{head}{body}</table>'


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _markdown_files(folder: Path) -> list[Path]:
    found = sorted((p for p in folder.glob("*.md") if p.is_file()), key=lambda p: p.name.lower())
    rank = {n: i for i, n in enumerate(MARKDOWN_ORDER)}
    return sorted(found, key=lambda p: rank.get(p.name, len(rank)))


def _default_title(folder: Path, summary: Any, markdown: list[Path]) -> str:
    """summary.json's scenario, else the first Markdown report's first `# ` heading, else the folder's name."""
    if isinstance(summary, dict) and isinstance(summary.get("scenario"), str):
        return summary["scenario"]
    for md in markdown[:1]:
        try:
            with md.open(encoding="utf-8", errors="replace") as fh:
                for line in fh:
                    if line.startswith("# "):
                        return line[2:].strip()
        except OSError:
            pass
    return _folder_name(folder)


def _folder_name(folder: Path) -> str:
    """The folder's name; for a run's hidden temporary folder (outputs.RunDirectory: .NAME.partial-…),
    the NAME it is about to be moved to."""
    name = folder.resolve().name
    if name.startswith(".") and PARTIAL_MARK in name:
        return name[1:].split(PARTIAL_MARK, 1)[0]
    return name


def _files_list(page: FolderMedia) -> str:
    items = []
    for p in page.files[:MAX_FILES_LISTED]:
        rel = p.relative_to(page.folder).as_posix()
        size = p.stat().st_size
        items.append(f'<li><a href="{relative_href(rel)}">{_e(rel)}</a> ({size:,} bytes)</li>')
    more = len(page.files) - MAX_FILES_LISTED
    tail = f"<li>… and {more} more</li>" if more > 0 else ""
    return f"<ul>{''.join(items)}{tail}</ul>"


def render_index(folder: Path, *, title: str | None = None, kind: str | None = None, intro: str = "",
                 video_limit: int = VIDEO_EMBED_LIMIT, image_limit: int = IMAGE_EMBED_LIMIT) -> str:
    """The HTML text of `folder`'s index page (see the module's docstring for what it shows).

    `title`: the page's title (default: `_default_title`); `kind`:
    what wrote the folder (default: `detect_kind`); `intro`: one paragraph of plain text under the title."""
    folder = Path(folder)
    kind = kind or detect_kind(folder)
    summary = _read_json(folder / "summary.json")
    markdown = _markdown_files(folder)
    if title is None:
        title = _default_title(folder, summary, markdown)
    page = FolderMedia(folder, image_limit, video_limit)
    sections: list[tuple[str, str, str]] = []  # (id, heading, body html)

    compare = _read_json(folder / "compare.json")
    if isinstance(compare, dict) and compare:
        sections.append(("compare", "Comparison (compare.json)", _columns_table(compare)))
    for md in markdown:
        try:
            text = md.read_text(encoding="utf-8", errors="replace")
        except OSError:
            continue
        sections.append((f"md-{slug(md.name)}", md.name, markdown_html(text, page)))
    if page.videos:
        sections.append(("video", "Video", "".join(page.video(v) for v in page.videos)))
    rest = [rel for rel in page.images if rel not in page.shown]
    if rest:
        sections.append(("figures", "Figures", "".join(page.figure(rel) for rel in rest)))
    if isinstance(summary, dict):
        sections.append(("summary", "Summary (summary.json)", _kv_table(summary)))
    yamls = sorted(folder.glob("*.yaml"), key=lambda p: (p.name != "scenario.yaml", p.name.lower()))
    for y in yamls:
        try:
            text = y.read_text(encoding="utf-8", errors="replace")
        except OSError:
            continue
        heading = "Scenario (scenario.yaml)" if y.name == "scenario.yaml" else y.name
        sections.append((f"yaml-{slug(y.name)}", heading, f"<pre>{_e(text)}</pre>"))
    provenance = _read_json(folder / "provenance.json")
    if isinstance(provenance, dict):
        sections.append(("provenance", "Provenance (provenance.json)", _kv_table(provenance)))
    if page.files:
        sections.append(("files", "Files", _files_list(page)))

    now = datetime.now(timezone.utc).isoformat(timespec="seconds")
    nav = " ".join(f'<a href="#{_e(sid)}">{_e(head)}</a>' for sid, head, _ in sections)
    body = "\n".join(f'<section id="{_e(sid)}"><h2>{_e(head)}</h2>\n{html_}</section>' for sid, head, html_ in sections)
    intro_html = f"<p>{_e(intro)}</p>" if intro else ""
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="{_e(_CSP)}">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="twir_mj.output.report_html">
<title>{_e(title)}</title>
<style>{_STYLE}</style>
</head>
<body data-kind="{_e(kind)}">
<h1>{_e(title)}</h1>
<p class="meta">twir {_e(kind)} · folder {_e(_folder_name(folder))} · page written {_e(now)}</p>
{intro_html}
<nav>{nav}</nav>
{body}
<script>{_SCRIPT}</script>
</body>
</html>
"""


def write_index(folder: Path, *, title: str | None = None, kind: str | None = None, intro: str = "",
                video_limit: int = VIDEO_EMBED_LIMIT, image_limit: int = IMAGE_EMBED_LIMIT) -> Path:
    """Write `folder`/index.html (atomically) from what `folder` holds; return its path.
    Call it last, once every other output is in the folder (see `render_index` for the options)."""
    folder = Path(folder)
    text = render_index(folder, title=title, kind=kind, intro=intro, video_limit=video_limit, image_limit=image_limit)
    path = folder / INDEX_HTML
    write_atomic(path, lambda fh: fh.write(text.encode("utf-8")), ".html")
    return path
