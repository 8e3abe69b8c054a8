"""Reading and writing certificate files: round trip, atomic writes, hostile input."""

import json
import os
import time

import numpy as np
import pytest

from sos_sim.certificate import (CertificateError, CertificateExpressionError,
                                 CertificateFileError, CertificateSchemaError, dumps_certificate,
                                 load_certificate, loads_json, read_certificate,
                                 write_certificate)
from sos_sim.certificate import io as cert_io


def test_round_trip_same_numbers(tmp_path, factories):
    data = factories.trig()
    data["W"]["terms"][1]["coefficients"][0][0] = 0.1 + 0.2  # not representable in short form
    data["constants"]["eta"] = 1 / 3
    path = write_certificate(data, tmp_path / "c.json")
    cert = read_certificate(path)
    assert cert.raw == json.loads(json.dumps(data))
    assert cert.W.coefficients[1, 0, 0] == 0.1 + 0.2 and cert.constants.eta == 1 / 3
    np.testing.assert_array_equal(cert.W.coefficients[0], data["W"]["terms"][0]["coefficients"])
    again = read_certificate(write_certificate(cert, tmp_path / "d.json"))
    np.testing.assert_array_equal(again.Y.coefficients, cert.Y.coefficients)
    np.testing.assert_array_equal(again.W.exponents, cert.W.exponents)
    assert again.raw == cert.raw
    assert "\n          [4.0, 1.0, 0.0],\n" in (tmp_path / "c.json").read_text()  # a row a line


def test_numpy_values_can_be_written(tmp_path, factories):
    data = factories.pair()
    data["W"]["terms"][0]["coefficients"] = np.array(data["W"]["terms"][0]["coefficients"])
    data["constants"]["eta"] = np.float64(0.1)
    data["Y"]["shape"] = [np.int64(1), np.int64(2)]
    cert = read_certificate(write_certificate(data, tmp_path / "n.json"))
    assert cert.W.coefficients[0, 0, 1] == 5.0 and cert.constants.eta == 0.1


def test_write_refuses_invalid_and_keeps_the_old_file(tmp_path, factories):
    path = write_certificate(factories.pair(), tmp_path / "c.json")
    before = path.read_bytes()
    bad = factories.pair()
    bad["W"]["shape"] = [3, 3]
    with pytest.raises(CertificateSchemaError, match=r"\$\.W\.shape"):
        write_certificate(bad, path)
    nan = factories.pair()
    nan["constants"]["eta"] = float("nan")
    with pytest.raises(CertificateError):
        write_certificate(nan, path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.json"]  # no temp files left


def test_write_is_atomic_when_interrupted(tmp_path, factories, monkeypatch):
    path = write_certificate(factories.pair(), tmp_path / "c.json")
    before = path.read_bytes()
    os.chmod(path, 0o600)

    def crash(src, dst):
        raise KeyboardInterrupt("killed during rename")
    monkeypatch.setattr(cert_io.os, "replace", crash)
    with pytest.raises(KeyboardInterrupt):
        write_certificate(factories.nonlinear(), path)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.json"]
    write_certificate(factories.nonlinear(), path)
    assert read_certificate(path).problem.domain.box == {"x1": (-0.5, 0.5), "x2": (-0.5, 0.5)}
    assert os.stat(path).st_mode & 0o777 == 0o600  # the permission bits are kept


def test_write_does_not_follow_a_temp_name(tmp_path, factories):
    write_certificate(factories.pair(), tmp_path / "c.json")
    write_certificate(factories.pair(), tmp_path / "c.json")
    assert [p.name for p in tmp_path.iterdir()] == ["c.json"]


# --- hostile input ------------------------------------------------------------------------
def cert_text(factories):
    return dumps_certificate(factories.pair())


def test_truncated_json(tmp_path, factories):
    text = cert_text(factories)
    for cut in (1, len(text) // 3, len(text) // 2, len(text) - 3):
        (tmp_path / "t.json").write_text(text[:cut])
        with pytest.raises(CertificateFileError, match="not valid JSON"):
            read_certificate(tmp_path / "t.json")


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity", "1e400", "-1e400",
                                   "9" * 400])
def test_non_finite_numbers_named_by_path(factories, token):
    text = cert_text(factories).replace('"eta": 0.1', f'"eta": {token}')
    with pytest.raises(CertificateSchemaError, match=r"^\$\.constants\.eta: expected a finite"):
        load_certificate(text)
    data = json.loads(cert_text(factories))
    data["unknown"] = {"list": [7, 8]}
    text = json.dumps(data).replace("[7, 8]", f"[7, {token}]")
    with pytest.raises(CertificateSchemaError, match=r"^\$\.unknown\.list\[1\]: expected a fin"):
        load_certificate(text)


def test_other_bad_json(tmp_path, factories):
    with pytest.raises(CertificateFileError, match="appears twice"):
        loads_json('{"a": 1, "a": 2}')
    with pytest.raises(CertificateFileError, match="not UTF-8"):
        loads_json(b'{"a": "\xff"}')
    assert loads_json("\ufeff" + '{"a": 1}') == {"a": 1}
    for text in ("", "nul", "[1,]", "{'a': 1}", '{"a": 01}'):
        with pytest.raises(CertificateFileError):
            loads_json(text)
    with pytest.raises(CertificateSchemaError, match=r"^\$: expected an object"):
        load_certificate("[1, 2]")


@pytest.mark.parametrize("opener, closer", [("[", "]"), ('{"a":', "}")])
def test_deeply_nested_json(tmp_path, opener, closer):
    depth = 100_000
    path = tmp_path / "deep.json"
    path.write_text(opener * depth + "1" + closer * depth)
    with pytest.raises(CertificateFileError, match="nested 100000 levels deep; the limit is 64"):
        read_certificate(path)
    path.write_text(opener * depth)  # truncated as well
    with pytest.raises(CertificateFileError, match="nested"):
        read_certificate(path)


def test_brackets_inside_strings_do_not_count(factories):
    data = factories.pair()
    data["note"] = "[" * 1000 + '\\" {{{'
    load_certificate(json.dumps(data))
    data["note"] = [[[[[[[[[[1]]]]]]]]]]  # unknown, moderately deep: fine
    load_certificate(json.dumps(data))


def test_huge_file_is_refused_before_reading(tmp_path):
    path = tmp_path / "huge.json"
    with open(path, "wb") as handle:  # sparse: 100 MB on paper, nothing on disk
        handle.truncate(100 * 1024 * 1024)
    t0 = time.perf_counter()
    with pytest.raises(CertificateFileError, match="104857600 bytes; the limit is 20971520"):
        read_certificate(path)
    assert time.perf_counter() - t0 < 1.0


def test_size_limit_is_configurable(tmp_path, factories):
    path = write_certificate(factories.pair(), tmp_path / "c.json")
    with pytest.raises(CertificateFileError, match="the limit is 100 bytes"):
        read_certificate(path, max_bytes=100)
    assert read_certificate(path, max_bytes=10**6)


def test_unreadable_paths(tmp_path):
    with pytest.raises(CertificateFileError, match="cannot read the file"):
        read_certificate(tmp_path / "missing.json")
    with pytest.raises(CertificateFileError, match="cannot read the file"):
        read_certificate(tmp_path)


@pytest.mark.parametrize("where, text, error, fragment", [
    ("dynamics", "__import__('os').system('ls')", CertificateExpressionError, "not allowed"),
    ("dynamics", "x1**10**10", CertificateExpressionError, "exponent 1e+10"),
    ("dynamics", "-x1 + zz", CertificateExpressionError, "unknown name 'zz'"),
    ("shape", None, CertificateSchemaError, "$.W.shape"),
])
def test_hostile_content_in_a_file(tmp_path, factories, where, text, error, fragment):
    data = factories.pair()
    if where == "dynamics":
        data["problem"]["sigma1"]["dynamics"] = [text]
    else:
        data["W"]["shape"] = [3, 2]
    path = tmp_path / "h.json"
    path.write_text(json.dumps(data))
    with pytest.raises(error) as info:
        read_certificate(path)
    assert fragment in str(info.value)
    assert isinstance(info.value, CertificateError) and isinstance(info.value, ValueError)


def test_in_memory_dicts_get_the_checks_of_a_file(factories):
    data = factories.pair()
    data["W"]["terms"][0]["coefficients"] = np.array(data["W"]["terms"][0]["coefficients"])
    cert = load_certificate(data)
    data["constants"]["eta"] = 5.0  # the certificate keeps its own copy
    assert cert.constants.eta == 0.1 and cert.raw["constants"]["eta"] == 0.1
    data["constants"]["eta"] = float("nan")
    with pytest.raises(CertificateSchemaError, match=r"^\$\.constants\.eta: expected a finite"):
        load_certificate(data)
    data["constants"]["eta"] = object()
    with pytest.raises(CertificateFileError, match="cannot be written as JSON"):
        load_certificate(data)
