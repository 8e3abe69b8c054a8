"""The shipped example specs, certified end to end as a user runs them.

Each certificate found is re-checked twice: by certify's own sampled check with the original
(unlifted) functions at 10⁴ random domain points (2,000 for the 211 × 211 ladder, whose stored
certificate the verifier re-checks at 40,963 points in test_stored_certificates), and by the
independent verifier.
"""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path

import pytest

from sos_sim import certify, load_spec
from sos_sim.spec import parse_spec
from sos_sim.verify import verify_certificate

pytestmark = pytest.mark.solver

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def _certify(spec, check_points=10_000, **overrides):
    options = dict(spec.options) | overrides
    return certify(spec.sigma1, spec.sigma2, spec.domain, check_points=check_points, **options)


def _assert_certified(result, points=10_000):
    assert result.status == "certified", result.summary()
    assert result.check.n_points == points and result.check.passed
    report = verify_certificate(result.certificate(), samples=4096, random_samples=1024)
    assert report.passed, report.summary()
    return report


def test_pvtol_is_certified_with_the_papers_constants():
    result = _certify(load_spec(EXAMPLES / "pvtol.toml"))
    _assert_certified(result)
    assert result.constants == pytest.approx({"gamma": 1e-3, "delta": 1e-2, "mu": 1e-2,
                                              "eta": 1e-5})
    assert result.method == "sos" and result.sos.solver == "CLARABEL"


def test_moore_greitzer_case_1_is_refused_by_theorem_2():
    result = _certify(load_spec(EXAMPLES / "moore_greitzer.toml"))
    assert result.status == "infeasible"
    assert result.necessary is not None and result.necessary.fails
    assert "Theorem 2" in result.diagnosis


def test_moore_greitzer_contracting_variant_is_certified():
    result = _certify(load_spec(EXAMPLES / "moore_greitzer_stabilised.toml"))
    _assert_certified(result)
    assert 0.3 < result.constants["gamma"] < 0.6  # the stored certificate has 0.454


def test_rc_ladder_n100_is_certified_by_scs_on_the_partial_schur_form():
    result = _certify(load_spec(EXAMPLES / "rc_ladder.toml"), check_points=2000)
    _assert_certified(result, points=2000)
    d = result.details
    assert result.method == "vertex" and d["n_lmis"] == 2
    assert d["full_size"] == 211 and d["lmi_size"] == 109 and d["schur"] == "full"
    assert result.sos.solver == "SCS"  # solver="auto": constant LMIs above SCS_BLOCK
    assert any("solver 'auto' chose 'scs'" in n for n in result.notes)


def test_small_rc_ladder_minimises_gamma_with_a_partial_schur_complement():
    sys.path.insert(0, str(ROOT / "scripts"))
    from build_rc_ladder import spec_text

    spec = parse_spec(tomllib.loads(spec_text(10, 4)), where="rc ladder n=10")
    result = _certify(spec, fixed={"delta": 1.0, "mu": 1.0, "eta": 0.1}, minimize="gamma",
                      interior=0)  # the optimum's own program (the re-solve fixes γ)
    _assert_certified(result)
    d = result.details
    assert d["schur"] == "partial" and d["full_size"] == 14 + 1 + 4 + 2 + 10
    assert d["lmi_size"] == 14 + 1 + 4 + 2  # the μ I block of the disturbances is gone
    assert result.sos.solver == "CLARABEL"
