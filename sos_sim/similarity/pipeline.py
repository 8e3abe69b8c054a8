"""certify → verify → (exact) → write: the one path from a result to a certificate on disk.

The command line (``sos-sim certify``), :meth:`SimilarityResult.save` and the family runner
(``sos-sim sweep``) all write certificates through :func:`accept`, so a file on disk has always
passed the same checks: the independent sampling verifier at the default options (the report
``certify`` already made is reused when the options are the default ones) and, when asked, the
exact re-check.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..certificate import CertificateError, load_certificate, write_certificate
from ..verify import VerificationError, VerifyOptions, VerifyReport, verify_certificate

if TYPE_CHECKING:
    from ..exact import ExactReport
    from .result import SimilarityResult


@dataclass
class Outcome:
    """What :func:`accept` did with one result.

    ``refused`` says why nothing was written (empty when the certificate was accepted);
    ``written`` is the path written, if one was asked for and the certificate was accepted.
    """

    result: SimilarityResult
    verification: VerifyReport | None = None
    exact: ExactReport | None = None
    written: str | None = None
    refused: str = ""
    certificate: dict[str, Any] | None = None

    @property
    def accepted(self) -> bool:
        return not self.refused

    def to_dict(self) -> dict[str, Any]:
        """The machine-readable record (the ``--json`` payload of ``sos-sim certify``)."""
        out: dict[str, Any] = {"status": self.result.status, "accepted": self.accepted,
                               "written": self.written, "summary": self.result.summary()}
        if self.refused:
            out["refused"] = self.refused
        if self.verification is not None:
            out["verify"] = self.verification.to_dict()
        if self.exact is not None:
            out["exact"] = self.exact.to_dict()
        return out

    def summary(self) -> str:
        lines = [self.result.summary()]
        if self.verification is not None:
            lines.append(f"independent check: {self.verification.summary()}")
        if self.exact is not None:
            if self.exact.proved:
                lines.append("exact re-check: proved exactly")
        if self.refused:
            lines.append(self.refused if "not written" in self.refused
                         else f"{self.refused}; certificate not written")
        elif self.written:
            lines.append(f"written: {self.written}")
        return "\n".join(lines)


def _verification(result: SimilarityResult, certificate: dict,
                  options: VerifyOptions | None) -> VerifyReport:
    stored = getattr(result, "verification", None)
    if stored is not None and (options is None or options == VerifyOptions()):
        return stored
    return verify_certificate(certificate, options)


def accept(result: SimilarityResult, path: str | os.PathLike | None = None, *,
           verify_options: VerifyOptions | None = None, exact: bool = False,
           bits: int = 40) -> Outcome:
    """Run the checks a certificate must pass before it is written, and write it to ``path``.

    Only a "certified" result has a certificate.  The independent verifier must pass (at
    ``verify_options``; the default options reuse ``certify``'s own report), and with ``exact``
    the exact re-check must prove it (``bits``: the rounding of the Gram matrices).  Nothing is
    written unless everything asked for passed; the returned :class:`Outcome` says why.
    """
    outcome = Outcome(result)
    if not result.certified:
        outcome.refused = f"the result is {result.status!r}, not certified"
        return outcome
    certificate = result.certificate()
    outcome.certificate = certificate
    try:
        outcome.verification = _verification(result, certificate, verify_options)
    except (CertificateError, VerificationError) as exc:
        outcome.refused = f"the independent check cannot run on the certificate: {exc}"
        return outcome
    if not outcome.verification.passed:
        outcome.refused = "independent check FAILED: " + outcome.verification.summary()
        return outcome
    if exact:
        from ..exact import check_exact

        outcome.exact = check_exact(load_certificate(certificate), bits=bits)
        if not outcome.exact.proved:
            outcome.refused = "exact re-check FAILED, certificate not written: " + \
                outcome.exact.summary()
            return outcome
    if path is not None:
        write_certificate(certificate, path)
        outcome.written = os.fspath(path)
    return outcome
