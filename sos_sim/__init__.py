"""sos_sim: sum-of-squares certificates of (Te, gamma, delta)-similarity."""

__version__ = "0.1.0"
