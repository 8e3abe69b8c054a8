"""Tests of :mod:`sos_sim.exact.rational`: exact conversions, rounding to a dyadic grid, text
round trips, and the backend switch (both backends where python-flint is installed)."""

import decimal
import math
import os
import subprocess
import sys
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sos_sim.exact import rational as R

BACKENDS = R.available_backends()
needs_flint = pytest.mark.skipif(not R.FLINT_AVAILABLE, reason="python-flint not installed")


def frac(q):
    """A value of either backend as a Fraction, for comparisons across backends."""
    return Fraction(*R.numer_denom(q))


@pytest.fixture(params=BACKENDS)
def backend(request):
    return request.param


def backend_type(backend):
    return R._flint.fmpq if backend == "flint" else Fraction


def test_active_backend_matches_the_installation():
    wanted = os.environ.get(R.ENV_VAR, "").strip().lower()
    if wanted == "fractions" or not R.FLINT_AVAILABLE:
        assert R.BACKEND == "fractions" and R.Rational is Fraction
    else:
        assert R.BACKEND == "flint" and R.Rational is R._flint.fmpq
    assert isinstance(R.rational(1), R.Rational)


def _backend_in_subprocess(value):
    env = dict(os.environ, **{R.ENV_VAR: value})
    code = "from sos_sim.exact import rational as r; print(r.BACKEND, r.Rational.__name__)"
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          cwd=os.path.dirname(os.path.dirname(os.path.dirname(__file__))))


def test_environment_variable_forces_the_fallback():
    out = _backend_in_subprocess("fractions")
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["fractions", "Fraction"]


def test_environment_variable_with_a_bad_value_is_refused():
    out = _backend_in_subprocess("gmpy")
    assert out.returncode != 0 and "SOS_SIM_EXACT_BACKEND" in out.stderr


@needs_flint
def test_environment_variable_can_require_flint():
    out = _backend_in_subprocess("flint")
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["flint", "fmpq"]


@pytest.mark.parametrize("text, value", [
    ("12", Fraction(12)), ("-7", Fraction(-7)), ("1.732", Fraction(1732, 1000)),
    ("-1e-5", Fraction(-1, 100000)), ("2.5E3", Fraction(2500)), (".5", Fraction(1, 2)),
    ("5.", Fraction(5)), ("+0.125", Fraction(1, 8)), ("3/4", Fraction(3, 4)),
    ("-6/4", Fraction(-3, 2)), (" 1 / 3 ", Fraction(1, 3)), ("0.1", Fraction(1, 10)),
])
def test_text_is_read_exactly(backend, text, value):
    q = R.rational(text, backend)
    assert isinstance(q, backend_type(backend))
    assert frac(q) == value


@pytest.mark.parametrize("text", ["", "abc", "1.2.3", "1/0", "e5", "3/-4", "inf", "nan", "0x10",
                                  ".", "1e", "1/2/3", "1,5", "1e999999999"])
def test_unreadable_text_is_refused_naming_it(text):
    with pytest.raises(ValueError, match="1/0|exponent|cannot read"):
        R.rational(text)


def test_float_is_converted_to_its_binary_value(backend):
    q = R.rational(0.1, backend)
    assert frac(q) == Fraction(3602879701896397, 2 ** 55)
    assert frac(q) != Fraction(1, 10)
    assert frac(R.rational(-0.0, backend)) == 0
    assert frac(R.rational(5e-324, backend)) == Fraction(1, 2 ** 1074)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, np.float64("nan"),
                                 np.float32("inf"), decimal.Decimal("nan")])
def test_non_finite_numbers_are_refused(bad):
    with pytest.raises(ValueError, match="not finite"):
        R.rational(bad)


def test_other_exact_types_and_numpy_scalars(backend):
    cases = [(Fraction(-2, 6), Fraction(-1, 3)), (np.int64(-9), Fraction(-9)),
             (np.float32(0.1), Fraction(13421773, 2 ** 27)), (decimal.Decimal("1.25"),
                                                               Fraction(5, 4)),
             (np.array(2.5), Fraction(5, 2)), (10 ** 40, Fraction(10 ** 40))]
    if R.FLINT_AVAILABLE:
        cases += [(R._flint.fmpq(7, 3), Fraction(7, 3)), (R._flint.fmpz(-4), Fraction(-4))]
    for x, value in cases:
        q = R.rational(x, backend)
        assert isinstance(q, backend_type(backend)), x
        assert frac(q) == value, x


def test_unsupported_types_are_refused():
    for bad in (True, None, [1], 1j):
        with pytest.raises(TypeError):
            R.rational(bad)


@needs_flint
def test_backends_convert_into_each_other():
    f = R.rational(Fraction(5, 7), "flint")
    assert isinstance(f, R._flint.fmpq) and frac(f) == Fraction(5, 7)
    g = R.rational(f, "fractions")
    assert isinstance(g, Fraction) and g == Fraction(5, 7)
    assert R.rational(f, "flint") is f


def test_unknown_backend_is_refused():
    with pytest.raises(ValueError, match="unknown exact backend"):
        R.rational(1, "gmpy")


def test_rational_matrix_from_arrays_and_lists(backend):
    M = R.rational_matrix(np.array([[0.5, -2.0], [0.1, 3.0]]), backend)
    assert [[frac(x) for x in row] for row in M] == \
        [[Fraction(1, 2), -2], [Fraction(3602879701896397, 2 ** 55), 3]]
    L = R.rational_matrix([[1, "1/3"], [Fraction(2, 3), 0.25]], backend)
    assert all(isinstance(x, backend_type(backend)) for row in L for x in row)
    assert [[frac(x) for x in row] for row in L] == [[1, Fraction(1, 3)],
                                                     [Fraction(2, 3), Fraction(1, 4)]]
    assert R.rational_matrix(np.array([[1, 2]], dtype=np.int64), backend)[0][1] == 2
    assert R.rational_matrix([], backend) == []


def test_rational_matrix_errors_name_the_problem():
    with pytest.raises(ValueError, match=r"entry \(1, 0\) is nan"):
        R.rational_matrix(np.array([[1.0, 2.0], [np.nan, 3.0]]))
    with pytest.raises(ValueError, match="ragged"):
        R.rational_matrix([[1, 2], [3]])
    with pytest.raises(ValueError, match="2-D"):
        R.rational_matrix(np.zeros(3))
    with pytest.raises(ValueError, match="row 1"):
        R.rational_matrix([[1, 2], [3, "x"]])


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_as_float_inverts_the_exact_conversion(x):
    for backend in BACKENDS:
        assert R.as_float(R.rational(x, backend)) == x


def test_as_float_rounds_to_nearest_and_saturates():
    assert R.as_float(Fraction(1, 3)) == 1 / 3
    assert R.as_float(R.rational("1e400")) == math.inf
    assert R.as_float(R.rational("-1e400")) == -math.inf
    assert R.as_float(R.rational("1e-400")) == 0.0
    # halfway between 1 and the next double: ties to even (down to 1.0)
    assert R.as_float(Fraction(2 ** 53 + 1, 2 ** 53)) == 1.0
    assert R.as_float(Fraction(2 ** 53 + 3, 2 ** 53)) == 1.0 + 2 * 2.0 ** -52


@pytest.mark.parametrize("x, bits, value", [
    (0.1, 4, Fraction(2, 16)), (-0.1, 4, Fraction(-2, 16)), (0.3, 2, Fraction(1, 4)),
    (2.5, 0, Fraction(2)), (3.5, 0, Fraction(4)), (37.0, -3, Fraction(40)), (0.0, 10, 0),
    (1e300, 3, Fraction(int(1e300))), (5e-324, 60, 0),
])
def test_round_to_grid_known_values(backend, x, bits, value):
    q = R.round_to_grid(x, bits, backend)
    assert isinstance(q, backend_type(backend))
    assert frac(q) == value


@given(st.floats(min_value=-1e6, max_value=1e6), st.integers(min_value=-8, max_value=80))
def test_round_to_grid_is_a_nearest_grid_point(x, bits):
    q = frac(R.round_to_grid(x, bits))
    h = Fraction(2) ** -bits
    assert (q / h).denominator == 1
    assert abs(q - Fraction(x)) <= h / 2


def test_round_to_grid_refuses_bad_arguments():
    with pytest.raises(ValueError, match="not finite"):
        R.round_to_grid(math.nan, 4)
    with pytest.raises(TypeError):
        R.round_to_grid(0.5, 2.0)
    with pytest.raises(TypeError):
        R.round_to_grid("0.5", 2)


def test_round_matrix_agrees_with_round_to_grid(backend):
    rng = np.random.default_rng(3)
    a = rng.standard_normal((4, 5)) * 10.0 ** rng.integers(-8, 8, (4, 5))
    a[0, 0], a[0, 1] = 1e300, 2.5 / 16  # overflowing scale (scalar path) and a tie
    for bits in (-3, 0, 4, 40, 1000):
        M = R.round_matrix(a, bits, backend)
        assert [[frac(x) for x in row] for row in M] == \
            [[frac(R.round_to_grid(float(v), bits, backend)) for v in row] for row in a]
    with pytest.raises(ValueError, match=r"entry \(0, 1\) is inf"):
        R.round_matrix([[1.0, math.inf]], 3)


def test_to_text_round_trips(backend):
    for q in (Fraction(-3, 4), Fraction(5), Fraction(0), Fraction(1, 2 ** 80)):
        text = R.to_text(R.rational(q, backend))
        assert text == str(q)
        assert frac(R.rational(text, backend)) == q


def test_describe_shows_values_beyond_the_double_range():
    assert R.describe(R.rational("-3.2e-9")) == "-3.2e-09"
    assert R.describe(R.rational(0)) == "0"
    assert "e-400" in R.describe(R.rational("-1e-400"))
    assert R.describe(R.rational("-1e-400")).startswith("-1")
