"""The files one output folder's `index.html` shows (`twir_mj.output.report_html`): its figures and
videos, each embedded once as a base64 `data:` URI (or linked when over a size limit), and the
escaped text and relative links into the folder that the page and its Markdown use."""

from __future__ import annotations

import base64
import html
import re
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any
from urllib.parse import quote

__all__ = [
    "INDEX_HTML", "VIDEO_EMBED_LIMIT", "IMAGE_EMBED_LIMIT", "FIGURE_ORDER", "IMAGE_TYPES", "VIDEO_TYPES",
    "escape", "relative_href", "slug", "figure_anchor", "Media", "FolderMedia",
]

INDEX_HTML = "index.html"
VIDEO_EMBED_LIMIT = 8_000_000
"""Largest video embedded in the page [bytes of the file]; a larger one is a relative link. A 20 s
run's video is about 0.3 MB; base64 makes the page 4/3 of the file."""
IMAGE_EMBED_LIMIT = 8_000_000
"""Largest figure embedded [bytes]; a larger one is a relative link (the project's are < 0.3 MB)."""
FIGURE_ORDER = ("state.png", "errors.png", "torques.png", "disturbance.png", "traction.png", "path.png", "compare.png")
"""Figure names shown first, in this order (a run's plots as `twir_mj.output.plots` makes them)."""
IMAGE_TYPES = {".png": "image/png", ".svg": "image/svg+xml", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}
"""The figures a page shows, by suffix: their MIME types."""
VIDEO_TYPES = {".mp4": "video/mp4", ".webm": "video/webm"}
"""The videos a page shows, by suffix: their MIME types."""


def escape(text: Any) -> str:
    """`str(text)` escaped for HTML text and attribute values (quotes included)."""
    return html.escape(str(text), quote=True)


def relative_href(rel: str) -> str:
    """The href of the folder-relative POSIX path `rel`, percent-encoded ("/" kept)."""
    return quote(PurePosixPath(rel).as_posix(), safe="/")


def slug(text: str) -> str:
    """`text` as an HTML id: every character but letters, digits, "_" and "-" replaced by "-"."""
    return re.sub(r"[^A-Za-z0-9_-]", "-", text)


def figure_anchor(rel: str) -> str:
    """The id of the figure of the image at folder-relative path `rel`."""
    return "fig-" + slug(rel)


@dataclass
class Media:
    """One figure or video of the folder."""

    rel: str
    """Its path relative to the folder, POSIX."""
    path: Path
    mime: str

    @property
    def size(self) -> int:
        """The file's size [bytes]."""
        return self.path.stat().st_size


class FolderMedia:
    """The files, figures and videos of one folder (hidden files and index.html left out), each
    figure embedded once: `figure` remembers in `shown` what it has embedded.

    Args:
        folder: the output folder.
        image_limit, video_limit: largest figure / video embedded [bytes]; a larger one is linked.
    """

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
            (r for r in rels if r.suffix.lower() in IMAGE_TYPES),
            key=lambda r: (len(r.parts) > 1, r.parent.as_posix().lower(), rank.get(r.name, len(rank)), r.name.lower()),
        )
        self.images = {r.as_posix(): Media(r.as_posix(), folder / r, IMAGE_TYPES[r.suffix.lower()]) for r in images}
        self.videos = [
            Media(r.as_posix(), folder / r, VIDEO_TYPES[r.suffix.lower()]) for r in rels if r.suffix.lower() in VIDEO_TYPES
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
            return f'<p><a href="#{figure_anchor(rel)}">{escape(caption or rel)}</a> (shown above)</p>'
        self.shown.add(rel)
        cap = escape(rel) if caption in (None, "", rel) else f"{escape(caption)} — {escape(rel)}"
        if media.size > self.image_limit:
            return (f'<figure id="{figure_anchor(rel)}"><p class="note">Not embedded ({media.size / 1e6:.1f} MB, over the '
                    f'{self.image_limit / 1e6:g} MB limit): <a href="{relative_href(rel)}">{escape(rel)}</a></p></figure>')
        data = base64.b64encode(media.path.read_bytes()).decode("ascii")
        return (f'<figure id="{figure_anchor(rel)}"><img src="data:{media.mime};base64,{data}" alt="{escape(caption or rel)}">'
                f"<figcaption>{cap}</figcaption></figure>")

    def video(self, media: Media) -> str:
        """A <video> of `media`, embedded; a note with a relative link when over the video limit."""
        size = media.size
        link = f'<a href="{relative_href(media.rel)}">{escape(media.rel)}</a>'
        if size > self.video_limit:
            return (f'<p class="note">{link} ({size / 1e6:.1f} MB) is not embedded: over the '
                    f'{self.video_limit / 1e6:g} MB limit of this page; it opens from the folder.</p>')
        data = base64.b64encode(media.path.read_bytes()).decode("ascii")
        return (f'<figure><video controls preload="metadata" src="data:{media.mime};base64,{data}"></video>'
                f"<figcaption>{link} ({size / 1e6:.2f} MB, embedded)</figcaption></figure>")
