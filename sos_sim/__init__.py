"""sos_sim: sum-of-squares certificates of (Te, gamma, delta)-similarity.

    from sos_sim import System, Domain, certify, check_necessary

Names are loaded on first use, so that ``import sos_sim.verify`` (the independent verifier)
does not load the modelling layers it must not depend on.
"""

from importlib import import_module

__version__ = "0.1.0"

_LAZY = {
    "System": "sos_sim.systems",
    "Domain": "sos_sim.systems",
    "certify": "sos_sim.similarity",
    "check_necessary": "sos_sim.similarity",
    "SimilarityResult": "sos_sim.similarity",
    "NecessaryResult": "sos_sim.similarity",
    "trade_off": "sos_sim.similarity",
    "SOSProgram": "sos_sim.sos",
    "SemialgebraicSet": "sos_sim.sos",
    "verify_certificate": "sos_sim.verify",
    "read_certificate": "sos_sim.certificate",
    "write_certificate": "sos_sim.certificate",
    "simulate": "sos_sim.simulate",
    "load_spec": "sos_sim.spec",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'sos_sim' has no attribute {name!r}")
