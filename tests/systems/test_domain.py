"""Domain: exact and float bounds, constraints, membership, certificate dict."""

import math

import numpy as np
import pytest
import sympy as sp

from sos_sim.systems import Domain, DomainError, real_symbol


def test_exact_and_float_bounds():
    d = Domain({"th": (-sp.pi / 3, sp.pi / 3), real_symbol("u21"): (-3, 3), "v": ("-pi/2", 0.5)})
    # the doubles just inside pi/3 (the box of a certificate must lie inside the exact box)
    assert d.bounds("th") == (-1.0471975511965976, 1.0471975511965976)
    assert sp.Float(d.bounds("th")[1], 50) < sp.N(sp.pi / 3, 50)
    assert sp.Float(math.nextafter(d.bounds("th")[1], 2.0), 50) > sp.N(sp.pi / 3, 50)
    assert d.bounds("v")[0] > -math.pi / 2 - 1e-15
    assert d.bounds("th")[1] == pytest.approx(math.pi / 3, abs=1e-15)
    assert d.bounds(real_symbol("th")) == d.bounds("th")
    assert d.exact_bounds("th") == (-sp.pi / 3, sp.pi / 3)
    assert d.exact_bounds("v") == (-sp.pi / 2, sp.Float(0.5))
    assert d.bounds("u21") == (-3.0, 3.0) and d.exact_bounds("u21") == (-3, 3)
    assert d.bounds("nothing") is None and d.exact_bounds("nothing") is None
    assert isinstance(d.bounds("u21")[0], float)


@pytest.mark.parametrize("box, message", [
    ({"x": (1, 1)}, r"'x' has lo = 1.0 >= hi = 1.0"),
    ({"x": (2, 1)}, r"'x' has lo = 2.0 >= hi = 1.0"),
    ({"x": (0, float("inf"))}, r"bound inf of 'x'"),
    ({"x": (float("nan"), 1)}, r"bound nan of 'x'"),
    ({"x": (0, "y")}, r"bound 'y' of 'x' is not a number"),
    ({"x": (0, sp.Symbol("y"))}, r"of 'x' is not a number"),
    ({"x": (0, sp.oo)}, r"of 'x'"),
    ({"x": (0, 1, 2)}, r"bounds of 'x' must be a pair"),
    ({"x": "01"}, r"bounds of 'x' must be a pair"),
    ({"1x": (0, 1)}, r"box key '1x'"),
    ({"x": (True, 2)}, r"of 'x' is not a number"),
])
def test_box_errors_name_the_variable(box, message):
    with pytest.raises(DomainError, match=message):
        Domain(box)


def test_constraints_and_contains():
    d = Domain({"x": (-1, 1)}, constraints=["1 - x**2 - y**2", sp.Symbol("y") + 1])
    assert d.names == {"x", "y"}
    inside = d.contains({"x": np.array([0.0, 0.9, 0.5, 2.0]), "y": np.array([0.0, 0.9, -0.5, 0])})
    assert inside.tolist() == [True, False, True, False]
    assert d.contains({"x": 0.0, "y": np.zeros((2, 3))}).shape == (2, 3)
    assert bool(d.contains({"x": 1.0 + 1e-9, "y": 0.0}, tol=1e-6))
    with pytest.raises(DomainError, match=r"no values for \['y'\]"):
        d.contains({"x": 0.0})
    with pytest.raises(DomainError, match=r"constraints\[0\].*not allowed"):
        Domain(constraints=["x.real"])


def test_check_names():
    d = Domain({"th": (0, 1)}, ["q - th"])
    d.check_names(["th", "q", "r"])
    with pytest.raises(DomainError, match=r"\['q'\] are not names of the problem"):
        d.check_names(["th"])


def test_to_dict_and_back():
    d = Domain({"th": (-sp.pi / 3, sp.pi / 3), "u21": (-3, 3)}, ["th + 1"])
    data = d.to_dict()
    assert data == {"box": {"th": [-1.0471975511965976, 1.0471975511965976], "u21": [-3.0, 3.0]},
                    "constraints": ["th + 1"]}
    again = Domain.from_dict(data)
    assert again.box == d.box and again.constraints == d.constraints
    assert Domain().to_dict() == {"box": {}}
    assert "th in [-1.0472, 1.0472]" in repr(d)
