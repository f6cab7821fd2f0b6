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
"""

from __future__ import annotations

import base64
import hashlib
import html
import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path, PurePosixPath
from typing import Any
from urllib.parse import quote

from twir_mj.output.files import PARTIAL_MARK, write_atomic

__all__ = [
    "write_index", "render_index", "detect_kind", "INDEX_HTML", "VIDEO_EMBED_LIMIT", "IMAGE_EMBED_LIMIT",
    "FIGURE_ORDER", "MARKDOWN_ORDER",
]

INDEX_HTML = "index.html"
VIDEO_EMBED_LIMIT = 8_000_000
"""Largest video embedded in the page [bytes of the file]; a larger one is a relative link. A 20 s
run's video is about 0.3 MB; base64 makes the page 4/3 of the file."""
IMAGE_EMBED_LIMIT = 8_000_000
"""Largest figure embedded [bytes]; a larger one is a relative link (the project's are < 0.3 MB)."""
MAX_FILES_LISTED = 200
"""Most entries in the page's list of files (a sweep holds one results.jsonl, not one file a run)."""
FIGURE_ORDER = ("state.png", "errors.png", "torques.png", "disturbance.png", "traction.png", "path.png", "compare.png")
"""Figure names shown first, in this order (a run's plots as `twir_mj.output.plots` makes them)."""
MARKDOWN_ORDER = ("summary.md", "report.md", "validation.md")
"""Markdown reports rendered first, in this order; other top-level `*.md` follow by name."""
_IMAGE_TYPES = {".png": "image/png", ".svg": "image/svg+xml", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}
_VIDEO_TYPES = {".mp4": "video/mp4", ".webm": "video/webm"}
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


def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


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


def _relative_href(rel: str) -> str:
    return quote(PurePosixPath(rel).as_posix(), safe="/")


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]", "-", text)


def _anchor(rel: str) -> str:
    """The id of the figure of the image at `rel`."""
    return "fig-" + _slug(rel)


@dataclass
class _Media:
    rel: str  # path relative to the folder, POSIX
    path: Path
    mime: str

    @property
    def size(self) -> int:
        return self.path.stat().st_size


class _Page:
    """The figures and videos of one folder, each embedded once."""

    def __init__(self, folder: Path, image_limit: int, video_limit: int) -> None:
        self.folder = folder
        self.image_limit, self.video_limit = image_limit, video_limit
        rels = sorted(
            (p.relative_to(folder) for p in folder.rglob("*") if p.is_file()),
            key=lambda r: (len(r.parts) > 1, r.as_posix().lower()),  # the folder's own files first
        )
        rels = [r for r in rels if not any(part.startswith(".") for part in r.parts) and r.as_posix() != INDEX_HTML]
        self.files = [folder / r for r in rels]
        rank = {name: i for i, name in enumerate(FIGURE_ORDER)}
        images = sorted(
            (r for r in rels if r.suffix.lower() in _IMAGE_TYPES),
            key=lambda r: (len(r.parts) > 1, r.parent.as_posix().lower(), rank.get(r.name, len(rank)), r.name.lower()),
        )
        self.images = {r.as_posix(): _Media(r.as_posix(), folder / r, _IMAGE_TYPES[r.suffix.lower()]) for r in images}
        self.videos = [
            _Media(r.as_posix(), folder / r, _VIDEO_TYPES[r.suffix.lower()]) for r in rels if r.suffix.lower() in _VIDEO_TYPES
        ]
        self.shown: set[str] = set()

    def resolve(self, base: PurePosixPath, target: str) -> str | None:
        """The folder-relative path of a Markdown link's target (relative, inside the folder), else None."""
        if re.match(r"^[A-Za-z][A-Za-z0-9+.-]*:", target) or target.startswith(("/", "\\", "#")):
            return None
        parts: list[str] = []
        for part in (base / target.split("#", 1)[0]).parts:
            if part == "..":
                if not parts:
                    return None
                parts.pop()
            elif part != ".":
                parts.append(part)
        return "/".join(parts) or None

    def figure(self, rel: str, caption: str | None = None) -> str:
        """A <figure> of the image at `rel`, embedded; a link to it when it was shown already."""
        media = self.images[rel]
        if rel in self.shown:
            return f'<p><a href="#{_anchor(rel)}">{_e(caption or rel)}</a> (shown above)</p>'
        self.shown.add(rel)
        cap = _e(rel) if caption in (None, "", rel) else f"{_e(caption)} — {_e(rel)}"
        if media.size > self.image_limit:
            return (f'<figure id="{_anchor(rel)}"><p class="note">Not embedded ({media.size / 1e6:.1f} MB, over the '
                    f'{self.image_limit / 1e6:g} MB limit): <a href="{_relative_href(rel)}">{_e(rel)}</a></p></figure>')
        data = base64.b64encode(media.path.read_bytes()).decode("ascii")
        return (f'<figure id="{_anchor(rel)}"><img src="data:{media.mime};base64,{data}" alt="{_e(caption or rel)}">'
                f"<figcaption>{cap}</figcaption></figure>")

    def video(self, media: _Media) -> str:
        size = media.size
        link = f'<a href="{_relative_href(media.rel)}">{_e(media.rel)}</a>'
        if size > self.video_limit:
            return (f'<p class="note">{link} ({size / 1e6:.1f} MB) is not embedded: over the '
                    f'{self.video_limit / 1e6:g} MB limit of this page; it opens from the folder.</p>')
        data = base64.b64encode(media.path.read_bytes()).decode("ascii")
        return (f'<figure><video controls preload="metadata" src="data:{media.mime};base64,{data}"></video>'
                f"<figcaption>{link} ({size / 1e6:.2f} MB, embedded)</figcaption></figure>")


# --- Markdown (the subset the project's reports use) ---------------------------------------------

_INLINE = re.compile(
    r"`(?P<code>[^`]+)`"
    r"|!\[(?P<ialt>[^\]]*)\]\((?P<isrc>(?:[^()\s]|\([^()\s]*\))+)\)"
    r"|\[(?P<text>[^\]]+)\]\((?P<href>(?:[^()\s]|\([^()\s]*\))+)\)"
    r"|\*\*(?P<bold>.+?)\*\*"
    r"|(?<![\w*\\])\*(?P<em1>[^*\s](?:[^*]*[^*\s])?)\*(?!\w)"
    r"|(?<![\w\\])_(?P<em2>[^_\s](?:[^_]*[^_\s])?)_(?!\w)"
)
_TABLE_RULE = re.compile(r"^\|?\s*:?-{3,}:?\s*(\|\s*:?-{3,}:?\s*)*\|?\s*$")
_IMAGE_LINE = re.compile(r"^\s*!\[(?P<alt>[^\]]*)\]\((?P<src>(?:[^()\s]|\([^()\s]*\))+)\)\s*$")
_LIST_ITEM = re.compile(r"^\s*(?:[-*+]|(?P<num>\d+)[.)])\s+(?P<text>.*)$")
_HEADING = re.compile(r"^(?P<hashes>#{1,6})\s+(?P<text>.*?)\s*#*\s*$")


def _unescape_md(text: str) -> str:
    return re.sub(r"\\([\\`*_{}\[\]()#+\-.!|<>])", r"\1", text)


def _inline(text: str, page: _Page, base: PurePosixPath) -> str:
    out: list[str] = []
    pos = 0
    for m in _INLINE.finditer(text):
        out.append(_e(_unescape_md(text[pos:m.start()])))
        pos = m.end()
        if m["code"] is not None:
            out.append(f"<code>{_e(m['code'])}</code>")
        elif m["isrc"] is not None or m["href"] is not None:
            label = m["ialt"] if m["isrc"] is not None else m["text"]
            target = m["isrc"] if m["isrc"] is not None else m["href"]
            rel = page.resolve(base, target)
            inner = _inline(label, page, base) if label else _e(target)
            if rel is not None and rel in page.images:
                out.append(f'<a href="#{_anchor(rel)}">{inner}</a>')
            elif rel is not None:
                out.append(f'<a href="{_relative_href(rel)}">{inner}</a>')
            else:  # an absolute URL or a scheme: shown, never linked (the page fetches nothing)
                out.append(f"{inner} (<code>{_e(target)}</code>)")
        elif m["bold"] is not None:
            out.append(f"<strong>{_inline(m['bold'], page, base)}</strong>")
        else:
            out.append(f"<em>{_inline(m['em1'] or m['em2'], page, base)}</em>")
    out.append(_e(_unescape_md(text[pos:])))
    return "".join(out)


def _split_row(line: str) -> list[str]:
    line = line.strip()
    line = line[1:] if line.startswith("|") else line
    line = line[:-1] if line.endswith("|") and not line.endswith("\\|") else line
    return [c.strip() for c in re.split(r"(?<!\\)\|", line)]


def markdown_html(text: str, page: _Page, base: PurePosixPath = PurePosixPath("."), shift: int = 2) -> str:
    """HTML of the Markdown subset the project writes: ATX headings (shifted down `shift` levels),
    pipe tables, lists, fenced code, paragraphs; `code`, **bold**, *em*/_em_, links and images."""
    lines = text.splitlines()
    out: list[str] = []
    para: list[str] = []
    i = 0

    def flush() -> None:
        if para:
            out.append("<p>" + _inline(" ".join(para), page, base) + "</p>")
            para.clear()

    while i < len(lines):
        line = lines[i]
        if not line.strip():
            flush()
            i += 1
        elif line.lstrip().startswith("```"):
            flush()
            j = i + 1
            while j < len(lines) and not lines[j].lstrip().startswith("```"):
                j += 1
            out.append("<pre>" + _e("\n".join(lines[i + 1:j])) + "</pre>")
            i = j + 1
        elif m := _HEADING.match(line):
            flush()
            level = min(6, len(m["hashes"]) + shift)
            out.append(f"<h{level}>{_inline(m['text'], page, base)}</h{level}>")
            i += 1
        elif line.lstrip().startswith("|") and i + 1 < len(lines) and _TABLE_RULE.match(lines[i + 1].strip()):
            flush()
            head = _split_row(line)
            rows: list[list[str]] = []
            i += 2
            while i < len(lines) and lines[i].lstrip().startswith("|"):
                rows.append(_split_row(lines[i]))
                i += 1
            cells = "".join(f"<th>{_inline(c, page, base)}</th>" for c in head)
            body = "".join("<tr>" + "".join(f"<td>{_inline(c, page, base)}</td>" for c in r) + "</tr>" for r in rows)
            out.append(f"<table><tr>{cells}</tr>{body}</table>")
        elif m := _IMAGE_LINE.match(line):
            flush()
            rel = page.resolve(base, m["src"])
            if rel is not None and rel in page.images:
                out.append(page.figure(rel, m["alt"]))
            else:
                out.append("<p>" + _inline(line.strip(), page, base) + "</p>")
            i += 1
        elif m := _LIST_ITEM.match(line):
            flush()
            tag = "ol" if m["num"] else "ul"
            items: list[str] = []
            while i < len(lines) and (m := _LIST_ITEM.match(lines[i])):
                item = [m["text"]]
                i += 1
                while i < len(lines) and lines[i].startswith((" ", "\t")) and lines[i].strip() and not _LIST_ITEM.match(lines[i]):
                    item.append(lines[i].strip())
                    i += 1
                items.append("<li>" + _inline(" ".join(item), page, base) + "</li>")
            out.append(f"<{tag}>{''.join(items)}</{tag}>")
        else:
            para.append(line.strip())
            i += 1
    flush()
    return "\n".join(out)


# --- the page ---------------------------------------------------------------------------------------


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


def _files_list(page: _Page) -> str:
    items = []
    for p in page.files[:MAX_FILES_LISTED]:
        rel = p.relative_to(page.folder).as_posix()
        size = p.stat().st_size
        items.append(f'<li><a href="{_relative_href(rel)}">{_e(rel)}</a> ({size:,} bytes)</li>')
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
    page = _Page(folder, image_limit, video_limit)
    sections: list[tuple[str, str, str]] = []  # (id, heading, body html)

    compare = _read_json(folder / "compare.json")
    if isinstance(compare, dict) and compare:
        sections.append(("compare", "Comparison (compare.json)", _columns_table(compare)))
    for md in markdown:
        try:
            text = md.read_text(encoding="utf-8", errors="replace")
        except OSError:
            continue
        sections.append((f"md-{_slug(md.name)}", md.name, markdown_html(text, page)))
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
        sections.append((f"yaml-{_slug(y.name)}", heading, f"<pre>{_e(text)}</pre>"))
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
