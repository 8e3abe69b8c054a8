"""Closed-loop simulation of Σ1 and Σ2 with the certificate's driving input, and Definition 3.

The composite x = (x1, x2) is integrated with scipy.integrate.solve_ivp together with five
running integrals (‖y1−y2‖², ‖u1−u2‖², ‖(u1,u2)‖², ‖(d1,d2)‖², ‖ud‖²), so that both sides

    lhs(T) = ∫₀ᵀ ‖y1−y2‖²
    rhs(T) = γ∫‖u1−u2‖² + δ∫‖(u1,u2)‖² + μ∫‖(d1,d2)‖² − η∫‖ud‖² + b,   b = E(x*(0), x(0))

carry the solver's accuracy (no quadrature of samples).  The bound is claimed only inside the
certificate's domain, hence :class:`DomainWarning`.  Two terminal solve_ivp events bound a run:
the state norm (``blowup``) and the wall-clock budget (``max_seconds``); either one ends the
samples where it fired and is reported as :class:`EarlyStopWarning`.
"""

from __future__ import annotations

import json
import math
import re
import time
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from ..systems import Domain, System, composite, expr_to_str
from ..systems.errors import DomainError
from .driving import DrivingLaw, resolve_embedding, target_state
from .metric import Metric
from .result import DomainWarning, EarlyStopWarning, SimulationResult
from .signals import Signal, as_signal

__all__ = ["DomainWarning", "EarlyStopWarning", "SimulationResult", "load_certificate",
           "simulate"]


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


def _num(value: float) -> str:
    """A short number for messages: 1e6 rather than 1e+06."""
    return re.sub(r"e\+?(-?)0*(\d)", r"e\1\2", f"{value:.6g}")


class _WallClock:
    """The wall-clock budget as a terminal solve_ivp event, plus the switch the RHS consults.

    solve_ivp calls events only at step ends, so a stiff or slow step could run on long after
    the budget; hence :meth:`expired`, asked by the right-hand side, which then stops evaluating
    the systems (returns zeros) and the step in progress ends at once.  The event then places
    the stop at the last step completed within the budget (``t_good``, ``z_good``: the
    solver's own values, never the frozen step's).  Once fired, the event is ``t − t_stop`` so
    that solve_ivp's root search finds t_stop exactly.
    """

    terminal, direction = True, 1.0

    def __init__(self, max_seconds: float | None, z0: np.ndarray):
        self.max_seconds = max_seconds
        self.deadline = math.inf if max_seconds is None else time.monotonic() + max_seconds
        self.frozen = False
        self.t_stop: float | None = None
        self.t_good, self.z_good = 0.0, np.array(z0, dtype=float)

    def expired(self) -> bool:
        """Whether the budget is spent (from then on the right-hand side returns zeros)."""
        self.frozen = self.frozen or time.monotonic() > self.deadline
        return self.frozen

    def __call__(self, t: float, z: np.ndarray) -> float:
        if self.t_stop is None:
            if not self.frozen:
                self.t_good, self.z_good = t, np.array(z, dtype=float)
                if time.monotonic() <= self.deadline:
                    return -1.0
            self.t_stop = self.t_good
        return t - self.t_stop


def _blowup_event(bound: float, n: int) -> Callable[[float, np.ndarray], float]:
    """A terminal solve_ivp event: ‖x‖ − bound for the composite state x = z[:n] (not the
    running integrals); the Euclidean norm exceeds the bound whenever any component does."""
    def event(t: float, z: np.ndarray) -> float:
        return float(np.linalg.norm(z[:n])) - bound
    event.terminal, event.direction = True, 1.0
    return event


class _Stop(NamedTuple):
    """Why and where a terminal event ended the run (t, z: the last sample to keep)."""
    reason: str
    t: float
    z: np.ndarray
    message: str


def _check_limits(blowup: float | None, max_seconds: float | None, x0: np.ndarray) -> None:
    """ValueError for a non-positive limit, or an initial state already beyond ``blowup``."""
    for name, value in (("blowup", blowup), ("max_seconds", max_seconds)):
        if value is not None and not value > 0:
            raise ValueError(f"{name} must be positive or None, got {value}")
    if blowup is not None and np.linalg.norm(x0) >= blowup:
        raise ValueError(f"the initial state has norm {np.linalg.norm(x0):.6g} >= blowup = "
                         f"{_num(blowup)}: raise blowup or pass None")


def _stop_of(sol: Any, clock: _WallClock, blowup: float | None, t_final: float) -> _Stop | None:
    """The terminal event that ended ``sol`` (None when it ran to t_final or failed otherwise)."""
    if blowup is not None and sol.status == 1 and len(sol.t_events[1]):
        t = float(sol.t_events[1][0])
        return _Stop("blowup", t, sol.y_events[1][0],
                     f"state norm exceeded {_num(blowup)} at t = {t:.6g}: the system blew up "
                     f"(the run stops there instead of at t_final = {_num(t_final)})")
    if clock.t_stop is None and not (clock.frozen and sol.status == -1):
        return None
    return _Stop("max_seconds", clock.t_good, clock.z_good,
                 f"wall-clock limit of {_num(clock.max_seconds)} s reached at "
                 f"t = {clock.t_good:.6g}: the integration stopped there instead of at "
                 f"t_final = {_num(t_final)}")


class _Run(NamedTuple):
    """What :func:`_integrate` returns: solve_ivp's result, the samples, the stop, wall time."""
    sol: Any
    t: np.ndarray
    Z: np.ndarray
    stop: _Stop | None
    seconds: float


def _integrate(rhs: Callable[[float, np.ndarray], np.ndarray], z0: np.ndarray, n: int,
               t_final: float, n_samples: int, blowup: float | None,
               max_seconds: float | None, **options: Any) -> _Run:
    """solve_ivp on [0, t_final] with the blow-up and wall-clock events.

    The samples are the uniform grid up to the stop, then the stop's own time and state, so
    that the series (and everything computed from it) ends where the run did.
    """
    clock = _WallClock(max_seconds, z0)
    events = [clock] + ([_blowup_event(blowup, n)] if blowup is not None else [])

    def guarded(t: float, z: np.ndarray) -> np.ndarray:
        return np.zeros_like(z) if clock.expired() else rhs(t, z)

    t_eval = np.linspace(0.0, t_final, max(int(n_samples), 2))
    start = time.monotonic()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sol = solve_ivp(guarded, (0.0, t_final), z0, t_eval=t_eval, events=events, **options)
    seconds = time.monotonic() - start
    for w in caught:  # after the budget ran out the zero right-hand side upsets LSODA: say nothing
        if not (clock.frozen and issubclass(w.category, UserWarning)
                and not issubclass(w.category, (DomainWarning, EarlyStopWarning))):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    stop = _stop_of(sol, clock, blowup, t_final)
    t, Z = np.asarray(sol.t, dtype=float), np.asarray(sol.y, dtype=float).reshape(len(z0), -1).T
    if stop is not None:
        keep = t < stop.t
        t, Z = np.append(t[keep], stop.t), np.vstack([Z[keep], stop.z])
    return _Run(sol, t, Z, stop, seconds)


def simulate(certificate: Mapping[str, Any] | str | Path, t_final: float,
             u1: Signal = 0.0, u2: Signal = 0.0, d1: Signal = 0.0, d2: Signal = 0.0,
             x1_0: Any = None, x2_0: Any = None, use_driving: bool = True,
             rtol: float = 1e-7, atol: float = 1e-9, n_samples: int = 201,
             method: str = "LSODA", max_step: float = np.inf,
             geodesic_degree: int = 10, blowup: float | None = 1e6,
             max_seconds: float | None = 60.0, embedding: Any = None) -> SimulationResult:
    """Simulate Σ1 and Σ2 (with ud when ``use_driving``) and evaluate Definition 3 along the run.

    Signals (u1, u2, d1, d2) are callables of t, constants (scalars broadcast) or expression
    texts in ``t``.  Defaults: x1_0 = 0, x2_0 = P x1_0 (start on the target).  ``method``:
    LSODA by default, because certified closed loops are stiff (the stored PVTOL gains reach
    2e5; on 20 s of it RK45 took about 50 times LSODA's right-hand-side calls).  Warns
    :class:`DomainWarning` (and records it in ``result.warnings``) when a sample leaves the box.

    ``embedding``: P (n2 × n1) of the target x* = (x1, P x1) that ud and b are measured from;
    it overrides the certificate's ``problem.embedding``, and without either P = [I; 0] when
    n2 >= n1.  When n2 < n1 and neither gives P, ValueError says so (certify does not need P,
    so a certificate may lack it).

    Limits (None disables either): the run stops when ‖(x1, x2)‖ exceeds ``blowup`` (an
    unstable system otherwise integrates to overflow, for minutes) or after ``max_seconds`` of
    wall-clock integration; the samples then end at the stop, ``result.stop_reason`` says which
    limit fired and the message (also warned as :class:`EarlyStopWarning`) says when.
    """
    cert = load_certificate(certificate)
    problem = cert["problem"]
    s1, s2 = System.from_dict(problem["sigma1"]), System.from_dict(problem["sigma2"])
    n1, n2 = s1.n, s2.n
    P = resolve_embedding(n1, n2, embedding, problem.get("embedding"))
    comp = composite(s1, s2, P)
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
    _check_limits(blowup, max_seconds, x0)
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
    sol, t, Z, stop, seconds = _integrate(
        rhs, np.concatenate([x0, np.zeros(5)]), n, float(t_final), n_samples, blowup,
        max_seconds, method=method, rtol=rtol, atol=atol, max_step=max_step)
    messages: list[str] = []
    if stop is not None:
        messages.append(stop.message)
        warnings.warn(stop.message, EarlyStopWarning, stacklevel=2)
    elif sol.status != 0:
        messages.append(f"solve_ivp stopped early at t = {t[-1]:.6g}: {sol.message}")
        warnings.warn(messages[-1], RuntimeWarning, stacklevel=2)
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
                "method": method, "rtol": rtol, "atol": atol, "seconds": seconds,
                "geodesic_solves": law.solves, "geodesic_unconverged": law.unconverged},
        t_final=float(t_final), blowup=blowup, max_seconds=max_seconds,
        stop_reason=stop.reason if stop else None, stop_message=stop.message if stop else "",
        diagnostics={"K_target_tangent": float(K_tangent.max()) if len(K_tangent) else 0.0})
