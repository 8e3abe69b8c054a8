"""The sampling verifier: is M(x, w) of Theorem 1 positive semidefinite at the sampled points?

Pass criteria (defaults in :class:`VerifyOptions`), all at every sampled point of the domain:

    gamma, delta, mu, eta > 0
    M finite, and  lambda_min(D^-1/2 M D^-1/2) >= -rel_tol     (D = diag M; 1e-9)
        which implies  lambda_min(M) >= -rel_tol * max(diag M)   (the absolute tolerance)
    lambda_min(W) >= w_min                                       (1e-9, the format's bound)
    Killing residual of Ed's columns <= killing_tol * max|W|    (1e-9)
    at least one point satisfies domain.constraints
    no sign(x) makes the dynamics or outputs jump across x = 0      (:mod:`.continuity`)

The three tolerances are :data:`sos_sim.certificate.TOLERANCES`, the table that ``certify``'s
own sampled re-check uses too.  Names the box leaves unbounded are drawn from the law the
certificate records (``problem.domain.unbounded``, N(0, 1) when absent), and the report says so;
``default_bound`` replaces that law by a uniform range.

Sampling is not a proof between the points (an SOS certificate is); it is an independent
re-check that catches a wrong or corrupted certificate.  Screening (on by default): once a
smallest eigenvalue lam* is known, a batch is first tested with one batched Cholesky of
N - (lam* - 1e-12) I (as M - (lam* - 1e-12) D, the same test without forming N); only batches
where that fails get a full batched eigvalsh.  The reported
minimum is therefore exact up to 1e-12 in the normalised units, and far cheaper to obtain.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from ..certificate import (TOLERANCES, Certificate, evaluate_many, load_certificate,
                           read_certificate)
from ..certificate.expression import free_names
from .continuity import sign_jumps
from .sampling import sample_batches, sample_space
from .theorem1 import Theorem1

SCREEN_SLACK = 1e-12
BATCH_ELEMENTS = 1 << 22  # at most ~4M matrix entries (32 MB) per batch array, whatever the size


@dataclass(frozen=True)
class VerifyOptions:
    """How many points, which seed, which tolerances (see the module docstring)."""

    samples: int = 32768          # Sobol points (rounded up to a power of two)
    random_samples: int = 8192    # seeded uniform points
    corners: bool = True          # the box corners (all 2**k for k <= 12)
    max_corners: int = 4096
    seed: int = 0
    batch_size: int = 1024        # points per evaluation (fewer for large M: <= 4M entries);
    #                               1024 beat 4096 by ~1.5x on 19 x 19 (the batch stays in cache)
    default_bound: float | None = None  # uniform [-b, b] for unbounded names (else their law)
    rel_tol: float = TOLERANCES.eigenvalue
    w_min: float = TOLERANCES.w_min
    killing_tol: float = TOLERANCES.killing
    screen: bool = True


@dataclass
class VerifyReport:
    """The outcome of one verification; ``reasons`` says why it failed (empty when passed)."""

    passed: bool
    reasons: list[str]
    min_eig_relative: float             # min over points of lambda_min(D^-1/2 M D^-1/2)
    min_eig_absolute: float             # lambda_min(M) at the worst point
    scale: float                        # max(diag M) at the worst point
    worst_point: dict[str, float]
    min_eig_W: float
    worst_point_W: dict[str, float]
    killing_residual: float             # max |dW/dx . e_i - ...| over points and columns
    killing_relative: float             # the same divided by max|W|
    constants: dict[str, float]
    constants_positive: bool
    points: int                         # points checked (after the constraint filter)
    unbounded_names: list[str]          # sampled names without a box bound
    unbounded_law: str                  # how those were sampled ("" when there are none)
    rejected: int                       # sampled points outside domain.constraints
    sampled_names: list[str]            # names M depends on (these are sampled)
    unused_names: list[str]             # names M does not depend on (fixed; irrelevant)
    matrix_size: int
    tolerances: dict[str, float]
    seconds: float
    options: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> str:
        """One line: verdict, margin, worst point, number of points, time."""
        verdict = "PASS" if self.passed else "FAIL"
        point = ", ".join(f"{k}={v:.4g}" for k, v in self.worst_point.items()
                          if k in self.sampled_names)
        where = f"at [{point}]" if self.sampled_names else "(M is constant)"
        text = (f"{verdict}  min eig (normalised) {self.min_eig_relative:.3e}, absolute "
                f"{self.min_eig_absolute:.3e} {where}; min eig W {self.min_eig_W:.3e}; "
                f"Killing {self.killing_relative:.1e}; {self.points} points, "
                f"{self.seconds:.2f} s")
        if self.unbounded_law:
            text += f"; {self.unbounded_law}"
        return text if self.passed else text + "  (" + "; ".join(self.reasons) + ")"

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serialisable dict (non-finite floats become strings)."""
        def clean(v):
            if isinstance(v, float) and not math.isfinite(v):
                return str(v)
            if isinstance(v, dict):
                return {k: clean(u) for k, u in v.items()}
            if isinstance(v, list):
                return [clean(u) for u in v]
            return v
        return clean(asdict(self))


class _Min:
    """Smallest eigenvalue over a stream of batches, with Cholesky screening.

    ``update`` may shift the diagonal of ``stack`` in place (the caller's scratch buffer).
    """

    def __init__(self, screen: bool):
        self.value, self.index, self.screen = math.inf, None, screen
        self.full = self.screened = 0

    def update(self, stack: np.ndarray, points: np.ndarray) -> None:
        if not len(stack):
            return
        shift = 0.0
        if self.screen and math.isfinite(self.value):
            shift = self.value - SCREEN_SLACK
            diag = np.einsum("...ii->...i", stack)  # a writable view of the diagonals
            diag -= shift
            try:
                np.linalg.cholesky(stack)  # succeeds => every lambda_min > value - slack
                self.screened += len(stack)
                return
            except np.linalg.LinAlgError:
                pass
        self.full += len(stack)
        eig = np.linalg.eigvalsh(stack)[:, 0] + shift
        i = int(np.argmin(eig))
        if eig[i] < self.value:
            self.value, self.index = float(eig[i]), points[i].copy()

    def update_normalised(self, M: np.ndarray, points: np.ndarray,
                          scratch: np.ndarray | None = None, head: int = 0) -> None:
        """As ``update`` for N = D^-1/2 M D^-1/2, screened without forming N: N − tI ≻ 0
        ⟺ M − tD ≻ 0 (a congruence), so the screen shifts M's diagonal by t·D in place and
        puts it back; N is formed only for the batches that fail the screen.  ``head``: the
        rows after it form a block that is the same at every point (see _positive_definite)."""
        if not len(M):
            return
        d = np.diagonal(M, axis1=1, axis2=2).copy()
        unit = np.where(d > 0, d, 1.0)
        if self.screen and math.isfinite(self.value):
            diag = np.einsum("...ii->...i", M)
            diag -= (self.value - SCREEN_SLACK) * unit
            try:
                if _positive_definite(M, head):
                    self.screened += len(M)
                    return
            finally:
                diag[...] = d
        self.full += len(M)
        N = _normalise(M, scratch if scratch is not None and scratch.shape == M.shape else None)
        eig = np.linalg.eigvalsh(N)[:, 0]
        i = int(np.argmin(eig))
        if eig[i] < self.value:
            self.value, self.index = float(eig[i]), points[i].copy()

    def bad(self, points: np.ndarray) -> None:
        """Points where the matrix is not finite: the worst possible value."""
        if len(points) and self.value > -math.inf:
            self.value, self.index = -math.inf, points[0].copy()


def _positive_definite(M: np.ndarray, head: int = 0) -> bool:
    """Whether every matrix of the stack is positive definite (batched Cholesky).

    When the trailing block K = M[:, head:, head:] is the same for the whole stack (R^-1 and Q
    of Theorem 1 are constants) and large, M ≻ 0 ⟺ K ≻ 0 and X − Hᵀ K⁻¹ H ≻ 0: one Cholesky
    of K, two batched GEMMs and a Cholesky of the head block, 2.7x faster than a Cholesky of M
    at 211 x 211 (the RC ladder).
    """
    size = M.shape[-1]
    if head < 1 or size - head < 32 or not np.array_equal(M[0, head:, head:], M[-1, head:, head:]):
        try:
            np.linalg.cholesky(M)
            return True
        except np.linalg.LinAlgError:
            return False
    try:
        L = np.linalg.cholesky(M[0, head:, head:])
    except np.linalg.LinAlgError:
        return False
    V = np.linalg.solve(L, np.eye(size - head)) @ M[:, head:, :head]
    S = M[:, :head, :head] - np.swapaxes(V, -1, -2) @ V
    try:
        np.linalg.cholesky(S)
        return True
    except np.linalg.LinAlgError:
        return False


def _normalise(M: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """D^-1/2 M D^-1/2 (a congruence: keeps the inertia); unit scale where diag <= 0."""
    d = np.diagonal(M, axis1=1, axis2=2)
    s = 1.0 / np.sqrt(np.where(d > 0, d, 1.0))
    out = np.multiply(M, s[:, :, None], out=out)
    out *= s[:, None, :]
    return out


def _as_certificate(cert: Certificate | dict | str | os.PathLike) -> Certificate:
    if isinstance(cert, Certificate):
        return cert
    if isinstance(cert, dict):
        return load_certificate(cert)
    return read_certificate(cert)


def verify_certificate(cert: Certificate | dict | str | os.PathLike,
                       options: VerifyOptions | None = None, **overrides: Any) -> VerifyReport:
    """Re-check ``cert`` (a Certificate, a format-v1 dict or a path) by sampling its domain.

    Keyword ``overrides`` replace fields of ``options`` (e.g. ``samples=4096, seed=1``).
    Raises CertificateError when the input cannot be read, VerificationError when an option
    cannot be used (a negative ``default_bound``).
    """
    t0 = time.perf_counter()
    opts = replace(options or VerifyOptions(), **overrides)
    cert = _as_certificate(cert)
    model = Theorem1(cert)
    prob = cert.problem
    cons = prob.domain.constraints
    sampled = [name for name in prob.names if name in model.names or
               any(name in free_names(g) for g in cons)]
    unused = [name for name in prob.names if name not in sampled]
    law = prob.domain.unbounded
    space = sample_space(sampled, prob.domain.box, opts.default_bound, law.scale)
    free = [name for name in sampled if name not in prob.domain.box]
    if not free:
        law_text = ""
    elif opts.default_bound is None:
        law_text = law.describe(free)
    else:
        law_text = f"unbounded name(s) {', '.join(free)} sampled in [-{opts.default_bound:g}, " \
                   f"{opts.default_bound:g}] (default_bound)"
    fixed = {name: float(np.mean(prob.domain.box.get(name, (0.0, 0.0)))) for name in unused}

    batch_size = max(1, min(opts.batch_size, BATCH_ELEMENTS // model.size ** 2))
    m_min, w_min = _Min(opts.screen), _Min(opts.screen)
    killing, w_scale, points, rejected = 0.0, 0.0, 0, 0
    scratch: np.ndarray | None = None
    w_constant = model.W.constant
    for batch in sample_batches(space, samples=opts.samples, random_samples=opts.random_samples,
                                corners=opts.corners, max_corners=opts.max_corners,
                                seed=opts.seed, batch_size=batch_size):
        env = {name: batch[:, j] for j, name in enumerate(sampled)}
        if cons:
            keep = np.ones(len(batch), bool)
            for g in evaluate_many(list(cons), env):
                keep &= np.broadcast_to(g >= 0, keep.shape)  # nan compares False: rejected
            rejected += int((~keep).sum())
            batch = batch[keep]
            env = {name: batch[:, j] for j, name in enumerate(sampled)}
        count = len(batch)
        if not count:
            continue
        points += count
        M, W, kill = model.assemble(env, count, reuse=True)
        if scratch is None or scratch.shape != M.shape:
            scratch = np.empty_like(M)
        finite = np.isfinite(M.sum(axis=(1, 2)))  # one pass; nan/inf anywhere shows in the sum
        if not finite.all():
            m_min.bad(batch[~finite])
            M, batch_ok = M[finite], batch[finite]
        else:
            batch_ok = batch
        m_min.update_normalised(M, batch_ok, scratch, head=model.sizes["n"])
        killing = max(killing, float(np.nan_to_num(kill, nan=np.inf).max(initial=0.0)))
        w_scale = max(w_scale, float(np.nan_to_num(np.abs(W), nan=np.inf).max(initial=0.0)))
        if not w_constant:
            w_ok = np.isfinite(W).all(axis=(1, 2))
            w_min.bad(batch[~w_ok])
            w_min.update(W[w_ok], batch[w_ok])
    if w_constant and points:
        w_min.update(model.W.const_value[None], np.zeros((1, len(sampled))))

    def as_point(values: np.ndarray | None) -> dict[str, float]:
        if values is None:
            return {}
        out = dict(zip(sampled, map(float, values)))
        return {name: out.get(name, fixed.get(name, 0.0)) for name in prob.names}

    worst = as_point(m_min.index)
    abs_eig, scale = math.nan, math.nan
    if m_min.index is not None:
        env = {name: np.array([worst[name]]) for name in sampled}
        M1 = model.assemble(env, 1)[0]
        if np.isfinite(M1).all():
            abs_eig = float(np.linalg.eigvalsh(M1)[0, 0])
            scale = float(np.diagonal(M1[0]).max())
    c = cert.constants.as_dict()
    positive = all(v > 0 for v in c.values())
    kill_rel = killing / w_scale if w_scale > 0 else (0.0 if killing == 0 else math.inf)
    reasons = []
    if not positive:
        reasons.append("constants must be > 0: " + ", ".join(f"{k}={v:g}" for k, v in c.items()
                                                              if not v > 0))
    if not points:
        reasons.append("no sampled point satisfies the domain constraints")
    if m_min.value == -math.inf:
        reasons.append("M(x, w) is not finite at a sampled point")
    elif m_min.value < -opts.rel_tol:
        reasons.append(f"M is not positive semidefinite: normalised eigenvalue "
                       f"{m_min.value:.3e} < -{opts.rel_tol:g}")
    if w_min.value < opts.w_min:
        reasons.append(f"W is not >= {opts.w_min:g} I: smallest eigenvalue {w_min.value:.3e}")
    ranges = space.ranges()
    for jump in sign_jumps(cert, {n: ranges[j] for j, n in enumerate(sampled)}, opts.seed):
        reasons.append(f"the dynamics are not Lipschitz: {jump} (Theorem 1 does not apply)")
    if not kill_rel <= opts.killing_tol:
        reasons.append(f"Ed's columns are not Killing fields of W: residual {killing:.3e} "
                       f"(relative {kill_rel:.1e} > {opts.killing_tol:g})")
    return VerifyReport(
        passed=not reasons, reasons=reasons, min_eig_relative=m_min.value,
        min_eig_absolute=abs_eig, scale=scale, worst_point=worst, min_eig_W=w_min.value,
        worst_point_W=as_point(w_min.index) if not w_constant else {},
        killing_residual=killing, killing_relative=kill_rel, constants=c,
        constants_positive=positive, points=points, unbounded_names=free,
        unbounded_law=law_text, rejected=rejected, sampled_names=sampled,
        unused_names=unused, matrix_size=model.size,
        tolerances={"rel_tol": opts.rel_tol, "abs_tol": opts.rel_tol * scale
                    if math.isfinite(scale) else math.nan, "w_min": opts.w_min,
                    "killing_tol": opts.killing_tol, "screen_slack": SCREEN_SLACK},
        seconds=time.perf_counter() - t0,
        options={**asdict(opts), "full_eigvalsh_points": m_min.full,
                 "screened_points": m_min.screened})
