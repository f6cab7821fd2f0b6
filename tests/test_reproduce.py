"""`twir reproduce` on the analytic plant: the paper's §4 claims hold, the figures and the report are
written, the comparator's absence is reported, and the eq. (45) finding is computed."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest

from twir_mj import reproduce as rp

PAPER_CLAIMS = (
    "estimate_converges_cases_1_2",
    "estimate_converges_case_3",
    "observer_keeps_case1_performance",
    "plain_lqr_fails_case_3",
    "tracking_beats_state_feedback",
    "tracking_errors_converge",
    "smooth_control",
)


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduction")
    # The comparator (hinf_relin, re-linearised every period) takes minutes; it is left out here.
    res = rp.reproduce(out, ["analytic"], jobs=2, comparator=False)
    return out, res


def test_paper_claims_hold_on_the_analytic_plant(reproduction) -> None:
    _, res = reproduction
    claims = {c.key: c for c in res["claims"]}
    for key in PAPER_CLAIMS:
        value, holds = claims[key].results["analytic"]
        assert holds is True, f"{key}: {value}"
    # The comparator was not run: its claims are 'not measured' (None), never a pass.
    for key in ("tracking_beats_ref20_steady_state", "tracking_smoother_than_ref20"):
        assert claims[key].results["analytic"][1] is None


def test_measured_figures_match_the_paper(reproduction) -> None:
    _, res = reproduction
    fig = res["figures"]["analytic"]
    t3 = fig["d_conv_time"]["paper_case3"]
    assert 1.0 <= t3 <= 3.0  # "about 2 seconds"
    assert fig["d_conv_time"]["paper_case1"] < 0.1  # nonzero only briefly
    assert fig["lqr_only_heading_offset"] > 0.1 > 100 * fig["dob_heading_offset"]
    rms = fig["case4_rms"]
    assert rms["x"]["tracking"] < 0.1 * rms["x"]["state_feedback"]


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
    assert report.count("**holds**") >= len(PAPER_CLAIMS)
    assert "comparator was left out" in report
    import re

    claims_table = report.split("## Claims", 1)[1].split("## Runs", 1)[0]
    rows = [ln for ln in claims_table.splitlines() if ln.startswith("|")]
    assert len(rows) >= 2 + len(PAPER_CLAIMS)
    for row in rows:  # claim | measured | analytic: |x| inside a cell must be escaped
        assert len(re.findall(r"(?<!\\)\|", row)) == 4, row
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert {c["key"] for c in results["claims"]} >= set(PAPER_CLAIMS)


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
