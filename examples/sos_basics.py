"""The SOS engine on three textbook problems, each with its known answer printed beside it.

    python examples/sos_basics.py
"""

import numpy as np
import sympy as sp

from sos_sim.sos import SemialgebraicSet, SOSProgram

x, y = sp.symbols("x y")

# 1. Global lower bound: max t such that p - t is SOS.  Known optimum: -1.25 at x² = 3/2, y = 0.
prog = SOSProgram(variables=[x, y])
t = prog.new_scalar("t")
con = prog.add_sos(x**4 - 3 * x**2 + y**2 + 1 - t)
prog.maximize(t)
res = prog.solve()
print(f"1. lower bound of x^4 - 3x^2 + y^2 + 1: {res.value(t):.6f} (known -1.25), status {res.status}")
print(f"   Gram basis {con.basis.labels()}, {res.report(con).gram_size}x{res.report(con).gram_size}, "
      f"residual {res.report(con).residual:.1e}")

# 2. Motzkin's polynomial is nonnegative but not SOS: the program must be infeasible.
prog = SOSProgram(variables=[x, y])
prog.add_sos(x**4 * y**2 + x**2 * y**4 - 3 * x**2 * y**2 + 1)
res = prog.solve()
print(f"2. Motzkin polynomial SOS? status {res.status} (known: not SOS -> infeasible)")

# 3. A Lyapunov function for x1' = -x2 - 1.5 x1^2 - 0.5 x1^3, x2' = 3 x1 - x2.
x1, x2 = sp.symbols("x1 x2")
f = [-x2 - sp.Rational(3, 2) * x1**2 - sp.Rational(1, 2) * x1**3, 3 * x1 - x2]
prog = SOSProgram(variables=[x1, x2])
V = prog.new_polynomial("V", degree=4, min_degree=2)
eps = 1e-3 * (x1**2 + x2**2)
prog.add_sos(V - eps)
prog.add_sos(-(V.diff(x1) * f[0] + V.diff(x2) * f[1]) - eps)
res = prog.solve()
Vp = res.value(V)
print(f"3. Lyapunov function, status {res.status}: V = {Vp}")

# 4. Positivity on an interval needs the Putinar multiplier: 1 + x - x^2 >= 1 on [0, 1].
prog = SOSProgram(variables=[x])
t = prog.new_scalar("t")
prog.add_sos(1 + x - x**2 - t, on=SemialgebraicSet(inequalities=[x * (1 - x)]))
prog.maximize(t)
res = prog.solve()
print(f"4. min of 1 + x - x^2 on [0, 1]: {res.value(t):.6f} (known 1), status {res.status}")

# 5. On the circle s^2 + c^2 = 1 the minimum of s + c is -sqrt(2).
s, c = sp.symbols("s c")
prog = SOSProgram(variables=[s, c])
t = prog.new_scalar("t")
prog.add_sos(s + c - t, on=SemialgebraicSet(equalities=[s**2 + c**2 - 1]))
prog.maximize(t)
res = prog.solve()
print(f"5. min of s + c on the unit circle: {res.value(t):.6f} (known {-np.sqrt(2):.6f}), status {res.status}")
