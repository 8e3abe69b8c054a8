"""Hand-made certificate dicts with known answers, shared by tests/certificate and tests/verify.

pair(): the scalar linear pair of the verifier's unit tests,

    Σ1: x1' = -x1 + u1, y1 = x1        Σ2: x2' = -x2 + u2 + ud, y2 = x2, Ed = [[1]]
    W = [[5.1, 5], [5, 5.1]], Y = [[1.3, -2.4]], γ = δ = μ = 1, η = 0.1

for which M (6 x 6, constant) is written out by hand in tests/verify/test_theorem1.py; its
smallest eigenvalue is 0.9407 (0.196 after normalising by the diagonal).

nonlinear(): x_i' = -x_i + 0.5 x_i**2 + u_i on the box x1, x2 in [-0.5, 0.5], W = [[3.7, 3.5],
[3.5, 3.7]], Y = [[2.5, -2]], same constants.  M is affine in (x1, x2) with W and Y constant, so
the four corners are exact: smallest eigenvalue 0.426 at a corner; on [-0.7, 0.7] it fails.

trig(): a three-state composite whose W depends on cos(th) (th a state of Σ2), for the chain
rule and Ẇ; it is not meant to pass.
"""

import copy

FORMAT = "sos-sim/similarity-certificate"


def system(states, inputs, dynamics, outputs, disturbances=(), parameters=None, driving=None):
    out = {"states": list(states), "inputs": list(inputs), "disturbances": list(disturbances),
           "parameters": dict(parameters or {}), "dynamics": list(dynamics),
           "outputs": list(outputs)}
    if driving is not None:
        out["driving"] = [list(r) for r in driving]
    return out


def constant_matrix(rows):
    rows = [list(map(float, r)) for r in rows]
    return {"variables": [], "shape": [len(rows), len(rows[0])],
            "terms": [{"exponent": [], "coefficients": rows}]}


def certificate(sigma1, sigma2, W, Y, box=None, constants=None, **problem_extra):
    return {
        "format": FORMAT, "version": 1,
        "problem": {"sigma1": sigma1, "sigma2": sigma2, "domain": {"box": dict(box or {})},
                    **problem_extra},
        "constants": dict(constants or {"gamma": 1.0, "delta": 1.0, "mu": 1.0, "eta": 0.1}),
        "W": W, "Y": Y,
        "method": {"kind": "grid", "solver": "hand", "status": "optimal"},
        "sos_sim_version": "0.1.0",
    }


PAIR_W = [[5.1, 5.0], [5.0, 5.1]]
PAIR_Y = [[1.3, -2.4]]


def pair(dyn1="-x1 + u1", dyn2="-x2 + u2", W=PAIR_W, Y=PAIR_Y, eta=0.1, box=None):
    return certificate(system(["x1"], ["u1"], [dyn1], ["x1"]),
                       system(["x2"], ["u2"], [dyn2], ["x2"], driving=[["1"]]),
                       constant_matrix(W), constant_matrix(Y), box=box,
                       constants={"gamma": 1.0, "delta": 1.0, "mu": 1.0, "eta": eta})


NONLINEAR_BOX = {"x1": [-0.5, 0.5], "x2": [-0.5, 0.5]}


def nonlinear(box=NONLINEAR_BOX):
    return certificate(system(["x1"], ["u1"], ["-x1 + 0.5*x1**2 + u1"], ["x1"]),
                       system(["x2"], ["u2"], ["-x2 + 0.5*x2**2 + u2"], ["x2"], driving=[["1"]]),
                       constant_matrix([[3.7, 3.5], [3.5, 3.7]]), constant_matrix([[2.5, -2.0]]),
                       box=copy.deepcopy(box))


def trig():
    """x = (x1, x2, th); W(th) = W0 + cos(th) W1 + cos(th)**2 W2; Y(th) = Y0 + sin(th) Y1."""
    W = {"variables": ["cos(th)"], "shape": [3, 3], "terms": [
        {"exponent": [0], "coefficients": [[4.0, 1.0, 0.0], [1.0, 3.0, 0.0], [0.0, 0.0, 2.0]]},
        {"exponent": [1], "coefficients": [[0.5, 0.2, 0.1], [0.2, 0.3, 0.0], [0.1, 0.0, 0.4]]},
        {"exponent": [2], "coefficients": [[0.1, 0.0, 0.0], [0.0, 0.2, 0.05], [0.0, 0.05, 0.0]]}]}
    Y = {"variables": ["sin(th)"], "shape": [1, 3], "terms": [
        {"exponent": [0], "coefficients": [[0.5, -1.0, 0.0]]},
        {"exponent": [1], "coefficients": [[0.1, 0.2, 0.3]]}]}
    s1 = system(["x1"], ["u1"], ["-a*x1 + u1"], ["x1"], parameters={"a": 2.0})
    s2 = system(["x2", "th"], ["u2"], ["-x2 + sin(th)*u2 + d", "-th + x2**2 - d"], ["x2"],
                disturbances=["d"], driving=[["1"], ["0"]])
    return certificate(s1, s2, W, Y, box={"x1": [-1, 1], "x2": [-1, 1], "th": [-1, 1],
                                          "u1": [-2, 2], "u2": [-2, 2], "d": [-1, 1]},
                       embedding=[[1.0], [0.0]])
