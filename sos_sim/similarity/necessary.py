"""Theorem 2 (theory.md): Σ1 with zero input and disturbance must be contracting.

    M ⪰ margin·I on the domain  ⟹  X11 = Ẇ11 − A1 W11 − W11 A1ᵀ ⪰ B1 Q⁻¹ B1ᵀ + margin·I ≻ 0

so some W11 ≻ 0 has A1 W11 + W11 A1ᵀ − Ẇ11 ≺ 0.  Three tests, cheapest first:

    LTI (A1 constant)        Hurwitz ⟺ holds (a Lyapunov W11 is returned); eigenvalues decide
    equilibrium x1* of f1(·, 0, 0) in the domain    Ẇ11(x1*) = 0 for every W11, so for a left
        eigenvector v of A1(x1*) with eigenvalue λ:  v*X11 v = −2 Re λ · v*W11 v.
        Re λ > 0: impossible.  Re λ = 0: X11 ≻ 0 impossible, and X11 ⪰ B1Q⁻¹B1ᵀ impossible
        too when v*B1 ≠ 0 (no constants help).  Either way "fails" is a proof.
    SOS search               W11 ⪰ I, X11 − margin·I SOS on the domain (degree W_degree):
        found ⟹ "holds"; not found ⟹ "unknown" (not a proof that none exists).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from ..poly import PolynomialMatrix
from ..sos import SOSProgram
from ..systems import Domain, System, jacobian
from ..systems.intervals import drop_dirac
from .lmi import as_polynomial, metric_derivative
from .problem import polynomial_data

TOL = 1e-9


@dataclass(eq=False)
class NecessaryResult:
    """Outcome of :func:`check_necessary`; ``verdict`` is "holds", "fails" or "unknown"."""

    verdict: str
    diagnosis: str
    method: str
    eigenvalues: np.ndarray | None = None
    equilibria: list[dict] = field(default_factory=list)
    W11: PolynomialMatrix | None = None
    timings: dict = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    @property
    def holds(self) -> bool:
        """True only when a W11 was found (the necessary condition is then satisfied)."""
        return self.verdict == "holds"

    @property
    def fails(self) -> bool:
        """True when the condition is proved to fail (no similarity certificate can exist)."""
        return self.verdict == "fails"

    def __str__(self) -> str:
        return f"Theorem 2 ({self.method}): {self.verdict}. {self.diagnosis}"


def _fmt_eig(values) -> str:
    return ", ".join(f"{complex(v).real:.4g}{complex(v).imag:+.4g}i" if abs(complex(v).imag) > 0
                     else f"{complex(v).real:.4g}" for v in values)


def zero_input(sigma1: System):
    """f1(x1, 0, 0), A1(x1) = ∂f1/∂x1 and B1 = [∂f1/∂u1, ∂f1/∂d1] at zero input/disturbance."""
    zero = {s: 0 for s in sigma1.inputs + sigma1.disturbances}

    def clean(M):
        return M.applyfunc(lambda e: drop_dirac(sp.expand(e)) if e.has(sp.DiracDelta)
                           else e).xreplace(zero)

    f0 = sigma1.f.xreplace(zero)
    A = clean(sigma1.jacobian_x())
    B = clean(sp.Matrix.hstack(sigma1.jacobian_u(), sigma1.jacobian_d()))
    return f0, A, B


def _marginal_reason(A: np.ndarray, B: np.ndarray, lam: complex) -> str:
    """Why Re λ = 0 rules out every certificate: v*B1 ≠ 0 for a left eigenvector v."""
    w, vl = np.linalg.eig(A.T)  # left eigenvectors of A are right eigenvectors of Aᵀ
    k = int(np.argmin(np.abs(w - lam)))
    v = vl[:, k]
    if B.size and np.linalg.norm(v.conj() @ B) > 1e-9 * max(1.0, np.linalg.norm(B)):
        return (f" The left eigenvector v of λ = {_fmt_eig([lam])} has |v*B1| = "
                f"{np.linalg.norm(v.conj() @ B):.3g} ≠ 0, so v*X11v = 0 cannot dominate "
                "v*B1Q⁻¹B1ᵀv > 0: Theorem 1 is infeasible for every W, Y, γ, δ, μ, η, even "
                "without a margin.")
    return (" With a strict margin (as certify requires) no certificate exists; the "
            "non-strict condition might hold since v*B1 = 0.")


def _lti(A: np.ndarray, B: np.ndarray, t0: float) -> NecessaryResult:
    eig = np.linalg.eigvals(A) if A.size else np.zeros(0)
    scale = max(1.0, float(np.abs(A).max(initial=0.0)))
    worst = eig[np.argmax(eig.real)] if eig.size else None
    if worst is None or worst.real < -TOL * scale:
        W = np.eye(0)
        if A.size:
            from scipy.linalg import solve_continuous_lyapunov

            W = solve_continuous_lyapunov(A, -np.eye(A.shape[0]))
            W = 0.5 * (W + W.T)
        msg = ("Σ1 is linear in x1 and Hurwitz (largest real part "
               f"{worst.real if worst is not None else float('-inf'):.4g}); W11 solving "
               "A1 W11 + W11 A1ᵀ = −I is returned.")
        return NecessaryResult("holds", msg, "eigenvalues", eig, W11=PolynomialMatrix.constant(W),
                               timings={"total": time.perf_counter() - t0})
    if worst.real > TOL * scale:
        msg = (f"Σ1 with zero input is unstable: A1 has the eigenvalue {_fmt_eig([worst])} "
               f"(eigenvalues {_fmt_eig(eig)}). For its left eigenvector v, v*X11v = "
               "−2 Re λ v*W11v < 0 for every W11 ≻ 0, so Theorem 1 is infeasible for any "
               "constants.")
    else:
        msg = (f"Σ1 with zero input is only marginally stable: A1 has the eigenvalue "
               f"{_fmt_eig([worst])} on the imaginary axis (eigenvalues {_fmt_eig(eig)}); "
               "X11 = −A1W11 − W11A1ᵀ then has v*X11v = 0 for its left eigenvector v."
               + _marginal_reason(A, B, worst))
    return NecessaryResult("fails", msg, "eigenvalues", eig,
                           timings={"total": time.perf_counter() - t0})


def _inside(point: np.ndarray, states, domain: Domain, tol: float = 1e-9) -> bool:
    values = {s.name: point[i] for i, s in enumerate(states)}
    for name, (lo, hi) in domain.box.items():
        if name in values and not (lo - tol <= values[name] <= hi + tol):
            return False
    for g in domain.constraints:
        if {s.name for s in g.free_symbols} <= set(values):
            val = float(g.xreplace({s: values[s.name] for s in g.free_symbols}))
            if val < -tol:
                return False
    return True


def equilibria(f0: sp.Matrix, states, domain: Domain, n_starts: int = 20, seed: int = 0):
    """Equilibria of x' = f0(x) in the domain, found numerically from the origin and random
    starts (box uniform, unbounded states normal); deduplicated."""
    from scipy.optimize import root

    if not states:
        return []
    F = sp.lambdify(states, list(f0), modules="numpy")
    J = sp.lambdify(states, jacobian(f0, states).applyfunc(drop_dirac).tolist(),
                    modules="numpy")
    rng = np.random.default_rng(seed)
    starts = [np.zeros(len(states))]
    for _ in range(n_starts if len(states) <= 20 else 3):
        x = np.empty(len(states))
        for i, s in enumerate(states):
            b = domain.bounds(s)
            x[i] = rng.uniform(*b) if b else rng.normal()
        starts.append(x)
    found: list[np.ndarray] = []
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        for x0 in starts:
            try:
                sol = root(lambda x: np.asarray(F(*x), dtype=float).ravel(), x0,
                           jac=lambda x: np.asarray(J(*x), dtype=float), method="hybr")
            except (ValueError, TypeError, ZeroDivisionError, OverflowError):
                continue
            x = sol.x
            res = np.asarray(F(*x), dtype=float).ravel()
            if not np.all(np.isfinite(x)) or np.linalg.norm(res) > 1e-9 * max(1.0, np.abs(x).max()):
                continue
            if not _inside(x, states, domain):
                continue
            if all(np.linalg.norm(x - y) > 1e-6 * max(1.0, np.abs(y).max()) for y in found):
                found.append(x)
    return found


def _equilibrium_test(f0, A, B, states, domain, t0):
    records, worst = [], None
    for x in equilibria(f0, states, domain):
        sub = {s: float(x[i]) for i, s in enumerate(states)}
        An = np.array(A.xreplace(sub), dtype=float)
        Bn = np.array(B.xreplace(sub), dtype=float) if B.cols else np.zeros((len(states), 0))
        eig = np.linalg.eigvals(An)
        records.append({"point": {s.name: float(x[i]) for i, s in enumerate(states)},
                        "eigenvalues": eig})
        scale = max(1.0, float(np.abs(An).max(initial=0.0)))
        lam = eig[np.argmax(eig.real)]
        if lam.real >= -TOL * scale and (worst is None or lam.real > worst[0].real):
            worst = (lam, sub, An, Bn, scale)
    if worst is None:
        return records, None
    lam, sub, An, Bn, scale = worst
    where = ", ".join(f"{k} = {v:.6g}" for k, v in ((s.name, val) for s, val in sub.items()))
    msg = (f"At the equilibrium {where} of Σ1 with zero input (f1 = 0 there, so Ẇ11 = 0 for "
           f"every W11) the Jacobian A1 has the eigenvalue {_fmt_eig([lam])}. ")
    if lam.real > TOL * scale:
        msg += ("For its left eigenvector v, v*X11v = −2 Re λ v*W11v < 0: Σ1 is not "
                "contracting there and Theorem 1 is infeasible for any W, Y and constants.")
    else:
        msg += ("It lies on the imaginary axis, so X11 ≻ 0 is impossible." +
                _marginal_reason(An, Bn, lam))
    return records, NecessaryResult("fails", msg, "equilibria", equilibria=records,
                                    timings={"total": time.perf_counter() - t0})


def check_necessary(sigma1: System, domain: Domain | None = None, W_degree: int = 0,
                    W_variables=None, margin: float = 1e-6, solver: str = "clarabel",
                    search: bool = True) -> NecessaryResult:
    """Test Theorem 2's necessary condition: is Σ1 (zero input and disturbance) contracting?

    ``W_degree``/``W_variables`` shape the W11 searched for (default: constant); ``search=False``
    skips the SOS search (only the exact eigenvalue and equilibrium tests run).
    """
    t0 = time.perf_counter()
    domain = domain if domain is not None else Domain()
    f0, A, B = zero_input(sigma1)
    states = list(sigma1.states)
    if not A.free_symbols:
        return _lti(np.array(A, dtype=float).reshape(len(states), len(states)),
                    np.array(B, dtype=float).reshape(len(states), B.cols), t0)
    records, refuted = _equilibrium_test(f0, A, B, states, domain, t0)
    if refuted is not None:
        return refuted
    if not search:
        return NecessaryResult("unknown", "no equilibrium of Σ1 in the domain refutes it; the "
                               "SOS search for W11 was not run", "equilibria", equilibria=records,
                               timings={"total": time.perf_counter() - t0})
    return _sos_search(sigma1, f0, A, states, domain, W_degree, W_variables, margin, solver,
                       records, t0)


def _sos_search(sigma1, f0, A, states, domain, W_degree, W_variables, margin, solver, records,
                t0) -> NecessaryResult:
    names = {s.name: s for s in states}
    if W_degree and W_variables is None:
        w_states = states
    else:
        w_states = [names[v.name if isinstance(v, sp.Symbol) else v] for v in (W_variables or ())]
    if not W_degree:
        w_states = []
    pd = polynomial_data({"A": A}, f0, states, w_states, w_states, domain, order=states)
    prog = SOSProgram(pd.indeterminates)
    n = len(states)
    vnames = [v.name for v in pd.indeterminates]
    if w_states:
        W = prog.new_polynomial_matrix("W11", (n, n), symmetric=True,
                                       basis=pd.basis(w_states, W_degree, vnames))
        prog.add_sos_matrix(W - np.eye(n), on=pd.set_on(s.name for s in pd.chart_symbols(w_states)),
                            name="W11 >= I")
    else:
        W = prog.new_symmetric("W11", n)
        prog.add_psd(W - np.eye(n), name="W11 >= I")
    Ap = as_polynomial(pd.matrices["A"], pd.indeterminates)
    AW = Ap @ W
    X = -(AW + AW.T)
    Wdot = metric_derivative(W, pd.f, pd.charts)
    if Wdot is not None:
        X = X + Wdot
    X = X - margin * np.eye(n)
    used = [v for j, v in enumerate(X.variables) if X.exponents[:, j].any()]
    if used:
        prog.add_sos_matrix(X, on=pd.set_on(used), name="X11 > 0")
    else:
        prog.add_psd(X, name="X11 > 0")
    t1 = time.perf_counter()
    res = prog.solve(solver)
    timings = {"setup": t1 - t0, "solve": sum(res.timings.values()),
               "total": time.perf_counter() - t0}
    what = "constant W11" if not w_states else \
        f"W11 of degree {W_degree} in {[s.name for s in pd.chart_symbols(w_states)]}"
    if res.solved:
        W11 = res.polynomial(W)
        msg = (f"A {what} with W11 ⪰ I and A1W11 + W11A1ᵀ − Ẇ11 ⪯ −{margin:g}·I on the domain was "
               "found by SOS: Σ1 with zero input is contracting (necessary, not sufficient).")
        return NecessaryResult("holds", msg, "sos", equilibria=records, W11=W11, timings=timings,
                               notes=pd.notes)
    msg = (f"No {what} was found (solver status {res.status}, {res.solver_status}): the SOS "
           "search for a contraction metric of Σ1 failed. This is not a proof that none exists; "
           "try a higher W_degree, a smaller domain, or a stabilising feedback for Σ1.")
    return NecessaryResult("unknown", msg, "sos", equilibria=records, timings=timings,
                           notes=pd.notes)
