"""Speed of the exact PSD tools (sos_sim.exact.ldl) on certificate-sized Gram matrices.

The matrices: Q diag(λ) Qᵀ with Q a random orthogonal matrix and λ uniform in [1, 10], scaled
as D S D with D = diag(10^u), u uniform in [-1.5, 1.5] (entries from about 1e-3 to 1e3), taken
at the exact binary value of their doubles, or with --grid B first rounded to B bits relative to
the largest entry (what the Peyrl-Parrilo step of the exact check does).  For each size and
backend, times ``ldl_psd`` (exact LDLᵀ with largest-diagonal pivoting) and
``definite_by_congruence`` (float factor, exact product, Gershgorin) and prints a table.

    python scripts/bench_exact_ldl.py                          # n = 42 135 211, both backends
    python scripts/bench_exact_ldl.py --sizes 42 135 --backends flint --grid 40 --json out.json
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time

import numpy as np

from sos_sim.exact import ldl
from sos_sim.exact.rational import (as_float, available_backends, numer_denom, rational_matrix,
                                    round_to_grid)


def mixed_pd(n: int, seed: int) -> np.ndarray:
    """A random well-conditioned PD matrix with entries of mixed magnitudes."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    S = (Q * rng.uniform(1.0, 10.0, n)) @ Q.T
    d = 10 ** rng.uniform(-1.5, 1.5, n)
    A = d[:, None] * S * d[None, :]
    return (A + A.T) / 2


def exact_input(A: np.ndarray, grid: int | None, backend: str) -> list[list]:
    if grid is None:
        return rational_matrix(A, backend)
    bits = grid - math.frexp(float(np.abs(A).max()))[1]
    n = A.shape[0]
    rows = [[round_to_grid(float(A[i, j]), bits, backend) for j in range(n)] for i in range(n)]
    for i in range(n):  # symmetric by construction
        for j in range(i):
            rows[i][j] = rows[j][i]
    return rows


def bench_row(n: int, backend: str, seed: int, grid: int | None) -> dict:
    A = mixed_pd(n, seed)
    exact = exact_input(A, grid, backend)
    t = time.perf_counter()
    res = ldl.ldl_psd(exact, backend=backend)
    t_ldl = time.perf_counter() - t
    t = time.perf_counter()
    cong = ldl.definite_by_congruence(exact, A, backend=backend)
    t_cong = time.perf_counter() - t
    num_bits = max(max(abs(p).bit_length(), q.bit_length())
                   for p, q in map(numer_denom, res.pivots))
    return {"n": n, "backend": backend, "grid": grid, "ldl_s": round(t_ldl, 3),
            "ldl_definite": res.definite, "min_pivot": as_float(res.min_pivot),
            "pivot_bits": num_bits, "congruence_s": round(t_cong, 3),
            "congruence_proved": cong.proved, "congruence_rounds": cong.rounds}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="*", default=[42, 135, 211])
    ap.add_argument("--backends", nargs="*", default=list(available_backends()))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--grid", type=int, default=None,
                    help="round entries to this many bits relative to the largest first")
    ap.add_argument("--json", help="write the rows to this file")
    args = ap.parse_args()
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"{time.strftime('%Y-%m-%d')}, entries: "
          + ("exact doubles" if args.grid is None else f"{args.grid}-bit grid"))
    print(f"{'n':>5} {'backend':>10} {'ldl_psd s':>10} {'definite':>9} {'min pivot':>10} "
          f"{'pivot bits':>10} {'congruence s':>13} {'proved':>7}")
    rows = []
    for n in args.sizes:
        for backend in args.backends:
            r = bench_row(n, backend, args.seed, args.grid)
            rows.append(r)
            print(f"{n:>5} {backend:>10} {r['ldl_s']:>10.2f} {str(r['ldl_definite']):>9} "
                  f"{r['min_pivot']:>10.3g} {r['pivot_bits']:>10} {r['congruence_s']:>13.3f} "
                  f"{str(r['congruence_proved']):>7}", flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
