"""Does a sign(...) make the dynamics or outputs jump?  Theorem 1 needs Lipschitz dynamics.

The certificate's derivative takes d sign(u) = 0, which is right almost everywhere; but where
sign(x) enters without a vanishing factor (5·sign(x), sign(x)·u) the dynamics jump across
x = 0, trajectories there separate, and M ⪰ 0 everywhere else proves nothing.  For each
sign(x) of a name, the expression on x = 0 from both sides (sign = +1 and −1) is evaluated at
seeded random values of the other names and must agree; a sign of anything but a single name
is reported as not checkable.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..certificate import Certificate, Var, evaluate_many
from ..certificate.nodes import Node, free_names, one_sided, sign_arguments

POINTS = 64
TOLERANCE = 1e-9


def sign_jumps(cert: Certificate, bounds: Mapping[str, tuple[float, float]] | None = None,
               seed: int = 0) -> list[str]:
    """One line per expression and sign argument across which it may jump (empty: none)."""
    prob = cert.problem
    exprs: Sequence[tuple[str, Node]] = (
        [(f"sigma1 dynamics[{k}]", e) for k, e in enumerate(prob.sigma1.dynamics)]
        + [(f"sigma2 dynamics[{k}]", e) for k, e in enumerate(prob.sigma2.dynamics)]
        + [(f"sigma1 outputs[{k}]", e) for k, e in enumerate(prob.sigma1.outputs)]
        + [(f"sigma2 outputs[{k}]", e) for k, e in enumerate(prob.sigma2.outputs)])
    box = dict(prob.domain.box) | dict(bounds or {})
    rng = np.random.default_rng(seed)
    out = []
    for where, e in exprs:
        for arg in sign_arguments(e):
            if not isinstance(arg, Var):
                out.append(f"{where}: sign of a compound argument (continuity not checkable)")
                continue
            plus, minus = one_sided(e, arg.name, 1.0), one_sided(e, arg.name, -1.0)
            env = {n: rng.uniform(*box.get(n, (-1.0, 1.0)), POINTS)
                   for n in free_names(plus) | free_names(minus)}
            a, b = (np.broadcast_to(v, (POINTS,)) for v in evaluate_many([plus, minus], env))
            gap = float(np.max(np.abs(a - b)))
            if not gap <= TOLERANCE * (1.0 + float(np.max(np.abs(a)))):
                out.append(f"{where} jumps by up to {gap:.3g} across {arg.name} = 0")
    return out
