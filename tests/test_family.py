"""Families of certificates: sweeps over spec parameters and eta, reruns, batch verification."""

import csv
import json
import pathlib

import pytest

import sos_sim.similarity
from sos_sim.cli import main, parse_range, InputError
from sos_sim.family import FamilyError, certify_family, grid_points, point_data, point_name
from sos_sim.verify import verify_certificate

# x1' = -a x1 + u1 against x2' = -2 x2 + u2 driven by ud: contracting for a > 0, and for a < 0
# Theorem 2's pre-check refuses (sigma1 expands), which gives a failing point cheaply.
SPEC = """
[sigma1]
states = ["x1"]
inputs = ["u1"]
parameters = { a = 1.0 }
dynamics = ["-a*x1 + u1"]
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
minimize = "gamma"
fixed = { delta = 1.0, mu = 1.0, eta = 0.1 }
"""

GRID = {"a": [0.5, 2.0], "eta": [0.001, 0.1]}


@pytest.fixture
def spec(tmp_path):
    path = tmp_path / "lin.toml"
    path.write_text(SPEC)
    return path


@pytest.fixture
def count_certify(monkeypatch):
    """Count the calls of certify made in this process (jobs=1 runs points in-process)."""
    calls = []
    real = sos_sim.similarity.certify

    def counting(*args, **kwargs):
        calls.append(kwargs.get("fixed"))
        return real(*args, **kwargs)

    monkeypatch.setattr(sos_sim.similarity, "certify", counting)
    return calls


def test_grid_is_the_cartesian_product_with_stable_names():
    points = grid_points({"a": [1, 2], "eta": [0.1, 0.2, 0.3]})
    assert len(points) == 6 and points[0] == {"a": 1.0, "eta": 0.1} and points[-1] == {"a": 2.0, "eta": 0.3}
    assert point_name({"a": 0.1 + 0.2, "eta": 1e-5}) == "a=0.3_eta=1e-05.json"
    with pytest.raises(FamilyError, match="non-empty list"):
        grid_points({"a": []})
    with pytest.raises(FamilyError, match="not a finite number"):
        grid_points({"a": [float("nan")]})


def test_point_substitutes_parameters_and_eta_and_rejects_unknown_names():
    import tomllib

    data = tomllib.loads(SPEC)
    out = point_data(data, {"a": 3.0, "eta": 0.5})
    assert out["sigma1"]["parameters"] == {"a": 3.0}
    assert out["certify"]["fixed"] == {"delta": 1.0, "mu": 1.0, "eta": 0.5}
    assert data["sigma1"]["parameters"] == {"a": 1.0}  # the input is not modified
    with pytest.raises(FamilyError, match="cannot sweep 'b'.*declared: \\['a'\\]"):
        point_data(data, {"b": 1.0})


@pytest.mark.solver
def test_sweep_writes_certificates_and_summaries_then_rerun_skips(spec, tmp_path, count_certify):
    out = tmp_path / "fam"
    rows = certify_family(spec, GRID, out)
    assert [r["status"] for r in rows] == ["certified"] * 4
    assert len(count_certify) == 4
    assert [(r["a"], r["eta"]) for r in rows] == [(0.5, 0.001), (0.5, 0.1), (2.0, 0.001), (2.0, 0.1)]
    for r in rows:
        cert = out / r["file"]
        assert r["file"] == point_name({"a": r["a"], "eta": r["eta"]}) and not r["reused"]
        raw = json.loads(cert.read_text())
        assert raw["problem"]["sigma1"]["parameters"] == {"a": r["a"]}
        assert raw["constants"]["eta"] == r["eta"] == r["eta"]
        assert verify_certificate(cert).passed
    with open(out / "summary.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    assert list(table[0]) == ["a", "eta", "status", "gamma", "delta", "mu", "seconds", "file",
                              "reused", "error"]
    assert [float(t["gamma"]) for t in table] == [r["gamma"] for r in rows]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["parameters"] == ["a", "eta"]
    assert [p["file"] for p in summary["points"]] == [r["file"] for r in rows]

    again = certify_family(spec, GRID, out)
    assert len(count_certify) == 4  # nothing re-solved
    assert all(r["reused"] and r["status"] == "certified" for r in again)
    assert [r["gamma"] for r in again] == [r["gamma"] for r in rows]


@pytest.mark.solver
def test_corrupted_or_foreign_certificate_is_redone(spec, tmp_path, count_certify):
    out = tmp_path / "fam"
    rows = certify_family(spec, GRID, out)
    (out / rows[0]["file"]).write_text("{ not json")
    # a valid certificate of another point under this point's name must not be taken for it
    (out / rows[3]["file"]).write_text((out / rows[2]["file"]).read_text())
    count_certify.clear()
    again = certify_family(spec, GRID, out)
    assert [r["reused"] for r in again] == [False, True, True, False]
    assert count_certify == [{"delta": 1.0, "mu": 1.0, "eta": 0.001}, {"delta": 1.0, "mu": 1.0, "eta": 0.1}]
    assert verify_certificate(out / rows[0]["file"]).passed
    assert json.loads((out / rows[3]["file"]).read_text())["constants"]["eta"] == 0.1


@pytest.mark.solver
def test_interrupted_run_keeps_what_finished(spec, tmp_path):
    out = tmp_path / "fam"

    def stop_after_two(row, done, total):
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        certify_family(spec, GRID, out, progress=stop_after_two)
    summary = json.loads((out / "summary.json").read_text())
    assert [p["status"] for p in summary["points"]] == ["certified", "certified"]
    assert sorted(p.name for p in out.glob("a=*.json")) == sorted(p["file"] for p in summary["points"])


@pytest.mark.solver
def test_two_workers_give_the_same_table(spec, tmp_path):
    one = certify_family(spec, {"a": [0.5, 2.0]}, tmp_path / "one")
    two = certify_family(spec, {"a": [0.5, 2.0]}, tmp_path / "two", jobs=2)
    keep = ("a", "status", "gamma", "file")
    assert [{k: r[k] for k in keep} for r in two] == [{k: r[k] for k in keep} for r in one]
    for r in two:
        assert verify_certificate(tmp_path / "two" / r["file"]).passed


@pytest.mark.parametrize("text, message", [
    ("a=0.5:2", "expected NAME=lo:hi:count"),
    ("0.5:2:3", "expected NAME=lo:hi:count"),
    ("a=0.5:x:3", "expected NAME=lo:hi:count"),
    ("a=0.5:2:0", "count >= 1"),
    ("a=1:1:3", "repeats one value"),
])
def test_bad_param_syntax_is_an_input_error(spec, tmp_path, capsys, text, message):
    assert main(["sweep", str(spec), "--param", text, "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "--param" in err and message in err
    assert not (tmp_path / "o").exists()


def test_ranges_are_linear_for_param_and_logarithmic_for_eta():
    assert parse_range("--param", "m=0.4:0.6:3") == ("m", pytest.approx([0.4, 0.5, 0.6]))
    assert parse_range("--eta", "1e-3:1:4", log=True)[1] == pytest.approx([1e-3, 1e-2, 1e-1, 1])
    with pytest.raises(InputError, match="--eta.*lo > 0"):
        parse_range("--eta", "0:1:3", log=True)


def test_sweep_input_errors_exit_2(spec, tmp_path, capsys):
    o = str(tmp_path / "o")
    assert main(["sweep", str(tmp_path / "missing.toml"), "--eta", "0.1:1:2", "-o", o]) == 2
    assert main(["sweep", str(spec), "--param", "b=0:1:2", "-o", o]) == 2
    assert main(["sweep", str(spec), "-o", o]) == 2
    err = capsys.readouterr().err
    assert "cannot read" in err and "cannot sweep 'b'" in err and "nothing to sweep" in err


@pytest.mark.solver
def test_sweep_cli_exit_codes_progress_and_plot(spec, tmp_path, capsys):
    out = tmp_path / "ok"
    assert main(["sweep", str(spec), "--param", "a=0.5:2:2", "--eta", "1e-3:0.1:2", "-o", str(out)]) == 0
    captured = capsys.readouterr()
    assert "[4/4] a = 2, eta = 0.1: certified, 0 failed so far" in captured.err
    assert "4 of 4 points certified" in captured.out
    pytest.importorskip("matplotlib")
    assert (out / "tradeoff.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bad = tmp_path / "bad"  # a = -1: sigma1 expands, Theorem 2 refuses that point
    assert main(["sweep", str(spec), "--param", "a=-1:1:2", "-o", str(bad)]) == 1
    err = capsys.readouterr().err
    assert "[2/2]" in err and "1 failed so far" in err
    rows = json.loads((bad / "summary.json").read_text())["points"]
    assert [r["status"] for r in rows] == ["infeasible", "certified"] and rows[0]["file"] == ""


ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.mark.solver
def test_verify_jobs_prints_the_same_lines_in_input_order(tmp_path, capsys):
    stored = sorted(str(p) for p in (ROOT / "certificates").glob("moore_greitzer*.json"))
    broken = tmp_path / "broken.json"
    broken.write_text("{}")
    paths = stored + [str(broken)] + stored
    assert main(["verify", *paths]) == 2
    sequential = capsys.readouterr().out
    assert main(["verify", "--jobs", "2", *paths]) == 2
    parallel = capsys.readouterr().out
    strip = [line.rsplit(",", 1)[0] for line in sequential.splitlines()]  # drop the timing
    assert [line.rsplit(",", 1)[0] for line in parallel.splitlines()] == strip
    assert strip[-1].startswith(f"{2 * len(stored)} passed, 0 failed")
    assert main(["verify", "--jobs", "0", *stored]) == 2


def test_dask_without_the_extra_is_a_clear_error(monkeypatch):
    import sys

    from sos_sim.family import dask_executor

    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(FamilyError, match="dask extra"):
        with dask_executor("tcp://127.0.0.1:1"):
            pass


@pytest.mark.solver
def test_sweep_and_verify_on_a_dask_cluster(spec, tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    from sos_sim.family import dask_executor

    out = tmp_path / "dask"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        assert main(["sweep", str(spec), "--param", "a=0.5:2:2", "--eta", "1e-3:0.1:2",
                     "-o", str(out), "--dask", address]) == 0
        rows = json.loads((out / "summary.json").read_text())["points"]
        assert [r["status"] for r in rows] == ["certified"] * 4
        assert [r["file"] for r in rows] == [point_name({"a": a, "eta": e})
                                             for a in (0.5, 2.0) for e in (0.001, 0.1)]
        capsys.readouterr()
        paths = [str(out / r["file"]) for r in rows]
        assert main(["verify", *paths]) == 0
        sequential = capsys.readouterr().out
        assert main(["verify", "--dask", address, *paths]) == 0
        on_dask = capsys.readouterr().out
    assert [ln.rsplit(",", 1)[0] for ln in on_dask.splitlines()] == \
        [ln.rsplit(",", 1)[0] for ln in sequential.splitlines()]
    with pytest.raises(OSError):
        with dask_executor("tcp://127.0.0.1:1", timeout=1):
            pass
