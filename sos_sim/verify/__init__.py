"""The independent sampling verifier of similarity certificates.

It imports only :mod:`sos_sim.certificate`, numpy and scipy -- never the polynomial layer, the
SOS compiler, the similarity builder or sympy -- so it does not trust the code it checks.

    verify_certificate(cert_or_path, VerifyOptions(...)) -> VerifyReport
"""

from .errors import VerificationError
from .sampling import SampleSpace, corner_points, domain_bounds, sample_batches, sample_space
from .theorem1 import ExprMatrix, PolyEval, Theorem1
from .verifier import VerifyOptions, VerifyReport, verify_certificate

__all__ = ["VerificationError", "SampleSpace", "corner_points", "domain_bounds", "sample_batches",
           "sample_space",
           "ExprMatrix", "PolyEval", "Theorem1", "VerifyOptions", "VerifyReport",
           "verify_certificate"]
