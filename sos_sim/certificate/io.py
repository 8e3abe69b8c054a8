"""Reading and writing certificate files (format v1), safe against hostile input.

Reading: the size is checked before anything is read (20 MB by default), the JSON nesting depth
is checked by a linear scan before ``json.loads`` (64 by default), NaN / Infinity / 1e400 / huge
integers and duplicate keys are refused with the JSON path, then :func:`.schema.validate_certificate`
checks the content.  Every failure is a :class:`~.errors.CertificateError`, never a traceback
from json or a recursion limit.

Writing is atomic: a temporary file in the target's folder, flushed and fsync'ed, then
``os.replace`` -- a crash leaves either the old file or the new one, never half of one.
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from .errors import CertificateError, CertificateFileError, CertificateSchemaError, short
from .model import Certificate
from .schema import UnsafeNumber, validate_certificate

MAX_BYTES = 20 * 1024 * 1024
MAX_JSON_DEPTH = 64
_STRING = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"', re.S)
_MAX_INT_DIGITS = 310  # beyond this an integer cannot be a finite double


def _depth(text: str) -> int:
    """Largest bracket nesting depth of a JSON text (strings removed first); linear time."""
    bare = _STRING.sub('""', text).encode("utf-8", "replace")
    raw = np.frombuffer(bare, dtype=np.uint8)
    idx = np.flatnonzero((raw == 91) | (raw == 123) | (raw == 93) | (raw == 125))
    if not idx.size:
        return 0
    steps = np.where((raw[idx] == 91) | (raw[idx] == 123), 1, -1)
    return int(np.cumsum(steps).max())


def _find_unsafe(data: Any) -> tuple[str, UnsafeNumber] | None:
    """Path and value of the first UnsafeNumber placeholder in ``data`` (iterative walk)."""
    stack: list[tuple[str, Any]] = [("$", data)]
    while stack:
        path, value = stack.pop()
        if isinstance(value, UnsafeNumber):
            return path, value
        if isinstance(value, dict):
            stack.extend((f"{path}.{k}", v) for k, v in reversed(list(value.items())))
        elif isinstance(value, list):
            stack.extend((f"{path}[{i}]", v) for i, v in reversed(list(enumerate(value))))
    return None


def loads_json(text: str | bytes, *, max_depth: int = MAX_JSON_DEPTH, where: str = "input") -> Any:
    """Parse a JSON text with the safety checks of this module (no schema check)."""
    if isinstance(text, (bytes, bytearray)):
        try:
            text = bytes(text).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise CertificateFileError(f"{where}: not UTF-8 text (byte {exc.start}: "
                                       f"{exc.reason})") from None
    text = text.removeprefix("\ufeff")
    depth = _depth(text)
    if depth > max_depth:
        raise CertificateFileError(f"{where}: JSON nested {depth} levels deep; the limit is "
                                   f"{max_depth} (a certificate needs about 6)")
    unsafe: list[int] = []

    def number(kind):
        def hook(s: str):
            if kind == "int" and len(s.lstrip("-")) <= _MAX_INT_DIGITS:
                return int(s)
            if kind == "float" and math.isfinite(value := float(s)):
                return value
            unsafe.append(1)
            return UnsafeNumber(s)
        return hook

    def pairs(items: list[tuple[str, Any]]) -> dict:
        out = dict(items)
        if len(out) != len(items):
            keys = [k for k, _ in items]
            dup = next(k for k in keys if keys.count(k) > 1)
            raise CertificateFileError(f"{where}: the key {short(dup, 40)!r} appears twice in "
                                       "one JSON object")
        return out

    try:
        data = json.loads(text, parse_int=number("int"), parse_float=number("float"),
                          parse_constant=number("constant"), object_pairs_hook=pairs)
    except json.JSONDecodeError as exc:
        raise CertificateFileError(f"{where}: not valid JSON: {exc.msg} at line {exc.lineno} "
                                   f"column {exc.colno}") from None
    except (RecursionError, MemoryError, ValueError) as exc:
        if isinstance(exc, CertificateError):
            raise
        raise CertificateFileError(f"{where}: cannot be parsed as JSON "
                                   f"({type(exc).__name__}: {short(str(exc))})") from None
    if unsafe and (hit := _find_unsafe(data)) is not None:
        raise CertificateSchemaError(hit[0], "a finite number", f"{short(hit[1].text, 40)} "
                                     "(NaN, Infinity and numbers outside double range are not "
                                     "allowed)")
    return data


def load_certificate(source: str | bytes | dict, *, max_depth: int = MAX_JSON_DEPTH) -> Certificate:
    """A certificate from a JSON text or an in-memory dict (numpy values allowed), validated.

    A dict goes through a JSON round trip first, so that it gets exactly the checks (and the
    path-named errors) of a file, and the certificate does not share mutable state with it.
    """
    data = _plain_copy(source, max_depth) if isinstance(source, dict) \
        else loads_json(source, max_depth=max_depth)
    return validate_certificate(data)


def read_certificate(path: str | os.PathLike, *, max_bytes: int = MAX_BYTES,
                     max_depth: int = MAX_JSON_DEPTH) -> Certificate:
    """Read and validate the certificate file ``path``; any problem is a CertificateError."""
    where = str(path)
    try:
        size = os.stat(path).st_size
        if size > max_bytes:
            raise CertificateFileError(f"{where}: the file has {size} bytes; the limit is "
                                       f"{max_bytes} bytes")
        with open(path, "rb") as handle:
            blob = handle.read(max_bytes + 1)
    except OSError as exc:
        raise CertificateFileError(f"{where}: cannot read the file ({exc.strerror or exc})") \
            from None
    if len(blob) > max_bytes:
        raise CertificateFileError(f"{where}: more than {max_bytes} bytes; the limit is "
                                   f"{max_bytes} bytes")
    return validate_certificate(loads_json(blob, max_depth=max_depth, where=where))


# --- writing ------------------------------------------------------------------------------
def _plain(value: Any) -> Any:
    """json.dumps fallback: numpy arrays and scalars become lists and Python numbers."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (tuple, set, frozenset)):
        return list(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def _format(value: Any, indent: int) -> str:
    """Indented JSON with every array of scalars (a matrix row, an exponent) on one line."""
    pad, inner = " " * indent, " " * (indent + 2)
    if isinstance(value, dict):
        if not value:
            return "{}"
        items = [f"{inner}{json.dumps(k, ensure_ascii=False)}: {_format(v, indent + 2)}"
                 for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(value, list):
        if all(not isinstance(v, (dict, list)) for v in value):
            return "[" + ", ".join(json.dumps(v, ensure_ascii=False) for v in value) + "]"
        return "[\n" + ",\n".join(inner + _format(v, indent + 2) for v in value) + "\n" + pad + "]"
    return json.dumps(value, ensure_ascii=False, allow_nan=False)


def _plain_copy(data: Any, max_depth: int = MAX_JSON_DEPTH) -> Any:
    """``data`` with numpy values made plain, through JSON text (non-finite numbers -> errors)."""
    try:
        text = json.dumps(data, default=_plain, allow_nan=True)
    except (TypeError, ValueError, RecursionError) as exc:
        raise CertificateFileError(f"the certificate cannot be written as JSON: "
                                   f"{short(str(exc))}") from None
    return loads_json(text, max_depth=max_depth, where="certificate")


def dumps_certificate(cert: Certificate | dict, *, validate: bool = True) -> str:
    """The JSON text of ``cert`` (a Certificate or a format-v1 dict; numpy values allowed).

    With ``validate`` the content is checked with :func:`.schema.validate_certificate` first,
    so that what is written is exactly what a reader accepts.
    """
    plain = _plain_copy(cert.raw if isinstance(cert, Certificate) else cert)
    if validate:
        validate_certificate(plain)
    return _format(plain, 0) + "\n"


def write_certificate(cert: Certificate | dict, path: str | os.PathLike, *,
                      validate: bool = True) -> Path:
    """Write ``cert`` to ``path`` atomically (temp file in the same folder, fsync, os.replace).

    An existing file keeps its permission bits; a new one gets 0o644.  OSError propagates.
    """
    try:
        payload = dumps_certificate(cert, validate=validate).encode("utf-8")
    except UnicodeEncodeError as exc:
        raise CertificateFileError(f"the certificate has text that is not valid Unicode "
                                   f"({exc.reason})") from None
    target = Path(path)
    folder = target.parent
    try:
        mode = os.stat(target).st_mode & 0o7777
    except FileNotFoundError:
        mode = 0o644
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(payload)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    try:  # make the rename itself durable (POSIX); not possible everywhere
        dir_fd = os.open(folder if str(folder) else ".", os.O_RDONLY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)
    except OSError:
        pass
    return target
