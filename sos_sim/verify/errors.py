"""Errors of the verifier.  A failing certificate is not an error: it gives a failing report."""

from __future__ import annotations

from ..certificate.errors import CertificateError


class VerificationError(CertificateError):
    """The certificate cannot be checked as given (e.g. M depends on a name the box leaves
    unbounded and no default bound was given).  A CertificateError, so a command line maps it
    to "the input cannot be used" (exit 2) together with read errors."""
