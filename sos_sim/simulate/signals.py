"""Inputs and disturbances of a simulation as functions of time t -> array (size,).

Accepted: a callable of t (returning a scalar or a sequence), a constant (a number, broadcast, or
a sequence of numbers) or an expression text in ``t`` (or a list of them), parsed with the
project's whitelist parser (never ``eval``) and lambdified with numpy.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Sequence
from typing import Union

import numpy as np
import sympy as sp

from ..systems import parse_expression, real_symbol

Signal = Union[Callable[[float], object], float, Sequence[float], str, Sequence[str], None]


def _from_texts(texts: Sequence[str], size: int, label: str) -> Callable[[float], np.ndarray]:
    t = real_symbol("t")
    exprs = [parse_expression(text, {"t": t}) for text in texts]
    funcs = [sp.lambdify([t], e, modules="numpy") for e in exprs]
    if len(funcs) == 1 and size != 1:
        funcs = funcs * size
    if len(funcs) != size:
        raise ValueError(f"{label}: {len(funcs)} expressions for a signal of size {size}")
    return lambda time: np.array([float(f(time)) for f in funcs])


def as_signal(value: Signal, size: int, label: str) -> Callable[[float], np.ndarray]:
    """A function t -> float array (size,) from a callable, a constant or expression texts."""
    if value is None:
        value = 0.0
    if isinstance(value, str) or (isinstance(value, Sequence) and value
                                  and all(isinstance(v, str) for v in value)):
        return _from_texts([value] if isinstance(value, str) else list(value), size, label)
    if callable(value):
        def call(t: float) -> np.ndarray:
            out = np.asarray(value(t), dtype=float).reshape(-1)
            if out.size == 1 and size != 1:
                out = np.full(size, out[0])
            if out.size != size:
                raise ValueError(f"{label}({t}) returned {out.size} values; the signal has "
                                 f"size {size}")
            return out
        return call
    arr = np.asarray(value, dtype=float).reshape(-1)
    if isinstance(value, numbers.Real) or arr.size == 1:
        arr = np.full(size, float(arr[0]) if arr.size else 0.0)
    if arr.size != size:
        raise ValueError(f"{label}: {arr.size} constant values for a signal of size {size}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{label}: constant values must be finite, got {arr.tolist()}")
    return lambda t: arr
