"""The README's quick-start example must run and print the known answers."""

import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.mark.solver
def test_sos_basics_prints_known_answers():
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "sos_basics.py")], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    text = out.stdout
    bound = float(re.search(r"1\. lower bound of .*?: (-?[0-9.]+)", text).group(1))
    assert abs(bound + 1.25) < 1e-5
    assert "status infeasible" in text.splitlines()[2]
    interval = float(re.search(r"4\. min of .*?: (-?[0-9.]+)", text).group(1))
    assert abs(interval - 1.0) < 1e-5
    circle = float(re.search(r"5\. min of .*?: (-?[0-9.]+)", text).group(1))
    assert abs(circle + 2**0.5) < 1e-5
