"""CertifyOptions: the same keywords and defaults as certify, and the checks of from_mapping."""

from __future__ import annotations

import dataclasses
import inspect
import tomllib

import numpy as np
import pytest
import sympy as sp

from sos_sim.similarity import CertifyOptions, certify
from sos_sim.similarity.options import OptionsError

FIELDS = dataclasses.fields(CertifyOptions)


def certify_keywords() -> dict[str, object]:
    """certify's parameters after (sigma1, sigma2, domain), with their defaults."""
    params = list(inspect.signature(certify).parameters.values())
    assert [p.name for p in params[:3]] == ["sigma1", "sigma2", "domain"]
    assert all(p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) for p in params[3:])
    return {p.name: p.default for p in params[3:]}


def example(option: dataclasses.Field) -> object:
    """The option's documented TOML example, as tomllib reads it."""
    return tomllib.loads(f"v = {option.metadata['example']}")["v"]


def test_fields_are_certifys_keyword_parameters_with_the_same_defaults():
    assert {f.name: f.default for f in FIELDS} == certify_keywords()


def test_every_field_is_listed_in_the_docstring():
    attributes = CertifyOptions.__doc__.split("Attributes")[1]
    missing = [f.name for f in FIELDS if f.name not in attributes]
    assert missing == []


def test_field_names_follow_the_fields():
    assert CertifyOptions.field_names() == tuple(f.name for f in FIELDS)


def test_to_kwargs_holds_only_the_changed_options():
    assert CertifyOptions().to_kwargs() == {}
    opts = CertifyOptions(method="vertex", margin=1e-6, fixed={"eta": 0.5}, verify=False)
    assert opts.to_kwargs() == {"method": "vertex", "fixed": {"eta": 0.5}, "verify": False}


@pytest.mark.parametrize("option", FIELDS, ids=lambda f: f.name)
def test_each_documented_example_is_accepted(option):
    value = example(option)
    opts = CertifyOptions.from_mapping({option.name: value})
    assert getattr(opts, option.name) == value


def test_python_objects_are_accepted_where_certify_takes_them():
    opts = CertifyOptions.from_mapping({"embedding": np.eye(2), "W_variables": [sp.Symbol("x1")],
                                        "rate": None, "W_degree": np.int64(2)})
    assert opts.embedding.shape == (2, 2) and opts.rate is None


def test_an_unknown_key_names_the_nearest_known_one():
    with pytest.raises(OptionsError, match=r"\[certify\]: unknown key 'time_limt'; did you mean "
                                           r"'time_limit'"):
        CertifyOptions.from_mapping({"time_limt": 10})


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("W_degree", "2", r"W_degree: must be an integer, got '2' \(str\); write W_degree = 2 "
                          "without the quotes"),
        ("W_degree", 2.0, "W_degree: must be an integer.*for example W_degree = 2"),
        ("check_points", True, "check_points: must be an integer"),
        ("margin", "1e-3", "margin: must be a number.*write margin = 1e-3 without the quotes"),
        ("verify", "false", "verify: must be true or false.*write verify = false without"),
        ("method", None, "method: must be a string"),
        ("maximize", "gamma", r'maximize: must be "eta".*for example maximize = "eta"'),
        ("minimize", ["gamma"], "minimize: must be a string"),
        ("fixed", {"gamma": "0.1"}, "fixed: must be a table of constant names to numbers"),
        ("W_variables", "x1", r'W_variables: must be a list of state names.*\["x1"\]'),
        ("embedding", [[1, 0], [0]], "embedding: must be a matrix"),
        ("embedding", [], "embedding: must be a matrix"),
        ("grid", 2.5, "grid: must be an integer"),
        ("user_bounds", {"sin(x1)": [1]}, r"user_bounds: must be a table .*\[lo, hi\]"),
        ("conditioning", {"scale": 1}, "conditioning: must be a string"),
        ("solve_options", "verbose", "solve_options: must be a table"),
    ],
)
def test_a_wrong_type_names_the_field_and_the_fix(key, value, message):
    with pytest.raises(OptionsError, match=r"\[certify\] " + message):
        CertifyOptions.from_mapping({key: value})


def test_a_non_mapping_is_refused_and_errors_are_value_errors():
    with pytest.raises(ValueError, match=r"where must be a table"):
        CertifyOptions.from_mapping(["method"], where="where")
