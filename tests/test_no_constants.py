"""Held-out pairs with no constants given: sos-sim certify answers the question by itself.

Pairs known to be similar must come back certified (and the written certificate verifies);
an unstable Σ1 must be refused with Theorem 2's diagnosis.
"""

import json
from pathlib import Path

import pytest

from sos_sim.cli import main
from sos_sim.verify import verify_certificate

ROOT = Path(__file__).resolve().parents[1]
PAIRS = {
    "pendulum": (ROOT / "examples" / "pendulum_linearisation.toml").read_text(),
    "moore_greitzer": (ROOT / "examples" / "moore_greitzer_stabilised.toml").read_text()
    .replace('minimize = "gamma"\n', "").replace(
        "fixed = { delta = 1.0, mu = 1.0, eta = 0.1 }\n", ""),
    "contracting_itself": """
[sigma1]
states = ["x1"]
inputs = ["u1"]
dynamics = ["-x1 - x1**3 + u1"]
outputs = ["x1"]
[sigma2]
states = ["x2"]
inputs = ["u2"]
disturbances = ["d2"]
dynamics = ["-x2 - x2**3 + u2 + d2"]
outputs = ["x2"]
driving = [["1"]]
[domain]
box = { x1 = [-1, 1], x2 = [-1, 1] }
""",
}
PAIRS["chain_3_vs_2_no_embedding"] = """
[sigma1]
states = ["x1", "x2", "x3"]
inputs = ["u1"]
dynamics = ["-x1 + x2", "-x2 + x3", "-x3 + u1"]
outputs = ["x1"]
[sigma2]
states = ["z1", "z2"]
inputs = ["u2"]
dynamics = ["-z1 + z2", "-z2 + u2"]
outputs = ["z1"]
driving = [["1", "0"], ["0", "1"]]
[domain]
box = { x1 = [-1, 1], x2 = [-1, 1], x3 = [-1, 1], z1 = [-1, 1], z2 = [-1, 1] }
"""
UNSTABLE = """
[sigma1]
states = ["x1"]
inputs = ["u1"]
dynamics = ["x1 + u1"]
outputs = ["x1"]
[sigma2]
states = ["x2"]
inputs = ["u2"]
dynamics = ["-x2 + u2"]
outputs = ["x2"]
driving = [["1"]]
[domain]
box = { x1 = [-1, 1], x2 = [-1, 1] }
"""


@pytest.mark.solver
@pytest.mark.parametrize("name", sorted(PAIRS))
def test_a_similar_pair_is_certified_with_no_constants(name, tmp_path, capsys):
    assert "fixed" not in PAIRS[name] and "minimize" not in PAIRS[name]
    spec = tmp_path / f"{name}.toml"
    spec.write_text(PAIRS[name])
    cert = tmp_path / f"{name}.json"
    assert main(["certify", str(spec), "-o", str(cert), "--quiet", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["status"] == "certified" and payload["written"] == str(cert)
    assert "at eta = " in payload["summary"].splitlines()[0]
    raw = json.loads(cert.read_text())
    assert raw["method"]["objective"].startswith("minimise ")
    if name.endswith("no_embedding"):  # the claim needs no P; only simulating ud does
        assert "embedding" not in raw["problem"]
    assert verify_certificate(cert).passed


@pytest.mark.solver
def test_an_unstable_sigma1_is_refused_with_theorem_2(tmp_path, capsys):
    spec = tmp_path / "unstable.toml"
    spec.write_text(UNSTABLE)
    assert main(["certify", str(spec), "-o", str(tmp_path / "u.json"), "--quiet"]) == 1
    out = capsys.readouterr().out
    assert "Theorem 2" in out and "not written" in out
    assert not (tmp_path / "u.json").exists()
