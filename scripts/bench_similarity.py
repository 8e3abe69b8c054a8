"""End-to-end time and peak memory of ``sos_sim.certify`` on the paper's examples.

Each case runs in a fresh Python process (so that the peak resident memory, ru_maxrss, is the
case's own) and prints one JSON line; the parent collects them into a markdown table.

    rc N      the RC ladder of scripts/build_rc_ladder.py (n = N, order-4 balanced truncation,
              the spec's constants: feasibility at γ = μ = 1, δ = 0.02, η = 0.1, margin 1e-3)
    pvtol     examples/pvtol.toml            (SOS on the arc, u21 at its vertices)
    mg        examples/moore_greitzer_stabilised.toml   (SOS, γ minimised)

"total" is certify() from the spec's systems to a SimilarityResult: composite and Jacobians,
Theorem 2's pre-check, the program, every solve, and the sampled re-check at 2,000 points.
With --verify the independent verifier (sos_sim.verify, default sampling) is timed as well.

    python scripts/bench_similarity.py                       # rc 10 25 50 100 200, pvtol, mg
    python scripts/bench_similarity.py --rc 50 --solver clarabel
    python scripts/bench_similarity.py --cases pvtol --repeat 3
    python scripts/bench_similarity.py --rc 100 --cases rc --set minimize='"delta"' \
        --set fixed='{"gamma": 1, "mu": 1, "eta": 0.1}'      # override certify options (JSON)
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = {"pvtol": ROOT / "examples" / "pvtol.toml",
            "mg": ROOT / "examples" / "moore_greitzer_stabilised.toml"}


def _spec(case: str, arg: int | None):
    from sos_sim.spec import load_spec, parse_spec

    if case == "rc":
        sys.path.insert(0, str(ROOT / "scripts"))
        from build_rc_ladder import spec_text

        return parse_spec(tomllib.loads(spec_text(arg, 4)), where=f"rc ladder n={arg}")
    return load_spec(EXAMPLES[case])


def run_one(case: str, arg: int | None, solver: str | None, verify: bool,
            overrides: dict | None = None) -> dict:
    """Certify one case in this process and return its measurements."""
    t0 = time.perf_counter()
    from sos_sim import certify

    spec = _spec(case, arg)
    options = dict(spec.options)
    if solver:
        options["solver"] = solver
    options.update(overrides or {})
    t1 = time.perf_counter()
    result = certify(spec.sigma1, spec.sigma2, spec.domain, **options)
    t2 = time.perf_counter()
    out = {"case": case if arg is None else f"{case} n={arg}", "status": result.status,
           "total_s": t2 - t1, "import_and_parse_s": t1 - t0,
           "solve_s": result.timings.get("solve"), "check_s": result.timings.get("check"),
           "lmi": f"{result.details.get('n_lmis')} x {result.details.get('lmi_size')}"
                  f" (full {result.details.get('full_size')})",
           "solver": result.sos.solver if result.sos is not None else None,
           "constants": result.constants}
    if verify and result.certified:
        from sos_sim.verify import verify_certificate

        t3 = time.perf_counter()
        report = verify_certificate(result.certificate())
        out["verify_s"] = time.perf_counter() - t3
        out["verify_passed"] = report.passed
        out["verify_margin"] = report.min_eig_relative
    out["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def _child(case: str, arg: int | None, solver: str | None, verify: bool, timeout: float,
           sets: list[str]) -> dict:
    cmd = [sys.executable, __file__, "--one", case] + [f"--set={s}" for s in sets]
    if arg is not None:
        cmd += ["--n", str(arg)]
    if solver:
        cmd += ["--solver", solver]
    if verify:
        cmd.append("--verify")
    label = case if arg is None else f"{case} n={arg}"
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                              env={**os.environ, "PYTHONWARNINGS": "ignore"})
    except subprocess.TimeoutExpired:
        return {"case": label, "status": f"timeout after {timeout:g} s"}
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith("{")]
    if done.returncode or not lines:
        tail = (done.stderr or "").strip().splitlines()[-1:] or ["no output"]
        return {"case": label, "status": f"exit {done.returncode}: {tail[0][:120]}"}
    return json.loads(lines[-1])


def _fmt(v, digits: int = 3) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


def table(rows: list[dict]) -> str:
    head = ("| case | status | solver | LMIs | certify total (s) | solve (s) | sampled check (s) "
            "| verifier (s) | peak memory (MiB) |\n|---|---|---|---|---|---|---|---|---|")
    body = [f"| {r['case']} | {r['status']} | {_fmt(r.get('solver'))} | {_fmt(r.get('lmi'))} "
            f"| {_fmt(r.get('total_s'))} | {_fmt(r.get('solve_s'))} | {_fmt(r.get('check_s'))} "
            f"| {_fmt(r.get('verify_s'))} | {_fmt(r.get('peak_rss_mib'), 4)} |" for r in rows]
    return "\n".join([head, *body])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", nargs="*", default=["rc", "pvtol", "mg"],
                    choices=["rc", "pvtol", "mg"])
    ap.add_argument("--rc", nargs="*", type=int, default=[10, 25, 50, 100, 200],
                    help="ladder sizes n")
    ap.add_argument("--solver", help="override the spec's solver (default: auto)")
    ap.add_argument("--verify", action="store_true", help="also time the independent verifier")
    ap.add_argument("--repeat", type=int, default=1, help="runs per case (each in a new process)")
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds per case")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=JSON",
                    help="override one certify option, e.g. minimize='\"delta\"'")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    ap.add_argument("--n", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        overrides = {}
        for item in args.set:
            key, _, value = item.partition("=")
            overrides[key] = json.loads(value)
        print(json.dumps(run_one(args.one, args.n, args.solver, args.verify, overrides)))
        return
    jobs = [(c, n) for c in args.cases for n in (args.rc if c == "rc" else [None])]
    rows = []
    for case, n in jobs:
        for _ in range(args.repeat):
            row = _child(case, n, args.solver, args.verify, args.timeout, args.set)
            rows.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
    print(json.dumps(rows, indent=1) if args.json else table(rows))


if __name__ == "__main__":
    main()
