"""Every certificate in certificates/ re-verifies with the independent sampling verifier."""

import pathlib

import pytest

from sos_sim.verify import verify_certificate

CERTS = sorted((pathlib.Path(__file__).resolve().parents[1] / "certificates").glob("*.json"))


@pytest.mark.parametrize("path", CERTS, ids=[p.stem for p in CERTS])
def test_stored_certificate_verifies(path):
    report = verify_certificate(path)
    assert report.passed, report.summary()
    assert report.points >= 10_000


def test_there_are_stored_certificates():
    assert CERTS, "certificates/ holds no certificate"
