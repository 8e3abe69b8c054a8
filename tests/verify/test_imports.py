"""The verifier is independent: it imports only sos_sim.certificate, numpy, scipy and the stdlib."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ALLOWED_TOP = {"numpy", "scipy"}
ALLOWED_OWN = ("sos_sim.certificate", "sos_sim.verify")


def test_verify_imports_only_the_certificate_package_numpy_scipy(imports):
    imports.check("sos_sim.verify", ALLOWED_OWN, ALLOWED_TOP)


def test_certificate_imports_no_modelling_layer_and_no_sympy(imports):
    imports.check("sos_sim.certificate", ("sos_sim.certificate",), ALLOWED_TOP)


def test_the_import_checker_sees_forbidden_imports(tmp_path, imports):
    bad = tmp_path / "bad.py"
    bad.write_text("import sympy\nfrom ..poly import Polynomial\nfrom .. import systems\n")
    mods = imports.imported_modules(bad, "sos_sim.verify")
    assert {"sympy", "sos_sim.poly", "sos_sim.systems"} <= set(mods)


def test_importing_the_verifier_loads_no_forbidden_module(imports):
    assert imports.loaded_modules("import sos_sim.verify, sos_sim.certificate", (
        "sos_sim.poly", "sos_sim.sos", "sos_sim.similarity", "sos_sim.systems")) == []
