import json

import pytest

from sos_sim import Domain, System, certify
from sos_sim.verify import verify_certificate


@pytest.mark.solver
def test_save_writes_a_certificate_that_verifies(tmp_path):
    s1 = System(["x1"], ["u1"], ["-x1 + u1"], ["x1"])
    s2 = System(["x2"], ["u2"], ["-2*x2 + u2"], ["x2"], driving=[["1"]])
    dom = Domain({"x1": (-1, 1), "x2": (-1, 1), "u1": (-1, 1), "u2": (-1, 1)})
    res = certify(s1, s2, dom, fixed={"gamma": 1.0, "delta": 1.0, "mu": 1.0, "eta": 0.1})
    assert res.certified
    path = tmp_path / "pair.json"
    res.save(path)
    assert json.loads(path.read_text())["format"] == "sos-sim/similarity-certificate"
    assert verify_certificate(path).passed


@pytest.mark.solver
def test_save_refuses_an_uncertified_result(tmp_path):
    s1 = System(["x1"], ["u1"], ["x1 + u1"], ["x1"])
    s2 = System(["x2"], ["u2"], ["-x2 + u2"], ["x2"], driving=[["1"]])
    res = certify(s1, s2, Domain({"x1": (-1, 1), "x2": (-1, 1)}),
                  fixed={"gamma": 1.0, "delta": 1.0, "mu": 1.0, "eta": 0.1})
    with pytest.raises(ValueError, match="not certified"):
        res.save(tmp_path / "never.json")
