"""Exit codes and outputs of the sos-sim command line (0 yes, 1 no, 2 unusable input)."""

import json
import logging
import pathlib
import re
import subprocess
import sys

import pytest

from sos_sim import __version__
from sos_sim.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[1]

SCALAR_SPEC = """
[sigma1]
states = ["x1"]
inputs = ["u1"]
dynamics = ["-x1 + u1"]
outputs = ["x1"]

[sigma2]
states = ["x2"]
inputs = ["u2"]
dynamics = ["-2*x2 + u2"]
outputs = ["x2"]
driving = [["1"]]

[domain]
box = { x1 = [-1, 1], x2 = [-1, 1], u1 = [-1, 1], u2 = [-1, 1] }

[certify]
method = "sos"
fixed = { gamma = 1.0, delta = 1.0, mu = 1.0, eta = 0.1 }
"""


def test_version_flag(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"sos-sim {__version__}"


def test_console_script_runs_as_module():
    out = subprocess.run([sys.executable, "-m", "sos_sim.cli", "--version"], capture_output=True, text=True)
    assert out.returncode == 0 and __version__ in out.stdout


def test_help_shows_an_example(capsys):
    with pytest.raises(SystemExit):
        main(["certify", "--help"])
    assert "sos-sim certify" in capsys.readouterr().out


@pytest.mark.solver
def test_check_reports_the_moore_greitzer_diagnosis(capsys):
    code = main(["check", str(ROOT / "examples" / "moore_greitzer.toml")])
    out = capsys.readouterr().out
    assert code == 1
    assert "imaginary axis" in out and "infeasible" in out


def test_unreadable_spec_is_exit_2(tmp_path, capsys):
    assert main(["check", str(tmp_path / "missing.toml")]) == 2
    bad = tmp_path / "bad.toml"
    bad.write_text(SCALAR_SPEC.replace("-x1 + u1", "__import__('os').system('ls')"))
    assert main(["check", str(bad)]) == 2
    assert "error" in capsys.readouterr().err


@pytest.mark.solver
def test_certify_verify_inspect_round_trip(tmp_path, capsys):
    spec = tmp_path / "pair.toml"
    spec.write_text(SCALAR_SPEC)
    cert = tmp_path / "pair.json"
    assert main(["certify", str(spec), "-o", str(cert)]) == 0
    assert cert.exists()
    capsys.readouterr()
    assert main(["verify", str(cert), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["summary"]["pass"] == 1
    assert main(["inspect", str(cert)]) == 0
    assert "constants" in capsys.readouterr().out

    broken = json.loads(cert.read_text())
    broken["constants"]["eta"] *= 1e3  # a much larger penalty on ud breaks the LMI
    bad = tmp_path / "broken.json"
    bad.write_text(json.dumps(broken))
    garbage = tmp_path / "garbage.json"
    garbage.write_text('{"format": ')
    assert main(["verify", str(cert), str(bad)]) == 1
    assert main(["verify", str(cert), str(garbage)]) == 2
    text = capsys.readouterr().out
    assert "1 passed, 1 failed, 0 unreadable" in text and "1 passed, 0 failed, 1 unreadable" in text


def test_verify_exact_proves_stored_certificates_and_refuses_a_mutant(tmp_path, capsys):
    good = ROOT / "certificates" / "moore_greitzer_stabilised.json"
    assert main(["verify", "--exact", "--samples", "256", str(good)]) == 0
    out = capsys.readouterr().out
    assert "proved exactly" in out and "exact: 1 proved, 0 not proved" in out
    mutant = json.loads(good.read_text())
    for t in mutant["Y"]["terms"]:  # the sampling verifier rejects it too; exact says where
        t["coefficients"] = [[10 * c for c in row] for row in t["coefficients"]]
    bad = tmp_path / "mutant.json"
    bad.write_text(json.dumps(mutant))
    assert main(["verify", "--exact", "--samples", "256", "--json", str(good), str(bad)]) == 1
    rows = json.loads(capsys.readouterr().out)["certificates"]
    assert [r["exact"]["proved"] for r in rows] == [True, False]
    failed = [s for s in rows[1]["exact"]["steps"] if not s["passed"]]
    assert failed and failed[0]["name"].startswith("lmi")


@pytest.mark.solver
def test_certify_exact_writes_only_proved_certificates(tmp_path, capsys):
    spec = tmp_path / "pair.toml"
    spec.write_text(SCALAR_SPEC)
    cert = tmp_path / "pair.json"
    assert main(["certify", str(spec), "-o", str(cert), "--exact", "--quiet"]) == 0
    assert "exact re-check: proved exactly" in capsys.readouterr().out
    assert main(["inspect", str(cert)]) == 0
    assert "sos_identity: " in capsys.readouterr().out


@pytest.mark.solver
def test_certify_exact_refuses_an_optimum_that_does_not_round(tmp_path, capsys):
    # interior = 0 keeps the optimum of gamma, whose Gram matrix is singular (measured: the
    # projected Gram matrix then has a negative pivot of about -1e-8)
    text = (ROOT / "examples" / "moore_greitzer_stabilised.toml").read_text()
    spec = tmp_path / "mg.toml"
    spec.write_text(text.replace("margin = 1e-3", "margin = 1e-3\ninterior = 0"))
    cert = tmp_path / "mg.json"
    assert main(["certify", str(spec), "-o", str(cert), "--exact", "--quiet"]) == 1
    assert "exact re-check FAILED, certificate not written" in capsys.readouterr().out
    assert not cert.exists()


def test_verify_exact_without_identity_data_fails_with_advice(tmp_path, capsys):
    data = json.loads((ROOT / "certificates" / "pvtol.json").read_text())
    del data["sos_identity"]
    path = tmp_path / "old.json"
    path.write_text(json.dumps(data))
    assert main(["verify", "--samples", "256", str(path)]) == 0  # sampling alone still passes
    assert main(["verify", "--exact", "--samples", "256", str(path)]) == 1
    assert "no sos_identity field" in capsys.readouterr().out
    assert main(["inspect", str(path)]) == 0
    assert "sos_identity: none" in capsys.readouterr().out


@pytest.mark.solver
def test_certify_refuses_an_infeasible_pair(tmp_path):
    spec = tmp_path / "unstable.toml"
    spec.write_text(SCALAR_SPEC.replace("-x1 + u1", "x1 + u1"))
    cert = tmp_path / "never.json"
    assert main(["certify", str(spec), "-o", str(cert)]) == 1
    assert not cert.exists()


CUBIC_SPEC = SCALAR_SPEC.replace("-x1 + u1", "-x1 - x1**3 + u1")
PROGRESS = re.compile(r"^\[\s*\d+\.\d+s\] ", re.M)


@pytest.mark.solver
def test_certify_shows_progress_on_stderr_only(tmp_path, capsys):
    spec = tmp_path / "pair.toml"
    spec.write_text(SCALAR_SPEC)
    assert main(["certify", str(spec), "-o", str(tmp_path / "c.json"), "--json"]) == 0
    out, err = capsys.readouterr()
    payload = json.loads(out)  # stdout is the JSON document alone
    assert payload["status"] == "certified" and not PROGRESS.search(out)
    lines = [line for line in err.splitlines() if PROGRESS.match(line)]
    text = "\n".join(lines)
    for stage in ("certifying", "composite:", "Theorem 2 precheck", "polynomial data:",
                  "built Theorem 1", "solve Theorem 1 (vertex) with clarabel",
                  "solve Theorem 1 (vertex): optimal", "sampled check:", "done: certified",
                  "independent check: passed"):
        assert stage in text, (stage, text)
    assert re.search(r"optimal \(CLARABEL: \w+\) in \d+\.\d+ s", text)
    assert logging.getLogger("sos_sim").handlers == []  # the handler is removed afterwards


@pytest.mark.solver
def test_grid_progress_and_quiet(tmp_path, capsys):
    spec = tmp_path / "cubic.toml"
    spec.write_text(CUBIC_SPEC.replace('method = "sos"', 'method = "grid"'))
    assert main(["certify", str(spec), "-o", str(tmp_path / "g.json")]) == 1  # not a proof
    out, err = capsys.readouterr()
    assert "NOT A PROOF" in out and not PROGRESS.search(out)
    points = re.findall(r"grid point (\d+)/(\d+)", err)
    assert points and points[-1][0] == points[-1][1] == "7"
    assert "grid: 7 point(s) over x1 (7)" in err and "done: grid_feasible" in err
    assert main(["certify", str(spec), "-o", str(tmp_path / "g.json"), "--quiet"]) == 1
    out, err = capsys.readouterr()
    assert "NOT A PROOF" in out and err == ""


@pytest.mark.solver
def test_certify_route_theorem3_from_the_command_line(tmp_path, capsys):
    spec = tmp_path / "cubic.toml"
    spec.write_text(CUBIC_SPEC.replace(
        "fixed = { gamma = 1.0, delta = 1.0, mu = 1.0, eta = 0.1 }",
        'minimize = "gamma+delta+mu"\nfixed = { eta = 0.1 }\nroute = "theorem3"'))
    cert = tmp_path / "t3.json"
    assert main(["certify", str(spec), "-o", str(cert), "--rate", "0.2"]) == 0
    out, err = capsys.readouterr()
    assert "route theorem3 with rate 0.2" in out
    assert "Theorem 3 route, stage 1" in err and "stage 1: optimal" in err
    method = json.loads(cert.read_text())["method"]
    assert method["route"] == "theorem3" and method["rate"] == 0.2
    assert main(["certify", str(spec), "-o", str(cert), "--rate", "-1"]) == 2
    assert "rate must be a finite number > 0" in capsys.readouterr().err


def test_simulate_stops_a_run_at_its_wall_clock_limit_and_says_so(capsys):
    cert = ROOT / "certificates" / "moore_greitzer_stabilised.json"
    assert main(["simulate", str(cert), "--t-final", "1e5", "--u1", "sin(t)",
                 "--max-seconds", "0.2"]) == 0
    out = capsys.readouterr().out
    assert "STOPPED EARLY" in out and "wall-clock limit of 0.2 s" in out
