"""Schema validation of format v1: every error names the JSON path, the expectation, the finding."""

import copy
import math
import re

import numpy as np
import pytest

from sos_sim.certificate import (CertificateExpressionError, CertificateSchemaError, Num,
                                 free_names, validate_certificate)

MISSING = object()


def edit(cert, path, value):
    """Copy of ``cert`` with the item at ``path`` (a tuple of keys/indices) replaced or deleted."""
    out = copy.deepcopy(cert)
    node = out
    for key in path[:-1]:
        node = node[key]
    if value is MISSING:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return out


def refuse(cert, path, fragment=""):
    with pytest.raises(CertificateSchemaError) as info:
        validate_certificate(cert)
    assert info.value.path == path, str(info.value)
    assert fragment in str(info.value), str(info.value)
    assert str(info.value).startswith(f"{path}: expected ")
    return info.value


def test_valid_certificates_parse(factories):
    cert = validate_certificate(factories.trig())
    prob = cert.problem
    assert prob.states == ("x1", "x2", "th")
    assert prob.exogenous == ("u1", "u2", "d")
    assert prob.sizes == {"n1": 1, "n2": 2, "n": 3, "m": 1, "p": 1, "q1": 0, "q2": 1, "qd": 1}
    assert cert.W.exponents.shape == (3, 1) and cert.W.coefficients.shape == (3, 3, 3)
    assert [v.kind for v in cert.W.variables] == ["cos"] and cert.W.variables[0].state == "th"
    assert cert.constants.eta == 0.1 and cert.method["kind"] == "grid"
    assert cert.problem.sigma1.parameters == {"a": 2.0}
    assert prob.embedding.shape == (2, 1)
    assert prob.sigma2.driving[1][0] == Num(0.0)
    assert validate_certificate(factories.pair()).W.is_constant


def test_unknown_fields_are_ignored(factories):
    cert = factories.pair()
    cert["extra"] = {"anything": [1, 2, {"deep": None}]}
    cert["problem"]["sigma1"]["comment"] = "hello"
    cert["W"]["terms"][0]["gram"] = [[1]]
    cert["method"]["residual"] = 1e-9
    cert["problem"]["sigma1"]["driving"] = "not used for sigma1"
    validate_certificate(cert)


def test_numbers_are_accepted_as_expressions(factories):
    cert = edit(factories.pair(), ("problem", "sigma2", "driving"), [[1]])
    assert validate_certificate(cert).problem.sigma2.driving == ((Num(1.0),),)


@pytest.mark.parametrize("path, value, where, fragment", [
    (("format",), "other", "$.format", "'sos-sim/similarity-certificate'"),
    (("version",), 2, "$.version", "version 1 only"),
    (("version",), True, "$.version", ""),
    (("version",), MISSING, "$.version", "required field"),
    (("problem",), [], "$.problem", "an object"),
    (("problem", "sigma1", "states"), MISSING, "$.problem.sigma1.states", "missing"),
    (("problem", "sigma1", "states"), [], "$.problem.sigma1.states", "at least one state"),
    (("problem", "sigma1", "states"), "x1", "$.problem.sigma1.states", "array of names"),
    (("problem", "sigma1", "states"), ["sin"], "$.problem.sigma1.states[0]", "a name"),
    (("problem", "sigma1", "states"), ["pi"], "$.problem.sigma1.states[0]", "a name"),
    (("problem", "sigma1", "states"), ["1x"], "$.problem.sigma1.states[0]", "a name"),
    (("problem", "sigma1", "states"), [3], "$.problem.sigma1.states[0]", "an integer 3"),
    (("problem", "sigma2", "states"), ["x1"], "$.problem.sigma2.states[0]",
     "already used at $.problem.sigma1.states[0]"),
    (("problem", "sigma2", "inputs"), ["u1"], "$.problem.sigma2.inputs[0]", "unique"),
    (("problem", "sigma2", "inputs"), ["u2", "u3"], "$.problem.sigma2.inputs", "1 inputs"),
    (("problem", "sigma2", "outputs"), ["x2", "x2"], "$.problem.sigma2.outputs", "1 outputs"),
    (("problem", "sigma1", "disturbances"), MISSING, "$.problem.sigma1.disturbances", ""),
    (("problem", "sigma1", "parameters"), {"x1": 1.0}, "$.problem.sigma1.parameters.x1", ""),
    (("problem", "sigma1", "parameters"), {"k": "1"}, "$.problem.sigma1.parameters.k",
     "a finite number"),
    (("problem", "sigma1", "dynamics"), ["-x1", "0"], "$.problem.sigma1.dynamics", "1 expressions"),
    (("problem", "sigma1", "dynamics"), [["-x1"]], "$.problem.sigma1.dynamics[0]", "expression"),
    (("problem", "sigma2", "driving"), MISSING, "$.problem.sigma2.driving", "required"),
    (("problem", "sigma2", "driving"), [["1"], ["0"]], "$.problem.sigma2.driving", "1 rows"),
    (("problem", "sigma2", "driving"), [[]], "$.problem.sigma2.driving[0]", "at least one column"),
    (("problem", "domain"), MISSING, "$.problem.domain", "required"),
    (("problem", "domain", "box"), {"zz": [0, 1]}, "$.problem.domain.box.zz", "name of a state"),
    (("problem", "domain", "box"), {"x1": [1, 0]}, "$.problem.domain.box.x1", "low <= high"),
    (("problem", "domain", "box"), {"x1": [0]}, "$.problem.domain.box.x1", "[low, high]"),
    (("problem", "domain", "box"), {"x1": [0, "1"]}, "$.problem.domain.box.x1[1]", "finite"),
    (("problem", "embedding"), [[1], [0]], "$.problem.embedding", "a 1 x 1 matrix (1 rows)"),
    (("problem", "embedding"), [[1, 0]], "$.problem.embedding[0]", "a row of 1 numbers"),
    (("constants", "eta"), MISSING, "$.constants.eta", "required"),
    (("constants", "gamma"), "0.1", "$.constants.gamma", "a finite number"),
    (("constants", "gamma"), True, "$.constants.gamma", "a boolean"),
    (("constants", "mu"), None, "$.constants.mu", "null"),
    (("W", "shape"), [2, 3], "$.W.shape", "[2, 2]"),
    (("W", "shape"), [2.0, 2.0], "$.W.shape", "[2, 2]"),
    (("W", "terms", 0, "coefficients"), [[1, 0]], "$.W.terms[0].coefficients", "2 rows"),
    (("W", "terms", 0, "coefficients"), [[1, 0], [0]], "$.W.terms[0].coefficients[1]",
     "a row of 2 numbers"),
    (("W", "terms", 0, "coefficients"), [[1, 0], [0, "1"]],
     "$.W.terms[0].coefficients[1][1]", "a finite number"),
    (("W", "terms", 0, "coefficients"), [[1, 2], [0, 1]], "$.W.terms[0].coefficients",
     "symmetric"),
    (("W", "terms", 0, "exponent"), [1], "$.W.terms[0].exponent", "0 exponents"),
    (("W", "terms"), {}, "$.W.terms", "an array"),
    (("W", "variables"), ["x1**2"], "$.W.variables[0]", "sin(NAME)"),
    (("Y", "shape"), [2, 2], "$.Y.shape", "[1, 2]"),
    (("Y", "terms", 0, "coefficients"), [[1, 2], [3, 4]], "$.Y.terms[0].coefficients", "1 rows"),
    (("method",), MISSING, "$.method", "required"),
    (("method", "kind"), 3, "$.method.kind", "a string"),
    (("method", "solve_seconds"), "fast", "$.method.solve_seconds", "finite number"),
    (("sos_sim_version",), 1, "$.sos_sim_version", "a string"),
])
def test_schema_errors_name_path_expected_found(factories, path, value, where, fragment):
    err = refuse(edit(factories.pair(), path, value), where, fragment)
    assert err.expected and err.found


@pytest.mark.parametrize("variable, fragment", [
    ("sin(2*th)", "sin(2*th)"), ("sin(u1)", "unknown name 'u1'"), ("cos(zz)", "unknown name"),
    ("tan(th)", "tan(th)"), ("sin(th)**2", "sin(th)**2"), (7, "a string"),
])
def test_matrix_variables_are_states_or_their_sin_cos(factories, variable, fragment):
    refuse(edit(factories.trig(), ("W", "variables"), [variable]), "$.W.variables[0]", fragment)


def test_matrix_variable_and_exponent_checks(factories):
    refuse(edit(factories.trig(), ("W", "variables"), ["cos(th)", "cos( th )"]), "$.W.variables",
           "distinct")
    for bad in (-1, 1.0, True, 65):
        refuse(edit(factories.trig(), ("W", "terms", 1, "exponent"), [bad]),
               "$.W.terms[1].exponent[0]", "an integer from 0 to 64")
    refuse(edit(factories.trig(), ("problem", "embedding"), [[1.0, 0.0]]), "$.problem.embedding",
           "a 2 x 1 matrix")


def test_embedding_is_optional_whatever_the_sizes(factories):
    """The claim does not involve P: absent (or null) it is None, for n2 > n1 and n2 < n1."""
    for value in (MISSING, None):
        assert validate_certificate(edit(factories.trig(), ("problem", "embedding"),
                                         value)).problem.embedding is None
    cert = validate_certificate(three_vs_two(factories))
    assert cert.problem.sizes["n1"] == 3 and cert.problem.sizes["n2"] == 2
    assert cert.problem.embedding is None
    P = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    given = validate_certificate(three_vs_two(factories, embedding=P)).problem.embedding
    assert given.tolist() == P
    refuse(three_vs_two(factories, embedding=[[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]),
           "$.problem.embedding", "a 2 x 3 matrix (2 rows)")
    refuse(three_vs_two(factories, embedding=[[1.0, 0.0], [0.0, 1.0]]), "$.problem.embedding[0]",
           "a row of 3 numbers")
    refuse(three_vs_two(factories, embedding=[[1.0, 0.0, "x"], [0.0, 1.0, 0.0]]),
           "$.problem.embedding[0][2]", "a finite number")


def three_vs_two(factories, **problem_extra):
    s1 = factories.system(["x1", "x2", "x3"], ["u1"], ["-x1 + x2", "-x2 + x3", "-x3 + u1"],
                          ["x1"])
    s2 = factories.system(["z1", "z2"], ["u2"], ["-z1 + z2", "-z2 + u2"], ["z1"],
                          driving=[["1", "0"], ["0", "1"]])
    # the schema only: W = I, Y = 0 (tests/simulate/test_embedding.py has one that verifies)
    return factories.certificate(s1, s2, factories.constant_matrix(np.eye(5)),
                                 factories.constant_matrix(np.zeros((2, 5))),
                                 box={k: [-1, 1] for k in ("x1", "x2", "x3", "z1", "z2")},
                                 **problem_extra)


def test_symmetry_tolerance_and_symmetrisation(factories):
    cert = factories.pair()
    cert["W"]["terms"][0]["coefficients"][0][1] += 1e-12  # within 1e-9 x max|C|
    W = validate_certificate(cert).W.coefficients[0]
    assert np.array_equal(W, W.T)
    # two terms with the same exponent: the symmetry of their sum is what counts
    cert = factories.pair()
    cert["W"]["terms"] = [{"exponent": [], "coefficients": [[5.1, 6.0], [4.0, 5.1]]},
                          {"exponent": [], "coefficients": [[0.0, -1.0], [1.0, 0.0]]}]
    validate_certificate(cert)


@pytest.mark.parametrize("path, text, fragment", [
    (("problem", "sigma1", "dynamics", 0), "__import__('os').system('ls')", "not allowed"),
    (("problem", "sigma1", "dynamics", 0), "-x1 + x2", "unknown name 'x2'"),  # Σ2's state
    (("problem", "sigma1", "dynamics", 0), "x1**10**10", "exponent"),
    (("problem", "sigma1", "outputs", 0), "x1 + u1", "unknown name 'u1'"),  # g(x) only
    (("problem", "sigma2", "driving", 0, 0), "u2", "unknown name 'u2'"),
    (("problem", "sigma2", "driving", 0, 0), "1/0", "division by the constant 0"),
])
def test_expression_errors_carry_the_path(factories, path, text, fragment):
    where = "$." + ".".join(str(p) for p in path)
    where = re.sub(r"\.(\d+)", r"[\1]", where)
    with pytest.raises(CertificateExpressionError) as info:
        validate_certificate(edit(factories.pair(), path, text))
    assert info.value.path == where and fragment in str(info.value), str(info.value)


def test_constraints_and_parameters(factories):
    cert = factories.trig()
    cert["problem"]["domain"]["constraints"] = ["a - x1**2 - th**2"]  # sigma1's parameter a
    g = validate_certificate(cert).problem.domain.constraints[0]
    assert free_names(g) == {"x1", "th"}
    cert["problem"]["domain"]["constraints"] = ["q - x1"]
    with pytest.raises(CertificateExpressionError, match="unknown name 'q'"):
        validate_certificate(cert)


def test_non_finite_python_floats_are_refused(factories):
    refuse(edit(factories.pair(), ("constants", "eta"), math.nan), "$.constants.eta", "finite")
    refuse(edit(factories.pair(), ("W", "terms", 0, "coefficients", 0, 0), math.inf),
           "$.W.terms[0].coefficients[0][0]", "finite")
    refuse(edit(factories.pair(), ("constants", "eta"), 10 ** 400), "$.constants.eta", "finite")
    refuse([], "$", "an object")
