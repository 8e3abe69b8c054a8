"""The embedding P (n2 x n1) is needed only where ud and b are evaluated, never by the claim.

CHAIN: Σ1 x1' = -x1 + x2, x2' = -x2 + x3, x3' = -x3 + u1 (y1 = x1) against Σ2 z1' = -z1 + z2,
z2' = -z2 + u2 + ud (y2 = z1, Ed = I2), so n2 = 2 < n1 = 3 and no default P exists.  W and Y
are constant, found once by a small SDP and rounded to two decimals; M is positive definite with
the normalised margin 0.049 (the verifier below recomputes it), γ = δ = μ = 1, η = 0.1.
"""

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from sos_sim.certificate import validate_certificate
from sos_sim.cli import main
from sos_sim.simulate import DrivingLaw, Metric, default_embedding, simulate
from sos_sim.systems import System, composite
from sos_sim.verify import verify_certificate

CHAIN_W = [[9.49, 6.7, 1.46, 9.55, 2.32], [6.7, 11.7, 8.78, 6.82, 9.61],
           [1.46, 8.78, 23.75, 1.23, 18.07], [9.55, 6.82, 1.23, 9.82, 2.2],
           [2.32, 9.61, 18.07, 2.2, 15.1]]
CHAIN_Y = [[4.7, 1.21, -6.93, 0.9, -4.04], [-2.92, 1.44, 2.0, -5.9, -5.01]]
P = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
MISSING_P = (r"the certificate has no embedding P \(n2 x n1\) and Σ2 has fewer states than Σ1 "
             r"\(n2 < n1\): the driving input needs the target x\* = \(x1, P x1\); pass "
             r"embedding=\.\.\. / --embedding '\[\[\.\.\.\]\]'")


@pytest.fixture
def chain(factories):
    """The 3-vs-2 certificate, without an embedding."""
    s1 = factories.system(["x1", "x2", "x3"], ["u1"], ["-x1 + x2", "-x2 + x3", "-x3 + u1"],
                          ["x1"])
    s2 = factories.system(["z1", "z2"], ["u2"], ["-z1 + z2", "-z2 + u2"], ["z1"],
                          driving=[["1", "0"], ["0", "1"]])
    return factories.certificate(s1, s2, factories.constant_matrix(CHAIN_W),
                                 factories.constant_matrix(CHAIN_Y),
                                 box={k: [-1, 1] for k in ("x1", "x2", "x3", "z1", "z2")})


def test_the_claim_needs_no_embedding(chain):
    assert "embedding" not in chain["problem"]
    cert = validate_certificate(chain)
    assert cert.problem.embedding is None and cert.problem.sizes["n2"] == 2
    report = verify_certificate(chain)
    assert report.passed, report.summary()
    assert report.min_eig_relative == pytest.approx(0.04902, abs=1e-4)
    # the verifier's M is the same with any P: it does not read the field at all
    with_p = copy.deepcopy(chain)
    with_p["problem"]["embedding"] = [[5.0, -3.0, 2.0], [0.0, 7.0, 1.0]]
    assert verify_certificate(with_p).min_eig_relative == report.min_eig_relative
    s1, s2 = (System.from_dict(chain["problem"][k]) for k in ("sigma1", "sigma2"))
    assert composite(s1, s2).embedding is None


def test_simulate_without_p_says_what_is_missing(chain):
    with pytest.raises(ValueError, match=MISSING_P) as info:
        simulate(chain, 1.0)
    assert "here n2 = 2, n1 = 3: a 2 x 3 matrix" in str(info.value)
    with pytest.raises(ValueError, match=MISSING_P):
        DrivingLaw(Metric.from_certificate(chain), 3)
    with pytest.raises(ValueError, match=MISSING_P):
        default_embedding(3, 2)


def test_simulate_with_the_embedding_argument(chain):
    x1_0, x2_0 = [0.5, -0.3, 0.2], [0.1, 0.4]
    kwargs = dict(x1_0=x1_0, x2_0=x2_0, u1="sin(t)", u2="0.5*cos(2*t)", n_samples=81)
    result = simulate(chain, 6.0, embedding=P, **kwargs)
    assert result.holds().all() and result.max_ratio < 1.0
    K = np.linalg.solve(np.array(CHAIN_W), np.array(CHAIN_Y).T).T     # K = Y W^-1 (W symmetric)
    x0 = np.array(x1_0 + x2_0)
    target = np.concatenate([x0[:3], np.array(P) @ x0[:3]])
    assert np.allclose(result.ud[0], K @ (x0 - target))
    assert result.b == pytest.approx((x0 - target) @ np.linalg.solve(CHAIN_W, x0 - target))
    assert np.allclose(result.x_target[:, 3:], result.x1 @ np.array(P).T)
    # the same P stored in the certificate gives the same run; the argument wins over it
    stored = copy.deepcopy(chain)
    stored["problem"]["embedding"] = P
    again = simulate(stored, 6.0, **kwargs)
    assert np.array_equal(again.ud, result.ud) and again.b == result.b
    other = copy.deepcopy(chain)
    other["problem"]["embedding"] = [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    assert np.array_equal(simulate(other, 6.0, embedding=P, **kwargs).ud, result.ud)
    assert not np.allclose(simulate(other, 6.0, **kwargs).ud, result.ud)
    # x2_0 defaults to P x1_0 (start on the target): b = 0 and ud(0) = 0
    start = simulate(chain, 1.0, embedding=P, x1_0=x1_0)
    assert np.allclose(start.x2[0], x1_0[:2]) and start.b == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(start.ud[0], 0.0)


@pytest.mark.parametrize("bad, fragment", [
    ([[1, 0], [0, 1]], "embedding must be a finite n2 x n1 = 2 x 3 matrix (n2 rows of n1 "
                       "numbers), got shape 2 x 2"),
    ([[1, 0, 0], [0, 1]], "got rows of unequal lengths"),
    ([[1, 0, "a"], [0, 1, 0]], "of numbers, got the entry 'a'"),
    ([[1, 0, float("nan")], [0, 1, 0]], "got non-finite entries"),
])
def test_a_wrong_embedding_argument_is_refused(chain, bad, fragment):
    with pytest.raises(ValueError) as info:
        simulate(chain, 1.0, embedding=bad)
    assert fragment in str(info.value)


def test_a_wrong_stored_embedding_names_the_field(chain):
    chain["problem"]["embedding"] = [[1.0, 0.0], [0.0, 1.0]]
    with pytest.raises(ValueError, match=r"the certificate's embedding \(\$\.problem\.embedding\)"
                                         r" must be a finite n2 x n1 = 2 x 3 matrix"):
        simulate(chain, 1.0)


def test_equal_and_larger_sigma2_keep_the_default(factories):
    """n2 >= n1: no embedding needed, P = I or [I; 0] as before; a given P still overrides."""
    pair = factories.pair()
    base = simulate(pair, 2.0, x1_0=0.3, x2_0=-0.2, u1="sin(t)")
    same = simulate(pair, 2.0, x1_0=0.3, x2_0=-0.2, u1="sin(t)", embedding=[[1.0]])
    assert np.array_equal(base.ud, same.ud) and base.b == same.b
    scaled = simulate(pair, 2.0, x1_0=0.3, x2_0=-0.2, u1="sin(t)", embedding=[[0.5]])
    assert not np.allclose(scaled.ud, base.ud)
    assert np.allclose(scaled.x_target[:, 1], 0.5 * scaled.x1[:, 0])
    trig = factories.trig()
    del trig["problem"]["embedding"]                # n2 = 2 > n1 = 1: P = [1; 0]
    assert np.array_equal(DrivingLaw(Metric.from_certificate(trig), 1).P, [[1.0], [0.0]])
    assert default_embedding(1, 2).tolist() == [[1.0], [0.0]]


def _cli(capsys, *argv):
    code = main(["simulate", *map(str, argv)])
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_embedding_option(chain, tmp_path, capsys):
    path = tmp_path / "chain.json"
    path.write_text(json.dumps(chain))
    code, out, err = _cli(capsys, path, "--t-final", "3", "--u1", "sin(t)")
    assert code == 2 and "has no embedding P (n2 x n1)" in err and "--embedding '[[" in err
    code, out, err = _cli(capsys, path, "--t-final", "3", "--json")   # --json: on stdout
    assert code == 2 and "has no embedding P (n2 x n1)" in json.loads(out)["error"]
    code, out, err = _cli(capsys, path, "--t-final", "3", "--u1", "sin(t)", "--json",
                          "--embedding", "[[1,0,0],[0,1,0]]")
    assert code == 0, err
    payload = json.loads(out)
    expected = simulate(chain, 3.0, u1="sin(t)", embedding=P)
    assert payload["holds_everywhere"]
    assert np.allclose(payload["series"]["ud"], expected.ud)
    assert np.max(np.abs(expected.ud)) > 1e-3       # the run does use P
    code, out, err = _cli(capsys, path, "--t-final", "1", "--embedding", "[[0,1,0],[0,0,1]]")
    assert code == 0 and "Definition 3" in out


@pytest.mark.parametrize("text, fragment", [
    ("[[1,0,0],[0,1,0]", "not valid JSON"),
    ("[[1,0],[0,1]]", "got shape 2 x 2"),
    ("[[1,0,0],[0,1,0],[0,0,1]]", "got shape 3 x 3"),
    ("[1, 0, 0]", "got shape 3"),
    ("7", "got a scalar"),
    ('[[1,0,0],[0,1,"x"]]', "got the entry 'x'"),
])
def test_cli_bad_embedding_is_exit_2_naming_the_option_and_shape(chain, tmp_path, capsys,
                                                                  text, fragment):
    path = tmp_path / "chain.json"
    path.write_text(json.dumps(chain))
    code, out, err = _cli(capsys, path, "--embedding", text)
    assert code == 2 and out == ""
    assert "--embedding" in err and "2 x 3" in err and "n2 x n1" in err and fragment in err


def test_cli_embedding_with_equal_sizes(factories, tmp_path, capsys):
    path = Path(tmp_path / "pair.json")
    path.write_text(json.dumps(factories.pair()))
    assert _cli(capsys, path, "--t-final", "1", "--embedding", "[[1]]")[0] == 0
    code, out, err = _cli(capsys, path, "--t-final", "1", "--embedding", "[[1, 0]]")
    assert code == 2 and "--embedding '[[1, 0]]' must be a finite n2 x n1 = 1 x 1 matrix" in err
