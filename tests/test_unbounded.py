"""One rule for names the box leaves unbounded, in certify, verify, exact and sweep.

The SOS proof covers such names globally; every checker samples them from the law that the
certificate records (problem.domain.unbounded, N(0, 1)), and says so.
"""

import json
from pathlib import Path

import pytest

from sos_sim.cli import main

SPEC = Path(__file__).resolve().parents[1] / "examples" / "cubic_global.toml"


@pytest.mark.solver
def test_an_unbounded_spec_certifies_verifies_exactly_and_sweeps(tmp_path, capsys):
    cert = tmp_path / "g.json"
    assert main(["certify", str(SPEC), "-o", str(cert), "--quiet", "--exact"]) == 0
    raw = json.loads(cert.read_text())
    assert raw["problem"]["domain"]["box"] == {}
    assert raw["problem"]["domain"]["unbounded"] == {"law": "normal", "scale": 1.0}
    capsys.readouterr()
    assert main(["verify", "--exact", str(cert)]) == 0
    out = capsys.readouterr().out
    assert "sampled from N(0, 1^2)" in out and "proved exactly" in out
    sweep = tmp_path / "sweep"
    assert main(["sweep", str(SPEC), "--eta", "0.01:0.1:2", "-o", str(sweep), "--quiet",
                 "--exact"]) == 0
    rows = json.loads((sweep / "summary.json").read_text())["points"]
    assert [r["status"] for r in rows] == ["certified", "certified"]
    assert main(["verify", *map(str, sorted(sweep.glob("*=*.json")))]) == 0
