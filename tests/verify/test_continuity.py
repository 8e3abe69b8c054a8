"""sign(...) in the dynamics: continuous uses pass, jumps are reported by the verifier."""

import pytest

from sos_sim.certificate import load_certificate
from sos_sim.verify import verify_certificate
from sos_sim.verify.continuity import sign_jumps


@pytest.mark.parametrize("dyn2, jumps", [
    ("-x2 + u2", 0),
    ("-x2 - 0.1*x2**2*sign(x2) + u2", 0),   # C¹ (the RC ladder's nonlinearity)
    ("-x2 - 0.1*x2*sign(x2) + u2", 0),      # -0.1|x2|: continuous
    ("-x2 + 0.1*sign(x2) + u2", 1),
    ("-x2 + 0.1*sign(x2)*u2 + u2", 1),      # a jump wherever u2 != 0
    ("-x2 + 0.1*sign(x2 + u2)*(x2 + u2) + u2", 1),  # compound argument: not checkable
])
def test_sign_jumps_of_the_dynamics(factories, dyn2, jumps):
    cert = load_certificate(factories.pair(dyn2=dyn2, box={"x2": [-1, 1], "u2": [-1, 1]}))
    assert len(sign_jumps(cert)) == jumps


def test_the_verifier_fails_a_certificate_whose_dynamics_jump(factories):
    # the LMI itself holds (d sign = 0 keeps M as for the linear pair); the jump is the failure
    d = factories.pair(dyn2="-x2 + 0.001*sign(x2) + u2", box={"x2": [-1, 1]})
    report = verify_certificate(d, samples=256, random_samples=64)
    assert not report.passed
    assert any("not Lipschitz" in r and "x2 = 0" in r for r in report.reasons)
    assert verify_certificate(factories.pair(box={"x2": [-1, 1]}), samples=256,
                              random_samples=64).passed
