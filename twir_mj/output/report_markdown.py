"""HTML of the Markdown subset the project's reports use (`summary.md`, `report.md`, …), for the
folder page of `twir_mj.output.report_html`: ATX headings, pipe tables, lists, fenced code,
paragraphs; `code`, **bold**, *em*/_em_, links and images. Everything is escaped; a link is kept
only when relative and inside the folder (never a scheme such as `http:` or `javascript:`); an
image line of a figure of the folder shows that figure in place."""

from __future__ import annotations

import re
from pathlib import PurePosixPath

from twir_mj.output.report_media import FolderMedia, escape, figure_anchor, relative_href

__all__ = ["markdown_html"]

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


def _inline(text: str, page: FolderMedia, base: PurePosixPath) -> str:
    out: list[str] = []
    pos = 0
    for m in _INLINE.finditer(text):
        out.append(escape(_unescape_md(text[pos:m.start()])))
        pos = m.end()
        if m["code"] is not None:
            out.append(f"<code>{escape(m['code'])}</code>")
        elif m["isrc"] is not None or m["href"] is not None:
            label = m["ialt"] if m["isrc"] is not None else m["text"]
            target = m["isrc"] if m["isrc"] is not None else m["href"]
            rel = page.resolve(base, target)
            inner = _inline(label, page, base) if label else escape(target)
            if rel is not None and rel in page.images:
                out.append(f'<a href="#{figure_anchor(rel)}">{inner}</a>')
            elif rel is not None:
                out.append(f'<a href="{relative_href(rel)}">{inner}</a>')
            else:  # an absolute URL or a scheme: shown, never linked (the page fetches nothing)
                out.append(f"{inner} (<code>{escape(target)}</code>)")
        elif m["bold"] is not None:
            out.append(f"<strong>{_inline(m['bold'], page, base)}</strong>")
        else:
            out.append(f"<em>{_inline(m['em1'] or m['em2'], page, base)}</em>")
    out.append(escape(_unescape_md(text[pos:])))
    return "".join(out)


def _split_row(line: str) -> list[str]:
    line = line.strip()
    line = line[1:] if line.startswith("|") else line
    line = line[:-1] if line.endswith("|") and not line.endswith("\\|") else line
    return [c.strip() for c in re.split(r"(?<!\\)\|", line)]


def markdown_html(text: str, page: FolderMedia, base: PurePosixPath = PurePosixPath("."), shift: int = 2) -> str:
    """HTML of the Markdown subset the project writes: ATX headings (shifted down `shift` levels),
    pipe tables, lists, fenced code, paragraphs; `code`, **bold**, *em*/_em_, links and images.
    Links resolve against `base` (the report's folder-relative directory) in `page`'s folder."""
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
            out.append("<pre>" + escape("\n".join(lines[i + 1:j])) + "</pre>")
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
