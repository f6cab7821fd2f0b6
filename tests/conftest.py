"""Shared fixtures: scenario paths and cached closed-loop runs of the paper's cases."""

from __future__ import annotations

import os

# One BLAS thread per test process: with two xdist workers on two cores, threaded BLAS only
# oversubscribes (a 6×6 Riccati solve went from 1 ms to 10–24 ms that way).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import re
import shutil
import subprocess
from functools import lru_cache
from pathlib import Path

import pytest

from twir_mj.scenario.schema import load_scenario
from twir_mj.sim.loop import SimResult, simulate

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


@lru_cache(maxsize=None)
def paper_run(name: str, plant: str) -> SimResult:
    """One full run of scenarios/<name>.yaml on `plant`, computed once per test process."""
    return simulate(load_scenario(SCENARIOS / f"{name}.yaml"), plant)


@pytest.fixture(scope="session")
def run_case():
    return paper_run


# --- a real browser (headless Chromium, installed by scripts/setup.sh --dev) --------------------------


def chromium_binary() -> str:
    """The chromium on PATH; a failure in CI (which installs it), a skip with the reason elsewhere."""
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found is None:
        if os.environ.get("CI"):
            pytest.fail("chromium not found on PATH (neither chromium nor chromium-browser): CI installs it with scripts/setup.sh --dev")
        pytest.skip("chromium not on PATH (scripts/setup.sh --dev installs it; in CI this test fails instead)")
    return found


def open_in_chromium(page: Path, work: Path) -> tuple[str, list[str], Path]:
    """Load `page` in headless Chromium: (the DOM after load, the console lines logged, the screenshot)."""
    browser = chromium_binary()
    shot = work / "shot.png"
    cmd = [
        browser, "--headless", "--disable-gpu", "--no-sandbox", "--no-first-run", "--disable-extensions",
        f"--user-data-dir={work / 'profile'}", "--enable-logging=stderr", "--v=0",
        "--virtual-time-budget=5000", "--window-size=1200,2000", f"--screenshot={shot}", "--dump-dom",
        page.resolve().as_uri(),
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=90, stdin=subprocess.DEVNULL)
    assert done.returncode == 0, done.stderr[-2000:]
    console = [line for line in done.stderr.splitlines() if ":CONSOLE" in line]
    return done.stdout, console, shot


def assert_page_shows_its_figures(page: Path, work: Path) -> str:
    """`page` (a twir index.html) opened in Chromium: every image of the page decoded, no console
    error, and a screenshot that is not blank (text, tables, plots). Returns the DOM."""
    from PIL import Image, ImageStat

    html = page.read_text(encoding="utf-8")
    n = html.count("<img ")
    dom, console, shot = open_in_chromium(page, work)
    body = re.search(r"<body[^>]*>", dom)
    assert body, dom[:500]
    assert f'data-images-loaded="{n}/{n}"' in body[0], body[0]  # every <img> decoded: naturalWidth > 0
    assert console == [], console
    with Image.open(shot) as im:
        gray = im.convert("L")
        assert ImageStat.Stat(gray).stddev[0] > 20  # far from one flat colour
        dark = sum(gray.histogram()[:128]) / (im.size[0] * im.size[1])
        assert 0.005 < dark < 0.5, dark
    return dom
