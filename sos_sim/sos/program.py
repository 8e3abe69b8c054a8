"""The modelling front end: decision variables, SOS / PSD / linear constraints and an objective.

    add_sos(p)                 p = σ0                          σ0 SOS (Gram matrix ⪰ 0)
    add_sos(p, on=K)           p = σ0 + Σ σ_i g_i + Σ λ_j h_j  σ SOS, λ free     (Putinar)
    add_sos_matrix(M, on=K)    the same with vᵀ M v, σ SOS matrices, Λ free symmetric matrices
    add_psd(M)                 M = S                           S ⪰ 0 (M free of indeterminates)

Every constraint becomes rows of one sparse linear system ``A [1; z] = 0`` over the decision
vector ``z`` plus PSD blocks; :mod:`.compile` hands that system to cvxpy.
"""

from __future__ import annotations

import contextlib
import functools
import itertools
from typing import Sequence

import numpy as np
import scipy.sparse as sps
import sympy as sp

from ..poly import monomials as mono
from ..poly.errors import VariableError
from .basis import MonomialBasis, admissible_degree, full_basis, newton_basis, sos_support
from .constraints import FreeBlock, LinearConstraint, PSDBlock, SOSConstraint
from .errors import DegreeError, EmptyProgramError, NotSymmetricError, SOSError
from .expression import AffineExpr, as_expr, common_program, sum_exprs
from .gram import gram_expression, upper_index
from .sets import SemialgebraicSet

_ids = itertools.count(1)


def _atomic(method):
    """Run a constraint-adding method so that an error leaves the program as it was."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        with self._transaction():
            return method(self, *args, **kwargs)

    return wrapper


class SOSProgram:
    """A sum-of-squares program in the indeterminates ``variables`` (sympy Symbols or names)."""

    def __init__(self, variables: Sequence = ()) -> None:
        names = [str(v) for v in variables]
        if len(set(names)) != len(names):
            raise VariableError(f"duplicate indeterminates in {names}")
        for v in variables:
            if not isinstance(v, (str, sp.Symbol)):
                raise VariableError(f"indeterminates must be sympy Symbols or names, got {v!r}")
        self.variables: tuple[str, ...] = tuple(names)
        self.id = next(_ids)
        self.n_cols = 1
        self.free_blocks: list[FreeBlock] = []
        self.psd_blocks: list[PSDBlock] = []
        self.sos_constraints: list[SOSConstraint] = []
        self._eq_rows: list[sps.csr_matrix] = []
        self._eq_labels: list[str] = []
        self._n_eq = 0
        self._ineq_rows: list[sps.csr_matrix] = []
        self.objective: AffineExpr | None = None
        self.sense = "min"
        self._names: set[str] = set()

    # ------------------------------------------------------------------ variables
    def _claim(self, name: str) -> str:
        if name in self._names:
            raise SOSError(f"a decision variable named {name!r} already exists; pick another name")
        self._names.add(name)
        return name

    @contextlib.contextmanager
    def _transaction(self):
        """Undo every block, column, row and name added inside the block if it raises."""
        saved = (self.n_cols, len(self.free_blocks), len(self.psd_blocks), len(self.sos_constraints),
                 len(self._eq_rows), self._n_eq, len(self._ineq_rows), set(self._names))
        try:
            yield
        except BaseException:
            (self.n_cols, n_free, n_psd, n_sos, n_rows, self._n_eq, n_ineq, self._names) = saved
            del self.free_blocks[n_free:], self.psd_blocks[n_psd:], self.sos_constraints[n_sos:]
            del self._eq_rows[n_rows:], self._eq_labels[n_rows:], self._ineq_rows[n_ineq:]
            raise

    def _free(self, name: str, n: int) -> int:
        start = self.n_cols
        self.free_blocks.append(FreeBlock(name, start, n))
        self.n_cols += n
        return start

    def _unit_expr(self, variables, exps, shape, cols, name) -> AffineExpr:
        rows = np.arange(len(cols))
        L = sps.csr_matrix((np.ones(len(cols)), (rows, cols)), shape=(len(cols), self.n_cols))
        e = AffineExpr(variables, exps, shape, L, self.id, name)
        return e

    def new_scalar(self, name: str) -> AffineExpr:
        """A free scalar decision variable."""
        start = self._free(self._claim(name), 1)
        return self._unit_expr(self.variables, np.zeros((1, len(self.variables))), (), [start], name)

    def new_symmetric(self, name: str, n: int) -> AffineExpr:
        """A free symmetric ``n × n`` decision matrix (its upper triangle is the unknown)."""
        n = _positive(n, "n")
        start = self._free(self._claim(name), n * (n + 1) // 2)
        self.free_blocks[-1].symmetric_size = n
        i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        cols = start + upper_index(np.minimum(i, j), np.maximum(i, j), n).reshape(-1)
        return self._unit_expr(self.variables, np.zeros((1, len(self.variables))), (n, n), cols, name)

    def new_polynomial(self, name: str, degree: int | None = None, *, basis=None,
                       min_degree: int = 0, variables: Sequence | None = None) -> AffineExpr:
        """A polynomial whose coefficients are unknowns, over a degree range or a given basis.

        ``variables`` restricts which indeterminates it may depend on.
        """
        return self.new_polynomial_matrix(name, (), degree=degree, basis=basis,
                                          min_degree=min_degree, variables=variables)

    def new_polynomial_matrix(self, name: str, shape, degree: int | None = None, *,
                              symmetric: bool = False, basis=None, min_degree: int = 0,
                              variables: Sequence | None = None) -> AffineExpr:
        """A polynomial matrix of ``shape`` with unknown coefficients (``symmetric`` ties (i,j), (j,i))."""
        shape = tuple(int(s) for s in shape)
        if len(shape) not in (0, 2) or any(s <= 0 for s in shape):
            raise SOSError(f"shape must be () or (rows, cols) with positive sizes, got {shape}")
        if symmetric and (len(shape) != 2 or shape[0] != shape[1]):
            raise SOSError(f"a symmetric polynomial matrix must be square, got shape {shape}")
        mons = self._monomials(degree, basis, min_degree, variables, name)
        S = int(np.prod(shape)) if shape else 1
        T = mons.shape[0]
        if symmetric:
            n = shape[0]
            per = n * (n + 1) // 2
            i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
            local = upper_index(np.minimum(i, j), np.maximum(i, j), n).reshape(-1)
        else:
            per = S
            local = np.arange(S)
        start = self._free(self._claim(name), T * per)
        cols = (start + np.arange(T)[:, None] * per + local[None, :]).reshape(-1)
        return self._unit_expr(self.variables, mons, shape, cols, name)

    def _monomials(self, degree, basis, min_degree, variables, name) -> np.ndarray:
        allowed = self.variables if variables is None else tuple(str(v) for v in variables)
        unknown = [v for v in allowed if v not in self.variables]
        if unknown:
            raise VariableError(f"{name}: variables {unknown} are not indeterminates of the program")
        if basis is not None:
            mons = np.asarray(basis, dtype=np.int64)
            if mons.ndim != 2 or mons.shape[1] != len(self.variables):
                raise SOSError(
                    f"{name}: basis must be an array of exponent rows with {len(self.variables)} "
                    f"columns (one per variable {self.variables}), got shape {mons.shape}"
                )
            return mons
        if degree is None:
            raise SOSError(f"{name}: give degree=... or basis=...")
        if int(degree) != degree or degree < 0:
            raise DegreeError(f"{name}: degree must be a non-negative integer, got {degree!r}")
        sub = mono.monomials_up_to(len(allowed), int(degree), int(min_degree))
        return mono.remap_columns(sub, allowed, self.variables)

    def _new_psd(self, name: str, k: int, basis: MonomialBasis | None) -> PSDBlock:
        block = PSDBlock(name, self.n_cols, k, basis)
        if k:  # an empty Gram matrix (e.g. for the zero polynomial) has no unknowns to solve for
            self.psd_blocks.append(block)
        self.n_cols += block.n_cols
        return block

    def new_sos_matrix(self, name: str, n: int, degree: int) -> tuple[AffineExpr, PSDBlock]:
        """An ``n × n`` SOS matrix polynomial of even ``degree`` (full basis) and its Gram block."""
        if degree % 2:
            raise DegreeError(f"{name}: an SOS multiplier needs an even degree, got {degree}")
        basis = full_basis(self.variables, n, degree // 2)
        block = self._new_psd(self._claim(name), basis.size, basis)
        expr = gram_expression(basis, block.start, self.n_cols)
        expr.program_id = self.id
        return expr, block

    def new_sos_polynomial(self, name: str, degree: int) -> AffineExpr:
        """A scalar SOS polynomial of even ``degree`` (its Gram matrix is a PSD block)."""
        expr, _ = self.new_sos_matrix(name, 1, degree)
        return expr[0, 0]

    # ------------------------------------------------------------------ constraints
    def _expr(self, value, what: str) -> AffineExpr:
        e = as_expr(value, self.variables)
        if e is NotImplemented:
            raise SOSError(f"{what}: cannot use an object of type {type(value).__name__}")
        common_program(e.program_id, self.id)
        used = [v for j, v in enumerate(e.variables) if np.any(e.exponents[:, j])]
        undeclared = [v for v in used if v not in self.variables]
        if undeclared:
            raise VariableError(
                f"{what}: {undeclared} appear in the expression but are not indeterminates of the "
                f"program {self.variables}; declare them in SOSProgram(variables=...) or substitute values"
            )
        keep = [v for v in e.variables if v in self.variables]
        idx = [e.variables.index(v) for v in keep]
        e = AffineExpr(tuple(keep), e.exponents[:, idx], e.shape, e.L, e.program_id, e.name)
        return e.with_variables(self.variables).with_columns(self.n_cols)

    def _add_rows(self, L: sps.csr_matrix, label: str) -> slice:
        L = sps.csr_matrix(L)
        keep = np.diff(L.indptr) > 0
        L = L[keep]
        start = self._n_eq
        self._eq_rows.append(L)
        self._eq_labels.append(label)
        self._n_eq += L.shape[0]
        return slice(start, self._n_eq)

    def add_equality(self, expr, name: str | None = None) -> slice:
        """``expr == 0`` as a polynomial identity (every coefficient of every entry is zero)."""
        e = self._expr(expr, name or "equality")
        return self._add_rows(e.L, name or f"equality{len(self._eq_rows)}")

    def add_inequality(self, expr, name: str | None = None) -> None:
        """``expr >= 0`` entrywise; ``expr`` must not depend on the indeterminates."""
        e = self._expr(expr, name or "inequality")
        _require_constant(e, "add_inequality", "add_sos")
        L = sps.csr_matrix(e.L)
        self._ineq_rows.append(L[np.diff(L.indptr) > 0])

    def add(self, constraint: LinearConstraint):
        """Add a constraint made with ``>=`` / ``<=`` (``expr >= 0`` or ``expr == 0``)."""
        if constraint.sense == "ge":
            return self.add_inequality(constraint.expr)
        return self.add_equality(constraint.expr)

    @_atomic
    def add_psd(self, M, name: str | None = None) -> PSDBlock:
        """``M ⪰ 0`` for a symmetric matrix expression free of indeterminates."""
        name = self._claim(name or f"psd{len(self.psd_blocks)}")
        e = self._expr(M, name)
        _require_constant(e, "add_psd", "add_sos_matrix")
        if e.is_scalar:
            e = e._broadcast((1, 1))
        _check_symmetric(e, name)
        k = e.shape[0]
        block = self._new_psd(name, k, full_basis(self.variables, k, 0))
        slack = gram_expression(block.basis, block.start, self.n_cols)
        self._add_rows(_upper_rows(self._expr(e - slack, name)), name)
        return block

    def add_sos(self, p, on: SemialgebraicSet | None = None, multiplier_degree: int | None = None,
                name: str | None = None) -> SOSConstraint:
        """``p`` is a sum of squares (on ``K`` when ``on`` is given, by Putinar multipliers).

        Terms of odd degree whose coefficients hold decision variables are allowed: the
        coefficient equations force the ones no Gram product can produce to zero.  Only a term
        of odd degree with a constant coefficient and no even degree above it is refused.
        """
        name = name or f"sos{len(self.sos_constraints)}"
        e = self._expr(p, name)
        if not e.is_scalar:
            raise SOSError(f"{name}: add_sos takes a scalar polynomial; use add_sos_matrix for a matrix")
        return self._add_sos(e._broadcast((1, 1)), on, multiplier_degree, name, matrix=False)

    def add_sos_matrix(self, M, on: SemialgebraicSet | None = None,
                       multiplier_degree: int | None = None, name: str | None = None) -> SOSConstraint:
        """The symmetric polynomial matrix ``M`` is SOS: ``vᵀ M v`` is SOS in ``(x, v)``."""
        name = name or f"sos{len(self.sos_constraints)}"
        e = self._expr(M, name)
        if e.is_scalar or e.shape[0] != e.shape[1]:
            raise NotSymmetricError(f"{name}: add_sos_matrix needs a square matrix, got shape {e.shape}")
        _check_symmetric(e, name)
        return self._add_sos(e, on, multiplier_degree, name, matrix=True)

    @_atomic
    def _add_sos(self, e: AffineExpr, on, multiplier_degree, name, matrix: bool) -> SOSConstraint:
        self._claim(name)
        r = e.shape[0]
        deg = e.degree()
        g_list, h_list = on.polynomials(self.variables) if on is not None else ([], [])
        top = max([deg] + [g.degree() for g in g_list] + [h.degree() for h in h_list])
        if on is None:
            _check_even_degree(e, name)
        target = top + (top % 2)
        parts = [e]  # the identity  e - Σ g σ - Σ h Λ - σ0 = 0, summed once at the end
        multipliers, eq_multipliers = [], []
        for i, g in enumerate(g_list):
            d = _multiplier_degree(multiplier_degree, target, g.degree(), name, f"inequality {i}")
            sigma, block = self.new_sos_matrix(f"{name}.sigma{i + 1}", r, d)
            multipliers.append((g, block))
            parts.append(-(g * self._expr(sigma, name)))
        for j, h in enumerate(h_list):
            d = max(target - h.degree(), 0)
            lam = self.new_polynomial_matrix(f"{name}.lambda{j + 1}", (r, r), degree=d, symmetric=True)
            eq_multipliers.append((h, lam))
            parts.append(-(h * lam))
        parts = [self._expr(p, name) for p in parts]
        if len(parts) > 1:  # the remainder's structural support decides the basis
            parts = [self._expr(sum_exprs(parts), name)]
        basis = newton_basis(self.variables, _diagonal_supports(parts[0]))
        block = self._new_psd(f"{name}.gram", basis.size, basis)
        sigma0 = gram_expression(basis, block.start, self.n_cols)
        identity = self._expr(sum_exprs(parts + [-sigma0]), name)
        rows = self._add_rows(_upper_rows(identity), name)
        con = SOSConstraint(name, e, block, multipliers, eq_multipliers, rows, matrix)
        self.sos_constraints.append(con)
        return con

    # ------------------------------------------------------------------ objective
    def minimize(self, expr) -> None:
        self._set_objective(expr, "min")

    def maximize(self, expr) -> None:
        self._set_objective(expr, "max")

    def _set_objective(self, expr, sense: str) -> None:
        e = self._expr(expr, "objective")
        if not e.is_scalar:
            raise SOSError(f"the objective must be a scalar, got shape {e.shape}")
        _require_constant(e, "the objective", "a scalar decision variable bounding it")
        self.objective, self.sense = e, sense

    # ------------------------------------------------------------------ assembled system
    def equality_system(self) -> sps.csr_matrix:
        """All equality rows, ``A [1; z] = 0``, padded to the current number of columns."""
        return self._stacked(self._eq_rows)

    def inequality_system(self) -> sps.csr_matrix:
        """All inequality rows, ``A [1; z] >= 0``."""
        return self._stacked(self._ineq_rows)

    def _stacked(self, blocks: list[sps.csr_matrix]) -> sps.csr_matrix:
        mats = []
        for L in blocks:
            L = L.copy()
            L.resize((L.shape[0], self.n_cols))
            mats.append(L)
        return sps.vstack(mats, format="csr") if mats else sps.csr_matrix((0, self.n_cols))

    def objective_vector(self) -> np.ndarray:
        c = np.zeros(self.n_cols)
        if self.objective is not None:
            row = self.objective.with_columns(self.n_cols).L
            if row.shape[0]:
                c = np.asarray(row.sum(axis=0)).reshape(-1)
        return c

    def check_not_empty(self) -> None:
        if self._n_eq == 0 and not self._ineq_rows and not self.psd_blocks and self.objective is None:
            raise EmptyProgramError(
                "the program has no constraints and no objective; add_sos / add_psd / add_inequality first"
            )

    def solve(self, solver: str = "clarabel", *, time_limit: float | None = None, **options):
        """Solve with cvxpy; see :func:`sos_sim.sos.solve.solve_program` for the options.

        ``time_limit`` is in seconds per solver attempt (``None``: a default from the program's
        size, 0 or ``math.inf``: none).
        """
        from .solve import solve_program

        return solve_program(self, solver=solver, time_limit=time_limit, **options)


# ---------------------------------------------------------------------- helpers
def _positive(n, what: str) -> int:
    if int(n) != n or n <= 0:
        raise SOSError(f"{what} must be a positive integer, got {n!r}")
    return int(n)


def _require_constant(e: AffineExpr, where: str, instead: str) -> None:
    dep = e.support_terms() & np.any(e.exponents != 0, axis=1)
    if np.any(dep):
        t = e.exponents[np.nonzero(dep)[0][0]]
        m = _monomial_text(e.variables, t)
        raise SOSError(f"{where} must not depend on the indeterminates (it has a term in {m}); use {instead}")


def _check_symmetric(e: AffineExpr, name: str) -> None:
    r = e.shape[0]
    perm = np.arange(r * r).reshape(r, r).T.reshape(-1)
    rows = (np.arange(e.n_terms)[:, None] * (r * r) + perm[None, :]).reshape(-1)
    diff = sps.csr_matrix(e.L - e.L[rows])
    diff.eliminate_zeros()
    if diff.nnz and np.max(np.abs(diff.data)) > 1e-12 * max(1.0, np.max(np.abs(e.L.data), initial=0)):
        bad = np.nonzero(np.diff(sps.csr_matrix(np.abs(diff) > 1e-12).indptr))[0]
        r, c = e.shape
        entry = int(bad[0]) % (r * c) if bad.size else 0
        raise NotSymmetricError(
            f"{name}: the matrix is not symmetric (entry ({entry // c}, {entry % c}) differs from its "
            "transpose); pass (M + M.T)/2 if that is what you mean"
        )


def _upper_rows(e: AffineExpr) -> sps.csr_matrix:
    r = e.shape[0]
    i, j = np.divmod(np.arange(r * r), r)
    upper = np.nonzero(i <= j)[0]
    rows = (np.arange(e.n_terms)[:, None] * (r * r) + upper[None, :]).reshape(-1)
    return e.L[rows]


def _fixed_entries(e: AffineExpr) -> np.ndarray:
    """``(T, S)`` mask of coefficients that are non-zero constants (free of decision variables)."""
    L = sps.csr_matrix(e.L)
    constant = np.asarray(L[:, 0].toarray()).reshape(-1) != 0
    free_of_decisions = np.diff(sps.csr_matrix(L[:, 1:]).indptr) == 0
    return (constant & free_of_decisions).reshape(e.entry_support().shape)


def _diagonal_supports(e: AffineExpr) -> list[np.ndarray]:
    """Per diagonal entry, the support an SOS instance can have (see :func:`.basis.sos_support`):
    each diagonal entry of an SOS matrix is itself SOS."""
    r = e.shape[0]
    sup = e.entry_support()
    fixed = _fixed_entries(e)
    out = []
    for d in np.arange(r) * (r + 1):
        exps = e.exponents[sup[:, d]]
        out.append(exps[sos_support(exps, fixed[sup[:, d], d])])
    return out


def _check_even_degree(e: AffineExpr, name: str) -> None:
    """Refuse only what no choice of the decision variables can make SOS: a term of odd degree
    with a constant coefficient and no even degree above it (``vᵀ M v`` for a matrix)."""
    sup = e.support_terms()
    fixed = _fixed_entries(e).any(axis=1) & sup
    degs = e.exponents.sum(axis=1)
    if admissible_degree(degs[sup], fixed[sup]) is not None:
        return
    d = int(degs[fixed].max())
    idx = np.nonzero(fixed & (degs == d))[0][0]
    above = " and every term above it has odd degree" if degs[sup].max() > d else ""
    raise DegreeError(
        f"{name}: degree {d} is odd, so it cannot be a sum of squares (odd leading term "
        f"{_monomial_text(e.variables, e.exponents[idx])} has a constant coefficient{above}); "
        "add a set with on=... or fix the degree"
    )


def _multiplier_degree(given, target, g_degree, name, which) -> int:
    if given is not None:
        d = int(given)
        if d < 0 or d % 2:
            raise DegreeError(f"{name}: multiplier_degree must be even and >= 0, got {given}")
        return d
    d = target - g_degree
    return max(d - (d % 2), 0)


def _monomial_text(variables, exponents) -> str:
    return "*".join(f"{v}^{k}" if k > 1 else v for v, k in zip(variables, exponents) if k) or "1"
