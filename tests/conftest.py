"""Fixtures shared by several test folders."""

import ast
import importlib.util
import subprocess
import sys
import types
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


ROOT = Path(__file__).resolve().parents[1]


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


def check(package: str, allowed_own: tuple[str, ...], allowed_top: set[str]) -> None:
    folder = ROOT / Path(*package.split("."))
    files = sorted(folder.glob("*.py"))
    assert files
    for path in files:
        for mod in imported_modules(path, package):
            top = mod.split(".")[0]
            if top == "sos_sim":
                assert mod.startswith(allowed_own), f"{path.name} imports {mod}"
            else:
                assert top in allowed_top or top in sys.stdlib_module_names, \
                    f"{path.name} imports {mod}"


def loaded_modules(statement: str, forbidden: tuple[str, ...]) -> list[str]:
    """Modules starting with ``forbidden`` (or sympy/cvxpy) that ``statement`` loads, in a fresh
    interpreter."""
    code = (f"import sys\n{statement}\n"
            "bad = [m for m in sys.modules if m.split('.')[0] in ('sympy', 'cvxpy') or "
            f"m.startswith({tuple(forbidden)!r})]\nprint(repr(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         check=True)
    return ast.literal_eval(out.stdout.strip().splitlines()[-1])


@pytest.fixture
def imports():
    """The import checkers (imported_modules, check, loaded_modules) of the independence tests."""
    return types.SimpleNamespace(imported_modules=imported_modules, check=check,
                                 loaded_modules=loaded_modules)


@pytest.fixture
def factories():
    """The certificate factories of certificate/cert_factories.py (pair, nonlinear, trig, ...)."""
    return _load()
