"""Assemble the Theorem 1 program for the methods sos, vertex and grid.

    sos      M(x, w) − margin·I SOS on the lifted domain (Putinar); box variables in which M is
             multi-affine (or affine in v², v entering only as v²) and on which W, Y do not depend
             are replaced by the end points of their interval first (exact, one LMI per vertex)
    vertex   the same when nothing else is left: one constant LMI per vertex (exact)
    grid     one constant LMI per grid point, with the original functions (NOT a proof)

    W − margin·I ⪰ 0 (constant W) or SOS on the domain of W's variables (polynomial W).

What is imposed is a :class:`Form`: by default Theorem 1 with W, Y decision variables; the two
stages of Theorem 3's route (:mod:`.theorem3`) change the matrix, the unknowns and the bounds on
W, and reuse everything else (lifting, vertices, grids, Killing equalities, congruences).
Programs log their solves (start, end, seconds) and grids their progress on the "sos_sim"
logger at INFO level.
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from ..sos import AffineExpr, SOSProgram
from ..systems import Composite, Domain, lift_trig
from .check import vectorise
from .errors import GRID_NEEDS_BOX, MethodError
from .identity import IdentitySource, Imposed, abstraction_records, name_meanings
from .lmi import (Congruence, Constants, LMIInfo, as_polynomial, directional_derivative,
                  evaluate_at, killing_residual, metric_derivative, theorem1_matrix)
from .objective import ObjectiveSpec
from .problem import Chart, PolynomialData, chart_basis

MAX_GRID_POINTS = 20000
GRID_PROGRESS_STEPS = 10  # log "grid point i/N" about every N/10 points

_log = logging.getLogger(__name__)


class LoggedProgram(SOSProgram):
    """An :class:`SOSProgram` that reports each solve (size, solver, status, seconds) on the
    "sos_sim" logger: the progress of a long run, whichever strategy calls ``solve``."""

    label = "program"

    def solve(self, solver: str = "clarabel", **options):
        largest = max((b.k for b in self.psd_blocks), default=0)
        _log.info("solve %s with %s: %d PSD block(s) (largest %d), %d SOS constraint(s), "
                  "%d decision columns", self.label, solver, len(self.psd_blocks), largest,
                  len(self.sos_constraints), self.n_cols - 1)
        t = time.perf_counter()
        res = super().solve(solver, **options)
        _log.info("solve %s: %s (%s: %s) in %.2f s", self.label, res.status, res.solver,
                  res.solver_status, time.perf_counter() - t)
        return res


class Form:
    """What a builder imposes; this base class is Theorem 1 with W, Y decision variables.

    Subclasses (:mod:`.theorem3`) override the three hooks.  ``extras`` is a dict the hooks may
    fill with expressions to read after the solve (it becomes :attr:`Built.extras`).
    """

    label = "Theorem 1"
    killing = True  # impose L_e W = 0 for the non-constant columns of E (W a decision)

    def unknowns(self, prog: SOSProgram, comp: Composite, charts, W_states, W_degree: int,
                 Y_states, Y_degree: int, cong: Congruence | None, extras: dict):
        """(W, Y) as expressions of ``prog`` (in the coordinates of ``cong``)."""
        return _metric_and_multiplier(prog, comp, charts, W_states, W_degree, Y_states,
                                      Y_degree)

    def metric_bounds(self, prog: SOSProgram, W: AffineExpr, margin: float,
                      cong: Congruence | None, extras: dict) -> list[tuple[str, AffineExpr]]:
        """(label, expression) pairs required PSD wherever W is: W ⪰ margin·I."""
        floor = cong.W_floor(margin) if cong else margin * np.eye(W.shape[0])
        return [("W >= margin I", W - floor)]

    def matrix(self, A, B, C, D, E, W: AffineExpr, Wdot, Y, constants: Constants, q_basis,
               symbols, schur: bool) -> tuple[AffineExpr, LMIInfo]:
        """The matrix required ⪰ margin·I at every point (vertex, grid point, or SOS)."""
        return theorem1_matrix(A, B, C, D, E, W, Wdot, Y, constants, q_basis, symbols,
                               schur=schur)


THEOREM1 = Form()


@dataclass(eq=False)
class Built:
    """A program ready to solve and the handles needed to read its solution."""

    program: SOSProgram
    W: AffineExpr
    Y: AffineExpr | None
    scalars: dict[str, AffineExpr]
    W_names: list[str]
    Y_names: list[str]
    meaning: dict[str, sp.Expr]
    details: dict = field(default_factory=dict)
    constant_lmis: list = field(default_factory=list)  # (label, M) free of indeterminates
    extras: dict[str, AffineExpr] = field(default_factory=dict)  # filled by the Form's hooks
    identity: IdentitySource | None = None  # sos / vertex programs: what the SOS identity is of


def decision_constants(prog: SOSProgram, spec: ObjectiveSpec,
                       rho_scale: float = 1.0) -> tuple[Constants, dict]:
    """Constants as numbers (fixed) or scalar decisions (free, >= 0), and the objective.

    ``rho_scale`` = s² of a :class:`Congruence`: the program's ρ̃ is ρ s² (a free "rho"
    decision stands for ρ̃)."""
    scalars: dict[str, AffineExpr] = {}
    values = {}
    for k in ("gamma", "delta", "mu"):
        if k in spec.weights:
            scalars[k] = prog.new_scalar(k)
            prog.add_inequality(scalars[k], name=f"{k} >= 0")
            values[k] = scalars[k]
        else:
            values[k] = spec.fixed[k]
    if spec.eta_free:
        scalars["rho"] = prog.new_scalar("rho")
        prog.add_inequality(scalars["rho"], name="rho >= 0")
        rho = scalars["rho"]
    else:
        rho = rho_scale / spec.fixed["eta"]
    if spec.weights:
        terms = [w * scalars[k] for k, w in spec.weights.items()]
        if spec.rho_weight > 0:
            terms.append((spec.rho_weight / rho_scale) * rho)
        obj = terms[0]
        for t in terms[1:]:
            obj = obj + t
        prog.minimize(obj)
    elif spec.maximize_eta:
        prog.minimize(rho)
    return Constants(values["gamma"], values["delta"], values["mu"], rho), scalars


def _metric_and_multiplier(prog, comp, charts, W_states, W_degree, Y_states, Y_degree):
    n, qd = comp.n, comp.qd
    names = prog.variables
    if W_states:
        W = prog.new_polynomial_matrix("W", (n, n), symmetric=True,
                                       basis=chart_basis(charts, W_states, W_degree, names))
    else:
        W = prog.new_symmetric("W", n)
    Y = None
    if qd:
        if Y_states:
            Y = prog.new_polynomial_matrix("Y", (qd, n),
                                           basis=chart_basis(charts, Y_states, Y_degree, names))
        else:
            Y = prog.new_polynomial_matrix("Y", (qd, n), degree=0)
    return W, Y


def _used(e: AffineExpr) -> list[str]:
    return [v for j, v in enumerate(e.variables) if e.exponents[:, j].any()]


def vertex_modes(pd: PolynomialData, excluded: set[sp.Symbol], max_vertices: int = 64):
    """Box variables that may be replaced by end points: ``{v: (mode, (a, b))}``.

    ``affine``: every entry of A, B, C, E and of f (for Ẇ) has degree <= 1 in v; ``even``: v
    occurs only as v² (then v² ranges over an interval and M is affine in it).  Products of
    such variables are allowed: λ_min of a multi-affine matrix is minimised at a vertex.
    """
    exprs = [e for m in pd.matrices.values() for e in m if e != 0] + list(pd.f.values())
    out = {}
    for v in pd.indeterminates:
        if v in excluded or v not in pd.bounds:
            continue
        powers = set()
        for e in exprs:
            if v in e.free_symbols:
                powers |= {m[0] for m in sp.Poly(e, v).monoms()}
        lo, hi = pd.bounds[v]
        if powers <= {0, 1}:
            out[v] = ("affine", (lo, hi))
        elif powers <= {0, 2}:
            # the end points of |v| themselves (not sqrt of their rounded squares): M is then
            # checked at v² = lo² and hi² exactly, which an exact re-check can confirm
            out[v] = ("even", (0.0 if lo <= 0 <= hi else min(abs(lo), abs(hi)),
                               max(abs(lo), abs(hi))))
        if 2 ** len(out) > max_vertices:
            del out[v]
            break
    return out


def _killing(prog, comp: Composite, pd: PolynomialData, W: AffineExpr, program_symbols,
             cong: Congruence | None) -> int:
    """Equalities L_e W = 0 for the columns of E that are not constant; returns their number."""
    count = 0
    for i in range(comp.qd):
        key = f"J{i}"
        if key not in pd.matrices:
            continue
        column = {x: pd.matrices["E"][k, i] for k, x in enumerate(comp.x)}
        J = as_polynomial(pd.matrices[key], program_symbols)
        if cong is not None:
            J = cong.jacobian(J)
        res = killing_residual(W, column, J, pd.charts, program_symbols)
        prog.add_equality(res, name=f"Killing condition, column {i} of Ed")
        count += 1
    return count


def build_symbolic(comp: Composite, pd: PolynomialData, spec: ObjectiveSpec, W_states,
                   W_degree, Y_states, Y_degree, margin: float, vertices: dict,
                   schur: bool, cong: Congruence | None = None,
                   form: Form | None = None) -> Built:
    """The sos / vertex program: one (matrix SOS or constant) LMI per vertex assignment,
    in the coordinates of ``cong`` when given; ``form`` says what is imposed (Theorem 1)."""
    t0 = time.perf_counter()
    form = form or THEOREM1
    chart_syms = set(pd.chart_symbols(list(W_states) + list(Y_states)))
    symbols = [v for v in pd.indeterminates if v not in vertices]
    prog = LoggedProgram(symbols)
    extras: dict = {}
    W, Y = form.unknowns(prog, comp, pd.charts, W_states, W_degree, Y_states, Y_degree, cong,
                         extras)
    constants, scalars = decision_constants(prog, spec, cong.s ** 2 if cong else 1.0)
    W_vars = [s.name for s in pd.chart_symbols(W_states)]
    metric = []
    for label, bound in form.metric_bounds(prog, W, margin, cong, extras):
        if W_states:
            con = prog.add_sos_matrix(bound, on=pd.set_on(W_vars), name=label)
            metric.append(Imposed(label, {}, con))
        else:
            prog.add_psd(bound, name=label)
            metric.append(Imposed(label, {}))
    n_killing = _killing(prog, comp, pd, W, symbols, cong) if form.killing else 0
    keys = list(vertices)
    assignments = list(itertools.product(*(vertices[v][1] for v in keys))) or [()]
    info, kinds, grams, constant, imposed = None, [], [], [], []
    for values in assignments:
        sub = dict(zip(keys, (sp.Float(x) for x in values)))
        mats = {k: (m.xreplace(sub) if sub else m) for k, m in pd.matrices.items()}
        f = {s: (e.xreplace(sub) if sub else e) for s, e in pd.f.items()}
        Wdot = metric_derivative(W, f, pd.charts)
        A, B, C, E = (as_polynomial(mats[k], symbols) if mats[k].cols else None
                      for k in ("A", "B", "C", "E"))
        if cong is not None:
            A, B, C, E = cong.apply(A, B, C, E)
        M, info = form.matrix(A, B, C, comp.D, E, W, Wdot, Y, constants, comp.Q_basis(),
                              symbols, schur)
        Mm = M - margin * np.eye(info.size)
        label = "M" + ("" if not sub else "[" + ", ".join(
            f"{v.name}={x:g}" for v, x in zip(keys, values)) + "]")
        used = _used(Mm)
        vertex = {v.name: float(x) for v, x in zip(keys, values)}
        if used:
            con = prog.add_sos_matrix(Mm, on=pd.set_on(used), name=label)
            kinds.append("sos")
            grams.append(con.gram.k)
            imposed.append(Imposed(label, vertex, con))
        else:
            prog.add_psd(Mm, name=label)
            kinds.append("psd")
            constant.append((label, M))
            imposed.append(Imposed(label, vertex))
    meaning = {v.name: pd.lift.substitution_back.get(v, v) for v in chart_syms}
    details = {"lmi_size": info.size, "full_size": info.full_size, "schur": info.schur,
               "n_lmis": len(assignments), "lmi_kinds": sorted(set(kinds)), "gram_sizes": grams,
               "indeterminates": [v.name for v in symbols], "killing_equalities": n_killing,
               "vertices": {v.name: [mode, list(vertices[v][1])] for v, (mode, _) in
                            ((v, vertices[v]) for v in keys)},
               "abstractions": pd.abstraction.describe(), "set": pd.describe()}
    prog.label = f"{form.label} ({'sos' if 'sos' in kinds else 'vertex'})"
    _log.info("built %s: %d LMI(s) of size %d (%s), Gram blocks %s, in %.2f s", prog.label,
              len(assignments), info.size, ", ".join(sorted(set(kinds))),
              sorted(set(grams)) or "none", time.perf_counter() - t0)
    parameters = [p for p, _, _ in pd.abstraction.parameters if p in set(pd.indeterminates)]
    source = IdentitySource(imposed, metric, info.eliminated, info.full_size,
                            name_meanings(pd, list(symbols) + list(keys) + parameters),
                            abstraction_records(pd, parameters))
    return Built(prog, W, Y, scalars, [s.name for s in pd.chart_symbols(W_states)],
                 [s.name for s in pd.chart_symbols(Y_states)], meaning, details, constant,
                 extras, source)


def _grid_axes(symbols, domain: Domain, grid) -> dict[sp.Symbol, np.ndarray]:
    axes = {}
    for v in sorted(symbols, key=lambda s: s.name):
        b = domain.bounds(v)
        if b is None:
            raise MethodError(GRID_NEEDS_BOX.format(name=v.name))
        count = grid.get(v.name, grid.get("__default__", 7)) if isinstance(grid, dict) \
            else int(grid)
        if count < 2:
            raise MethodError(f"grid: {v.name!r} needs at least 2 points, got {count}")
        axes[v] = np.linspace(b[0], b[1], count)
    return axes


def build_grid(comp: Composite, domain: Domain, spec: ObjectiveSpec, W_states, W_degree,
               Y_states, Y_degree, margin: float, grid, schur: bool,
               cong: Congruence | None = None, form: Form | None = None) -> Built:
    """One constant LMI per grid point with the original functions: NOT a proof.

    Logs "grid point i/N" about every tenth of the points (the slow part of a fine grid)."""
    t0 = time.perf_counter()
    form = form or THEOREM1
    f_w = [comp.f[comp.x.index(s)] for s in W_states]
    exprs = list(comp.A) + list(comp.B) + list(comp.C) + list(comp.E) + f_w
    lift = lift_trig(exprs, domain, avoid={s.name for s in comp.x + comp.w})
    charts = {s: Chart(s, lift.new_symbols[s]) if s in lift.new_symbols else Chart(s, (s,))
              for s in list(W_states) + list(Y_states)}
    chart_syms = [v for s in dict.fromkeys(list(W_states) + list(Y_states))
                  for v in charts[s].symbols]
    prog = LoggedProgram(chart_syms)
    extras: dict = {}
    W, Y = form.unknowns(prog, comp, charts, W_states, W_degree, Y_states, Y_degree, cong,
                         extras)
    constants, scalars = decision_constants(prog, spec, cong.s ** 2 if cong else 1.0)
    bounds = form.metric_bounds(prog, W, margin, cong, extras)
    used = set().union(*(e.free_symbols for e in exprs)) | set(W_states) | set(Y_states)
    axes = _grid_axes(used, domain, grid)
    total = int(np.prod([a.size for a in axes.values()])) if axes else 1
    if total > MAX_GRID_POINTS:
        raise MethodError(f"grid: {total} points exceed the limit {MAX_GRID_POINTS}; use fewer "
                          "points per axis or method='sos'")
    mesh = np.meshgrid(*axes.values(), indexing="ij") if axes else []
    points = {v.name: m.reshape(-1) for v, m in zip(axes, mesh)}
    A, B, C, E = (vectorise(M, points, total) for M in (comp.A, comp.B, comp.C, comp.E))
    F = vectorise(sp.Matrix(len(f_w), 1, f_w), points, total) if f_w else None
    dW = {s: directional_derivative(W, {s: sp.Integer(1)}, charts) for s in W_states}
    if not W_states:
        for label, bound in bounds:
            prog.add_psd(bound, name=label)
    info = None
    step = max(1, math.ceil(total / GRID_PROGRESS_STEPS))
    _log.info("grid: %d point(s) over %s", total,
              ", ".join(f"{v.name} ({a.size})" for v, a in axes.items()) or "no variable")
    for i in range(total):
        if (i + 1) % step == 0 or i + 1 == total:
            _log.info("grid point %d/%d", i + 1, total)
        vals = {}
        for s in chart_syms:
            base = next(st for st, ch in charts.items() if s in ch.symbols)
            x = float(points[base.name][i])
            ch = charts[base]
            vals[s.name] = x if not ch.lifted else (math.sin(x) if s == ch.symbols[0]
                                                     else math.cos(x))
        Wi = evaluate_at(W, vals)
        Yi = evaluate_at(Y, vals) if Y is not None else None
        Wdot = None
        for k, s in enumerate(W_states):
            if dW[s] is not None and F[i, k, 0] != 0:
                term = evaluate_at(dW[s], vals) * float(F[i, k, 0])
                Wdot = term if Wdot is None else Wdot + term
        if W_states:
            for label, bound in bounds:
                prog.add_psd(evaluate_at(bound, vals), name=f"{label} @ {i}")
        Ai, Bi, Ci, Ei = (as_polynomial(X[i]) if X.shape[2] else None for X in (A, B, C, E))
        if cong is not None:
            Ai, Bi, Ci, Ei = cong.apply(Ai, Bi, Ci, Ei)
        M, info = form.matrix(Ai, Bi, Ci, comp.D, Ei, Wi, Wdot, Yi, constants, comp.Q_basis(),
                              (), schur)
        prog.add_psd(M - margin * np.eye(info.size), name=f"M @ grid point {i}")
    meaning = {v.name: lift.substitution_back.get(v, v) for v in chart_syms}
    details = {"lmi_size": info.size, "full_size": info.full_size, "schur": info.schur,
               "n_lmis": total, "grid_points": {v.name: a.size for v, a in axes.items()},
               "indeterminates": [v.name for v in chart_syms]}
    prog.label = f"{form.label} (grid)"
    _log.info("built %s: %d LMI(s) of size %d in %.2f s", prog.label, total, info.size,
              time.perf_counter() - t0)
    return Built(prog, W, Y, scalars, [s.name for v in W_states for s in charts[v].symbols],
                 [s.name for v in Y_states for s in charts[v].symbols], meaning, details,
                 extras=extras)
