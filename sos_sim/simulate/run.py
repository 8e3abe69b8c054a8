"""Closed-loop simulation of Σ1 and Σ2 with the certificate's driving input, and Definition 3.

The composite x = (x1, x2) is integrated with scipy.integrate.solve_ivp together with five
running integrals (‖y1−y2‖², ‖u1−u2‖², ‖(u1,u2)‖², ‖(d1,d2)‖², ‖ud‖²), so that both sides

    lhs(T) = ∫₀ᵀ ‖y1−y2‖²
    rhs(T) = γ∫‖u1−u2‖² + δ∫‖(u1,u2)‖² + μ∫‖(d1,d2)‖² − η∫‖ud‖² + b,   b = E(x*(0), x(0))

carry the solver's accuracy (no quadrature of samples).  The bound is claimed only inside the
certificate's domain, hence :class:`DomainWarning`.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from ..systems import Domain, System, composite, expr_to_str
from ..systems.errors import DomainError
from .driving import DrivingLaw, target_state
from .metric import Metric
from .result import DomainWarning, SimulationResult
from .signals import Signal, as_signal

__all__ = ["DomainWarning", "SimulationResult", "load_certificate", "simulate"]


def load_certificate(certificate: Mapping[str, Any] | str | Path) -> dict[str, Any]:
    """The certificate dict, read from a JSON file when given a path."""
    if isinstance(certificate, Mapping):
        return dict(certificate)
    with open(certificate, encoding="utf-8") as fh:
        return json.load(fh)


def _vector_fn(exprs: list[sp.Expr], symbols: list[sp.Symbol]) -> Callable[..., np.ndarray]:
    """f(*values) -> array (len(exprs), *broadcast shape) from sympy expressions."""
    func = sp.lambdify(symbols, exprs, modules="numpy")

    def call(*values: Any) -> np.ndarray:
        if not exprs:
            shape = np.broadcast_shapes(*(np.shape(v) for v in values)) if values else ()
            return np.zeros((0, *shape))
        out = func(*values)
        if all(np.ndim(v) == 0 for v in values):    # the ODE right-hand side: no broadcasting
            return np.array(out, dtype=float)
        shape = np.broadcast_shapes(*(np.shape(v) for v in out), *(np.shape(v) for v in values))
        return np.array([np.broadcast_to(np.asarray(v, dtype=float), shape) for v in out])
    return call


class _Side:
    """One system's f, Ed and g as numpy functions of (states, inputs, disturbances)."""

    def __init__(self, system: System):
        self.n, self.m, self.q, self.qd = system.n, system.m, system.q, system.qd
        syms = list(system.states + system.inputs + system.disturbances)
        self.f = _vector_fn(list(system.f), syms)
        self.g = _vector_fn(list(system.g), list(system.states))
        self.Ed = _vector_fn(list(system.Ed), list(system.states))

    def rhs(self, x: np.ndarray, u: np.ndarray, d: np.ndarray, ud: np.ndarray) -> np.ndarray:
        dx = self.f(*x, *u, *d)
        if self.qd:
            dx = dx + self.Ed(*x).reshape(self.n, self.qd) @ ud
        return dx


def _check_domain(domain: Domain, values: dict[str, np.ndarray], t: np.ndarray,
                  messages: list[str]) -> np.ndarray:
    """Inside-flags per sample; appends a message and warns DomainWarning on the first exit."""
    try:
        inside = domain.contains(values)
    except DomainError as exc:
        msg = f"the domain could not be checked: {exc}"
        messages.append(msg)
        warnings.warn(msg, DomainWarning, stacklevel=3)
        return np.ones(len(t), dtype=bool)
    inside = np.broadcast_to(inside, t.shape)
    if inside.all():
        return inside
    k = int(np.argmin(inside))
    where = [f"{name} = {values[name][k]:.6g} outside [{lo:.6g}, {hi:.6g}]"
             for name, (lo, hi) in domain.box.items() if not lo <= values[name][k] <= hi]
    where = where or ["a domain constraint g >= 0 is violated"]
    msg = (f"the trajectory leaves the certificate's domain at t = {t[k]:.6g} ("
           f"{'; '.join(where)}); {int((~inside).sum())} of {len(t)} samples are outside, and "
           "the bound of Definition 3 is only claimed inside the domain")
    messages.append(msg)
    warnings.warn(msg, DomainWarning, stacklevel=3)
    return inside


def simulate(certificate: Mapping[str, Any] | str | Path, t_final: float,
             u1: Signal = 0.0, u2: Signal = 0.0, d1: Signal = 0.0, d2: Signal = 0.0,
             x1_0: Any = None, x2_0: Any = None, use_driving: bool = True,
             rtol: float = 1e-7, atol: float = 1e-9, n_samples: int = 201,
             method: str = "LSODA", max_step: float = np.inf,
             geodesic_degree: int = 10) -> SimulationResult:
    """Simulate Σ1 and Σ2 (with ud when ``use_driving``) and evaluate Definition 3 along the run.

    Signals (u1, u2, d1, d2) are callables of t, constants (scalars broadcast) or expression
    texts in ``t``.  Defaults: x1_0 = 0, x2_0 = P x1_0 (start on the target).  ``method``:
    LSODA by default, because certified closed loops are stiff (the stored PVTOL gains reach
    2e5; on 20 s of it RK45 took about 50 times LSODA's right-hand-side calls).  Warns
    :class:`DomainWarning` (and records it in ``result.warnings``) when a sample leaves the box.
    """
    cert = load_certificate(certificate)
    problem = cert["problem"]
    s1, s2 = System.from_dict(problem["sigma1"]), System.from_dict(problem["sigma2"])
    comp = composite(s1, s2, problem.get("embedding"))
    P, n1, n2 = comp.embedding, s1.n, s2.n
    consts = {k: float(cert["constants"][k]) for k in ("gamma", "delta", "mu", "eta")}
    metric = Metric.from_certificate(cert)
    if metric.qd != s2.qd:
        raise ValueError(f"Y has {metric.qd} rows but sigma2 has qd = {s2.qd} driving inputs")
    law = DrivingLaw(metric, n1, P, degree=geodesic_degree)
    sig = {"u1": as_signal(u1, s1.m, "u1"), "u2": as_signal(u2, s2.m, "u2"),
           "d1": as_signal(d1, s1.q, "d1"), "d2": as_signal(d2, s2.q, "d2")}
    x1 = np.zeros(n1) if x1_0 is None else np.asarray(x1_0, dtype=float).reshape(n1)
    x2 = P @ x1 if x2_0 is None else np.asarray(x2_0, dtype=float).reshape(n2)
    x0 = np.concatenate([x1, x2])
    side1, side2, n, qd = _Side(s1), _Side(s2), n1 + n2, s2.qd

    def ud_of(x: np.ndarray) -> np.ndarray:
        return law(x) if use_driving and qd else np.zeros(qd)

    def rhs(t: float, z: np.ndarray) -> np.ndarray:
        x1, x2 = z[:n1], z[n1:n]
        u1, u2, d1, d2 = (sig[k](t) for k in ("u1", "u2", "d1", "d2"))
        ud = ud_of(z[:n])
        e = side1.g(*x1) - side2.g(*x2)
        running = [e @ e, (u1 - u2) @ (u1 - u2), u1 @ u1 + u2 @ u2, d1 @ d1 + d2 @ d2, ud @ ud]
        return np.concatenate([side1.rhs(x1, u1, d1, np.zeros(0)), side2.rhs(x2, u2, d2, ud),
                               running])

    b = law.energy(x0)
    t_eval = np.linspace(0.0, float(t_final), max(int(n_samples), 2))
    sol = solve_ivp(rhs, (0.0, float(t_final)), np.concatenate([x0, np.zeros(5)]),
                    method=method, t_eval=t_eval, rtol=rtol, atol=atol, max_step=max_step)
    messages: list[str] = []
    if sol.status != 0:
        messages.append(f"solve_ivp stopped early at t = {sol.t[-1]:.6g}: {sol.message}")
        warnings.warn(messages[-1], RuntimeWarning, stacklevel=2)
    t, Z = sol.t, sol.y.T
    X1, X2 = Z[:, :n1], Z[:, n1:n]
    inputs = {k: np.array([sig[k](ti) for ti in t]).reshape(len(t), -1) for k in sig}
    UD = np.array([ud_of(z) for z in Z[:, :n]]).reshape(len(t), qd)
    I_err, I_du, I_u, I_d, I_ud = Z[:, n:].T
    lhs = I_err
    rhs_v = consts["gamma"] * I_du + consts["delta"] * I_u + consts["mu"] * I_d \
        - consts["eta"] * I_ud + b
    values = {s.name: col for s, col in zip(comp.x, np.hstack([X1, X2]).T)}
    for key, system in (("u1", s1), ("u2", s2)):
        values.update({s.name: col for s, col in zip(system.inputs, inputs[key].T)})
    for key, system in (("d1", s1), ("d2", s2)):
        values.update({s.name: col for s, col in zip(system.disturbances, inputs[key].T)})
    tangent = np.vstack([np.eye(n1), P])             # the target manifold {(x1, P x1)}
    X = np.hstack([X1, X2])
    K = metric.K(X[:1] if law.constant else X)       # constant W and Y: one solve is enough
    K_norm = np.linalg.norm(K, axis=(-2, -1))
    K_tangent = np.linalg.norm(K @ tangent, axis=(-2, -1)) / np.where(K_norm > 0, K_norm, 1.0)
    inside = _check_domain(Domain.from_dict(problem.get("domain") or {}), values, t, messages)
    return SimulationResult(
        t=t, x1=X1, x2=X2, y1=side1.g(*X1.T).T.reshape(len(t), -1),
        y2=side2.g(*X2.T).T.reshape(len(t), -1), ud=UD, u1=inputs["u1"], u2=inputs["u2"],
        d1=inputs["d1"], d2=inputs["d2"], lhs=lhs, rhs=rhs_v, b=b, constants=consts,
        use_driving=use_driving, inside=inside, warnings=messages,
        x_target=target_state(np.hstack([X1, X2]), n1, P),
        names={"states1": [s.name for s in s1.states], "states2": [s.name for s in s2.states],
               "outputs1": [expr_to_str(e) for e in s1.outputs],
               "outputs2": [expr_to_str(e) for e in s2.outputs]},
        solver={"status": int(sol.status), "message": str(sol.message), "nfev": int(sol.nfev),
                "method": method, "rtol": rtol, "atol": atol,
                "geodesic_solves": law.solves, "geodesic_unconverged": law.unconverged},
        diagnostics={"K_target_tangent": float(K_tangent.max()) if len(K_tangent) else 0.0})
