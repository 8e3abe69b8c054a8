"""Exact rational numbers for the exact re-check, on python-flint when it is there.

The exact checks must not depend on a floating-point detour, yet must be fast on matrices of a
few hundred rows: ``flint.fmpq`` (C, GMP) is used when it imports, ``fractions.Fraction``
otherwise.  The two types do not mix in arithmetic (``fmpq + Fraction`` raises, ``fmpq ==
Fraction`` is False), so every value entering the exact layer goes through :func:`rational`,
which returns the active backend's type.

``SOS_SIM_EXACT_BACKEND`` selects the backend when the module is imported: unset, empty or
``auto`` (flint if importable), ``fractions`` (force the fallback, e.g. to test it) or ``flint``
(require it).

    BACKEND, Rational                 "flint" / "fractions" and the matching type
    rational(x)                       exact value of an int, float, decimal/fraction text, ...
    rational_matrix(a)                the same for every entry of a 2-D array or nested lists
    as_float(q), to_text(q)           nearest double; "p/q" or "p" for JSON reports
    round_to_grid(x, bits)            nearest multiple of 2**-bits (Peyrl-Parrilo rounding)
    round_matrix(a, bits)             the same for every entry
"""

from __future__ import annotations

import decimal
import math
import numbers
import os
import re
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import numpy as np

try:
    import flint as _flint
except ImportError:  # python-flint is optional
    _flint = None

BACKENDS = ("flint", "fractions")
ENV_VAR = "SOS_SIM_EXACT_BACKEND"
MAX_DECIMAL_EXPONENT = 100_000  # refuse "1e999999999": its exact value would not fit in memory


def _select_backend() -> str:
    wanted = os.environ.get(ENV_VAR, "").strip().lower()
    if wanted in ("", "auto"):
        return "flint" if _flint is not None else "fractions"
    if wanted == "fractions":
        return "fractions"
    if wanted == "flint":
        if _flint is None:
            raise ImportError(f"{ENV_VAR}=flint but python-flint is not installed "
                              "(pip install python-flint, or unset the variable)")
        return "flint"
    raise ValueError(f"{ENV_VAR} must be 'flint', 'fractions' or 'auto', got {wanted!r}")


BACKEND: str = _select_backend()
FLINT_AVAILABLE: bool = _flint is not None
Rational: type = _flint.fmpq if BACKEND == "flint" else Fraction

_DECIMAL_RE = re.compile(r"([+-]?)(\d*)(?:\.(\d*))?(?:[eE]([+-]?\d+))?", re.ASCII)
_RATIO_RE = re.compile(r"([+-]?\d+)\s*/\s*(\d+)", re.ASCII)


def available_backends() -> tuple[str, ...]:
    """The backends usable here ("fractions" always; "flint" when python-flint imports)."""
    return BACKENDS if FLINT_AVAILABLE else ("fractions",)


def _check_backend(backend: str) -> str:
    if backend not in BACKENDS:
        raise ValueError(f"unknown exact backend {backend!r}; expected one of {BACKENDS}")
    if backend == "flint" and not FLINT_AVAILABLE:
        raise ImportError("the flint backend needs python-flint, which is not installed")
    return backend


def make_rational(p: int, q: int = 1, backend: str | None = None) -> Any:
    """p/q (integers, q != 0) in the given backend's type (default: the active one)."""
    if q == 0:
        raise ZeroDivisionError(f"rational {p}/0")
    if (backend or BACKEND) == "flint":
        return _flint.fmpq(p, q)
    return Fraction(p, q)


def numer_denom(q: Any) -> tuple[int, int]:
    """(numerator, denominator) of an exact rational of either backend as python ints, the
    denominator positive and coprime to the numerator."""
    if isinstance(q, int) and not isinstance(q, bool):
        return q, 1
    if isinstance(q, Fraction):
        return q.numerator, q.denominator
    if _flint is not None and isinstance(q, _flint.fmpq):
        return int(q.p), int(q.q)
    if _flint is not None and isinstance(q, _flint.fmpz):
        return int(q), 1
    raise TypeError(f"expected an exact rational, got {type(q).__name__} {q!r}")


def _parse_text(text: str) -> tuple[int, int]:
    s = text.strip()
    m = _RATIO_RE.fullmatch(s)
    if m:
        p, q = int(m.group(1)), int(m.group(2))
        if q == 0:
            raise ValueError(f"rational text {text!r} has a zero denominator")
        g = math.gcd(p, q)
        return p // g, q // g
    m = _DECIMAL_RE.fullmatch(s)
    if m is None or not (m.group(2) or m.group(3)):
        raise ValueError(f"cannot read {text!r} as an exact number: expected an integer, a "
                         "decimal such as '1.732' or '-1e-5', or a ratio 'p/q'")
    sign, whole, frac, exp = m.group(1), m.group(2), m.group(3) or "", m.group(4)
    e = int(exp) if exp else 0
    if abs(e) > MAX_DECIMAL_EXPONENT:
        raise ValueError(f"exponent of {text!r} is beyond +-{MAX_DECIMAL_EXPONENT}")
    digits = int((whole or "0") + frac)
    e -= len(frac)
    if e >= 0:
        p, q = digits * 10 ** e, 1
    else:
        q = 10 ** -e
        g = math.gcd(digits, q)
        p, q = digits // g, q // g
    return (-p if sign == "-" else p), q


def _float_ratio(x: float, what: Any) -> tuple[int, int]:
    if not math.isfinite(x):
        raise ValueError(f"cannot convert {what!r} to an exact rational (not finite)")
    return x.as_integer_ratio()


def _ratio(x: Any) -> tuple[int, int]:
    """(p, q) of x, exactly."""
    if isinstance(x, bool) or isinstance(x, np.bool_):
        raise TypeError(f"refusing to convert the boolean {x!r} to a number")
    if isinstance(x, int):
        return x, 1
    if isinstance(x, float):
        return _float_ratio(x, x)
    if isinstance(x, str):
        return _parse_text(x)
    if isinstance(x, Fraction):
        return x.numerator, x.denominator
    if _flint is not None and isinstance(x, (_flint.fmpq, _flint.fmpz)):
        return numer_denom(x)
    if isinstance(x, np.integer):
        return int(x), 1
    if isinstance(x, np.floating):
        if not np.isfinite(x):
            raise ValueError(f"cannot convert {x!r} to an exact rational (not finite)")
        p, q = x.as_integer_ratio()
        return int(p), int(q)
    if isinstance(x, decimal.Decimal):
        if not x.is_finite():
            raise ValueError(f"cannot convert {x!r} to an exact rational (not finite)")
        return x.as_integer_ratio()
    if isinstance(x, numbers.Rational):
        return int(x.numerator), int(x.denominator)
    if isinstance(x, np.ndarray) and x.ndim == 0:
        return _ratio(x[()])
    raise TypeError(f"cannot convert {type(x).__name__} {x!r} to an exact rational")


def rational(x: Any, backend: str | None = None) -> Any:
    """The exact value of ``x`` as a Rational of the active backend (or of ``backend``).

    Accepts int, float (its exact binary value), str (integer, decimal or exponent text, or
    "p/q"; read exactly, never through a float), Fraction, flint fmpq/fmpz, Decimal and numpy
    scalars.  nan, inf and unreadable text raise ValueError naming the value.
    """
    kind = _check_backend(backend) if backend else BACKEND
    if kind == "flint" and isinstance(x, _flint.fmpq):
        return x
    if kind == "fractions" and isinstance(x, Fraction):
        return x
    p, q = _ratio(x)
    return make_rational(p, q, kind)


def rational_matrix(a: Any, backend: str | None = None) -> list[list[Any]]:
    """Every entry of a 2-D numpy array or rectangular nested lists, converted exactly."""
    if isinstance(a, np.ndarray):
        if a.ndim != 2:
            raise ValueError(f"expected a 2-D matrix, got an array of shape {a.shape}")
        if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            i, j = (int(v) for v in np.argwhere(~np.isfinite(a))[0])
            raise ValueError(f"matrix entry ({i}, {j}) is {float(a[i, j])!r}, not a finite number")
        rows: Sequence[Any] = a.tolist() if a.dtype.kind in "biuf" else list(a)
    else:
        rows = list(a)
    out = []
    width = None
    for i, row in enumerate(rows):
        if isinstance(row, (str, bytes)) or not isinstance(row, (Sequence, np.ndarray)):
            raise ValueError(f"expected a 2-D matrix, but row {i} is {type(row).__name__}")
        if width is None:
            width = len(row)
        elif len(row) != width:
            raise ValueError(f"ragged matrix: row {i} has {len(row)} entries, row 0 has {width}")
        try:
            out.append([rational(x, backend) for x in row])
        except (ValueError, TypeError) as exc:
            raise type(exc)(f"matrix row {i}: {exc}") from None
    return out


def as_float(q: Any) -> float:
    """The double nearest to the exact rational ``q`` (±inf beyond the double range)."""
    p, d = numer_denom(q) if not isinstance(q, float) else _float_ratio(q, q)
    try:
        return p / d  # python's int/int division is correctly rounded
    except OverflowError:
        return math.inf if p > 0 else -math.inf


def round_to_grid(x: float, bits: int, backend: str | None = None) -> Any:
    """The multiple of 2**-bits nearest to ``x`` (exactly; ties to even), as a Rational."""
    if isinstance(bits, bool) or not isinstance(bits, (int, np.integer)):
        raise TypeError(f"bits must be an integer, got {bits!r}")
    if isinstance(x, str):
        raise TypeError(f"round_to_grid expects a number, not the text {x!r}")
    bits = int(bits)
    p, q = _ratio(x)
    num, den = (p << bits, q) if bits >= 0 else (p, q << -bits)
    m = round(Fraction(num, den))
    return make_rational(m << max(-bits, 0), 1 << max(bits, 0), backend)


def round_matrix(a: Any, bits: int, backend: str | None = None) -> list[list[Any]]:
    """:func:`round_to_grid` of every entry of a 2-D float array (vectorised when exact)."""
    arr = np.asarray(a, dtype=float)
    if arr.ndim != 2:
        raise ValueError(f"expected a 2-D matrix, got an array of shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        i, j = (int(v) for v in np.argwhere(~np.isfinite(arr))[0])
        raise ValueError(f"matrix entry ({i}, {j}) is {float(arr[i, j])!r}, not a finite number")
    bits = int(bits)
    if bits >= 0:
        # scaling by 2**bits is exact unless it overflows; rint of a double is exact
        with np.errstate(over="ignore"):
            scaled = np.ldexp(arr, bits)
        if np.all(np.isfinite(scaled)):
            den = 1 << bits
            return [[make_rational(int(m), den, backend) for m in row]
                    for row in np.rint(scaled).tolist()]
    return [[round_to_grid(x, bits, backend) for x in row] for row in arr.tolist()]


def to_text(q: Any) -> str:
    """"p/q" (lowest terms, q > 1) or "p", for JSON reports; :func:`rational` reads it back."""
    p, d = numer_denom(q)
    return str(p) if d == 1 else f"{p}/{d}"


def describe(q: Any, digits: int = 3) -> str:
    """A short decimal approximation of ``q`` for messages (e.g. "-3.2e-09"), also for values
    outside the double range."""
    p, d = numer_denom(q)
    f = as_float(q)
    if p == 0 or (f != 0.0 and math.isfinite(f)):
        return f"{f:.{digits}g}"
    import mpmath  # only for values a double cannot show
    return mpmath.nstr(mpmath.mpf(p) / d, digits)
