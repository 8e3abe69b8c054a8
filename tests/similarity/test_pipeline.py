"""certify → verify → (exact) → write: one path for the CLI, save() and sweeps."""

import json

import pytest

from sos_sim import Domain, System, certify
from sos_sim.similarity.pipeline import accept
from sos_sim.verify import VerifyOptions, verify_certificate

FIXED = {"gamma": 1.0, "delta": 1.0, "mu": 1.0, "eta": 0.1}


def _pair():
    s1 = System(["x1"], ["u1"], ["-x1 - x1**3 + u1"], ["x1"])
    s2 = System(["x2"], ["u2"], ["-x2 + u2"], ["x2"], driving=[["1"]])
    return s1, s2, Domain({"x1": (-1, 1), "x2": (-1, 1), "u1": (-1, 1), "u2": (-1, 1)})


@pytest.fixture(scope="module")
def certified():
    s1, s2, dom = _pair()
    res = certify(s1, s2, dom, Y_degree=2, fixed=FIXED)
    assert res.certified and res.verification is not None and res.verification.passed
    return res


@pytest.mark.solver
def test_accept_reuses_certifys_report_at_the_default_options(certified, tmp_path):
    out = accept(certified, tmp_path / "a.json")
    assert out.accepted and out.verification is certified.verification
    assert verify_certificate(out.written).passed
    other = accept(certified, None, verify_options=VerifyOptions(samples=256, seed=3))
    assert other.accepted and other.verification is not certified.verification
    assert other.verification.options["seed"] == 3 and other.written is None


@pytest.mark.solver
def test_a_certificate_the_verifier_rejects_is_never_written(certified, tmp_path):
    bad = certify(*_pair(), Y_degree=2, fixed=FIXED, verify=False)
    assert bad.certified and bad.verification is None
    bad.constants = dict(bad.constants, gamma=1e-6, delta=1e-6)  # too small for this W, Y
    out = accept(bad, tmp_path / "bad.json")
    assert not out.accepted and "independent check FAILED" in out.refused
    assert not (tmp_path / "bad.json").exists()
    with pytest.raises(ValueError, match="independent check FAILED"):
        bad.save(tmp_path / "bad.json")
    assert not (tmp_path / "bad.json").exists()


@pytest.mark.solver
def test_exact_is_part_of_the_same_path(certified, tmp_path):
    out = certified.save(tmp_path / "c.json", exact=True)
    assert out.accepted and out.exact is not None and out.exact.proved
    payload = out.to_dict()
    assert payload["exact"]["proved"] and payload["written"] == str(tmp_path / "c.json")
    assert json.loads((tmp_path / "c.json").read_text())["constants"] == certified.constants


@pytest.mark.solver
def test_certify_answers_certified_only_when_the_verifier_passes(monkeypatch):
    """A verifier that rejects turns certify's answer into solver_failed, with its words."""
    import sos_sim.verify as verify_module

    real = verify_module.verify_certificate

    def strict(cert, options=None, **kw):
        return real(cert, options, rel_tol=-1.0, **kw)  # demands λ_min >= 1: fails

    monkeypatch.setattr(verify_module, "verify_certificate", strict)
    res = certify(*_pair(), Y_degree=2, fixed=FIXED)
    assert res.status == "solver_failed" and "independent verifier rejected" in res.diagnosis
    assert not res.verification.passed
