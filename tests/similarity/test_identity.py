"""The "sos_identity" field: the SOS identity of a certified sos / vertex result.

Each stored identity is re-assembled here with numpy from its JSON alone (Gram part, inequality
and equality multipliers) and compared with the stored matrix; the stored matrix is in turn
compared with K·M·Kᵀ (Schur-complemented, minus margin·I) of the Theorem 1 matrix M that the
independent verifier rebuilds from the certificate, which checks the congruence, the Schur rows,
the vertex values and what the variables mean.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sos_sim import load_spec
from sos_sim.certificate import load_certificate, read_certificate
from sos_sim.poly import PolynomialMatrix
from sos_sim.similarity import certify, identity
from sos_sim.similarity.identity import poly_json
from sos_sim.systems import Domain, System
from sos_sim.verify import verify_certificate
from sos_sim.verify.theorem1 import Theorem1

pytestmark = pytest.mark.solver

ROOT = Path(__file__).resolve().parents[2]
BOX = Domain(box={"x1": (-1, 1)})


def _spec_result(name: str, **overrides):
    spec = load_spec(ROOT / "examples" / f"{name}.toml")
    return certify(spec.sigma1, spec.sigma2, spec.domain, check_points=200,
                   **(dict(spec.options) | overrides))


@pytest.fixture(scope="module")
def pvtol():
    result = _spec_result("pvtol")
    assert result.status == "certified", result.summary()
    return result


@pytest.fixture(scope="module")
def moore_greitzer():
    result = _spec_result("moore_greitzer_stabilised")
    assert result.status == "certified", result.summary()
    return result


def _pair(dynamics: str = "-x1 - x1**3 + u1"):
    return (System(["x1"], ["u1"], [dynamics], ["x1"]),
            System(["x2"], ["u2"], ["-x2 + u2"], ["x2"], driving=[[1]]))


# ---------------------------------------------------------------- re-assembly from the JSON
def _terms(poly: dict) -> dict[tuple, np.ndarray]:
    out: dict[tuple, np.ndarray] = {}
    for t in poly["terms"]:
        key = tuple(t["exponent"])
        out[key] = out.get(key, 0) + np.asarray(t["coefficients"], dtype=float)
    return out


def _assert_terms_close(got: dict, want: dict, *, rtol: float = 1e-9,
                        atol: float = 1e-12) -> None:
    """Every monomial's coefficient matrix agrees (a monomial missing on one side counts as
    zero there): an explicit element-wise comparison, since pytest.approx does not compare
    dictionaries of arrays / nested lists element by element."""
    bad = []
    for key in sorted(set(got) | set(want)):
        g = np.asarray(got.get(key, 0.0), dtype=float)
        w = np.asarray(want.get(key, 0.0), dtype=float)
        if np.shape(g) != np.shape(w) and g.ndim and w.ndim:
            bad.append(f"{key}: shape {np.shape(g)} != {np.shape(w)}")
        elif not np.allclose(g, w, rtol=rtol, atol=atol):
            bad.append(f"{key}: {g.tolist()} != {w.tolist()}")
    assert not bad, "coefficients differ: " + "; ".join(bad)


def _gram_terms(basis: dict, gram, r: int) -> dict[tuple, np.ndarray]:
    blocks = np.asarray(basis["blocks"], dtype=int)
    exps = np.asarray(basis["exponents"], dtype=int).reshape(blocks.size, -1)
    G = np.asarray(gram, dtype=float).reshape(blocks.size, blocks.size)
    out: dict[tuple, np.ndarray] = {}
    for I in range(blocks.size):
        for J in range(blocks.size):
            key = tuple(exps[I] + exps[J])
            out.setdefault(key, np.zeros((r, r)))[blocks[I], blocks[J]] += G[I, J]
    return out


def _times(scalar: dict, matrix: dict) -> dict[tuple, np.ndarray]:
    out: dict[tuple, np.ndarray] = {}
    for ea, ca in scalar.items():
        for eb, cb in matrix.items():
            key = tuple(np.add(ea, eb))
            out[key] = out.get(key, 0) + ca[0, 0] * cb
    return out


def _add(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = out.get(k, 0) + v
    return out


def _identity_error(record: dict) -> float:
    """max |matrix − (Gram part + Σ g σ + Σ h Λ)| over the largest |coefficient| of matrix."""
    r = record["matrix"]["shape"][0]
    rhs = _gram_terms(record["gram"]["basis"], record["gram"]["matrix"], r)
    for ineq in record["inequalities"]:
        assert ineq["g"]["shape"] == [1, 1]
        sigma = _gram_terms(ineq["basis"], ineq["gram"], r)
        if ineq["gram"]:  # PSD up to the solver's accuracy (interior point: a touch below 0)
            G = np.asarray(ineq["gram"])
            assert np.linalg.eigvalsh(G)[0] > -1e-6 * np.abs(G).max()
        rhs = _add(rhs, _times(_terms(ineq["g"]), sigma))
    for eq in record["equalities"]:
        lam = _terms(eq["multiplier"])
        assert all(np.array_equal(c, c.T) for c in lam.values())
        rhs = _add(rhs, _times(_terms(eq["h"]), lam))
    lhs = _terms(record["matrix"])
    scale = max(np.abs(c).max() for c in lhs.values())
    diff = max(np.abs(lhs.get(k, 0) - rhs.get(k, 0)).max() for k in set(lhs) | set(rhs))
    return float(diff / scale)


def _evaluate(poly: dict, values: dict[str, np.ndarray], count: int) -> np.ndarray:
    """A POLY at ``count`` points: (count, r, c)."""
    out = np.zeros((count, *poly["shape"]))
    for t in poly["terms"]:
        mon = np.ones(count)
        for name, k in zip(poly["variables"], t["exponent"]):
            mon = mon * values[name] ** k
        out += mon[:, None, None] * np.asarray(t["coefficients"])
    return out


def _value_of(text: str, env: dict[str, np.ndarray]) -> np.ndarray:
    """A meaning text of the forms NAME, sin(NAME), cos(NAME) (all this test needs)."""
    hit = re.fullmatch(r"(sin|cos)\((\w+)\)", text)
    if hit:
        return getattr(np, hit[1])(env[hit[2]])
    return env[text]


def _congruence_error(cert: dict, record: dict, count: int = 64, seed: int = 3) -> float:
    """max |K M Kᵀ (Schur, − margin I) − matrix| / max |matrix| at random points, M from the
    certificate by the independent verifier's Theorem 1 assembly, at the record's vertex."""
    ident = cert["sos_identity"]
    model = Theorem1(load_certificate(cert))
    rng = np.random.default_rng(seed)
    env = {name: rng.uniform(-1, 1, count) for name in model.names}
    for name, value in record["vertex"].items():
        env[ident["meaning"][name]] = np.full(count, value)  # vertex of a state or an input
    M, _, _ = model.assemble(env, count)
    sizes = load_certificate(cert).problem.sizes
    n, p, qd = sizes["n"], sizes["p"], sizes["qd"]
    K = np.eye(M.shape[1])
    if ident["congruence"] is not None:
        T, s = np.asarray(ident["congruence"]["T"]), ident["congruence"]["s"]
        K[:n, :n] = np.linalg.inv(T)
        K[n + p:n + p + qd, n + p:n + p + qd] *= s
    Mt = K @ M @ K.T
    gone = ident["schur_rows"]
    keep = [i for i in range(M.shape[1]) if i not in gone]
    S = Mt[:, keep][:, :, keep]
    if gone:
        Mke, Mee = Mt[:, keep][:, :, gone], Mt[:, gone][:, :, gone]
        S = S - Mke @ np.linalg.solve(Mee, np.swapaxes(Mke, 1, 2))
    S = S - ident["margin"] * np.eye(len(keep))
    values = {v: _value_of(ident["meaning"][v], env) for v in ident["variables"]}
    stored = _evaluate(record["matrix"], values, count)
    return float(np.abs(S - stored).max() / np.abs(stored).max())


# ---------------------------------------------------------------- the cases
def test_moore_greitzer_identity_reassembles(moore_greitzer):
    cert = moore_greitzer.certificate()
    ident = cert["sos_identity"]
    assert ident["version"] == 1 and ident["route"] == "theorem1"
    assert ident["variables"] == ["x1", "x2", "z1", "z2"]
    assert ident["meaning"] == {v: v for v in ident["variables"]}
    # γ was minimised, then fixed (backed off) for the interior re-solve: the whole Q block
    # (rows 7, 8 of n 4 + p 1 + qd 2 + w 2) is Schur-eliminated in the stored program
    assert "interior" in moore_greitzer.timings
    assert ident["abstractions"] == [] and ident["schur_rows"] == [7, 8]
    assert ident["full_size"] == 9 and ident["margin"] == 1e-3
    (lmi,) = ident["lmis"]
    assert lmi["label"] == "M" and lmi["vertex"] == {} and lmi["kind"] == "sos"
    assert len(lmi["inequalities"]) == 4 and lmi["equalities"] == []  # the four box bounds
    assert lmi["matrix"]["shape"] == [7, 7]
    assert _identity_error(lmi) < 1e-7
    assert _congruence_error(cert, lmi) < 1e-7
    wrong = cert | {"sos_identity": ident | {"congruence": ident["congruence"] | {"s": 1.0}}}
    assert _congruence_error(wrong, lmi) > 1e-3  # the qd rows really are scaled by s
    assert [m["kind"] for m in ident["metric"]] == ["psd"]  # W constant


def test_pvtol_identity_records_congruence_schur_rows_and_vertices(pvtol):
    cert = pvtol.certificate()
    ident = cert["sos_identity"]
    assert ident["variables"] == ["sin_th", "cos_th"]
    assert ident["meaning"] == {"sin_th": "sin(th)", "cos_th": "cos(th)", "u21": "u21"}
    assert ident["full_size"] == 19  # n 10, p 2, qd 2, w 5
    assert ident["schur_rows"] == [14, 15, 16, 17, 18]  # the whole Q block (γ, δ, μ fixed)
    assert [m["vertex"] for m in ident["lmis"]] == [{"u21": -3.0}, {"u21": 3.0}]
    assert [m["label"] for m in ident["lmis"]] == ["M[u21=-3]", "M[u21=3]"]
    T = np.asarray(ident["congruence"]["T"])
    assert T.shape == (10, 10) and np.allclose(T, T.T) and np.linalg.eigvalsh(T)[0] > 0
    assert ident["congruence"]["s"] > 0
    for lmi in ident["lmis"]:
        assert lmi["kind"] == "sos" and lmi["matrix"]["shape"] == [14, 14]
        (eq,) = lmi["equalities"]  # the circle s² + c² − 1 = 0
        _assert_terms_close(_terms(eq["h"]), {(2, 0): [[1.0]], (0, 2): [[1.0]],
                                              (0, 0): [[-1.0]]})
        assert len(lmi["inequalities"]) == 2  # the arc of th in [-pi/3, pi/3]
        assert _identity_error(lmi) < 1e-7
        assert _congruence_error(cert, lmi) < 1e-7
    assert _congruence_error(cert, ident["lmis"][0] | {"vertex": {"u21": 3.0}}) > 1e-3


def test_pvtol_certificate_reads_and_verifies_with_the_field(pvtol, tmp_path):
    path = tmp_path / "pvtol.json"
    pvtol.save(path)
    cert = read_certificate(path)
    assert cert.raw["sos_identity"] == pvtol.certificate()["sos_identity"]
    report = verify_certificate(path, samples=1024, random_samples=256)
    assert report.passed, report.summary()


def test_vertex_only_records_are_psd_without_gram():
    s1, s2 = _pair()
    result = certify(s1, s2, BOX, method="vertex", check_points=200,
                     fixed={"gamma": 1.0, "delta": 1.0, "mu": 1.0, "eta": 1.0})
    assert result.status == "certified"
    ident = result.certificate()["sos_identity"]
    assert ident["variables"] == [] and ident["meaning"] == {"x1": "x1"}
    assert ident["congruence"] is None and ident["schur_rows"] == [4, 5]
    assert ident["lmis"] == [{"label": "M[x1=0]", "vertex": {"x1": 0.0}, "kind": "psd"},
                             {"label": "M[x1=1]", "vertex": {"x1": 1.0}, "kind": "psd"}]
    assert ident["metric"] == [{"label": "W >= margin I", "vertex": {}, "kind": "psd"}]
    report = verify_certificate(result.certificate(), samples=512, random_samples=128)
    assert report.passed, report.summary()


def test_theorem3_route_records_its_stage_2_program():
    s1, s2 = _pair()
    result = certify(s1, s2, BOX, route="theorem3", check_points=0,
                     fixed={"gamma": 1.0, "delta": 1.0, "mu": 1.0, "eta": 1.0})
    assert result.status == "certified"
    ident = result.certificate()["sos_identity"]
    assert ident["route"] == "theorem3" and ident["full_size"] == 6
    assert [m["vertex"] for m in ident["lmis"]] == [{"x1": 0.0}, {"x1": 1.0}]


def test_abstraction_parameters_are_described():
    s1, s2 = _pair("-x1 - x1*abs(x1) + u1")
    result = certify(s1, s2, BOX, check_points=200)
    assert result.status == "certified"
    ident = result.certificate()["sos_identity"]
    (p,) = ident["abstractions"]
    assert p["expression"] == "abs(x1)" and p["interval"] == [0.0, 1.0]
    assert ident["meaning"] == {p["name"]: "abs(x1)"}
    assert [m["vertex"] for m in ident["lmis"]] == [{p["name"]: 0.0}, {p["name"]: 1.0}]


def test_polynomial_metric_gets_an_sos_record():
    s1, s2 = _pair()
    result = certify(s1, s2, BOX, vertices=False, W_degree=2, check_points=200)
    assert result.status == "certified"
    cert = result.certificate()
    ident = cert["sos_identity"]
    (metric,) = ident["metric"]
    assert metric["kind"] == "sos" and metric["matrix"]["shape"] == [2, 2]
    assert _identity_error(metric) < 1e-7
    (lmi,) = ident["lmis"]
    assert _identity_error(lmi) < 1e-7 and _congruence_error(cert, lmi) < 1e-7


def test_store_identity_false_grid_and_too_large_leave_the_field_out(monkeypatch):
    s1, s2 = _pair()
    off = certify(s1, s2, BOX, method="vertex", check_points=0, store_identity=False)
    assert off.status == "certified" and "sos_identity" not in off.certificate()
    grid = certify(s1, s2, BOX, method="grid", grid=3, check_points=0)
    assert grid.status == "grid_feasible" and "sos_identity" not in grid.certificate()
    monkeypatch.setattr(identity, "MAX_NUMBERS", 10)
    big = certify(s1, s2, BOX, vertices=False, check_points=0)
    assert big.status == "certified" and "sos_identity" not in big.certificate()
    assert any("sos_identity omitted" in n and "10 numbers" in n for n in big.notes)


# ---------------------------------------------------------------- POLY encoding
@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 2), st.integers(0, 2),
                          st.sampled_from([0.0, 1.0, -2.5, 3.25])), min_size=1, max_size=6),
       st.floats(-2, 2), st.floats(-2, 2))
def test_poly_json_merges_equal_monomials_and_drops_zero_terms(terms, a, b):
    exps = np.array([[i, j] for i, j, _ in terms])
    coef = np.array([[[c, 0.0], [0.0, -c]] for _, _, c in terms])
    P = PolynomialMatrix(("x", "y"), exps, coef)
    out = poly_json(P, ["y", "z", "x"])  # reordered, with a variable P does not use
    assert out["variables"] == ["y", "z", "x"] and out["shape"] == [2, 2]
    keys = [tuple(t["exponent"]) for t in out["terms"]]
    assert len(keys) == len(set(keys))
    assert all(np.any(np.asarray(t["coefficients"]) != 0) for t in out["terms"])
    assert all(k[1] == 0 for k in keys)
    expected = sum(c * a ** i * b ** j for i, j, c in terms)
    got = _evaluate(out, {"x": np.array([a]), "y": np.array([b]), "z": np.array([7.0])}, 1)
    assert got[0] == pytest.approx(np.array([[expected, 0], [0, -expected]]), abs=1e-9)
