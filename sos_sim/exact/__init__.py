"""Exact (rational) re-check of certificates: the SOS identity, not samples, decides.

    check_exact(path_or_certificate) -> ExactReport      ``sos-sim verify --exact``

Layers: :mod:`.rational` (exact numbers; python-flint when installed, else fractions),
:mod:`.polynomial` (sparse exact polynomials), :mod:`.ldl` (exact LDLᵀ), :mod:`.intervals`
(outward-rounded enclosures), :mod:`.lifting` and :mod:`.theorem1` (M rebuilt from the
certificate), :mod:`.identity` (Peyrl–Parrilo rounding and projection), :mod:`.check`.
Like :mod:`sos_sim.verify` it reads only the certificate: nothing of the compiler is used.
"""

from .check import ExactReport, ExactStep, check_exact

__all__ = ["ExactReport", "ExactStep", "check_exact"]
