"""Speed of the sampling verifier (sos_sim.verify) on a PVTOL-sized certificate.

The certificate: Σ1 the LQR-closed double integrator, Σ2 the PVTOL (theory.md), M is 19 × 19,
n = 10, W constant, Y quadratic in (sin th, cos th).  Domain th ∈ [−π/3, π/3], u21 ∈ [−3, 3]
and ±10 for every other state, input and disturbance.  W and Y come from a small gridded LMI
solved with cvxpy + Clarabel (γ = δ = μ = 0.1, about 3 s; it is a benchmark input, not a
stored certificate), or with --synthetic from random numbers (the LMI then fails; the timing is
the same work).  Times the verifier (with and without Cholesky screening) against a bare
batched ``np.linalg.eigvalsh`` on the same number of 19 × 19 matrices and prints points/second.

    python scripts/bench_verify.py [--samples 131072] [--synthetic] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

M_MASS, J, G = 0.486, 0.00383, 9.81
A1 = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-1, 0, -1.732, 0], [0, -1, 0, -1.732]], dtype=float)
Y_MONOMIALS = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)]  # powers of (sin th, cos th)
CONSTANTS = {"gamma": 0.1, "delta": 0.1, "mu": 0.1}


def pvtol_certificate(W: np.ndarray, Y: np.ndarray, eta: float, method: str = "grid") -> dict:
    """Format-v1 dict; ``Y`` is (6, 2, 10), one coefficient matrix per Y_MONOMIALS entry."""
    bound = [-10.0, 10.0]
    box = {name: bound for name in ("px1", "pz1", "vx1", "vz1", "ax", "az", "px", "pz", "vx",
                                    "vz", "thd", "u22", "d2")}
    box.update({"th": [-math.pi / 3, math.pi / 3], "u21": [-3.0, 3.0]})
    return {
        "format": "sos-sim/similarity-certificate", "version": 1,
        "problem": {
            "sigma1": {"states": ["px1", "pz1", "vx1", "vz1"], "inputs": ["ax", "az"],
                       "disturbances": [], "parameters": {},
                       "dynamics": ["vx1", "vz1", "-px1 - 1.732*vx1 + ax",
                                    "-pz1 - 1.732*vz1 + az"],
                       "outputs": ["px1", "pz1"]},
            "sigma2": {"states": ["px", "pz", "vx", "vz", "th", "thd"], "inputs": ["u21", "u22"],
                       "disturbances": ["d2"], "parameters": {"m": M_MASS, "J": J, "g": G},
                       "dynamics": ["vx", "vz", "-g*sin(th) - sin(th)*u21/m + d2",
                                    "g*cos(th) - g + cos(th)*u21/m", "thd", "u22/J"],
                       "outputs": ["px", "pz"],
                       "driving": [["0", "0"], ["0", "0"], ["-0.25/m", "0"], ["0.968/m", "0"],
                                   ["0", "0"], ["0", "1/J"]]},
            "domain": {"box": box},
            "embedding": np.vstack([np.eye(4), np.zeros((2, 4))]).tolist(),
        },
        "constants": {**CONSTANTS, "eta": float(eta)},
        "W": {"variables": [], "shape": [10, 10],
              "terms": [{"exponent": [], "coefficients": ((W + W.T) / 2).tolist()}]},
        "Y": {"variables": ["sin(th)", "cos(th)"], "shape": [2, 10],
              "terms": [{"exponent": list(e), "coefficients": Y[k].tolist()}
                        for k, e in enumerate(Y_MONOMIALS)]},
        "method": {"kind": method, "solver": "CLARABEL", "status": "optimal"},
    }


def solve_pvtol(grid: int = 15) -> tuple[np.ndarray, np.ndarray, float]:
    """W, Y, eta from the Theorem 1 LMI on a th grid and the u21 vertices (cvxpy + Clarabel)."""
    import cvxpy as cp

    gam, dl, mu = CONSTANTS["gamma"], CONSTANTS["delta"], CONSTANTS["mu"]
    Ed = np.array([[0, 0], [0, 0], [-0.25 / M_MASS, 0], [0.968 / M_MASS, 0], [0, 0], [0, 1 / J]])
    E = np.vstack([np.zeros((4, 2)), Ed])
    C = np.zeros((4, 10))
    C[0, 0] = C[1, 1] = 1
    C[0, 4] = C[1, 5] = -1
    D = np.vstack([np.zeros((2, 2)), np.eye(2)])
    Q = np.zeros((5, 5))
    Q[:4, :4] = np.block([[(gam + dl) * np.eye(2), -gam * np.eye(2)],
                          [-gam * np.eye(2), (gam + dl) * np.eye(2)]])
    Q[4, 4] = mu
    W = cp.Variable((10, 10), symmetric=True)
    Ys = [cp.Variable((2, 10)) for _ in Y_MONOMIALS]
    rho = cp.Variable()
    cons = [W >> 1e-3 * np.eye(10), rho <= 1e4]
    for th in np.linspace(-math.pi / 3, math.pi / 3, grid):
        s, c = math.sin(th), math.cos(th)
        Y = sum(s ** a * c ** b * Yk for (a, b), Yk in zip(Y_MONOMIALS, Ys))
        for u in (-3.0, 3.0):
            A = np.zeros((10, 10))
            A[:4, :4] = A1
            A[4, 6] = A[5, 7] = A[8, 9] = 1
            A[6, 8], A[7, 8] = -G * c - c * u / M_MASS, -G * s - s * u / M_MASS
            B = np.zeros((10, 5))
            B[2, 0] = B[3, 1] = 1
            B[6, 2], B[7, 2], B[9, 3], B[6, 4] = -s / M_MASS, c / M_MASS, 1 / J, 1
            X = -W @ A.T - A @ W - E @ Y - Y.T @ E.T
            GY = C @ W + D @ Y
            Rinv = cp.bmat([[np.eye(2), np.zeros((2, 2))], [np.zeros((2, 2)), rho * np.eye(2)]])
            M = cp.bmat([[X, GY.T, B], [GY, Rinv, np.zeros((4, 5))], [B.T, np.zeros((5, 4)), Q]])
            cons.append((M + M.T) / 2 >> 1e-3 * np.eye(19))
    cp.Problem(cp.Minimize(rho + 1e-3 * cp.norm(W, "fro")), cons).solve(solver="CLARABEL")
    return W.value, np.array([Yk.value for Yk in Ys]), 1.0 / float(rho.value)


def synthetic(seed: int = 0) -> tuple[np.ndarray, np.ndarray, float]:
    rng = np.random.default_rng(seed)
    R = rng.standard_normal((10, 10))
    return R @ R.T + np.eye(10), rng.standard_normal((6, 2, 10)), 0.01


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--samples", type=int, default=131072, help="Sobol points")
    parser.add_argument("--synthetic", action="store_true", help="random W, Y (no solver)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    from sos_sim.certificate import load_certificate
    from sos_sim.verify import VerifyOptions, verify_certificate

    t0 = time.perf_counter()
    W, Y, eta = synthetic() if args.synthetic else solve_pvtol()
    build_s = time.perf_counter() - t0
    cert = load_certificate(pvtol_certificate(W, Y, eta))
    rand = args.samples // 4
    verify_certificate(cert, samples=256, random_samples=0)  # warm-up
    rows = {}
    for screen in (True, False):
        report = verify_certificate(cert, samples=args.samples, random_samples=rand, screen=screen)
        secs = best_of(lambda: verify_certificate(cert, samples=args.samples,
                                                  random_samples=rand, screen=screen),
                       args.repeats)
        rows["screened" if screen else "full eigvalsh"] = (report, secs)
    points = rows["screened"][0].points
    batch = VerifyOptions().batch_size
    rng = np.random.default_rng(0)
    S = rng.standard_normal((batch, 19, 19))
    S = S + np.swapaxes(S, 1, 2)
    n_batches = math.ceil(points / batch)
    bare = best_of(lambda: [np.linalg.eigvalsh(S) for _ in range(n_batches)], args.repeats)
    bare_rate = n_batches * batch / bare
    out = {"certificate": "synthetic" if args.synthetic else f"gridded LMI ({build_s:.1f} s)",
           "points": points, "bare_eigvalsh_points_per_s": bare_rate}
    for name, (report, secs) in rows.items():
        out[name] = {"seconds": secs, "points_per_s": report.points / secs,
                     "ratio_to_bare_eigvalsh": (report.points / secs) / bare_rate,
                     "passed": report.passed, "min_eig_relative": report.min_eig_relative,
                     "full_eigvalsh_points": report.options["full_eigvalsh_points"]}
    if args.json:
        print(json.dumps(out, indent=2))
        return
    print(f"certificate: {out['certificate']}; {points} points per run "
          f"(corners + {args.samples} Sobol + {rand} random), best of {args.repeats}")
    print(f"  bare batched eigvalsh, 19x19     : {bare_rate:12,.0f} points/s")
    for name, row in out.items():
        if isinstance(row, dict):
            print(f"  verifier, {name:<22}: {row['points_per_s']:12,.0f} points/s  "
                  f"(x{row['ratio_to_bare_eigvalsh']:.2f} of bare eigvalsh; "
                  f"{row['full_eigvalsh_points']} points through eigvalsh; passed="
                  f"{row['passed']}, min normalised eig {row['min_eig_relative']:.3e})")


if __name__ == "__main__":
    main()
