import dataclasses

import pytest

from sos_sim.similarity import CertifyOptions
from sos_sim.spec import CERTIFY_KEYS, SpecError, load_spec, parse_spec

GOOD = """
[sigma1]
states = ["x1"]
inputs = ["u1"]
dynamics = ["-x1 + u1"]
outputs = ["x1"]

[sigma2]
states = ["x2"]
inputs = ["u2"]
parameters = { a = 2.0 }
dynamics = ["-a*x2 + u2"]
outputs = ["x2"]
driving = [["1"]]

[domain]
box = { x1 = [-1, 1], x2 = ["-pi/3", "pi/3"] }

[certify]
method = "sos"
fixed = { gamma = 0.1, delta = 0.1, mu = 0.1, eta = 1.0 }
"""


def write(tmp_path, text):
    p = tmp_path / "spec.toml"
    p.write_text(text)
    return p


def test_good_spec_builds_systems_domain_and_options(tmp_path):
    spec = load_spec(write(tmp_path, GOOD))
    assert spec.sigma1.n == 1 and spec.sigma2.qd == 1
    assert spec.sigma2.parameters == {"a": 2.0}
    assert spec.domain.box["x2"][1] == pytest.approx(1.0471975511965979)
    assert spec.options["fixed"]["eta"] == 1.0


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda t: t.replace("[certify]", "[certfy]"), "unknown key 'certfy'; did you mean 'certify'"),
        (lambda t: t.replace('dynamics = ["-x1 + u1"]', 'dynamcs = ["-x1 + u1"]'), "did you mean 'dynamics'"),
        (lambda t: t.replace('"-a*x2 + u2"', '"__import__(\'os\').system(\'ls\')"'), r"\[sigma2\]"),
        (lambda t: t.replace("[domain]\n", "[domian]\n"), "unknown key 'domian'"),
        (lambda t: t.replace("x1 = [-1, 1]", "x1 = [1, -1]"), r"\[domain\].*lo = 1.0 >= hi"),
        (lambda t: t + "\n[[[", "not valid TOML"),
    ],
)
def test_bad_specs_name_the_field(tmp_path, edit, message):
    with pytest.raises(SpecError, match=message):
        load_spec(write(tmp_path, edit(GOOD)))


def test_missing_file_and_missing_table(tmp_path):
    with pytest.raises(SpecError, match="cannot read"):
        load_spec(tmp_path / "nope.toml")
    with pytest.raises(SpecError, match=r"missing table \[domain\]"):
        parse_spec({"sigma1": {}, "sigma2": {}})


def test_route_and_rate_are_certify_options(tmp_path):
    spec = load_spec(write(tmp_path, GOOD + 'route = "theorem3"\nrate = 0.5\n'))
    assert spec.options["route"] == "theorem3" and spec.options["rate"] == 0.5
    with pytest.raises(SpecError, match=r"\[certify\]: unknown key 'rates'; did you mean 'rate'"):
        load_spec(write(tmp_path, GOOD + "rates = 0.5\n"))


def test_maximize_eta_at_fixed_gamma_delta_mu_is_a_spec_option(tmp_path):
    text = GOOD.replace("fixed = { gamma = 0.1, delta = 0.1, mu = 0.1, eta = 1.0 }",
                        'maximize = "eta"\nfixed = { gamma = 0.1, delta = 0.2, mu = 0.3 }')
    spec = load_spec(write(tmp_path, text))
    assert spec.options["maximize"] == "eta"
    assert spec.options["fixed"] == {"gamma": 0.1, "delta": 0.2, "mu": 0.3}


def test_a_typo_in_a_certify_key_suggests_the_right_one(tmp_path):
    with pytest.raises(SpecError, match=r"\[certify\]: unknown key 'maximise'; did you mean "
                                        r"'maximize'"):
        load_spec(write(tmp_path, GOOD + 'maximise = "eta"\n'))


def test_a_quoted_degree_names_the_field_and_the_fix(tmp_path):
    with pytest.raises(SpecError, match=r"spec.toml: \[certify\] W_degree: must be an integer, "
                                        r"got '2' \(str\); write W_degree = 2 without the quotes"):
        load_spec(write(tmp_path, GOOD + 'W_degree = "2"\n'))


def test_every_certify_option_is_a_spec_key(tmp_path):
    fields = dataclasses.fields(CertifyOptions)
    assert CERTIFY_KEYS == {f.name for f in fields}
    body = GOOD.split("[certify]")[0] + "[certify]\n"
    body += "".join(f"{f.name} = {f.metadata['example']}\n" for f in fields)
    spec = load_spec(write(tmp_path, body))
    assert list(spec.options) == [f.name for f in fields]
    assert spec.options["conditioning"] == "auto" and spec.options["verify"] is True
