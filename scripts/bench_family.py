"""Wall time of certificate families: a 32-point sweep and a batch verification, 1 and 2 workers.

    python scripts/bench_family.py [--spec SPEC.toml] [--points 32] [--cert CERT.json] [--copies 100]
                                   [--skip-sweep]

The sweep is eta on --points log-spaced values in [1e-3, 1] of the spec (default: the
Moore-Greitzer contracting form), run into a fresh directory each time (nothing reused), with
``certify_family(jobs=1)`` and ``jobs=2``.  The batch is ``sos-sim verify --jobs N`` on --copies
copies of a stored certificate, run as a subprocess (process start and imports included).
Prints a Markdown table; times are wall-clock seconds on this machine.
"""

from __future__ import annotations

import argparse
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]


def bench_sweep(spec: str, points: int, jobs: int, work: pathlib.Path) -> tuple[float, int]:
    """Seconds for one sweep with ``jobs`` workers, and the number of certified points."""
    from sos_sim.family import certify_family

    out = work / f"sweep_{jobs}"
    shutil.rmtree(out, ignore_errors=True)
    etas = [float(v) for v in np.geomspace(1e-3, 1.0, points)]
    t0 = time.perf_counter()
    rows = certify_family(spec, {"eta": etas}, out, jobs=jobs)
    return time.perf_counter() - t0, sum(r["status"] == "certified" for r in rows)


def bench_verify(cert: pathlib.Path, copies: int, jobs: int, work: pathlib.Path) -> tuple[float, int]:
    """Seconds of ``sos-sim verify --jobs N`` on ``copies`` copies of ``cert``, and its exit code."""
    folder = work / "copies"
    folder.mkdir(exist_ok=True)
    paths = []
    for i in range(copies):
        path = folder / f"copy_{i:03d}.json"
        if not path.exists():
            shutil.copyfile(cert, path)
        paths.append(str(path))
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "sos_sim.cli", "verify", "--jobs", str(jobs), *paths],
                          capture_output=True, text=True)
    return time.perf_counter() - t0, done.returncode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", default=str(ROOT / "examples" / "moore_greitzer_stabilised.toml"))
    parser.add_argument("--cert", default=str(ROOT / "certificates" / "moore_greitzer_stabilised.json"))
    parser.add_argument("--points", type=int, default=32)
    parser.add_argument("--copies", type=int, default=100)
    parser.add_argument("--skip-sweep", action="store_true", help="time the verification only")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = pathlib.Path(tmp)
        for jobs in () if args.skip_sweep else (1, 2):
            seconds, ok = bench_sweep(args.spec, args.points, jobs, work)
            rows.append((f"sweep {args.points} points (eta), {pathlib.Path(args.spec).name}", jobs,
                         seconds, f"{ok} certified"))
            print(rows[-1], file=sys.stderr, flush=True)
        for jobs in (1, 2):
            seconds, code = bench_verify(pathlib.Path(args.cert), args.copies, jobs, work)
            rows.append((f"verify {args.copies} copies of {pathlib.Path(args.cert).name}", jobs,
                         seconds, f"exit {code}"))
            print(rows[-1], file=sys.stderr, flush=True)
    print("| task | workers | wall time (s) | outcome |\n|---|---|---|---|")
    for task, jobs, seconds, outcome in rows:
        print(f"| {task} | {jobs} | {seconds:.1f} | {outcome} |")


if __name__ == "__main__":
    main()
