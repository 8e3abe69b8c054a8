"""The README's quick start must stay true: its main job runs, and the SOS example prints the
known answers."""

import json
import pathlib
import re
import shlex
import shutil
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


def _quick_start_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Quick start\s+```bash\n(.*?)```", text, re.S).group(1)
    return [line for line in block.splitlines() if line.strip()]


def test_quick_start_is_install_then_tests():
    install, tests = _quick_start_commands()
    assert install.startswith("python -m pip install -e '.[test]' && ")
    assert tests == "python -m pytest"


@pytest.mark.solver
def test_quick_start_main_job_writes_a_verified_certificate(tmp_path):
    """The part of the first quick-start command after the install, run in a scratch folder."""
    main_job = _quick_start_commands()[0].split(" && ", 1)[1]
    argv = shlex.split(main_job)
    assert argv[0] == "sos-sim"
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    out = subprocess.run([sys.executable, "-m", "sos_sim.cli", *argv[1:]], cwd=tmp_path,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    written = tmp_path / argv[argv.index("-o") + 1]
    cert = json.loads(written.read_text())
    assert cert["format"] == "sos-sim/similarity-certificate"
    assert "independent check: PASS" in out.stdout
