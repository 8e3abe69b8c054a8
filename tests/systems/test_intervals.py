"""Interval abstraction: the RC-ladder example, DiracDelta cleaning, soundness, user bounds."""

import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from sos_sim.systems import AbstractionError, Domain, System, abstract_nonpolynomial, real_symbol
from sos_sim.systems.intervals import drop_dirac, sign_to_abs

X1, X2, Y = real_symbol("x1"), real_symbol("x2"), real_symbol("y")
SQRT3 = math.sqrt(3)
BOX = Domain({"x1": (-sp.sqrt(3), sp.sqrt(3)), "x2": (-1, 2)})


def test_rc_ladder_entry():
    """d/dx1 of -sign(x1) x1² is -2|x1|: the parameter |x1| lies in [0, √3], the entry in
    [-2√3, 0], tight to 1e-9."""
    phi = System(["x1", "x2"], [], ["-2*x1 + x2 - sign(x1)*x1**2", "x1 - 2*x2"], ["x1"])
    J = phi.jacobian_x()
    assert J[0, 0].has(sp.DiracDelta)  # what sympy produces
    result = abstract_nonpolynomial(J, phi.states, BOX)
    assert len(result.parameters) == 1
    p, original, (lo, hi) = result.parameters[0]
    assert original == sp.Abs(X1)
    assert result.exprs[0, 0] == -2 - 2 * p
    assert result.exprs[1, :] == sp.Matrix([[1, -2]]) and result.exprs[0, 1] == 1
    assert lo <= 0 <= SQRT3 <= hi
    assert abs(lo) < 1e-9 and hi - SQRT3 < 1e-9
    entry = [-2 * hi, -2 * lo]  # the range of dphi1/dx1 = -2 p
    assert entry[0] <= -2 * SQRT3 and entry[1] >= 0 and entry[0] > -2 * SQRT3 - 1e-9
    assert result.describe() == [f"{p} = abs(x1) in [0, 1.73205080757]"]


def test_dirac_cleaning():
    assert drop_dirac(sp.diff(sp.sign(X1) * X1**2, X1)) == 2 * X1 * sp.sign(X1)
    cleaned = drop_dirac(sp.diff(sp.sign(X1 - 1) * (X1 - 1) ** 3, X1))
    assert sp.expand(cleaned - 3 * (X1 - 1) ** 2 * sp.sign(X1 - 1)) == 0
    assert drop_dirac(Y * X1**3 * sp.DiracDelta(X1) + X2) == X2
    for bad in (sp.DiracDelta(X1), sp.sign(X1) * sp.DiracDelta(X1), sp.DiracDelta(X1, 1) * X1,
                sp.DiracDelta(X1) * X1 / X1**2 * X2, sp.DiracDelta(X1) ** 2 * X1):
        with pytest.raises(AbstractionError, match="DiracDelta"):
            drop_dirac(bad)
    with pytest.raises(AbstractionError, match="not differentiable"):
        abstract_nonpolynomial([sp.diff(sp.Abs(X1), X1, 2)], [X1], BOX)


def test_sign_times_power_becomes_abs():
    assert sign_to_abs(sp.sign(X1) * X1) == sp.Abs(X1)
    assert sign_to_abs(-3 * sp.sign(X1) * X1**3 * Y) == -3 * sp.Abs(X1) * X1**2 * Y
    assert sign_to_abs(sp.sign(X1) * X2) == sp.sign(X1) * X2


def test_structure_of_the_abstraction():
    exprs = sp.Matrix([Y * sp.tanh(X2) + X2**2, 3 * sp.tanh(X2), sp.exp(X2) * X2 + 1,
                       -sp.sign(X1) * X1**2])
    result = abstract_nonpolynomial(exprs, [X1, X2, Y], BOX)
    p0, p1, p2 = (p for p, _, _ in result.parameters)
    assert result.exprs == sp.Matrix([Y * p0 + X2**2, 3 * p0, p1 + 1, -p2])  # shared tanh
    assert result.substitution_back == {p0: sp.tanh(X2), p1: X2 * sp.exp(X2),
                                        p2: X1 * sp.Abs(X1)}
    lo, hi = result.bounds[p0]
    assert lo <= math.tanh(-1) and hi >= math.tanh(2) and hi - math.tanh(2) < 1e-12
    lo, hi = result.bounds[p2]
    assert lo <= -3 and hi >= 3 and hi - 3 < 1e-12


def test_fresh_names_and_foreign_symbols():
    p0 = real_symbol("p0")
    result = abstract_nonpolynomial([p0 * sp.Abs(X2)], [p0, X2], BOX)
    assert [p.name for p, _, _ in result.parameters] == ["p1"]
    th = real_symbol("th")  # not among the polynomial symbols: bounded like a parameter
    result = abstract_nonpolynomial([X1 * th], [X1], Domain({"th": (0, 1)}))
    assert result.parameters[0][1] == th and result.exprs[0] == X1 * result.parameters[0][0]


def test_missing_bound_is_a_clear_error():
    with pytest.raises(AbstractionError, match=r"tanh\(y\) needs a bound on 'y'.*Domain box"):
        abstract_nonpolynomial([sp.tanh(Y)], [Y], BOX)


@pytest.mark.parametrize("expr, message", [
    (1 / X1, "contains 0; the enclosure is unbounded"),
    (sp.log(X1), "must be positive"),
    (sp.sqrt(X1), "must be >= 0"),
    (sp.tan(X2), "unbounded"),
    (sp.besselj(0, X1), "no interval rule"),
])
def test_unenclosable(expr, message):
    with pytest.raises(AbstractionError, match=message):
        abstract_nonpolynomial([expr], [X1, X2], BOX)


def test_user_bounds():
    result = abstract_nonpolynomial([-2 * sp.Abs(X1)], [X1], BOX, user_bounds={"abs(x1)": (0, 2)})
    assert result.parameters[0][2] == (0.0, 2.0)
    assert any("computed [0, 1.73205080757]" in line for line in result.describe())
    with pytest.raises(AbstractionError, match=r"does not contain the computed enclosure "
                                               r"\[0\.0, 1\.73205080756887"):
        abstract_nonpolynomial([sp.Abs(X1)], [X1], BOX, user_bounds={"abs(x1)": (0, 1.5)})
    with pytest.raises(AbstractionError, match=r"matches no abstracted sub-expression; "
                                               r"they are \['abs\(x1\)'\]"):
        abstract_nonpolynomial([sp.Abs(X1)], [X1], BOX, user_bounds={"tanh(x1)": (-1, 1)})
    bounds = {sp.sign(X1) * X1**2: (-3.5, 3.5)}  # sympy key, rewritten like the entry
    result = abstract_nonpolynomial([sp.sign(X1) * X1**2], [X1], BOX, user_bounds=bounds)
    assert result.parameters[0][2] == (-3.5, 3.5)


FUNCS = [sp.tanh(X1 * X2), sp.exp(X2) * X1, sp.Abs(X1 - X2) * X2, sp.sign(X2) * X2**2,
         sp.sin(X1) * sp.cos(X2), sp.sqrt(X2 + 1), sp.log(X2 + 2) / (1 + X1**2),
         (X2 + 1) ** sp.Rational(3, 2), X1 * sp.Abs(X1) ** 3]


@settings(max_examples=40, deadline=None)
@given(st.integers(0, len(FUNCS) - 1),
       st.lists(st.tuples(st.floats(-SQRT3, SQRT3), st.floats(-1, 2)), min_size=1, max_size=20))
def test_enclosures_are_sound(index, points):
    expr = FUNCS[index]
    result = abstract_nonpolynomial([expr], [X1, X2], BOX)
    (p, original, (lo, hi)), = result.parameters
    f = sp.lambdify([X1, X2], original, "numpy")
    g = sp.lambdify([X1, X2, p], result.exprs[0], "numpy")
    for a, b in points:
        value = float(f(a, b))
        assert lo <= value <= hi
        assert float(g(a, b, value)) == pytest.approx(float(sp.lambdify([X1, X2], expr)(a, b)))


def test_list_input_gives_list_output():
    result = abstract_nonpolynomial([X1 + 1, sp.Abs(X2)], ["x1", "x2"], BOX)
    assert isinstance(result.exprs, list) and result.exprs[0] == X1 + 1
    assert np.isclose(result.parameters[0][2][1], 2.0)
