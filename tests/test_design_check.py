"""The design check (`control.check_design`): a gain designed from weights is held to what the
design means — (A, B) stabilisable, (A, Q^½) detectable, a finite gain, the nominal closed loop
A − BK stable by `CLOSED_LOOP_MARGIN` — never to whether this machine's LAPACK raised.

No test here depends on whether a solver raises: the weights that must be refused are refused by
a property that holds or fails before any solver runs (detectability), or by one that any gain a
solver may return fails (the margin), and the check itself is fed hand-made gains.
"""

from __future__ import annotations

import numpy as np
import pytest

from twir_mj.controllers import baselines
from twir_mj.controllers import paper as control
from twir_mj.controllers.paper import CLOSED_LOOP_MARGIN, DesignError, check_design, designed_gain, lqr_gain
from twir_mj.controllers.registry import controller_spec
from twir_mj.errors import ScenarioError
from twir_mj.model.equations import linear_ab, numeric_jacobian
from twir_mj.model.params import PAPER
from twir_mj.scenario.schema import parse_scenario
from twir_mj.model.state import NU, NX, S

A, B = linear_ab(PAPER)
Q_ALL = np.eye(NX)
LQR_PREFIX = "expected Q, R for which the LQR design stabilises the upright robot ("
HINF_PREFIX = "expected Q, R, gamma for which the H∞ design stabilises the upright robot ("
BASE = {"duration": 0.5, "reference": {"kind": "setpoint", "x": 1.5}}


def slowest(K: np.ndarray) -> float:
    """max Re λ(A − BK) [1/s]."""
    return float(np.max(np.linalg.eigvals(A - B @ K).real))


def lqr_refusal(Q: list[float], R: list[float]) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(BASE | {"controller": {"kind": "lqr_dob", "gain": {"lqr": {"Q": Q, "R": R}}}}, "f.yaml")
    err = info.value
    assert err.key == "controller.gain.lqr" and err.expected.startswith(LQR_PREFIX), str(err)
    assert len(str(err).splitlines()) == 1 and len(str(err)) < 300
    return err


# The check on hand-made gains --------------------------------------------------------------------
def test_the_check_refuses_a_gain_that_leaves_the_closed_loop_unstable() -> None:
    """K = 0 leaves the pitch's unstable mode (λ ≈ +7.9 1/s) where it is: refused by the margin."""
    with pytest.raises(DesignError, match=r"slowest mode at Re λ = 7\.9 1/s, not below −0\.001") as info:
        check_design(A, B, Q_ALL, np.zeros((NU, NX)))
    assert "closed loop A − BK" in info.value.why


def test_the_check_refuses_a_marginal_gain_and_one_just_short_of_the_margin() -> None:
    """A gain that places the slowest mode at Re λ = 0 (the x, ψ modes untouched: eq. 45 with its x
    and ψ columns zeroed), and gains scaled so the slowest mode sits either side of the margin."""
    K = control.PAPER_K.copy()
    K[:, [S.X, S.PSI]] = 0.0
    assert abs(slowest(K)) < 1e-9  # the two integrators left at λ = 0
    with pytest.raises(DesignError, match="slowest mode"):
        check_design(A, B, Q_ALL, K)
    # scale the x and ψ columns until the slowest mode crosses the margin
    def scaled(s: float) -> np.ndarray:
        k = control.PAPER_K.copy()
        k[:, [S.X, S.PSI]] *= s
        return k

    lo, hi = 1e-6, 1.0  # slowest(scaled(lo)) > −margin > slowest(scaled(hi))
    for _ in range(60):
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if slowest(scaled(mid)) > -CLOSED_LOOP_MARGIN else (lo, mid)
    assert slowest(scaled(lo)) > -CLOSED_LOOP_MARGIN > slowest(scaled(hi))
    with pytest.raises(DesignError, match="slowest mode"):
        check_design(A, B, Q_ALL, scaled(lo))
    check_design(A, B, Q_ALL, scaled(hi))  # just inside the margin: accepted


def test_the_check_refuses_a_non_finite_gain_and_no_gain() -> None:
    K = control.PAPER_K.copy()
    K[0, 0] = np.nan
    with pytest.raises(DesignError, match="a non-finite gain"):
        check_design(A, B, Q_ALL, K)
    with pytest.raises(DesignError, match=r"no gain from the solver \(LinAlgError: made up\)"):
        check_design(A, B, Q_ALL, None, np.linalg.LinAlgError("made   up"))


def test_the_check_accepts_the_papers_gain_and_the_shipped_designs() -> None:
    check_design(A, B, Q_ALL, control.PAPER_K)  # eq. (45) stabilises the nominal model (−0.70 1/s)
    K = lqr_gain(A, B, control.PAPER_QC, control.PAPER_RC)
    assert slowest(K) < -1.0  # §4's stated weights: −1.07 1/s, far inside the margin


def test_stabilisability_is_checked_before_any_gain() -> None:
    """With B's ψ̇ row zeroed no torque turns the robot: the heading's mode at λ = 0 is not
    reached, refused whatever gain is given."""
    B_blind = B.copy()
    B_blind[S.DPSI] = 0.0
    with pytest.raises(DesignError, match=r"\(A, B\) not stabilisable: the torques do not reach the mode at λ = 0 \(ψ\)"):
        check_design(A, B_blind, Q_ALL, control.PAPER_K)


@pytest.mark.parametrize(
    "q, mode",
    [
        ([0, 0, 0, 0, 0, 0], "x"),  # nothing weighted: x comes first
        ([1, 0, 0, 0, 0, 0], "ψ"),  # only x weighted: the heading is free
        ([0, 1, 0, 0, 0, 0], "x"),  # only θ: the position is free
        ([1, 1, 0, 1, 1, 1], "ψ"),  # ψ̇ weighted but not ψ: ψ's integrator is free
    ],
)
def test_detectability_is_a_property_of_the_weights_not_of_the_solver(q: list[float], mode: str) -> None:
    """Each Q leaves a mode at λ = 0 unweighted: refused by the PBH test before a solver runs, so
    the same why on every machine (whatever gain any solver returns, the hand-made K of eq. 45
    included)."""
    with pytest.raises(DesignError, match=rf"\(A, Q\^½\) not detectable: Q puts no weight on the mode at λ = 0 \({mode}\)"):
        check_design(A, B, np.diag(q), control.PAPER_K)


def test_designed_gain_turns_any_solver_exception_into_the_properties_error() -> None:
    def raising() -> np.ndarray:
        raise np.linalg.LinAlgError("pencil")

    with pytest.raises(DesignError, match="not detectable"):  # the property first, not the exception
        designed_gain(A, B, np.zeros((NX, NX)), raising)
    with pytest.raises(DesignError, match=r"no gain from the solver \(LinAlgError: pencil\)"):
        designed_gain(A, B, Q_ALL, raising)
    with pytest.raises(DesignError, match="slowest mode"):  # a solver that "succeeds" with K = 0
        designed_gain(A, B, Q_ALL, lambda: np.zeros((NU, NX)))
    K = designed_gain(A, B, Q_ALL, lambda: control.PAPER_K)
    np.testing.assert_array_equal(K, control.PAPER_K)


# The scenario's gains ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "Q, R, why",
    [
        ([0] * 6, [1, 1], "(A, Q^½) not detectable"),
        ([1, 0, 0, 0, 0, 0], [1, 1], "(A, Q^½) not detectable: Q puts no weight on the mode at λ = 0 (ψ)"),
        ([0, 1, 0, 0, 0, 0], [1, 1], "(A, Q^½) not detectable: Q puts no weight on the mode at λ = 0 (x)"),
    ],
    ids=["Q=0", "only-x", "only-theta"],
)
def test_undetectable_weights_are_refused_naming_the_property(Q: list[float], R: list[float], why: str) -> None:
    assert why in lqr_refusal(Q, R).expected


def test_a_huge_R_is_refused_whatever_the_solver_does() -> None:
    """R = 1e12: the design barely moves x and ψ (Re λ ≈ −5e-6 1/s where it is solved); a solver
    that gives up is refused too. Either way the error is the design's, never a traceback."""
    err = lqr_refusal([1] * 6, [1e12, 1e12])
    assert "slowest mode" in err.expected or "no gain from the solver" in err.expected, err.expected


def test_a_tiny_R_gives_a_stabilising_high_gain() -> None:
    """R = 1e-6 (cheap control): accepted, and the gain built is finite and stabilising."""
    sc = parse_scenario(BASE | {"controller": {"kind": "lqr", "gain": {"lqr": {"Q": [1] * 6, "R": [1e-6, 1e-6]}}}})
    K = sc.controller.build(sc.control_period).law.K
    assert np.all(np.isfinite(K)) and np.max(np.abs(K)) > 100 and slowest(K) < -CLOSED_LOOP_MARGIN


def test_the_built_gain_is_the_solvers_gain_unchanged() -> None:
    """The check only refuses: the gain a scenario builds is python-control's, bit for bit."""
    import control as ct

    Q, R = [4, 3, 20, 3.5, 0.001, 0.9], [1, 1]
    sc = parse_scenario(BASE | {"controller": {"kind": "lqr", "gain": {"lqr": {"Q": Q, "R": R}}}})
    expected = np.asarray(ct.lqr(A, B, np.diag(Q), np.diag(R))[0], dtype=float)
    np.testing.assert_array_equal(sc.controller.build(sc.control_period).law.K, expected)


def test_an_explicit_gain_is_not_held_to_the_check() -> None:
    """A given K is an experiment, not a design: K = 0 (no feedback) validates and builds, and the
    run says what happens (the robot falls), instead of an error."""
    zero = [[0.0] * 6, [0.0] * 6]
    sc = parse_scenario(BASE | {"controller": {"kind": "lqr", "gain": {"K": zero}}, "initial_state": {"theta": 0.1}, "duration": 2.0})
    with pytest.raises(DesignError):
        check_design(A, B, Q_ALL, np.array(zero))  # what the check would say of it
    from twir_mj.sim.loop import simulate

    assert simulate(sc, "analytic").status == "fell"


def test_hinf_relin_is_held_to_the_same_check() -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(BASE | {"controller": {"kind": "hinf_relin", "Q": [1, 0, 0, 0, 0, 0]}}, "f.yaml")
    assert info.value.key == "controller" and info.value.expected.startswith(HINF_PREFIX)
    assert "(A, Q^½) not detectable: Q puts no weight on the mode at λ = 0 (ψ)" in info.value.expected
    # the default design passes, and HinfRelin's K0 is hinf_gain's gain unchanged
    spec = controller_spec(kind="hinf_relin")
    K0 = spec.build(1e-3).law.K0
    Aj, Bj = numeric_jacobian(PAPER)
    np.testing.assert_array_equal(K0, baselines.hinf_gain(Aj, Bj, np.diag(spec.Q), np.diag(spec.R), spec.gamma))
    with pytest.raises(DesignError, match="not detectable"):
        baselines.HinfRelin(np.zeros((NX, NX)), np.eye(NU), 5.0)
