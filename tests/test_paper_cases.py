"""The paper's §4 claims (twir_mj/studies/reproduce/claims.py, `CLAIMS`) on both plants: each claim, measured on the
full runs of the paper's cases, has the outcome the table documents — it holds, or, where the table
names the plant in `fails_on`, it does not (with the table's reason)."""

from __future__ import annotations

from functools import lru_cache

import pytest

from twir_mj.studies.reproduce.claims import CLAIMS, COMPARATOR_RUN, Claim, Limit, Measured, evaluate
from twir_mj.plants.api import PLANTS
from twir_mj.resources import scenarios_dir
from twir_mj.sim.loop import SimResult, simulate


@lru_cache(maxsize=None)
def _comparator_run(plant: str) -> SimResult:
    """The ref. [20] comparator (hinf_relin) on the case-4 circle, once per test process (slow: it
    re-solves its Riccati equation every period)."""
    from twir_mj.studies.reproduce.run import comparator_scenario

    return simulate(comparator_scenario(), plant)


def _runs(run_case, c: Claim, plant: str) -> dict[str, SimResult]:
    """The runs `c` needs on `plant`: conftest's cached paper cases, and the comparator."""
    return {n: _comparator_run(plant) if n == COMPARATOR_RUN else run_case(n, plant) for n in c.runs}


def _param(c: Claim, plant: str):
    marks = [pytest.mark.slow] if COMPARATOR_RUN in c.runs else []
    return pytest.param(c, plant, id=f"{c.key}-{plant}", marks=marks)


@pytest.mark.parametrize(("c", "plant"), [_param(c, p) for c in CLAIMS for p in PLANTS])
def test_claim_has_its_documented_outcome(run_case, c: Claim, plant: str) -> None:
    runs = _runs(run_case, c, plant)
    for name, r in runs.items():
        assert r.status == "completed" and r.t_end == pytest.approx(r.scenario.duration), name
    outcome = evaluate(c, runs)
    expected = c.expected(plant)
    assert outcome.holds is expected, f"{c.key} on {plant}: {outcome.value} (criterion: {c.criterion()})" + (
        "" if expected else f"; documented as failing because {c.why_fails}")


def test_the_table_is_well_formed() -> None:
    """Unique keys; every run named is a shipped scenario or the comparator; known failures name a
    real plant and say why."""
    assert len({c.key for c in CLAIMS}) == len(CLAIMS)
    shipped = {p.stem for p in scenarios_dir().glob("paper_case*.yaml")}
    for c in CLAIMS:
        assert c.limits and c.paper and c.how, c.key
        assert set(c.runs) <= shipped | {COMPARATOR_RUN}, c.key
        assert set(c.fails_on) <= set(PLANTS) and bool(c.fails_on) == bool(c.why_fails), c.key
    with pytest.raises(ValueError, match="go together"):
        Claim("k", "p", (), "h", lambda rs: Measured({}, ""), (), fails_on=("mujoco",))


def test_a_limit_fails_on_an_unmeasured_quantity() -> None:
    """A quantity the run never reached (None, e.g. an estimate that never converged) fails."""
    lim = Limit("t", "<", 0.1, "s", "time")
    assert lim.holds(0.05) and not lim.holds(0.2) and not lim.holds(None)
    assert lim.text() == "time < 0.1 s"
