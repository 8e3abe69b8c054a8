"""route="theorem3": a contraction metric with rate λ first, then the constants (theory.md,
Theorem 3).  Every certificate found is re-checked by the independent verifier and by the
conftest re-check with the original functions."""

from __future__ import annotations

import numpy as np
import pytest

from sos_sim.similarity import SimilarityError, certify
from sos_sim.similarity.lmi import Congruence
from sos_sim.similarity.theorem3 import DEFAULT_RATE
from sos_sim.systems import Domain, System
from sos_sim.verify import verify_certificate

pytestmark = pytest.mark.solver

BOX = Domain(box={"x1": (-1, 1)})
SUM = {"minimize": "gamma+delta+mu", "fixed": {"eta": 0.1}}


def _proved(independent, s1, s2, domain, r):
    assert r.status == "certified" and r.route == "theorem3", r.summary()
    report = verify_certificate(r.certificate(), default_bound=10.0)  # inputs are unbounded
    assert report.passed, report.summary()
    lam, scale = independent(s1, s2, domain, r)
    assert lam >= -1e-7 * scale, (lam, scale)


def test_theorem3_route_certifies_and_the_verifier_agrees(systems, independent):
    s1, s2 = systems.cubic(), systems.driven()
    r = certify(s1, s2, BOX, route="theorem3", rate=0.2, **SUM)
    _proved(independent, s1, s2, BOX, r)
    record = r.details["theorem3"]
    assert record["rate"] == 0.2 and record["stage1"]["status"] == "optimal"
    assert record["scale"] > 0 and record["stage1"]["kappa"] >= 1 - 1e-6
    assert "route theorem3 with rate 0.2" in r.summary()
    method = r.certificate()["method"]
    assert method["route"] == "theorem3" and method["rate"] == 0.2
    assert any("stage 1 found a contraction metric" in n for n in r.notes)
    assert r.timings["stage1"] > 0 and r.timings["stage2"] > 0


def test_default_rate_is_recorded(systems):
    r = certify(systems.cubic(), systems.driven(), BOX, route="theorem3", check_points=0, **SUM)
    assert r.details["theorem3"]["rate"] == DEFAULT_RATE
    assert any("rate was not given" in n for n in r.notes)


def test_polynomial_metric_given_congruence_and_grid(systems, independent):
    """W quadratic in x1 (SOS bounds I ⪯ W ⪯ κI), a given congruence (stage 2 maps the fixed
    W, Y into its coordinates), and the grid builder (not a proof)."""
    s1, s2 = systems.cubic(), systems.driven()
    poly = certify(s1, s2, BOX, route="theorem3", W_degree=2, W_variables=["x1"],
                   vertices=False, **SUM)
    _proved(independent, s1, s2, BOX, poly)
    assert poly.W.variables == ("x1",)
    cong = certify(s1, s2, BOX, route="theorem3",
                   conditioning=Congruence(np.array([[2.0, 0.3], [0.0, 0.5]]), s=0.5), **SUM)
    _proved(independent, s1, s2, BOX, cong)
    grid = certify(s1, s2, BOX, route="theorem3", method="grid", grid=5, **SUM)
    assert grid.status == "grid_feasible" and grid.route == "theorem3"


def test_unstable_sigma1_is_refused(systems):
    unstable = System(["x1"], ["u1"], ["x1 + u1"], ["x1"])
    r = certify(unstable, systems.driven(), route="theorem3", **SUM)
    assert r.status == "infeasible" and r.necessary.fails and "Theorem 2" in r.diagnosis
    assert r.route == "theorem3" and "stage1" not in r.details["theorem3"]  # before stage 1
    r = certify(unstable, systems.driven(), route="theorem3", precheck=False, **SUM)
    assert r.status == "infeasible" and "Stage 1 of the Theorem 3 route" in r.diagnosis
    assert r.route == "theorem3" and r.necessary.fails


def test_too_large_rate_makes_stage_1_infeasible(systems):
    """x1' = -x1 + u1 contracts at rate at most 1: λ = 5 is out of reach, λ = 0.5 is not."""
    s1, s2 = systems.linear("1"), System(["x2"], ["u2"], ["-x2 + u2"], ["x2"], driving=[[1]])
    r = certify(s1, s2, route="theorem3", rate=5.0, **SUM)
    assert r.status == "infeasible" and r.W is None
    assert r.details["theorem3"]["stage1"]["status"] == "infeasible"
    assert "Stage 1 of the Theorem 3 route" in r.diagnosis and "rate 5" in r.diagnosis
    assert "spectral abscissa" in r.diagnosis and "a smaller rate" in r.diagnosis
    ok = certify(s1, s2, route="theorem3", rate=0.5, **SUM)
    assert ok.status == "certified"


def test_stage_2_failure_names_stage_2(systems):
    r = certify(systems.cubic(), systems.driven(), BOX, route="theorem3", check_points=0,
                fixed={"gamma": 0.01, "delta": 0.01, "mu": 0.01, "eta": 0.1})
    assert r.status in ("infeasible", "solver_failed")
    assert r.details["theorem3"]["stage1"]["status"] == "optimal"
    assert r.diagnosis.startswith("Stage 2 of the Theorem 3 route")
    assert "route='theorem1'" in r.diagnosis


def test_route_constants_are_never_below_the_direct_optimum(systems):
    """Stage 2 searches W = t·W₁, Y = t·Y₁ inside the direct program's feasible set (same
    margin, vertices and coordinates: conditioning 'none'), so its optimum cannot be lower."""
    s1, s2 = systems.cubic(), systems.driven()
    kw = dict(conditioning="none", search="direct", check_points=0, **SUM)
    direct = certify(s1, s2, BOX, **kw)
    route = certify(s1, s2, BOX, route="theorem3", rate=0.2, **kw)
    assert direct.status == route.status == "certified"
    total = {r.route: sum(r.constants[k] for k in ("gamma", "delta", "mu"))
             for r in (direct, route)}
    assert total["theorem3"] >= total["theorem1"] * (1 - 1e-6), total


@pytest.mark.parametrize("kw, match", [
    ({"route": "theorem2"}, "route must be one of"),
    ({"rate": 0.1}, "does not use it"),
    ({"route": "theorem3", "rate": 0.0}, "finite number > 0"),
    ({"route": "theorem3", "rate": float("nan")}, "finite number > 0"),
    ({"route": "theorem3", "rate": True}, "finite number > 0"),
])
def test_route_and_rate_are_validated(systems, kw, match):
    with pytest.raises(SimilarityError, match=match):
        certify(systems.cubic(), systems.driven(), BOX, **kw)
