"""Reference SOS problems with known answers, shared by the solver, compiler and verifier tests.

Each function builds a fresh :class:`~sos_sim.sos.SOSProgram` and returns a :class:`Reference`:
the program, handles to its decision variables and constraints, the expected verdict (cvxpy's
status word) and, for optimisation problems, the known optimum of the handle ``objective``.

``certificate`` (when given) builds a hand-computed decision vector ``z`` (``z[0] = 1``) that
certifies the expected answer exactly, so the residual machinery can be tested without a solver.

==========================  ===========================================  ===========  ==========
problem                     question                                     verdict      value
==========================  ===========================================  ===========  ==========
motzkin                     x⁴y² + x²y⁴ − 3x²y² + 1 SOS?                 infeasible   —
motzkin_times_sum           (x² + y² + 1)·Motzkin SOS?                   optimal      —
quartic_lower_bound         max t: x⁴ − 3x² + y² + 1 − t SOS             optimal      −5/4
six_hump_camel              max t: camel(x, y) − t SOS                   optimal      −1.0316284535
interval_bound              max t: 1 + x − x² − t SOS on x(1 − x) ≥ 0    optimal      1
interval_bound_without_set  max t: 1 + x − x² − t SOS                    infeasible   —
psd_matrix                  [[x² + 1, x], [x, 1]] SOS matrix?            optimal      —
indefinite_matrix           [[x², x + 1], [x + 1, 1]] SOS matrix?        infeasible   —
moore_greitzer_lyapunov     V, −V̇ ⪰ ε|x|² (degree 2..4)                  optimal      —
circle_bound                max t: s + c − t SOS mod s² + c² = 1         optimal      −√2
==========================  ===========================================  ===========  ==========
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import sympy as sp

from sos_sim.sos import AffineExpr, SemialgebraicSet, SOSConstraint, SOSProgram
from sos_sim.sos.constraints import PSDBlock
from sos_sim.sos.gram import upper_index

x, y, s, c, x1, x2 = sp.symbols("x y s c x1 x2")

MOTZKIN = x**4 * y**2 + x**2 * y**4 - 3 * x**2 * y**2 + 1
SIX_HUMP_CAMEL = (
    4 * x**2 - sp.Rational(21, 10) * x**4 + x**6 / 3 + x * y - 4 * y**2 + 4 * y**4
)
SIX_HUMP_CAMEL_MIN = -1.031628453489877  # at (±0.0898, ∓0.7127); the SOS bound is exact
MOORE_GREITZER = (
    -x2 - sp.Rational(3, 2) * x1**2 - sp.Rational(1, 2) * x1**3,
    3 * x1 - x2,
)


@dataclass
class Reference:
    """A reference problem: the program, its handles and the known answer."""

    name: str
    program: SOSProgram
    status: str  # expected cvxpy status: "optimal" or "infeasible"
    constraints: dict[str, SOSConstraint] = field(default_factory=dict)
    handles: dict[str, AffineExpr] = field(default_factory=dict)
    objective: AffineExpr | None = None  # the handle whose optimal value is known
    value: float | None = None
    tol: float = 1e-5  # on |value(objective) − value|
    certificate: Callable[[], np.ndarray] | None = None  # a hand-computed z proving the answer
    notes: str = ""


# ---------------------------------------------------------------------- canned-solution helpers
def gram_entries(z: np.ndarray, block: PSDBlock, entries: dict[tuple[str, str], float]) -> None:
    """Write Gram entries given by basis labels (``("1", "x^2")``) into ``z`` (upper triangle)."""
    labels = block.basis.labels()
    for (a, b), v in entries.items():
        i, j = sorted((labels.index(a), labels.index(b)))
        z[block.start + upper_index(i, j, block.k)] = v


def decision_vector(prog: SOSProgram) -> np.ndarray:
    """The all-zero decision vector ``[1, 0, …, 0]`` of ``prog``."""
    z = np.zeros(prog.n_cols)
    z[0] = 1.0
    return z


def column(expr: AffineExpr) -> int:
    """The decision column of a scalar decision variable (``new_scalar``)."""
    cols = expr.L[:, 1:].nonzero()[1]
    assert cols.size == 1, f"{expr!r} is not a single decision variable"
    return int(cols[0]) + 1


# ---------------------------------------------------------------------- problems
def motzkin() -> Reference:
    """Nonnegative (AM–GM) but not a sum of squares."""
    prog = SOSProgram([x, y])
    con = prog.add_sos(MOTZKIN, name="motzkin")
    return Reference("motzkin", prog, "infeasible", {"motzkin": con})


def motzkin_times_sum() -> Reference:
    """(x² + y² + 1) · Motzkin is a sum of squares (a classical multiplier certificate)."""
    prog = SOSProgram([x, y])
    con = prog.add_sos(sp.expand((x**2 + y**2 + 1) * MOTZKIN), name="motzkin_times_sum")
    return Reference("motzkin_times_sum", prog, "optimal", {"sos": con})


def quartic_lower_bound() -> Reference:
    """x⁴ − 3x² + y² + 1 ≥ −5/4 with equality at x² = 3/2, y = 0: (x² − 3/2)² + y²."""
    prog = SOSProgram([x, y])
    t = prog.new_scalar("t")
    con = prog.add_sos(x**4 - 3 * x**2 + y**2 + 1 - t, name="bound")
    prog.maximize(t)

    def certificate() -> np.ndarray:
        z = decision_vector(prog)
        z[column(t)] = -1.25
        gram_entries(z, con.gram, {("1", "1"): 2.25, ("1", "x^2"): -1.5, ("x^2", "x^2"): 1.0,
                                   ("y", "y"): 1.0})
        return z

    return Reference("quartic_lower_bound", prog, "optimal", {"bound": con}, {"t": t}, t, -1.25,
                     certificate=certificate)


def six_hump_camel() -> Reference:
    """The six-hump camel function; its degree-6 SOS lower bound equals the global minimum."""
    prog = SOSProgram([x, y])
    t = prog.new_scalar("t")
    con = prog.add_sos(SIX_HUMP_CAMEL - t, name="bound")
    prog.maximize(t)
    return Reference("six_hump_camel", prog, "optimal", {"bound": con}, {"t": t}, t,
                     SIX_HUMP_CAMEL_MIN)


def interval_bound() -> Reference:
    """min of 1 + x − x² on [0, 1] is 1 (at both ends); needs the multiplier of x(1 − x) ≥ 0.

    The certificate is unique: p − 1 = x − x² = σ0 + σ1·x(1 − x) forces σ1 = 1, σ0 = 0.
    """
    prog = SOSProgram([x])
    t = prog.new_scalar("t")
    con = prog.add_sos(1 + x - x**2 - t, on=SemialgebraicSet([x * (1 - x)]), name="bound")
    prog.maximize(t)

    def certificate() -> np.ndarray:
        z = decision_vector(prog)
        z[column(t)] = 1.0
        gram_entries(z, con.multipliers[0][1], {("1", "1"): 1.0})
        return z

    return Reference("interval_bound", prog, "optimal", {"bound": con}, {"t": t}, t, 1.0,
                     certificate=certificate)


def interval_bound_without_set() -> Reference:
    """The same bound without the set: 1 + x − x² − t has a negative leading term, never SOS."""
    prog = SOSProgram([x])
    t = prog.new_scalar("t")
    con = prog.add_sos(1 + x - x**2 - t, name="bound")
    prog.maximize(t)
    return Reference("interval_bound_without_set", prog, "infeasible", {"bound": con}, {"t": t})


def psd_matrix() -> Reference:
    """[[x² + 1, x], [x, 1]]: vᵀMv = (x v0 + v1)² + v0²."""
    prog = SOSProgram([x])
    con = prog.add_sos_matrix(sp.Matrix([[x**2 + 1, x], [x, 1]]), name="matrix")

    def certificate() -> np.ndarray:
        z = decision_vector(prog)
        gram_entries(z, con.gram, {("v0*1", "v0*1"): 1.0, ("v0*x", "v0*x"): 1.0,
                                   ("v0*x", "v1*1"): 1.0, ("v1*1", "v1*1"): 1.0})
        return z

    return Reference("psd_matrix", prog, "optimal", {"matrix": con}, certificate=certificate)


def indefinite_matrix() -> Reference:
    """[[x², x + 1], [x + 1, 1]] has determinant −2x − 1 < 0 at x = 0: not PSD, so not SOS."""
    prog = SOSProgram([x])
    con = prog.add_sos_matrix(sp.Matrix([[x**2, x + 1], [x + 1, 1]]), name="matrix")
    return Reference("indefinite_matrix", prog, "infeasible", {"matrix": con})


def moore_greitzer_lyapunov(eps: float = 1e-3) -> Reference:
    """A quartic Lyapunov function of the Moore–Greitzer jet-engine model (Aylward et al.)

        ẋ1 = −x2 − 3/2 x1² − 1/2 x1³,   ẋ2 = 3 x1 − x2,

    with V − ε|x|² SOS and −V̇ − ε|x|² SOS (V of degree 2..4, so V(0) = 0 and ∇V(0) = 0).
    """
    prog = SOSProgram([x1, x2])
    V = prog.new_polynomial("V", 4, min_degree=2)
    Vdot = V.diff(x1) * MOORE_GREITZER[0] + V.diff(x2) * MOORE_GREITZER[1]
    r2 = x1**2 + x2**2
    pos = prog.add_sos(V - eps * r2, name="V_positive")
    dec = prog.add_sos(-Vdot - eps * r2, name="V_decreasing")
    return Reference("moore_greitzer_lyapunov", prog, "optimal",
                     {"V_positive": pos, "V_decreasing": dec}, {"V": V, "Vdot": Vdot},
                     notes=f"eps={eps}")


def circle_bound() -> Reference:
    """max of −(s + c) on the circle is √2, so max t with s + c − t ≥ 0 there is −√2.

    Certificate (unique): t = −√2 and λ = −1/√2 leave
    σ0 = s + c + √2 − λ(s² + c² − 1) = (1/√2)·[(s + 1/√2)² + (c + 1/√2)²].
    """
    prog = SOSProgram([s, c])
    t = prog.new_scalar("t")
    con = prog.add_sos(s + c - t, on=SemialgebraicSet(equalities=[s**2 + c**2 - 1]), name="bound")
    prog.maximize(t)
    mu = 1 / math.sqrt(2)

    def certificate() -> np.ndarray:
        z = decision_vector(prog)
        z[column(t)] = -math.sqrt(2)
        z[column(con.equality_multipliers[0][1][0, 0])] = -mu
        gram_entries(z, con.gram, {("1", "1"): mu, ("1", "s"): 0.5, ("1", "c"): 0.5,
                                   ("s", "s"): mu, ("c", "c"): mu})
        return z

    return Reference("circle_bound", prog, "optimal", {"bound": con}, {"t": t}, t, -math.sqrt(2),
                     certificate=certificate)


ALL = (
    motzkin,
    motzkin_times_sum,
    quartic_lower_bound,
    six_hump_camel,
    interval_bound,
    interval_bound_without_set,
    psd_matrix,
    indefinite_matrix,
    moore_greitzer_lyapunov,
    circle_bound,
)
WITH_CERTIFICATE = (quartic_lower_bound, interval_bound, psd_matrix, circle_bound)
