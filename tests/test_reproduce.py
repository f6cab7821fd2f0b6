"""`twir reproduce` on the analytic plant: the paper's §4 claims hold, the figures and the report are
written (report.md shows them in place), the folder describes itself (provenance.json, index.html),
the comparator's absence is reported, and the eq. (45) finding is computed."""

from __future__ import annotations

import json
import re
import struct

import numpy as np
import pytest

from conftest import assert_page_shows_its_figures

from twir_mj.studies.reproduce import run as rp
from twir_mj.studies.reproduce.claims import CLAIMS, COMPARATOR_RUN, claim
from twir_mj.errors import UsageError
from twir_mj.studies.reproduce.figures import FIG_CAPTIONS

COMPARATOR_CLAIMS = {c.key for c in CLAIMS if COMPARATOR_RUN in c.runs}
PAPER_CLAIMS = tuple(c.key for c in CLAIMS if c.key not in COMPARATOR_CLAIMS)
"""The claims measured without the (slow) comparator."""


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduction")
    # The comparator (hinf_relin, re-linearised every period) takes minutes; it is left out here.
    seen: list[tuple[int, int]] = []
    res = rp.reproduce(out, ["analytic"], workers=2, comparator=False, progress=lambda d, t: seen.append((d, t)),
                       provenance={"command": ["twir", "reproduce", "--marker"]})
    res["progress"] = seen
    return out, res


def test_claims_have_their_documented_outcome_on_the_analytic_plant(reproduction) -> None:
    """What `twir reproduce` reports is the table's verdict (tests/test_paper_cases.py checks the
    table itself on both plants)."""
    _, res = reproduction
    claims = {c.key: c for c in res["claims"]}
    assert list(claims) == [c.key for c in CLAIMS]
    for key in PAPER_CLAIMS:
        value, holds = claims[key].results["analytic"]
        assert holds is claim(key).expected("analytic"), f"{key}: {value}"
    # The comparator was not run: its claims are 'not measured' (None), never a pass.
    for key in COMPARATOR_CLAIMS:
        value, holds = claims[key].results["analytic"]
        assert holds is None and COMPARATOR_RUN in value


def test_figures_hold_the_measured_values(reproduction) -> None:
    """results.json's figures are the values the claims judged (one measurement, no second copy)."""
    _, res = reproduction
    fig = res["figures"]["analytic"]
    assert set(fig["d_conv_time"]) == {"paper_case1", "paper_case2", "paper_case3"}
    assert fig["d_conv_time"]["paper_case3"] is not None
    assert set(fig["case4_rms"]) == {"x", "θ", "ψ"}
    assert set(fig["case4_tracking_final_rates"]) == {"ẋ", "θ̇", "ψ̇"}


def test_claims_can_fail(reproduction) -> None:
    """Swap the baseline for the observer run: 'plain LQR fails' must then not hold."""
    _, res = reproduction
    runs = dict(res["runs"]["analytic"])
    runs["paper_case3_lqr_only"] = runs["paper_case3"]
    runs["paper_case4_state_feedback"] = runs["paper_case4_tracking"]
    claims = {c.key: c for c in rp.evaluate_claims({"analytic": runs})[0]}
    assert claims["plain_lqr_fails_case_3"].results["analytic"][1] is False
    assert claims["tracking_beats_state_feedback"].results["analytic"][1] is False


def test_figures_and_report_are_written(reproduction) -> None:
    out, _ = reproduction
    for name in rp.FIG_FILES.values():
        head = (out / "analytic" / name).read_bytes()[:24]
        assert head[:8] == b"\x89PNG\r\n\x1a\n", name
        w, h = struct.unpack(">II", head[16:24])
        assert w >= 800 and h >= 400
    report = (out / "report.md").read_text(encoding="utf-8")
    assert report.count("**holds**") >= sum(claim(k).expected("analytic") for k in PAPER_CLAIMS)
    assert "comparator was left out" in report
    assert all(c.why_fails in report for c in CLAIMS if c.fails_on)  # known failures say why
    claims_table = report.split("## Claims", 1)[1].split("## Runs", 1)[0]
    rows = [ln for ln in claims_table.splitlines() if ln.startswith("|")]
    assert len(rows) >= 2 + len(PAPER_CLAIMS)
    for row in rows:  # claim | measured | analytic: |x| inside a cell must be escaped
        assert len(re.findall(r"(?<!\\)\|", row)) == 4, row
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert [c["key"] for c in results["claims"]] == [c.key for c in CLAIMS]
    for entry in results["claims"]:  # each claim carries its criterion, from the table
        assert [(x["quantity"], x["value"]) for x in entry["criteria"]] == [
            (lim.quantity, lim.value) for lim in claim(entry["key"]).limits]


IMAGE = re.compile(r"^!\[(?P<alt>[^\]]+)\]\((?P<src>[^)\s]+\.png)\)$")


def test_report_shows_its_figures_in_place(reproduction) -> None:
    """Issue 21: report.md linked its figures; it shows them (`![…](plant/fig.png)`, one a line),
    every figure written, each once, and no bare link to a PNG is left."""
    out, _ = reproduction
    report = (out / "report.md").read_text(encoding="utf-8")
    shown = [m["src"] for line in report.splitlines() if (m := IMAGE.match(line))]
    assert shown == [f"analytic/{name}" for name in rp.FIG_FILES.values()]
    assert all((out / src).is_file() for src in shown)
    assert not re.search(r"(?<!!)\[[^\]]*\]\([^)]*\.png\)", report)  # a link, not an image
    assert report.index("## Figures") > report.index("## Runs")


def test_figures_section_shows_only_the_figures_written() -> None:
    from twir_mj.studies.reproduce.report import figures_section

    lines = figures_section(["mujoco", "analytic"], ["analytic/fig4_states.png"])
    assert [ln for ln in lines if ln.startswith("![")] == [
        f"![analytic: {FIG_CAPTIONS['fig4']}](analytic/fig4_states.png)"]
    assert "### mujoco" not in lines
    assert "No figure was written." in figures_section(["analytic"], [])


def test_reproduction_folder_describes_itself(reproduction, tmp_path) -> None:
    """provenance.json (as given by the command, collected as it started) and index.html, written
    last, whose figures all load in a browser: report.md's five, each shown once, in place."""
    out, res = reproduction
    assert json.loads((out / "provenance.json").read_text(encoding="utf-8")) == {"command": ["twir", "reproduce", "--marker"]}
    assert sorted(p.name for p in out.iterdir()) == ["analytic", "index.html", "provenance.json", "report.md", "results.json"]
    n = len(res["runs"]["analytic"])
    assert res["progress"] == [(k, n) for k in range(n + 1)]  # once before the first run, then after each
    page = (out / "index.html").read_text(encoding="utf-8")
    assert 'data-kind="reproduce"' in page and page.count("<img ") == len(rp.FIG_FILES)
    assert 'id="figures"' not in page  # no figure left over for a second section: all are in report.md
    assert_page_shows_its_figures(out / "index.html", tmp_path)


def test_provenance_is_collected_when_none_is_given(tmp_path, monkeypatch) -> None:
    from twir_mj.output import provenance

    monkeypatch.setattr(rp, "_run_all", lambda scenarios, plants, progress, workers: {p: {} for p in plants})
    monkeypatch.setattr(rp, "evaluate_claims", lambda runs: ([], {p: {} for p in runs}))
    monkeypatch.setattr(provenance, "collect", lambda argv=None: {"collected": True})
    monkeypatch.setattr("twir_mj.studies.reproduce.figures.write_figures", lambda rs, out: [])
    rp.reproduce(tmp_path / "r", ["analytic"], comparator=False)
    assert json.loads((tmp_path / "r" / "provenance.json").read_text()) == {"collected": True}
    assert "No figure was written." in (tmp_path / "r" / "report.md").read_text(encoding="utf-8")


def test_missing_comparator_kind_is_reported(monkeypatch) -> None:
    monkeypatch.setattr(rp, "COMPARATOR_KIND", "no_such_controller")
    scenarios, notes = rp._scenarios(comparator=True)
    assert all(s.controller.kind != "no_such_controller" for s in scenarios)
    assert any("comparator is missing" in n and "no_such_controller" in n for n in notes)


def test_gain_finding() -> None:
    g = rp.gain_finding()
    stated = np.array(g["K_stated"])
    expected = np.array([[-1.414, -3.412, -3.162, -1.906, -0.420, -0.668],
                         [-1.414, -3.412, 3.162, -1.906, -0.420, 0.668]])
    np.testing.assert_allclose(stated, expected, atol=6e-4)  # the stated Q_c, R_c do not give eq. (45)
    assert g["max_abs_diff_stated"] > 1.0
    assert g["max_abs_diff_alt"] <= 1e-3 and g["alt_within_last_digit"]  # the alternative Q does
    assert g["alt_matches_truncated"]  # every printed digit of eq. (45), truncated


@pytest.mark.parametrize(("plants", "workers", "match"), [
    ([], 1, "plants"), (["nowhere"], 1, "nowhere"), (["analytic"], 0, "workers"), (["analytic"], True, "workers"),
])
def test_bad_input_is_a_usage_error(tmp_path, plants, workers, match) -> None:
    with pytest.raises(UsageError, match=match):
        rp.reproduce(tmp_path, plants, workers=workers, comparator=False)
    assert not any(tmp_path.iterdir())  # nothing written


def test_comparator_scenario_is_the_case4_circle_with_hinf_relin() -> None:
    from twir_mj.scenario.schema import load_scenario

    sc = rp.comparator_scenario()
    base = load_scenario(rp.SCENARIO_DIR / rp.COMPARATOR_BASE)
    assert sc.name == COMPARATOR_RUN and sc.controller.kind == rp.COMPARATOR_KIND
    same = {"name", "description", "controller"}
    assert sc.model_dump(exclude=same) == base.model_dump(exclude=same)
