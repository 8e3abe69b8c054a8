"""Property: every result ``certify`` calls "certified" passes the independent verifier.

Random small polynomial pairs (a cubic Σ1 against a linear Σ2 driven on its state), random
boxes (some names left unbounded: the proof is then global and the verifier samples them from
the recorded law), random constants and Y degrees.  The verifier runs at a seed and sample
counts other than the ones ``certify`` used, so agreement is not by construction.
"""

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from sos_sim import Domain, System, certify
from sos_sim.verify import verify_certificate

coefficient = st.floats(0.2, 2.0)


@st.composite
def problems(draw):
    a, b = draw(coefficient), draw(st.floats(0.0, 1.0))
    c = draw(st.floats(-0.5, 0.5))
    k = draw(coefficient)
    s1 = System(["x1"], ["u1"], [f"-{a}*x1 - {b}*x1**3 + {c}*x1**2 + u1"], ["x1"])
    s2 = System(["x2"], ["u2"], [f"-{k}*x2 + u2"], ["x2"], driving=[["1"]])
    box = {}
    for name in ("x1", "x2", "u1", "u2"):
        r = draw(st.one_of(st.none(), st.floats(0.1, 2.0)))
        if r is not None:
            box[name] = (-r, r)
    fixed = {"gamma": draw(st.floats(0.1, 10.0)), "delta": draw(st.floats(0.1, 10.0)),
             "mu": draw(st.floats(0.1, 10.0)), "eta": draw(st.floats(0.01, 1.0))}
    return s1, s2, Domain(box), fixed, draw(st.sampled_from([0, 2]))


@pytest.mark.solver
@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(problems())
def test_every_certified_result_passes_the_verifier(problem):
    s1, s2, domain, fixed, y_degree = problem
    result = certify(s1, s2, domain, Y_degree=y_degree, fixed=fixed)
    assert result.status in ("certified", "infeasible", "solver_failed")
    event(result.status)
    if not result.certified:
        return
    assert result.verification.passed
    report = verify_certificate(result.certificate(), samples=2048, random_samples=2048, seed=7)
    assert report.passed, report.summary()
