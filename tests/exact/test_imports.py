"""The exact checker is independent of the compiler: it imports only sos_sim.certificate."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_exact_imports_only_the_certificate_package(imports):
    imports.check("sos_sim.exact", ("sos_sim.certificate", "sos_sim.exact"),
                  {"numpy", "scipy", "mpmath", "flint"})


def test_importing_the_exact_checker_loads_no_modelling_module():
    code = ("import sys, sos_sim.exact\n"
            "bad = [m for m in sys.modules if m.split('.')[0] in ('sympy', 'cvxpy') or "
            "m.startswith(('sos_sim.poly', 'sos_sim.sos', 'sos_sim.similarity', "
            "'sos_sim.systems', 'sos_sim.verify'))]\n"
            "print(bad)\nsys.exit(1 if bad else 0)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stdout + out.stderr
