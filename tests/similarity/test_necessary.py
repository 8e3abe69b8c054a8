"""Theorem 2: Σ1 with zero input must be contracting (eigenvalues, equilibria, SOS search)."""

from __future__ import annotations

import numpy as np
import pytest

from sos_sim.similarity import check_necessary
from sos_sim.systems import Domain, System


def test_hurwitz_lti_holds_with_a_lyapunov_metric():
    A = np.array([[0.0, 1.0], [-2.0, -3.0]])
    s1 = System.from_linear(A, np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]))
    r = check_necessary(s1)
    assert r.holds and r.verdict == "holds" and r.method == "eigenvalues"
    W = r.W11.coefficients.sum(axis=0)
    assert np.allclose(A @ W + W @ A.T, -np.eye(2), atol=1e-10)
    assert np.all(np.linalg.eigvalsh(W) > 0)


def test_unstable_lti_fails():
    r = check_necessary(System(["x1"], ["u1"], ["x1 + u1"], ["x1"]))
    assert r.fails and not r.holds and "unstable" in r.diagnosis
    assert r.eigenvalues[0] == pytest.approx(1.0)


def test_marginal_lti_fails_for_any_constants():
    """The linearised Moore–Greitzer model of case 1: eigenvalues ±i, inputs reach both."""
    s1 = System(["psi", "phi"], ["u1"], ["phi + u1", "-psi + d1"], ["phi"], ["d1"])
    r = check_necessary(s1)
    assert r.fails and "marginally stable" in r.diagnosis
    assert "v*B1" in r.diagnosis and "even without a margin" in r.diagnosis


def test_moore_greitzer_refuted_at_the_origin():
    s1 = System(["psi", "phi"], ["u1"], ["phi + u1", "-psi - 1.5*phi**2 - 0.5*phi**3 + d1"],
                ["phi"], ["d1"])
    dom = Domain(box={"psi": (-1, 1), "phi": (-1, 1)})
    r = check_necessary(s1, dom)
    assert r.fails and r.method == "equilibria"
    assert "equilibrium" in r.diagnosis and "psi = 0" in r.diagnosis
    assert any(np.allclose(e["eigenvalues"].real, 0, atol=1e-12) for e in r.equilibria)


def test_nonlinear_contracting_found_by_sos():
    s1 = System(["x1"], ["u1"], ["-x1 - x1**3 + u1"], ["x1"])
    dom = Domain(box={"x1": (-1, 1)})
    r = check_necessary(s1, dom)
    assert r.holds and r.method == "sos" and r.W11 is not None
    quick = check_necessary(s1, dom, search=False)
    assert quick.verdict == "unknown" and not quick.holds and not quick.fails


def test_unstable_equilibrium_away_from_the_origin():
    """x' = -x + x³ is stable at 0 but has unstable equilibria at ±1."""
    s1 = System(["x1"], ["u1"], ["-x1 + x1**3 + u1"], ["x1"])
    r = check_necessary(s1, Domain(box={"x1": (-2, 2)}))
    assert r.fails and ("x1 = 1" in r.diagnosis or "x1 = -1" in r.diagnosis)
    inside = check_necessary(s1, Domain(box={"x1": (-0.5, 0.5)}))
    assert inside.holds  # contracting on the smaller box (1 - 3x² > 0 there)


def test_no_refutation_and_no_metric_is_unknown():
    s1 = System(["x1"], ["u1"], ["1 + x1**2 + u1"], ["x1"])
    r = check_necessary(s1, Domain(box={"x1": (0.5, 1)}))
    assert r.verdict == "unknown" and "not a proof" in r.diagnosis
