"""The linear model as a control engineer reads it (model.state_space, model.linear_summary): named
states and inputs, eigenvalues of A and of A − BK, the controllability rank — against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from twir_mj.controllers.paper import PAPER_K
from twir_mj.model.equations import linear_ab, linear_summary, state_space
from twir_mj.model.params import PAPER, perturbed
from twir_mj.model.state import INPUT_NAMES, STATE_NAMES, S


@pytest.mark.parametrize("p", [PAPER, perturbed("case3")], ids=["paper", "case3"])
def test_the_open_loop_eigenvalues_are_the_closed_forms(p):
    A, B = linear_ab(p)
    eig = linear_summary(A, B)["eig_A"]
    # x and ψ are pure integrators; ψ̇ decays at a66 = −C d² / (…) alone (yaw decouples)
    assert sum(1 for v in eig if abs(v) < 1e-9) == 2
    assert any(abs(v - A[S.DPSI, S.DPSI]) < 1e-9 for v in eig)
    # the pitch–drive block [[a44, a45], [a54, a55]] with the θ column gives the other three, one unstable
    sub = A[np.ix_([S.THETA, S.DX, S.DTHETA], [S.THETA, S.DX, S.DTHETA])]
    for lam in np.linalg.eigvals(sub):
        assert min(abs(v - lam) for v in eig) < 1e-9
    assert sum(1 for v in eig if v.real > 1e-9) == 1  # the inverted pendulum's one unstable mode


def test_the_robot_is_controllable_and_loses_yaw_with_equal_torques():
    A, B = linear_ab(PAPER)
    assert linear_summary(A, B)["controllability_rank"] == 6
    common = B @ np.array([[1.0], [1.0]])  # τ_L = τ_R: no yaw torque, ψ and ψ̇ cannot be moved
    assert linear_summary(A, common)["controllability_rank"] == 4


def test_the_papers_gain_makes_every_closed_loop_eigenvalue_stable():
    A, B = linear_ab(PAPER)
    s = linear_summary(A, B, PAPER_K)
    assert len(s["eig_closed_loop"]) == 6 and max(v.real for v in s["eig_closed_loop"]) < 0
    np.testing.assert_allclose(sorted(np.linalg.eigvals(A - B @ PAPER_K).real), sorted(v.real for v in s["eig_closed_loop"]))
    assert s["K"] == PAPER_K.tolist() and s["states"] == list(STATE_NAMES) and s["inputs"] == list(INPUT_NAMES)


def test_the_state_space_names_its_states_and_inputs():
    A, B = linear_ab(PAPER)
    sys = state_space(A, B)
    assert sys.state_labels == list(STATE_NAMES) and sys.input_labels == list(INPUT_NAMES)
    np.testing.assert_array_equal(sys.A, A)
    np.testing.assert_array_equal(sys.B, B)
