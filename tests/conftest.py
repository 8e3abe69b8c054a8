"""Fixtures shared by several test folders."""

import importlib.util
import sys
from pathlib import Path

import pytest


def _load():
    name = "sos_sim_cert_factories"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(
            name, Path(__file__).resolve().parent / "certificate" / "cert_factories.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


@pytest.fixture
def factories():
    """The certificate factories of certificate/cert_factories.py (pair, nonlinear, trig, ...)."""
    return _load()
