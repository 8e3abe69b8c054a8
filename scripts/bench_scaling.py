"""Effect of the engine's scaling on the badly scaled PVTOL block LMI (scripts/bench_pvtol_lmi.py).

Runs, each with Clarabel and no fallback:
  1. scaling="none"                      (what a new user gets from a plain cvxpy model)
  2. scaling="auto"                      (row equilibration)
  3. an easy solve at γ = δ = μ = 0.1, then the paper's constants with preconditioner=easy result
     (congruence of every Gram block and diagonal congruence of W from the easy point)

    python scripts/bench_scaling.py [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import time

from bench_pvtol_lmi import pvtol_program


def row(label, res, seconds):
    out = {"run": label, "status": res.status, "solver_status": res.solver_status,
           "seconds": round(seconds, 2), "solve_s": round(res.timings["solve"], 2)}
    if res.z is not None:
        out["objective_rho"] = res.objective
        out["relative_residual"] = max(r.relative_residual for r in res.reports)
        out["min_gram_eig"] = min(r.min_eigenvalue for r in res.reports)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json")
    args = ap.parse_args()
    rows = []
    for mode in ("none", "auto"):
        prog, _, _ = pvtol_program()
        t = time.perf_counter()
        res = prog.solve("clarabel", scaling=mode, fallback=False)
        rows.append(row(f"scaling={mode}", res, time.perf_counter() - t))
        print(json.dumps(rows[-1]), flush=True)
    t = time.perf_counter()
    easy_prog, _, _ = pvtol_program(gamma=0.1, delta=0.1, mu=0.1)
    easy = easy_prog.solve("clarabel", fallback=False)
    rows.append(row("easy solve (0.1, 0.1, 0.1)", easy, time.perf_counter() - t))
    print(json.dumps(rows[-1]), flush=True)
    prog, _, _ = pvtol_program()
    t = time.perf_counter()
    res = prog.solve("clarabel", preconditioner=easy, fallback=False)
    rows.append(row("preconditioned from the easy solve", res, time.perf_counter() - t))
    print(json.dumps(rows[-1]), flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
