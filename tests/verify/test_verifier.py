"""The sampling verifier end to end: known-good certificates pass, broken mutations fail."""

import copy
import json
import math

import numpy as np
import pytest

from sos_sim.certificate import CertificateError, load_certificate, write_certificate
from sos_sim.verify import VerificationError, VerifyOptions, verify_certificate

FAST = dict(samples=1024, random_samples=256)


def test_scalar_pair_passes_with_the_hand_computed_margin(factories):
    r = verify_certificate(factories.pair())
    assert r.passed and r.reasons == []
    assert r.min_eig_absolute == pytest.approx(0.94070686, abs=1e-7)
    assert r.scale == pytest.approx(15.0)
    assert r.min_eig_relative == pytest.approx(0.19647385, abs=1e-7)
    assert r.min_eig_W == pytest.approx(0.1)
    assert r.killing_residual == 0.0 and r.constants_positive
    assert r.sampled_names == [] and r.unused_names == ["x1", "x2", "u1", "u2"]
    assert r.points == 1 and r.matrix_size == 6  # M is constant: one point is exact
    assert r.tolerances["rel_tol"] == 1e-9 and r.tolerances["w_min"] == 1e-9
    assert r.summary().startswith("PASS")
    json.dumps(r.to_dict())


@pytest.mark.parametrize("mutation", ["Y x10", "W sign flipped", "eta x1e3", "x1' = +x1",
                                      "gamma < 0"])
def test_mutations_that_break_the_lmi_fail(factories, mutation):
    cert = factories.pair()
    if mutation == "Y x10":
        cert["Y"]["terms"][0]["coefficients"] = [[13.0, -24.0]]
    elif mutation == "W sign flipped":
        cert["W"]["terms"][0]["coefficients"] = [[-5.1, -5.0], [-5.0, -5.1]]
    elif mutation == "eta x1e3":
        cert["constants"]["eta"] = 100.0
    elif mutation == "x1' = +x1":  # Σ1 no longer contracting (Theorem 2)
        cert["problem"]["sigma1"]["dynamics"] = ["x1 + u1"]
    else:
        cert["constants"]["gamma"] = -1.0
    r = verify_certificate(cert)
    assert not r.passed and r.reasons and r.summary().startswith("FAIL")
    if mutation == "W sign flipped":
        assert r.min_eig_W < 0 and any("W is not >=" in s for s in r.reasons)
    if mutation == "gamma < 0":
        assert not r.constants_positive and "constants must be > 0: gamma=-1" in r.reasons[0]
    else:
        assert r.min_eig_relative < -1e-3


def test_mutations_that_keep_the_lmi_pass(factories):
    # eta shrunk by 1e3 makes R^-1 = diag(1, 1/eta) larger: a weaker claim, still certified
    assert verify_certificate(factories.pair(eta=1e-4)).passed
    # a faster Σ2 keeps this certificate valid
    assert verify_certificate(factories.pair(dyn2="-2*x2 + u2")).passed


def test_nonlinear_certificate_and_a_widened_domain(factories):
    r = verify_certificate(factories.nonlinear(), **FAST)
    assert r.passed, r.summary()
    assert r.sampled_names == ["x1", "x2"] and r.points == 1 + 4 + 1024 + 256
    assert r.min_eig_absolute == pytest.approx(0.4262, abs=1e-3)
    assert {abs(r.worst_point["x1"]), abs(r.worst_point["x2"])} == {0.5}  # a corner
    wide = verify_certificate(factories.nonlinear(box={"x1": [-0.7, 0.7], "x2": [-0.7, 0.7]}),
                              **FAST)
    assert not wide.passed and wide.min_eig_relative < -0.05
    assert max(abs(wide.worst_point["x1"]), abs(wide.worst_point["x2"])) == 0.7


def test_a_dynamics_coefficient_changed_fails(factories):
    cert = factories.nonlinear()
    cert["problem"]["sigma1"]["dynamics"] = ["-x1 + 2.5*x1**2 + u1"]
    assert not verify_certificate(cert, **FAST).passed


def test_w_varying_along_ed_fails_the_killing_check(factories):
    cert = factories.pair(box={"x2": [-1, 1], "u2": [-1, 1]})
    cert["W"] = {"variables": ["x2"], "shape": [2, 2], "terms": [
        {"exponent": [0], "coefficients": [[5.1, 5.0], [5.0, 5.1]]},
        {"exponent": [1], "coefficients": [[0.0, 0.0], [0.0, 0.01]]}]}
    r = verify_certificate(cert, **FAST)
    assert not r.passed
    assert r.killing_residual == pytest.approx(0.01)
    assert any("Killing" in s for s in r.reasons)


def test_unbounded_names_are_sampled_from_the_recorded_law(factories):
    """A name the box leaves unbounded is claimed globally: it is drawn from N(0, s²), with s
    from the certificate (1 when absent); this certificate holds only near x2 = 0."""
    cert = factories.nonlinear(box={"x1": [-0.5, 0.5]})
    r = verify_certificate(cert, **FAST)
    assert not r.passed and r.unbounded_names == ["x2"] and "N(0, 1^2)" in r.summary()
    cert["problem"]["domain"]["unbounded"] = {"law": "normal", "scale": 0.1}
    r = verify_certificate(cert, **FAST)
    assert r.passed and "N(0, 0.1^2)" in r.unbounded_law
    r = verify_certificate(factories.nonlinear(box={"x1": [-0.5, 0.5]}), default_bound=0.5,
                           **FAST)
    assert r.passed and r.options["default_bound"] == 0.5 and "[-0.5, 0.5]" in r.unbounded_law
    bad = factories.nonlinear(box={"x1": [-0.5, 0.5]})
    bad["problem"]["domain"]["unbounded"] = {"law": "cauchy", "scale": 1}
    with pytest.raises(CertificateError, match="unbounded.law"):
        verify_certificate(bad, **FAST)


def test_constraints_filter_the_samples(factories):
    cert = factories.nonlinear(box={"x1": [-0.7, 0.7], "x2": [-0.7, 0.7]})
    cert["problem"]["domain"]["constraints"] = ["0.25 - x1**2", "0.25 - x2**2"]
    r = verify_certificate(cert, **FAST)
    assert r.passed and r.rejected > 0 and r.points + r.rejected == 1 + 4 + 1024 + 256
    cert["problem"]["domain"]["constraints"] = ["-1 - x1**2"]
    r = verify_certificate(cert, **FAST)
    assert not r.passed and r.points == 0 and "no sampled point" in r.reasons[0]


def test_non_finite_m_fails(factories):
    cert = factories.nonlinear(box={"x1": [-0.5, 0.5], "x2": [-0.5, 0.5]})
    cert["problem"]["sigma1"]["dynamics"] = ["-x1 + sqrt(x1 + 0.4) + u1"]  # d/dx1 is nan for x1 < -0.4
    r = verify_certificate(cert, **FAST)
    assert not r.passed and r.min_eig_relative == -math.inf
    assert "not finite" in r.reasons[0] and r.worst_point["x1"] <= -0.4


def test_reproducible_and_screening_is_exact(factories):
    cert = load_certificate(factories.trig())
    a = verify_certificate(cert, seed=5, **FAST)
    b = verify_certificate(cert, seed=5, **FAST)
    c = verify_certificate(cert, seed=5, screen=False, **FAST)
    assert a.min_eig_relative == b.min_eig_relative and a.worst_point == b.worst_point
    assert a.min_eig_relative == pytest.approx(c.min_eig_relative, abs=1e-12)
    assert c.options["full_eigvalsh_points"] == c.points
    assert a.options["screened_points"] > 0
    assert a.min_eig_W > 0 and a.worst_point_W  # W varies: its worst point is reported


def test_pass_from_a_file_and_options_object(tmp_path, factories):
    path = write_certificate(factories.nonlinear(), tmp_path / "nl.json")
    r = verify_certificate(path, VerifyOptions(samples=256, random_samples=0, batch_size=100))
    assert r.passed and r.points == 1 + 4 + 256
    with pytest.raises(CertificateError):
        verify_certificate(tmp_path / "missing.json")


def test_a_pvtol_sized_certificate_is_checked_at_its_real_size(factories):
    """W constant 10 x 10, Y in sin/cos th, M 19 x 19: correctness of shapes and speed."""
    rng = np.random.default_rng(0)
    R = rng.standard_normal((10, 10))
    s1 = factories.system(["px1", "pz1", "vx1", "vz1"], ["ax", "az"],
                          ["vx1", "vz1", "-px1 - 1.732*vx1 + ax", "-pz1 - 1.732*vz1 + az"],
                          ["px1", "pz1"])
    s2 = factories.system(["px", "pz", "vx", "vz", "th", "thd"], ["u21", "u22"],
                          ["vx", "vz", "-g*sin(th) - sin(th)*u21/m + d2",
                           "g*cos(th) - g + cos(th)*u21/m", "thd", "u22/J"], ["px", "pz"],
                          disturbances=["d2"], parameters={"m": 0.486, "J": 0.00383, "g": 9.81},
                          driving=[["0", "0"], ["0", "0"], ["-0.25/m", "0"], ["0.968/m", "0"],
                                   ["0", "0"], ["0", "1/J"]])
    Y = {"variables": ["sin(th)", "cos(th)"], "shape": [2, 10], "terms": [
        {"exponent": list(e), "coefficients": rng.standard_normal((2, 10)).tolist()}
        for e in [(0, 0), (1, 0), (0, 1), (1, 1)]]}
    cert = factories.certificate(s1, s2, factories.constant_matrix(R @ R.T + np.eye(10)), Y,
                                 box={"th": [-1.0472, 1.0472], "u21": [-3, 3]},
                                 embedding=np.vstack([np.eye(4), np.zeros((2, 4))]).tolist())
    r = verify_certificate(cert, samples=16384, random_samples=4096)
    assert r.matrix_size == 19 and r.sampled_names == ["th", "u21"]
    assert not r.passed  # random W, Y: no certificate
    mutated = copy.deepcopy(cert)
    mutated["problem"]["domain"]["box"] = {"th": [-1.0472, 1.0472]}
    assert verify_certificate(mutated, **FAST).unbounded_names == ["u21"]


@pytest.mark.parametrize("seed", range(6))
def test_block_screen_agrees_with_a_cholesky_of_the_whole_matrix(seed):
    """The Schur-complement screen over a constant trailing block (R^-1, Q) decides positive
    definiteness exactly as a Cholesky of M does, for stacks on both sides of the boundary."""
    from sos_sim.verify.verifier import _positive_definite

    rng = np.random.default_rng(seed)
    head, tail, count = 20, 40, 16
    size = head + tail
    A = rng.normal(size=(count, size, size))
    M = A @ np.swapaxes(A, 1, 2) / size
    M[:, head:, head:] = M[0, head:, head:]
    lam = np.linalg.eigvalsh(M)[:, 0]
    for shift in (0.5 * lam.min(), 0.5 * (lam.min() + lam.max()), 1.01 * lam.max()):
        S = M - shift * np.eye(size)
        expected = bool((np.linalg.eigvalsh(S)[:, 0] > 0).all())
        assert _positive_definite(S.copy(), head) is expected
        assert _positive_definite(S.copy(), 0) is expected
