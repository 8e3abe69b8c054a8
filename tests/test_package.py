"""The top-level package: lazy public names, and a verifier that loads no modelling code."""

import subprocess
import sys

import pytest

import sos_sim


def test_public_names_resolve():
    from sos_sim import Domain, System, certify, check_necessary  # noqa: F401

    assert callable(certify) and callable(check_necessary)


def test_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        sos_sim.nope  # noqa: B018


def test_importing_the_verifier_loads_no_modelling_layer():
    code = (
        "import sys, sos_sim.verify; "
        "bad = [m for m in ('sympy', 'cvxpy', 'sos_sim.sos', 'sos_sim.poly', 'sos_sim.similarity', "
        "'sos_sim.systems') if m in sys.modules]; print(bad)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
