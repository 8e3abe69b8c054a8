"""The verifier is independent: it imports only sos_sim.certificate, numpy, scipy and the stdlib."""

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ALLOWED_TOP = {"numpy", "scipy"}
ALLOWED_OWN = ("sos_sim.certificate", "sos_sim.verify")


def imported_modules(path: Path, package: str) -> list[str]:
    """Absolute names of every module imported by ``path`` (relative imports resolved)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.extend(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            out.append(mod)
            if node.module is None or mod in ("sos_sim",):  # from .. import x: x is a module
                out.extend(f"{mod}.{a.name}" for a in node.names)
    return out


def check(package: str, allowed_own: tuple[str, ...]) -> None:
    folder = ROOT / Path(*package.split("."))
    files = sorted(folder.glob("*.py"))
    assert files
    for path in files:
        for mod in imported_modules(path, package):
            top = mod.split(".")[0]
            if top == "sos_sim":
                assert mod.startswith(allowed_own), f"{path.name} imports {mod}"
            else:
                assert top in ALLOWED_TOP or top in sys.stdlib_module_names, \
                    f"{path.name} imports {mod}"


def test_verify_imports_only_the_certificate_package_numpy_scipy():
    check("sos_sim.verify", ALLOWED_OWN)


def test_certificate_imports_no_modelling_layer_and_no_sympy():
    check("sos_sim.certificate", ("sos_sim.certificate",))


def test_the_import_checker_sees_forbidden_imports(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("import sympy\nfrom ..poly import Polynomial\nfrom .. import systems\n")
    mods = imported_modules(bad, "sos_sim.verify")
    assert {"sympy", "sos_sim.poly", "sos_sim.systems"} <= set(mods)


def test_importing_the_verifier_loads_no_forbidden_module():
    code = ("import sys, sos_sim.verify, sos_sim.certificate\n"
            "bad = [m for m in sys.modules if m.split('.')[0] in ('sympy', 'cvxpy') or "
            "m.startswith(('sos_sim.poly', 'sos_sim.sos', 'sos_sim.similarity', "
            "'sos_sim.systems'))]\n"
            "print(bad)\nsys.exit(1 if bad else 0)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stdout + out.stderr
