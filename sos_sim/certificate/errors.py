"""Exceptions of the certificate layer; all subclass ``ValueError`` (bad input, not a bug).

A command line maps every :class:`CertificateError` to "the input cannot be read" (exit 2).
"""

from __future__ import annotations


def short(value: object, limit: int = 80) -> str:
    """``repr(value)`` cut to ``limit`` characters (hostile inputs can be huge)."""
    text = value if isinstance(value, str) else repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class CertificateError(ValueError):
    """Base class of every error raised by :mod:`sos_sim.certificate`."""


class CertificateFileError(CertificateError):
    """The file cannot be read as JSON: missing, too large, not UTF-8, bad syntax, too deep."""


class CertificateSchemaError(CertificateError):
    """A field does not follow format v1; names its JSON path, what was expected and found."""

    def __init__(self, path: str, expected: str, found: object):
        self.path, self.expected = path, expected
        self.found = found if isinstance(found, str) else describe(found)
        super().__init__(f"{path}: expected {expected}, found {self.found}")


class CertificateExpressionError(CertificateError):
    """An expression text is outside the grammar or its limits (see :mod:`.expression`)."""

    def __init__(self, message: str, path: str | None = None):
        self.path = path
        super().__init__(f"{path}: {message}" if path else message)


def describe(value: object) -> str:
    """A short description of a JSON value for error messages: its type and (cut) text."""
    kind = {dict: "an object", list: "an array", str: "a string", bool: "a boolean",
            int: "an integer", float: "a number", type(None): "null"}.get(type(value))
    if kind is None:
        return short(value)
    if isinstance(value, dict):
        return f"an object with keys {short(sorted(map(str, value))[:10])}"
    if isinstance(value, list):
        return f"an array of length {len(value)}"
    return f"{kind} {short(value, 60)}"
