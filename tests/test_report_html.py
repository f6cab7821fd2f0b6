"""twir_mj.output.report_html: one self-contained index.html per output folder — its structure (every
figure inline, the tables' values, the scenario and provenance, escaping, nothing fetched from a
network) and a real headless Chromium that opens it (figures loaded, no console error, not blank).

The browser test FAILS in CI (environment variable CI set) when chromium is missing: CI installs it
(`scripts/setup.sh --dev`). Elsewhere it skips, saying why."""

from __future__ import annotations

import base64
import html
import io
import json
import os
import re
import shutil
import subprocess
import time
from html.parser import HTMLParser
from pathlib import Path

import pytest
from conftest import assert_page_shows_its_figures, open_in_chromium

from twir_mj.output import provenance
from twir_mj.output import report_html
from twir_mj.cli import main
from twir_mj.scenario.schema import load_scenario, with_changes

ROOT = Path(__file__).resolve().parent.parent
HOSTILE = "<script>alert('pwned')</script> & \"quoted\" </pre><img src=x onerror=alert(1)>"
RUN_PLOTS = ["state.png", "errors.png", "torques.png", "disturbance.png"]


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real short analytic run with plots, its scenario.yaml (hostile description) and provenance.json."""
    base = tmp_path_factory.mktemp("report")
    scenario = with_changes(load_scenario(ROOT / "scenarios" / "paper_case1.yaml"), duration=1.0, description=HOSTILE)
    source = provenance.write_scenario(base / "in", scenario)
    out = base / "run"
    assert main(["run", str(source), "--out", str(out), "--plant", "analytic", "--plots"]) == 0
    provenance.write_scenario(out, scenario)
    provenance.write(out, provenance.collect(["twir", "run", str(source), "--out", str(out)]))
    return out


class _Tags(HTMLParser):
    """Every start tag with its attributes, and the text of each <script>."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.scripts: list[str] = []
        self._in_script = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, dict(attrs)))
        self._in_script = tag == "script"

    def handle_endtag(self, tag: str) -> None:
        self._in_script = False

    def handle_data(self, data: str) -> None:
        if self._in_script:
            self.scripts.append(data)


def _parse(text: str) -> _Tags:
    p = _Tags()
    p.feed(text)
    p.close()
    return p


def _assert_offline(text: str) -> None:
    """No src/href/poster/action/srcset leads anywhere but data: URIs, in-page anchors and relative paths."""
    tags = _parse(text)
    for tag, attrs in tags.tags:
        for name in ("src", "href", "poster", "action", "srcset", "data", "formaction"):
            value = attrs.get(name)
            if value is None:
                continue
            assert not re.match(r"^\s*(https?:|//|javascript:|file:|ftp:)", value, re.I), (tag, name, value[:80])
            if name == "src":
                assert value.startswith("data:"), (tag, value[:80])
        assert tag not in ("link", "iframe", "object", "embed", "base", "form"), tag
    assert not re.search(r"url\(", text.split("<body", 1)[0]), "CSS fetches nothing"
    assert tags.scripts == [report_html._SCRIPT]  # the one counting script, nothing else


def _data_uris(text: str) -> set[bytes]:
    return {base64.b64decode(m) for m in re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', text)}


def test_run_folder_page(run_folder: Path) -> None:
    path = report_html.write_index(run_folder)
    assert path == run_folder / "index.html"
    text = path.read_text(encoding="utf-8")
    assert report_html.detect_kind(run_folder) == "run"
    # every PNG of the folder, inline, once; in the plots' order
    pngs = sorted(run_folder.glob("*.png"))
    assert {p.name for p in pngs} >= set(RUN_PLOTS)
    assert _data_uris(text) == {p.read_bytes() for p in pngs}
    assert len(re.findall(r'<img src="data:image/png', text)) == len(pngs)
    positions = [text.index(f"<figcaption>{name}</figcaption>") for name in RUN_PLOTS]
    assert positions == sorted(positions)
    # summary.json's values in the table
    summary = json.loads((run_folder / "summary.json").read_text())
    assert f'<tr><th>rms_error.x</th><td class="num">{summary["rms_error"]["x"]:.6g}</td></tr>' in text
    assert f"<tr><th>status</th><td>{summary['status']}</td></tr>" in text
    assert f"<tr><th>steps</th><td class=\"num\">{summary['steps']}</td></tr>" in text
    assert "<title>paper_case1</title>" in text
    # the scenario and the provenance
    assert f"<pre>{html.escape((run_folder / 'scenario.yaml').read_text())}</pre>" in text
    prov = json.loads((run_folder / "provenance.json").read_text())
    assert f"<td>{html.escape(prov['git']['commit'] if prov['git'] else '—')}</td>" in text
    assert f"<tr><th>versions.numpy</th><td>{prov['versions']['numpy']}</td></tr>" in text
    # the hostile description (in summary.json and scenario.yaml) only ever escaped
    assert HOSTILE not in text and "<script>alert" not in text and "<img src=x" not in text
    assert html.escape(HOSTILE) in text
    assert '<a href="log.npz">log.npz</a>' in text  # the files list, relative links
    _assert_offline(text)


def test_video_embedded_under_the_limit_else_linked(tmp_path: Path) -> None:
    video = bytes(range(256)) * 40  # the bytes are embedded as they are; the browser test plays none
    (tmp_path / "video.mp4").write_bytes(video)
    (tmp_path / "summary.json").write_text(json.dumps({"scenario": "v", "status": "completed"}))
    text = report_html.render_index(tmp_path)
    src = re.search(r'<video controls preload="metadata" src="data:video/mp4;base64,([A-Za-z0-9+/=]+)"', text)
    assert src and base64.b64decode(src[1]) == video and "embedded" in text
    _assert_offline(text)
    linked = report_html.render_index(tmp_path, video_limit=1000)
    assert "<video" not in linked and "data:video" not in linked
    assert '<a href="video.mp4">video.mp4</a> (0.0 MB) is not embedded: over the 0.001 MB limit' in linked
    _assert_offline(linked)


def test_page_written_in_a_runs_temporary_folder(run_folder: Path, tmp_path: Path) -> None:
    """Written before outputs.RunDirectory moves the folder into place: the page names the final folder."""
    from twir_mj.output.files import RunDirectory

    directory = RunDirectory(tmp_path / "final_run")
    with directory as partial:
        shutil.copy(run_folder / "summary.json", partial)
        shutil.copy(run_folder / "log.npz", partial)
        report_html.write_index(partial, kind="run")
    text = (tmp_path / "final_run" / "index.html").read_text(encoding="utf-8")
    assert "· folder final_run ·" in text and "partial" not in text
    assert '<a href="log.npz">log.npz</a>' in text


def test_compare_folder_table(tmp_path: Path) -> None:
    metrics = {
        "lqr": {"status": "completed", "rms_error": {"x": 0.3560550706, "psi": 0.33}, "time_to_fall": None},
        "lqr_dob": {"status": "fell", "rms_error": {"x": 0.3177, "psi": 0.0536}, "time_to_fall": 1.25},
    }
    (tmp_path / "compare.json").write_text(json.dumps(metrics))
    from PIL import Image

    buf = io.BytesIO()
    Image.new("RGB", (8, 4), (200, 10, 10)).save(buf, format="PNG")
    (tmp_path / "compare.png").write_bytes(buf.getvalue())
    text = report_html.render_index(tmp_path, title="paper_case3 <lqr & lqr_dob>", intro="2 controllers")
    assert report_html.detect_kind(tmp_path) == "compare" and 'data-kind="compare"' in text
    assert "<tr><th></th><th>lqr</th><th>lqr_dob</th></tr>" in text
    assert '<tr><th>rms_error.x</th><td class="num">0.356055</td><td class="num">0.3177</td></tr>' in text
    assert '<tr><th>time_to_fall</th><td>—</td><td class="num">1.25</td></tr>' in text
    assert "<title>paper_case3 &lt;lqr &amp; lqr_dob&gt;</title>" in text and "<p>2 controllers</p>" in text
    assert _data_uris(text) == {buf.getvalue()}
    _assert_offline(text)


@pytest.mark.parametrize("folder, kind", [("renders/validation", "validate"), ("renders/sweep_case3", "sweep")])
def test_shipped_report_folders(folder: str, kind: str) -> None:
    """The project's own validate and sweep outputs: every figure inline (most in place, where the
    Markdown report shows them), the report's tables rendered, nothing fetched."""
    path = ROOT / folder
    text = report_html.render_index(path)
    assert report_html.detect_kind(path) == kind
    pngs = sorted(path.glob("*.png"))
    assert pngs and _data_uris(text) == {p.read_bytes() for p in pngs}
    md = next(path.glob("*.md")).read_text(encoding="utf-8")
    assert text.count("<table>") == len(re.findall(r"^\|?\s*:?-{3,}", md, re.M))  # one <table> per Markdown table
    first_heading = next(line[2:].strip() for line in md.splitlines() if line.startswith("# "))
    assert f"<title>{html.escape(first_heading)}</title>" in text
    _assert_offline(text)


def test_markdown_is_escaped_and_links_stay_local(tmp_path: Path) -> None:
    (tmp_path / "summary.md").write_text(
        "# Title <b>\n\nText with `code <i>` and **bold** and a [bad](javascript:alert(1)) link, "
        "an [external](https://example.com/x) one, a [local](results.jsonl) one and ![remote](http://evil/x.png).\n\n"
        "| a \\| b | c |\n|---|---|\n| <td>1 | **2** |\n\n- item *one*\n- item two\n\n![fig](map.png)\n",
        encoding="utf-8",
    )
    (tmp_path / "results.jsonl").write_text("{}\n")
    from PIL import Image

    Image.new("RGB", (4, 4)).save(tmp_path / "map.png")
    text = report_html.render_index(tmp_path)
    assert report_html.detect_kind(tmp_path) == "sweep"
    assert "<h3>Title &lt;b&gt;</h3>" in text and "<code>code &lt;i&gt;</code>" in text and "<strong>bold</strong>" in text
    assert 'href="javascript' not in text and "bad (<code>javascript:alert(1)</code>)" in text
    assert "external (<code>https://example.com/x</code>)" in text and '<a href="results.jsonl">local</a>' in text
    assert "<tr><th>a | b</th><th>c</th></tr><tr><td>&lt;td&gt;1</td><td><strong>2</strong></td></tr>" in text
    assert "<ul><li>item <em>one</em></li><li>item two</li></ul>" in text
    assert '<figure id="fig-map-png"><img src="data:image/png;base64,' in text
    assert text.count("data:image/png") == 1  # shown in place, not again under Figures
    _assert_offline(text)


# --- the real browser ---------------------------------------------------------------------------------


def test_chromium_opens_the_run_page(run_folder: Path, tmp_path: Path) -> None:
    page = report_html.write_index(run_folder)
    n = len(list(run_folder.glob("*.png")))
    assert n and page.read_text(encoding="utf-8").count("<img ") == n  # every figure of the folder, once
    start = time.perf_counter()
    assert_page_shows_its_figures(page, tmp_path)  # all n decoded, a clean console, a screenshot not blank
    wall = time.perf_counter() - start
    from PIL import Image

    with Image.open(tmp_path / "shot.png") as im:
        assert im.size == (1200, 2000)
    print(f"chromium: {wall:.1f} s for {page.stat().st_size / 1e3:.0f} kB")


def test_chromium_checks_can_fail(tmp_path: Path) -> None:
    """The checks above see a failure: in a page of ours with one good figure, one that is not an
    image, and an external image injected (which the page's policy blocks), one of three images
    loads and the console logs the violation."""
    folder = tmp_path / "folder"
    folder.mkdir()
    from PIL import Image

    Image.new("RGB", (40, 30), (0, 90, 200)).save(folder / "good.png")
    (folder / "broken.png").write_bytes(b"not a PNG " * 20)
    page = report_html.write_index(folder)
    text = page.read_text(encoding="utf-8").replace("</body>", '<img src="http://127.0.0.1:9/x.png"></body>')
    page.write_text(text, encoding="utf-8")
    dom, console, _ = open_in_chromium(page, tmp_path)
    assert 'data-images-loaded="1/3"' in dom
    assert any("Content Security Policy" in line for line in console), console
    again = tmp_path / "again"
    again.mkdir()
    with pytest.raises(AssertionError, match=r'<body[^>]*data-images-loaded="1/3"'):  # conftest's check rejects this page
        assert_page_shows_its_figures(page, again)
