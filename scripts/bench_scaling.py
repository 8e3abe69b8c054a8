"""Effect of the engine's scaling and preconditioning (results in BENCHMARKS.md).

A. Badly scaled coordinates.  The matrix-SOS family of bench_sos.py (n = 8) after the change of
   state coordinates A → S A S⁻¹, S = diag(10^linspace(−k, k, n)), with the objective
   min t s.t. I ⪯ W ⪯ t I (the optimum grows like cond(S)²).  For each spread k, Clarabel with
   scaling="none", with scaling="auto" (row equilibration), and preconditioned from the solution
   at the previous spread (continuation: same program structure, new data).
B. (--pvtol) The PVTOL block LMI of bench_pvtol_lmi.py: none, auto, and preconditioned from an easy
   solve at γ = δ = μ = 0.1.  Slow (minutes).

    python scripts/bench_scaling.py [--pvtol] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import sympy as sp


def scaled_family(n: int, spread: float, seed: int = 0):
    from sos_sim.poly import PolynomialMatrix
    from sos_sim.sos import SemialgebraicSet, SOSProgram

    rng = np.random.default_rng(seed)
    A0 = rng.standard_normal((n, n))
    A0 -= (np.max(np.linalg.eigvals(A0).real) + 1.0) * np.eye(n)
    A1 = 0.2 * rng.standard_normal((n, n))
    S = np.diag(10.0 ** np.linspace(-spread, spread, n))
    Si = np.linalg.inv(S)
    x = sp.Symbol("x")
    prog = SOSProgram([x])
    W = prog.new_symmetric("W", n)
    prog.add_psd(W - np.eye(n), name="W_lower")
    A = PolynomialMatrix(("x",), [[0], [1]], np.stack([S @ A0 @ Si, S @ A1 @ Si]))
    prog.add_sos_matrix(-(A @ W + W @ A.T) - 1e-3 * np.eye(n), on=SemialgebraicSet(inequalities=[1 - x**2]))
    t = prog.new_scalar("t")
    prog.add_psd(t * np.eye(n) - W, name="W_upper")
    prog.minimize(t)
    return prog


def row(label, res, seconds):
    out = {"run": label, "status": res.status, "solver_status": res.solver_status,
           "seconds": round(seconds, 3)}
    if res.z is not None:
        out["objective"] = res.objective
        out["relative_residual"] = max(r.relative_residual for r in res.reports)
    return out


def part_a(rows):
    previous = None
    for spread in (1.0, 1.5, 2.0, 2.25, 2.5, 2.75):
        solved = []
        for label, kwargs in (("none", {"scaling": "none"}), ("auto", {}),
                              ("preconditioned", {"preconditioner": previous})):
            if label == "preconditioned" and previous is None:
                continue
            t = time.perf_counter()
            res = scaled_family(8, spread).solve("clarabel", fallback=False, **kwargs)
            rows.append(row(f"spread {spread}: {label}", res, time.perf_counter() - t))
            print(json.dumps(rows[-1]), flush=True)
            if res.solved:
                solved.append(res)
        if solved:
            previous = solved[-1]


def part_b(rows):
    from bench_pvtol_lmi import pvtol_program

    for mode in ("none", "auto"):
        prog, _, _ = pvtol_program()
        t = time.perf_counter()
        res = prog.solve("clarabel", scaling=mode, fallback=False)
        rows.append(row(f"PVTOL scaling={mode}", res, time.perf_counter() - t))
        print(json.dumps(rows[-1]), flush=True)
    t = time.perf_counter()
    easy_prog, _, _ = pvtol_program(gamma=0.1, delta=0.1, mu=0.1)
    easy = easy_prog.solve("clarabel", fallback=False)
    rows.append(row("PVTOL easy solve (0.1, 0.1, 0.1)", easy, time.perf_counter() - t))
    print(json.dumps(rows[-1]), flush=True)
    prog, _, _ = pvtol_program()
    t = time.perf_counter()
    res = prog.solve("clarabel", preconditioner=easy, fallback=False)
    rows.append(row("PVTOL preconditioned from the easy solve", res, time.perf_counter() - t))
    print(json.dumps(rows[-1]), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pvtol", action="store_true")
    ap.add_argument("--json")
    args = ap.parse_args()
    rows: list[dict] = []
    part_a(rows)
    if args.pvtol:
        part_b(rows)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
