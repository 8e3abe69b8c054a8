"""Mutated copies of every stored certificate must be rejected by the independent verifier.

Each mutation breaks the LMI of Theorem 1: Y scaled by −10 (a larger Y of the same sign can
be a valid certificate too: more damping of Σ2), W negated, η raised by 10³ (a
stronger claim: η *shrunk* only weakens it), Σ1 destabilised in its first state, and the first
box bound of the domain widened threefold (not applicable to a global certificate, whose box
is empty).  Each original is verified once with the default
sampling; a mutated copy with 2,560 points (a broken LMI fails far from the boundary).
"""

import functools
import json
import pathlib

import pytest

from sos_sim.verify import verify_certificate

CERTS = sorted((pathlib.Path(__file__).resolve().parents[1] / "certificates").glob("*.json"))


def y_times_minus_10(c):
    for t in c["Y"]["terms"]:
        t["coefficients"] = [[-10 * v for v in row] for row in t["coefficients"]]


def w_negated(c):
    for t in c["W"]["terms"]:
        t["coefficients"] = [[-v for v in row] for row in t["coefficients"]]


def eta_raised(c):
    c["constants"]["eta"] *= 1e3


def sigma1_destabilised(c):
    s1 = c["problem"]["sigma1"]
    s1["dynamics"][0] = f"({s1['dynamics'][0]}) + 3*{s1['states'][0]}"


def domain_widened(c):
    box = c["problem"]["domain"]["box"]
    if not box:
        pytest.skip("a global certificate (empty box): there is no bound to widen")
    name = sorted(box)[0]
    lo, hi = box[name]
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    box[name] = [mid - 3 * half, mid + 3 * half]


@functools.cache
def _original_passes(path: pathlib.Path) -> bool:
    return verify_certificate(path).passed


MUTATIONS = [y_times_minus_10, w_negated, eta_raised, sigma1_destabilised, domain_widened]


@pytest.mark.parametrize("mutate", MUTATIONS, ids=[m.__name__ for m in MUTATIONS])
@pytest.mark.parametrize("path", CERTS, ids=[p.stem for p in CERTS])
def test_mutated_certificate_is_rejected(path, mutate):
    assert _original_passes(path)
    bad = json.loads(path.read_text())
    mutate(bad)
    report = verify_certificate(bad, samples=2048, random_samples=512)
    assert not report.passed, f"{mutate.__name__} was not caught: {report.summary()}"
