"""Benchmark of the SOS engine (results go to BENCHMARKS.md).

1. Matrix-SOS scaling family: find constant W ⪰ I with −(A(x)W + WA(x)ᵀ) − εI SOS on
   x ∈ [−1, 1] (Putinar multiplier for 1 − x²), A(x) = A0 + x·A1, A0 stable, n × n.
2. A PVTOL-sized matrix SOS: the 19 × 19 block LMI of Theorem 1 for the PVTOL / double-integrator
   pair, W constant, Y quadratic in (sin θ, cos θ), u21 at its two vertices ±3.

Each case runs in a fresh process so that peak memory (ru_maxrss) is its own.

    python scripts/bench_sos.py                 # family n = 10 25 50 100 with SCS, Clarabel up to 50
    python scripts/bench_sos.py --family 10 25 --solvers clarabel
    python scripts/bench_sos.py --pvtol
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import platform
import resource
import time

import numpy as np


def family_case(n: int, solver: str, multiplier: str = "quadratic", seed: int = 0) -> dict:
    import sympy as sp

    from sos_sim.poly import PolynomialMatrix
    from sos_sim.sos import SemialgebraicSet, SOSProgram

    if n > 3:  # one small build first, so one-time costs (imports, first calls) are not counted
        family_case(3, solver, multiplier, seed)
    rng = np.random.default_rng(seed)
    A0 = rng.standard_normal((n, n))
    A0 -= (np.max(np.linalg.eigvals(A0).real) + 1.0) * np.eye(n)
    A1 = 0.2 * rng.standard_normal((n, n))
    x = sp.Symbol("x")
    t0 = time.perf_counter()
    prog = SOSProgram([x])
    W = prog.new_symmetric("W", n)
    prog.add_psd(W - np.eye(n))
    A = PolynomialMatrix(("x",), [[0], [1]], np.stack([A0, A1]))
    M = -(A @ W + W @ A.T) - 1e-3 * np.eye(n)
    ineq = [1 - x**2] if multiplier == "quadratic" else [1 + x, 1 - x]
    con = prog.add_sos_matrix(M, on=SemialgebraicSet(inequalities=ineq))
    build = time.perf_counter() - t0
    res = prog.solve(solver, fallback=False)
    rep = res.reports[0] if res.reports else None
    return {
        "case": f"family n={n}, set {'{1-x^2>=0}' if multiplier == 'quadratic' else '{1+x>=0, 1-x>=0}'}",
        "solver": res.solver,
        "status": res.status,
        "build_s": build,
        "lower_s": res.timings["compile"],
        "canonicalize_s": res.timings["canonicalize"],
        "solve_s": res.timings["solve"],
        "gram": [con.gram.k] + [b.k for _, b in con.multipliers],
        "residual": rep.relative_residual if rep else None,
        "min_eig": rep.min_eigenvalue if rep else None,
    }



def _worker(queue, fn, args):
    try:
        out = fn(*args)
    except MemoryError:
        out = {"case": str(args), "status": "out of memory"}
    out["peak_rss_MiB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    queue.put(out)


def run_isolated(fn, *args, timeout: float = 900.0) -> dict:
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    proc = ctx.Process(target=_worker, args=(queue, fn, args))
    proc.start()
    proc.join(timeout)
    if proc.is_alive():
        proc.kill()
        return {"case": str(args), "status": f"killed after {timeout:.0f} s"}
    if queue.empty():
        return {"case": str(args), "status": f"crashed (exit code {proc.exitcode})"}
    return queue.get()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--family", type=int, nargs="*", default=[10, 25, 50, 100])
    ap.add_argument("--solvers", nargs="*", default=["scs", "clarabel"])
    ap.add_argument("--clarabel-max-n", type=int, default=50, help="Clarabel runs out of memory beyond")
    ap.add_argument("--multiplier", choices=["quadratic", "linear"], default="quadratic",
                    help="describe [-1, 1] as {1 - x^2 >= 0} (default) or {1 + x >= 0, 1 - x >= 0}")
    ap.add_argument("--pvtol", action="store_true", help="run the PVTOL-sized matrix SOS only")
    ap.add_argument("--json", help="write the rows to this file")
    args = ap.parse_args()
    rows = []
    print(f"# {platform.node()} {platform.processor() or platform.machine()}, {mp.cpu_count()} cores, "
          f"{time.strftime('%Y-%m-%d')}")
    if args.pvtol:
        from bench_pvtol_lmi import pvtol_row

        for solver in args.solvers:
            rows.append(run_isolated(pvtol_row, solver))
            print(json.dumps(rows[-1]))
    else:
        for n in args.family:
            for solver in args.solvers:
                if solver == "clarabel" and n > args.clarabel_max_n:
                    continue
                rows.append(run_isolated(family_case, n, solver, args.multiplier))
                print(json.dumps(rows[-1]))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
