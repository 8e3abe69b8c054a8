"""The PVTOL / double-integrator block LMI of Theorem 1 (19 × 19), written directly in the SOS API.

W constant (10 × 10, W ⪰ 1e-6 I), Y(s, c) quadratic in (s, c) = (sin θ, cos θ), s² + c² = 1,
c ≥ 1/2 (θ ∈ [−π/3, π/3]), u21 at its vertices ±3 (exact: W is constant and M is affine in u21),
γ = 0.001, δ = μ = 0.01; ρ = 1/η is a decision variable and is minimised (η maximised).

Used by scripts/bench_sos.py --pvtol and by the scaling measurement in BENCHMARKS.md.
"""

from __future__ import annotations

import time

import numpy as np
import sympy as sp

M_MASS, J, G = 0.486, 0.00383, 9.81
GAMMA, DELTA, MU = 0.001, 0.01, 0.01


def pvtol_program(u21_vertices=(-3.0, 3.0), gamma=GAMMA, delta=DELTA, mu=MU, schur=False):
    from sos_sim.sos import SemialgebraicSet, SOSProgram, bmat

    s, c = sp.symbols("s c")
    prog = SOSProgram([s, c])
    W = prog.new_symmetric("W", 10)
    # degree ≤ 2 in (s, c) without c² (= 1 − s² on the circle, so it would be a redundant direction)
    Y = prog.new_polynomial_matrix("Y", (2, 10), basis=[[0, 0], [1, 0], [0, 1], [2, 0], [1, 1]])
    rho = prog.new_scalar("rho")
    prog.add_psd(W - 1e-6 * np.eye(10), name="W_lower")
    prog.add_inequality(rho, name="rho_nonneg")

    A1 = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-1, 0, -1.732, 0], [0, -1, 0, -1.732]], dtype=float)
    B1 = np.array([[0, 0], [0, 0], [1, 0], [0, 1]], dtype=float)
    Ed = sp.Matrix([[0, 0], [0, 0], [-0.25 / M_MASS, 0], [0.968 / M_MASS, 0], [0, 0], [0, 1 / J]])
    E = sp.Matrix.vstack(sp.zeros(4, 2), Ed)
    C = sp.zeros(4, 10)
    C[0, 0], C[1, 1], C[0, 4], C[1, 5] = 1, 1, -1, -1
    D = sp.Matrix.vstack(sp.zeros(2, 2), sp.eye(2))
    Q = np.zeros((5, 5))
    Q[:4, :4] = np.block([[(gamma + delta) * np.eye(2), -gamma * np.eye(2)],
                          [-gamma * np.eye(2), (gamma + delta) * np.eye(2)]])
    Q[4, 4] = mu
    K = SemialgebraicSet(inequalities=[c - sp.Rational(1, 2)], equalities=[s**2 + c**2 - 1])
    cons = []
    for u in u21_vertices:
        A2 = sp.zeros(6, 6)
        A2[0, 2] = A2[1, 3] = A2[4, 5] = 1
        A2[2, 4] = -G * c - c * u / M_MASS
        A2[3, 4] = -G * s - s * u / M_MASS
        A = sp.diag(sp.Matrix(A1), A2)
        B = sp.zeros(10, 5)
        B[:4, :2] = sp.Matrix(B1)
        B[6, 2], B[7, 2], B[9, 3], B[6, 4] = -s / M_MASS, c / M_MASS, 1 / J, 1
        X = -(W @ A.T) - A @ W - E @ Y - Y.T @ E.T
        CWDY = C @ W + D @ Y
        Rinv = bmat([[np.eye(2), None], [None, rho * np.eye(2)]])
        if schur:  # Q is a constant positive definite block: eliminate it
            BQB = sp.Matrix(B) * sp.Matrix(np.linalg.inv(Q)) * sp.Matrix(B).T
            M = bmat([[X - BQB, CWDY.T], [CWDY, Rinv]])
        else:
            M = bmat([[X, CWDY.T, B], [CWDY, Rinv, np.zeros((4, 5))], [B.T, np.zeros((5, 4)), Q]])
        cons.append(prog.add_sos_matrix(M, on=K, name=f"lmi_u21={u:+g}"))
    prog.minimize(rho)
    return prog, {"W": W, "Y": Y, "rho": rho}, cons


def pvtol_row(solver: str, scaling: str = "auto", fallback: bool = False, schur: bool = False,
              solver_options: dict | None = None) -> dict:
    t0 = time.perf_counter()
    prog, vars_, cons = pvtol_program(schur=schur)
    build = time.perf_counter() - t0
    res = prog.solve(solver, scaling=scaling, fallback=fallback, solver_options=solver_options)
    row = {
        "case": f"PVTOL {'14x14 (Schur complement of Q)' if schur else '19x19'} LMI, two u21 vertices",
        "solver": res.solver,
        "scaling": scaling,
        "status": res.status,
        "solver_status": res.solver_status,
        "attempts": [f"{a.solver}/{a.scaling}: {a.status} ({a.solver_status})" for a in res.attempts],
        "build_s": build,
        "lower_s": res.timings["compile"],
        "canonicalize_s": res.timings["canonicalize"],
        "solve_s": res.timings["solve"],
        "gram": [c.gram.k for c in cons],
    }
    if res.z is not None:
        row["eta"] = 1.0 / res.value(vars_["rho"]) if res.value(vars_["rho"]) > 0 else None
        row["residual"] = max(r.relative_residual for r in res.reports)
        row["min_eig"] = min(r.min_eigenvalue for r in res.reports)
        row["W_eigs"] = [float(v) for v in np.linalg.eigvalsh(res.value(vars_["W"]))[[0, -1]]]
    return row


if __name__ == "__main__":
    import argparse
    import json

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("solver", nargs="?", default="clarabel")
    ap.add_argument("scaling", nargs="?", default="auto", choices=["auto", "none"])
    ap.add_argument("--fallback", action="store_true")
    ap.add_argument("--schur", action="store_true", help="eliminate the constant Q block")
    ap.add_argument("--solver-options", default="{}",
                    help='JSON, e.g. \'{"equilibrate_max_iter": 50, "equilibrate_min_scaling": 1e-6, '
                         '"equilibrate_max_scaling": 1e6}\'')
    a = ap.parse_args()
    print(json.dumps(pvtol_row(a.solver, a.scaling, fallback=a.fallback, schur=a.schur,
                               solver_options=json.loads(a.solver_options))))
