"""check_exact end to end: stored certificates are proved, mutated ones are refused at the right step."""

import copy
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from sos_sim.certificate import load_certificate
from sos_sim.exact import check_exact

ROOT = Path(__file__).resolve().parents[2]
STORED = sorted(p.name for p in (ROOT / "certificates").glob("*.json"))


def stored(name):
    return json.loads((ROOT / "certificates" / name).read_text())


def failed_step(report):
    assert not report.proved
    return report.failure.name, report.failure.detail


def test_every_stored_certificate_is_listed():
    assert {"pvtol.json", "moore_greitzer_stabilised.json", "rc_ladder.json"} <= set(STORED)


@pytest.mark.parametrize("name", STORED)
def test_stored_certificates_are_proved_exactly(name):
    report = check_exact(load_certificate(stored(name)))
    assert report.proved, report.summary()
    names = [s.name for s in report.steps]
    assert [n for n in names if n != "abstractions"][:4] == ["constants", "rebuild", "killing",
                                                             "metric"]
    assert ("abstractions" in names) == bool(stored(name)["sos_identity"]["abstractions"])
    assert any(n.startswith("lmi") for n in names)
    assert "proved exactly" in report.summary()


def test_pvtol_steps_say_what_was_proved():
    report = check_exact(load_certificate(stored("pvtol.json")))
    detail = {s.name: s.detail for s in report.steps}
    assert "2 vertices of u21 (affine)" in detail["vertices"]
    assert "T^-1" in detail["congruence"]
    lmis = [s for s in report.steps if s.name.startswith("lmi")]
    assert len(lmis) == 2 and all("SOS identity exact" in s.detail for s in lmis)


@pytest.fixture(scope="module")
def mg():
    return stored("moore_greitzer_stabilised.json")


def test_eta_far_too_large_is_refused(mg):
    d = copy.deepcopy(mg)
    d["constants"]["eta"] *= 1e3
    step, detail = failed_step(check_exact(load_certificate(d)))
    assert step.startswith("lmi") and "not PSD" in detail


def test_Y_scaled_breaks_the_identity(mg):
    d = copy.deepcopy(mg)
    for t in d["Y"]["terms"]:
        t["coefficients"] = [[10 * c for c in row] for row in t["coefficients"]]
    step, detail = failed_step(check_exact(load_certificate(d)))
    assert step.startswith("lmi")


def test_a_gram_entry_nudged_off_the_identity_is_repaired_or_refused(mg):
    # a tiny nudge is absorbed by the projection: rounding is what it is for
    d = copy.deepcopy(mg)
    d["sos_identity"]["lmis"][0]["gram"]["matrix"][0][0] += 1e-10
    assert check_exact(load_certificate(d)).proved
    # a large one is not: the projected Gram matrix is indefinite
    d = copy.deepcopy(mg)
    G = d["sos_identity"]["lmis"][0]["gram"]["matrix"]
    k = len(G) - 1
    G[0][k] = G[k][0] = G[0][k] + 50.0
    step, detail = failed_step(check_exact(load_certificate(d)))
    assert step.startswith("lmi") and "not PSD" in detail


def test_a_domain_widened_beyond_the_multipliers_is_refused(mg):
    d = copy.deepcopy(mg)
    d["problem"]["domain"]["box"]["x1"] = [-0.5, 0.5]
    step, detail = failed_step(check_exact(load_certificate(d)))
    assert step.startswith("lmi") and "could not be shown to hold on the domain" in detail


def test_without_identity_data_the_check_says_how_to_get_it(mg):
    d = copy.deepcopy(mg)
    del d["sos_identity"]
    step, detail = failed_step(check_exact(load_certificate(d)))
    assert step == "identity data" and "sos-sim certify" in detail


def test_a_grid_certificate_is_not_a_proof(factories):
    step, detail = failed_step(check_exact(load_certificate(factories.pair())))
    assert step == "method" and "grid" in detail


def test_W_not_positive_definite_is_refused(mg):
    d = copy.deepcopy(mg)
    for t in d["W"]["terms"]:
        t["coefficients"] = [[-c for c in row] for row in t["coefficients"]]
    step, detail = failed_step(check_exact(load_certificate(d)))
    assert step == "metric" and "not PSD" in detail


def test_vertex_certificate_with_an_interval_parameter_is_proved(factories):
    # sigma2 has -x2 - 0.1 x2^2 sign(x2): its Jacobian entry -1 - 0.2|x2| is enclosed on the box
    d = factories.pair(dyn2="-x2 - 0.1*x2**2*sign(x2) + u2", box={"x2": [-1.0, 1.0]})
    d["method"]["kind"] = "vertex"
    d["sos_identity"] = {"version": 1, "variables": [], "meaning": {}, "congruence": None,
                         "schur_rows": [], "margin": 0.0,
                         "lmis": [{"label": "M", "vertex": {}, "kind": "psd"}], "metric": []}
    report = check_exact(load_certificate(d))
    assert report.proved, report.summary()
    detail = {s.name: s.detail for s in report.steps}
    assert "df2[0]/dx2 in [-1.2" in detail["interval parameters"]
    assert sum(n.startswith("lmi") for n in detail) == 2  # both end points
    # on a box where the entry's range makes M indefinite the check refuses
    d["problem"]["domain"]["box"]["x2"] = [-60.0, 60.0]
    step, detail = failed_step(check_exact(load_certificate(d)))
    assert step.startswith("lmi") and "not PSD" in detail


def test_the_fractions_backend_proves_the_same(tmp_path):
    """Without python-flint the check falls back to fractions.Fraction (slower, same verdict)."""
    code = ("from sos_sim.exact import check_exact; from sos_sim.exact.rational import BACKEND; "
            "r = check_exact(%r); print(BACKEND, r.proved)"
            % str(ROOT / "certificates" / "moore_greitzer_stabilised.json"))
    env = dict(os.environ, SOS_SIM_EXACT_BACKEND="fractions")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True)
    assert out.stdout.split() == ["fractions", "True"]


def _certified(s1, s2, domain, **kw):
    from sos_sim.similarity import certify

    r = certify(s1, s2, domain, check_points=500, **kw)
    assert r.status == "certified", r.summary()
    return load_certificate(r.certificate())


@pytest.mark.solver
def test_vertices_through_v_squared_are_proved():
    """x1³ in Σ1: M depends on x1 only through x1², checked at x1² = 0.04 and 0.49."""
    from sos_sim.systems import Domain, System

    s1 = System(["x1"], ["u1"], ["-x1 - x1**3 + u1"], ["x1"])
    s2 = System(["x2"], ["u2"], ["-x2 + u2"], ["x2"], driving=[[1]])
    cert = _certified(s1, s2, Domain({"x1": (0.2, 0.7)}), method="vertex")
    assert cert.method["vertices"] == {"x1": ["even", [0.2, 0.7]]}
    report = check_exact(cert)
    assert report.proved, report.summary()
    assert "x1 (through x1^2)" in {s.name: s.detail for s in report.steps}["vertices"]
    # a record dropped: the range of x1² is no longer covered
    d = copy.deepcopy(cert.raw)
    d["sos_identity"]["lmis"] = d["sos_identity"]["lmis"][:1]
    step, detail = failed_step(check_exact(load_certificate(d)))
    assert step == "vertices" and "do not reach both ends" in detail


@pytest.mark.solver
def test_theorem3_route_certificate_is_proved():
    """Route theorem3 (stage 2 re-solved at constants backed off by 0.1%) on a cubic pair."""
    from sos_sim.systems import Domain, System

    s1 = System(["x1"], ["u1"], ["-x1 - x1**3 + u1"], ["x1"])
    s2 = System(["x2"], ["u2"], ["-x2 + u2"], ["x2"], driving=[[1]])
    cert = _certified(s1, s2, Domain({"x1": (-1, 1)}), route="theorem3", vertices=False,
                      minimize="gamma", fixed={"delta": 1.0, "mu": 1.0, "eta": 0.1})
    assert cert.method["route"] == "theorem3"
    report = check_exact(cert)
    assert report.proved, report.summary()


@pytest.mark.parametrize("path, value", [
    (("lmis",), "not a list"),
    (("lmis", 0), 7),
    (("lmis", 0, "gram"), None),
    (("lmis", 0, "gram", "matrix"), [[1.0]]),
    (("lmis", 0, "gram", "basis", "exponents"), [[0, 0, 0]]),
    (("lmis", 0, "matrix", "terms"), [{"exponent": [1], "coefficients": "x"}]),
    (("lmis", 0, "inequalities", 0, "g"), {"shape": [1, 1]}),
    (("variables",), ["nonsense"]),
    (("congruence", "T"), [[1.0, 2.0]]),
    (("schur_rows",), [99]),
])
def test_malformed_identity_data_is_refused_without_a_traceback(mg, path, value):
    d = copy.deepcopy(mg)
    node = d["sos_identity"]
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    report = check_exact(load_certificate(d))
    assert not report.proved and report.failure is not None


def test_a_recorded_abstraction_interval_that_is_too_narrow_is_refused():
    d = stored("rc_ladder.json")
    (rec,) = d["sos_identity"]["abstractions"]
    assert rec["expression"] == "abs(x1)"
    rec["interval"] = [0.0, 1.7]  # |x1| reaches 1.732 on the box
    step, detail = failed_step(check_exact(load_certificate(d)))
    assert step == "abstractions" and "outside the stored interval" in detail


def test_a_negative_margin_cannot_stand_in_for_M(mg):
    d = copy.deepcopy(mg)
    d["sos_identity"]["margin"] = -1.0
    step, detail = failed_step(check_exact(load_certificate(d)))
    assert step == "margin" and "negative" in detail


# --- holes found by review: each of these once got "proved exactly" for a false claim -------
def test_a_congruence_of_the_wrong_size_is_refused(mg):
    d = copy.deepcopy(mg)
    n = 4
    swap = [[1.0 if j == (i + n) % (2 * n) else 0.0 for j in range(2 * n)] for i in range(2 * n)]
    d["sos_identity"]["congruence"]["T"] = swap  # T^-1's top-left n x n block would be 0
    step, detail = failed_step(check_exact(load_certificate(d)))
    assert step == "congruence" and "4 x 4" in detail


def test_vertex_values_for_names_outside_the_box_are_refused():
    d = stored("pvtol.json")
    d["problem"]["domain"]["box"]["th"] = [-3.0, 3.0]
    for rec in d["sos_identity"]["lmis"]:
        rec["vertex"].update({"sin(th)": 0.0, "cos(th)": 1.0})  # M checked at th = 0 only
    step, detail = failed_step(check_exact(load_certificate(d)))
    assert step == "vertices" and "does not bound" in detail


def test_a_multiplier_coefficient_that_is_not_a_double_is_refused(mg):
    d = copy.deepcopy(mg)
    ident = d["sos_identity"]
    rec, nv = ident["lmis"][0], len(ident["variables"])
    g = {"variables": ident["variables"], "shape": [1, 1], "terms": [
        {"exponent": [0] * nv, "coefficients": [[2 ** 60]]},
        {"exponent": [0] * nv, "coefficients": [[-(2 ** 60 + 1)]]}]}  # exactly -1; as doubles 0
    rec["inequalities"].append({"g": g, "basis": {"blocks": [0], "exponents": [[0] * nv]},
                                "gram": [[1.0]]})
    step, detail = failed_step(check_exact(load_certificate(d)))
    assert step.startswith("lmi") and "not exactly a double" in detail


def test_a_sign_jump_in_the_dynamics_is_refused(mg):
    d = copy.deepcopy(mg)
    d["problem"]["sigma1"]["dynamics"][0] += " + 5*sign(x1)"  # trajectories separate at x1 = 0
    step, detail = failed_step(check_exact(load_certificate(d)))
    assert step == "rebuild" and "jump across ['x1']" in detail
