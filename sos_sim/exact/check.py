"""``verify --exact``: prove a certificate's claim in exact rational arithmetic, or say which step failed.

    constants    γ, δ, μ, η > 0
    rebuild      M(x, w) of Theorem 1 from the certificate alone (:mod:`.theorem1`)
    abstractions the compiler's recorded interval abstractions hold (outward-rounded enclosures)
    killing      Ed's columns are Killing fields of W: the residual is exactly 0 (mod sin²+cos²=1)
    metric       W ⪰ 1e-9·I: exact LDLᵀ (constant W) or the stored SOS identity (polynomial W)
    vertices     the end points of every vertex variable are covered and M is affine in each
    lmi ...      per vertex: for a constant LMI, M ⪰ 0 by exact LDLᵀ; for an SOS LMI, M is
                 transformed exactly as the program was (congruence K M Kᵀ, Schur complement over
                 a constant block proved ≻ 0, minus the margin) and the stored SOS identity is
                 re-checked by :func:`.identity.check_identity`

Interval parameters (non-polynomial Jacobian entries, enclosed with outward rounding) are
supported for constant LMIs; an SOS certificate that needs them is reported as not provable
here.  The result is "proved exactly" only if every step passed.
"""

from __future__ import annotations

import itertools
import os
import time
from dataclasses import dataclass, field
from typing import Any

from ..certificate import TOLERANCES, Certificate, parse_expression, read_certificate
from .identity import DEFAULT_BITS, IdentityError, check_identity
from .intervals import IntervalError, contains, enclose
from .ldl import prove_psd
from .lifting import NotPolynomial
from .matrix import ExactMatrix
from .rational import BACKEND, as_float, rational
from .theorem1 import ExactTheorem1, rebuild

W_MIN = repr(TOLERANCES.w_min)  # the format's bound W ⪰ w_min·I, as exact decimal text


@dataclass
class ExactStep:
    name: str
    passed: bool
    detail: str
    seconds: float


@dataclass
class ExactReport:
    """The outcome of the exact check of one certificate."""

    path: str
    proved: bool
    steps: list[ExactStep] = field(default_factory=list)
    seconds: float = 0.0
    backend: str = BACKEND

    @property
    def failure(self) -> ExactStep | None:
        return next((s for s in self.steps if not s.passed), None)

    def summary(self) -> str:
        if self.proved:
            return f"{self.path}: proved exactly ({len(self.steps)} steps, {self.seconds:.1f} s)"
        f = self.failure
        return f"{self.path}: NOT proved exactly: step '{f.name}' failed: {f.detail}" if f \
            else f"{self.path}: NOT proved exactly"

    def to_dict(self) -> dict[str, Any]:
        return {"path": self.path, "proved": self.proved, "seconds": self.seconds,
                "backend": self.backend,
                "steps": [{"name": s.name, "passed": s.passed, "detail": s.detail,
                           "seconds": s.seconds} for s in self.steps]}


class _Failed(Exception):
    pass


class _Run:
    def __init__(self, report: ExactReport):
        self.report = report

    def step(self, name: str, fn):
        t = time.perf_counter()
        try:
            ok, detail = fn()
        except (NotPolynomial, IntervalError, IdentityError, ValueError, KeyError,
                TypeError, IndexError, AttributeError, ZeroDivisionError) as exc:
            ok, detail = False, f"{type(exc).__name__}: {exc}"
        self.report.steps.append(ExactStep(name, bool(ok), detail, time.perf_counter() - t))
        if not ok:
            raise _Failed


def check_exact(cert: Certificate | str | os.PathLike, *,
                bits: int = DEFAULT_BITS) -> ExactReport:
    """Prove the certificate's claim exactly (see the module docstring)."""
    t0 = time.perf_counter()
    path = "<certificate>"
    if not isinstance(cert, Certificate):
        path = str(cert)
        cert = read_certificate(cert)
    report = ExactReport(path, False)
    run = _Run(report)
    try:
        _check(cert, run, bits)
        report.proved = True
    except _Failed:
        pass
    except (AttributeError, TypeError, KeyError, IndexError, ValueError) as exc:
        report.steps.append(ExactStep("identity data", False, "the sos_identity field is "
                                      f"malformed ({type(exc).__name__}: {exc})", 0.0))
    report.seconds = time.perf_counter() - t0
    return report


def _check(cert: Certificate, run: _Run, bits: int) -> None:
    constants = cert.constants.as_dict()

    def positive():
        bad = {k: v for k, v in constants.items() if not rational(v) > 0}
        return (not bad, f"not positive: {bad}" if bad else "gamma, delta, mu, eta > 0")

    run.step("constants", positive)
    kind = cert.method.get("kind")
    ident = cert.raw.get("sos_identity")
    if kind not in ("sos", "vertex"):
        run.step("method", lambda: (False, f"method {kind!r} is not a proof on the domain "
                                    "(only sos and vertex certificates can be proved)"))
    if not isinstance(ident, dict):
        run.step("identity data", lambda: (False, "the certificate has no sos_identity field; "
                                           "re-run sos-sim certify (it stores one by default)"))
    holder: dict[str, ExactTheorem1] = {}

    def do_rebuild():
        th = rebuild(cert)
        holder["th"] = th
        return True, (f"M is {th.size} x {th.size} over {len(th.ring.variables)} variables, "
                      f"{len(th.parameters)} interval parameter(s)")

    run.step("rebuild", do_rebuild)
    th = holder["th"]
    if ident.get("abstractions"):
        run.step("abstractions", lambda: _abstractions(cert, ident["abstractions"]))
    run.step("killing", lambda: _killing(th))
    run.step("metric", lambda: _metric(th, cert, ident, bits))
    records = ident.get("lmis", [])
    if not records:
        run.step("lmis", lambda: (False, "the identity data lists no LMI"))
    if all(r.get("kind") == "psd" for r in records):
        _vertex_lmis(th, cert, records, run)
    else:
        _sos_lmis(th, cert, ident, records, run, bits)


def _abstractions(cert: Certificate, records) -> tuple[bool, str]:
    """The compiler's interval abstractions (p = expression in [lo, hi]) hold on the box: an
    outward-rounded enclosure of the expression lies inside the stored interval."""
    box = cert.problem.domain.box
    done = []
    for rec in records:
        node = parse_expression(rec["expression"], cert.problem.names)
        lo, hi = enclose(node, box, pieces=8)
        a, b = (float(v) for v in rec["interval"])
        if not contains((a, b), (lo, hi)):
            return False, (f"{rec['name']} = {rec['expression']} ranges over at least "
                           f"[{float(lo):.17g}, {float(hi):.17g}] on the box, outside the stored "
                           f"interval [{a!r}, {b!r}]")
        done.append(f"{rec['name']} = {rec['expression']} in [{a:.12g}, {b:.12g}]")
    return True, "; ".join(done) + " (outward-rounded enclosures)"


def _killing(th: ExactTheorem1):
    worst = 0
    for K in th.killing:
        R = K.map(th.ring.reduce)
        worst = max(worst, R.max_abs_coefficient())
    if worst:
        return False, f"a Killing residual coefficient is {as_float(worst):.3g}, not 0"
    return True, f"{len(th.killing)} column(s) of Ed, residual exactly 0"


def _metric(th: ExactTheorem1, cert: Certificate, ident: dict, bits: int):
    W = th.W
    floor = rational(W_MIN)
    n = W.shape[0]
    if W.is_constant():
        values = W.constant_value()
        shifted = [[values[i][j] - (floor if i == j else 0) for j in range(n)] for i in range(n)]
        verdict = prove_psd(shifted)
        if not verdict.psd:
            return False, f"W - 1e-9 I is not PSD: {verdict.detail}"
        return True, f"W - 1e-9 I {verdict.detail}"
    margin = rational(ident.get("margin", 0.0))
    if margin < floor:
        return False, f"the stored margin {as_float(margin):g} is below 1e-9"
    records = [r for r in ident.get("metric", []) if r.get("kind") == "sos"]
    if len(records) != 1:
        return False, "a polynomial W needs exactly one stored SOS record for W - margin I"
    target = W - ExactMatrix.identity(n, th.ring.variables, margin)
    cong = ident.get("congruence")
    if cong:
        Ti = _inverse(_square(cong["T"], n, "congruence T"))
        Km = ExactMatrix.from_constants(Ti, th.ring.variables)
        target = Km @ target @ Km.T
    res = check_identity(target, records[0], ident["variables"], ident.get("meaning", {}),
                         th.ring, cert.problem.domain.box, cert.problem.domain.constraints, bits)
    if not res.proved:
        return False, f"{res.label}: {res.failure}"
    return True, (f"W - margin I SOS on the domain (Gram {res.gram_size}: {res.psd_detail}; "
                  f"largest adjustment {res.max_adjustment:.3g})")


def _powers_of(M: ExactMatrix, name: str) -> set[int]:
    k = M.variables.index(name)
    return {e[k] for _, _, p in M.nonzero_entries() for e in p.terms}


def _vertex_values(cert: Certificate, records, th: ExactTheorem1, run: _Run):
    """{name: [values]} of the box variables the records substitute, checked to be enough.

    M affine in v: the values must reach both ends of v's box.  M a function of v² only and
    affine in it: the values' squares must reach both ends of the range of v² on the box.
    Every combination of the values must have its LMI (a multi-affine M is then ⪰ 0 on the
    whole box, a convex combination of those vertices)."""
    box = cert.problem.domain.box
    names = sorted({k for r in records for k in r.get("vertex", {})})
    box_names = [k for k in names if k in box]
    values = {k: sorted({rational(r["vertex"][k]) for r in records if k in r.get("vertex", {})})
              for k in box_names}

    def coverage():
        kinds = []
        for k in box_names:
            lo, hi = rational(box[k][0]), rational(box[k][1])
            vals, powers = values[k], _powers_of(th.M, k)
            if max(powers, default=0) <= 1:
                if not (vals[0] <= lo and vals[-1] >= hi):
                    return False, (f"the LMIs put {k} = {[as_float(v) for v in vals]}, which do "
                                   f"not reach both ends of its box [{box[k][0]}, {box[k][1]}]")
                kinds.append(f"{k} (affine)")
            elif powers <= {0, 2}:
                t_lo = 0 if lo <= 0 <= hi else min(lo * lo, hi * hi)
                t_hi = max(lo * lo, hi * hi)
                squares = [v * v for v in vals]
                if not (min(squares) <= t_lo and max(squares) >= t_hi):
                    return False, (f"{k} enters M as {k}^2 only, but the LMIs' values of {k}^2 "
                                   f"do not reach both ends of its range [{as_float(t_lo)}, "
                                   f"{as_float(t_hi)}]")
                kinds.append(f"{k} (through {k}^2)")
            else:
                return False, (f"M is not affine in the vertex variable {k}, nor in {k}^2 "
                               f"(powers {sorted(powers)})")
        seen = {tuple(rational(r["vertex"][k]) for k in box_names) for r in records}
        missing = [c for c in itertools.product(*(values[k] for k in box_names))
                   if c not in seen]
        if missing:
            return False, f"{len(missing)} vertex combination(s) of {box_names} have no LMI"
        if not box_names:
            return True, "no box variable is replaced by its end points"
        return True, f"{len(seen)} vertices of {', '.join(kinds)}"

    run.step("vertices", coverage)
    return box_names, values


def _vertex_lmis(th: ExactTheorem1, cert: Certificate, records, run: _Run) -> None:
    box_names, ends = _vertex_values(cert, records, th, run)
    box = cert.problem.domain.box
    intervals: dict[str, list] = {}

    def enclosures():
        for prm in th.parameters:
            lo, hi = enclose(prm.node, box, pieces=8)
            intervals[prm.name] = [rational(lo), rational(hi)]
            if th.M.degree_in(prm.name) > 1:
                return False, f"M is not affine in the parameter {prm.name}"
        return True, "; ".join(f"{p.where} in [{as_float(intervals[p.name][0]):.12g}, "
                               f"{as_float(intervals[p.name][1]):.12g}]"
                               for p in th.parameters) or "none needed"

    run.step("interval parameters", enclosures)
    keys = box_names + [p.name for p in th.parameters]
    lists = [ends[k] for k in box_names] + [intervals[p.name] for p in th.parameters]
    for combo in itertools.product(*lists):
        values = dict(zip(keys, combo))
        label = ", ".join(f"{k}={as_float(v):.6g}" for k, v in values.items()) or "M"

        def one(values=values):
            Mv = th.M.substitute(values)
            if not Mv.is_constant():
                return False, (f"M still depends on {sorted(Mv.variables_used())} at a vertex: "
                               "a constant LMI cannot prove it")
            verdict = prove_psd(Mv.constant_value())
            if not verdict.psd:
                return False, f"M is not PSD: {verdict.detail}"
            return True, f"M ({Mv.shape[0]} x {Mv.shape[0]}) {verdict.detail}"

        run.step(f"lmi [{label}]", one)


def _sos_lmis(th: ExactTheorem1, cert: Certificate, ident: dict, records, run: _Run,
              bits: int) -> None:
    if th.parameters:
        run.step("interval parameters", lambda: (False, (
            "non-polynomial Jacobian entries (" + ", ".join(p.where for p in th.parameters)
            + ") need interval parameters, which the exact check supports for constant "
            "(vertex) LMIs only")))
    box = cert.problem.domain.box
    stray = sorted({k for r in records for k in r.get("vertex", {}) if k not in box})
    if stray:
        run.step("vertices", lambda: (False, (
            f"the LMIs put values in for {stray}, which the domain box does not bound: an SOS "
            "LMI may only replace box variables by their end points")))
    _vertex_values(cert, records, th, run)
    z = th.sizes
    n, p, qd = z["n"], z["p"], z["qd"]
    variables = th.ring.variables
    cong = ident.get("congruence")
    K = None
    if cong:
        def make_K():
            nonlocal K
            Ti = _inverse(_square(cong["T"], n, "congruence T"))
            s = rational(cong["s"])
            if s == 0:
                return False, "the congruence scale s is 0"
            size = th.size
            rows = [[rational(0)] * size for _ in range(size)]
            for i in range(n):
                for j in range(n):
                    rows[i][j] = Ti[i][j]
            for i in range(n, size):
                rows[i][i] = s if n + p <= i < n + p + qd else rational(1)
            K = ExactMatrix.from_constants(rows, variables)
            return True, f"K = diag(T^-1, I, s I, I) with T {n} x {n} invertible (exact inverse)"

        run.step("congruence", make_K)
    schur = [int(i) for i in ident.get("schur_rows", [])]
    margin = rational(ident.get("margin", 0.0))
    if margin < 0:
        run.step("margin", lambda: (False, f"the stored margin {ident.get('margin')} is negative: "
                                    "the identity would prove M ⪰ -margin·I, not M ⪰ 0"))
    for rec in records:
        label = str(rec.get("label", "?"))

        def one(rec=rec):
            values = {k: rational(v) for k, v in rec.get("vertex", {}).items()}
            Mv = th.M.substitute(values) if values else th.M
            if K is not None:
                Mv = K @ Mv @ K.T
            if schur:
                keep = [i for i in range(th.size) if i not in set(schur)]
                Cff = Mv.block(schur, schur)
                if not Cff.is_constant():
                    return False, "the Schur-eliminated block is not constant"
                verdict = prove_psd(Cff.constant_value())
                if not verdict.definite:
                    return False, f"the Schur-eliminated block is not positive definite: " \
                                  f"{verdict.detail}"
                Ci = ExactMatrix.from_constants(_inverse(Cff.constant_value()), variables)
                Mv = Mv.block(keep, keep) - Mv.block(keep, schur) @ Ci @ Mv.block(schur, keep)
            target = Mv - ExactMatrix.identity(Mv.shape[0], variables, margin)
            res = check_identity(target, rec, ident["variables"], ident.get("meaning", {}),
                                 th.ring, cert.problem.domain.box,
                                 cert.problem.domain.constraints, bits)
            if not res.proved:
                return False, res.failure
            return True, (f"SOS identity exact (Gram {res.gram_size}: {res.psd_detail}; "
                          f"largest adjustment {res.max_adjustment:.3g}, rebuilt vs stored "
                          f"matrix {res.stored_difference:.3g})")

        run.step(f"lmi {label}", one)


def _square(rows, n: int, what: str):
    """``rows`` as an exact n × n matrix, or ValueError (a T of another size would make K
    singular and the congruence meaningless)."""
    if not isinstance(rows, list) or len(rows) != n or \
            any(not isinstance(r, list) or len(r) != n for r in rows):
        raise ValueError(f"{what} must be {n} x {n} (the composite state size)")
    return [[rational(v) for v in row] for row in rows]


def _inverse(rows):
    """Exact inverse by Gauss–Jordan (small matrices); ValueError when singular."""
    k = len(rows)
    A = [list(r) + [rational(1 if i == j else 0) for j in range(k)] for i, r in enumerate(rows)]
    for col in range(k):
        piv = next((r for r in range(col, k) if A[r][col] != 0), None)
        if piv is None:
            raise ValueError("the matrix is singular")
        A[col], A[piv] = A[piv], A[col]
        inv = 1 / A[col][col]
        A[col] = [v * inv for v in A[col]]
        for r in range(k):
            if r != col and A[r][col] != 0:
                f = A[r][col]
                A[r] = [a - f * b for a, b in zip(A[r], A[col])]
    return [row[k:] for row in A]
