"""Spec files: a TOML description of a similarity problem (two systems, a domain, options).

    [sigma1]   states, inputs, disturbances, parameters, dynamics, outputs, name
    [sigma2]   the same, plus driving (n2 × qd matrix of expressions)
    [domain]   box = { name = [lo, hi] }, constraints = ["g(x) >= 0" written as "g(x)"]
    [certify]  every keyword of :func:`~sos_sim.similarity.certify.certify` (the fields of
               :class:`~sos_sim.similarity.options.CertifyOptions`): method, solver, W_degree,
               Y_degree, fixed, minimize, maximize = "eta", route, rate, time_limit, verify, ...
               conditioning takes its string forms ("auto", "none"), embedding a list of rows

Expressions are strings parsed by the whitelist parser of :mod:`sos_sim.systems.parse`; the file
itself is read with :mod:`tomllib`.  Unknown tables or keys are errors (typos must not pass
silently), each naming the field and the nearest known name.
"""

from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass, field
from typing import Any

from .similarity.options import CertifyOptions, OptionsError, unknown_key
from .systems import Domain, System, SystemsError

MAX_SPEC_BYTES = 5_000_000
SYSTEM_KEYS = {"name", "states", "inputs", "disturbances", "parameters", "dynamics", "outputs", "driving"}
DOMAIN_KEYS = {"box", "constraints"}
CERTIFY_KEYS = frozenset(CertifyOptions.field_names())  # one source: certify's keywords
TABLES = {"sigma1": SYSTEM_KEYS, "sigma2": SYSTEM_KEYS, "domain": DOMAIN_KEYS, "certify": CERTIFY_KEYS}


class SpecError(ValueError):
    """A spec file that cannot be used; the message names the file and the field."""


@dataclass
class Spec:
    """A parsed spec: the two systems, the domain and the certify options."""

    sigma1: System
    sigma2: System
    domain: Domain
    options: dict[str, Any] = field(default_factory=dict)
    path: str | None = None


def _unknown(where: str, keys, allowed) -> None:
    for key in keys:
        if key not in allowed:
            raise SpecError(unknown_key(where, key, allowed))


def parse_spec(data: dict, where: str = "spec") -> Spec:
    """Build a :class:`Spec` from an already loaded TOML/JSON mapping."""
    if not isinstance(data, dict):
        raise SpecError(f"{where}: expected a table at the top level")
    _unknown(where, data.keys(), TABLES)
    for table in ("sigma1", "sigma2", "domain"):
        if table not in data:
            raise SpecError(f"{where}: missing table [{table}]")
        if not isinstance(data[table], dict):
            raise SpecError(f"{where}: [{table}] must be a table")
        _unknown(f"{where}: [{table}]", data[table].keys(), TABLES[table])
    systems = []
    for table in ("sigma1", "sigma2"):
        try:
            systems.append(System.from_dict(data[table]))
        except SystemsError as exc:
            raise SpecError(f"{where}: [{table}]: {exc}") from None
    try:
        domain = Domain.from_dict(data["domain"])
    except SystemsError as exc:
        raise SpecError(f"{where}: [domain]: {exc}") from None
    return Spec(systems[0], systems[1], domain, _certify_options(data.get("certify", {}), where))


def _certify_options(table: Any, where: str) -> dict[str, Any]:
    """The ``[certify]`` table as given, once its names and value types are checked.

    The table itself is kept (not the options object) because the CLI passes it to certify
    as keywords: only what the file gave, so certify's own defaults apply to the rest.
    """
    if not isinstance(table, dict):
        raise SpecError(f"{where}: [certify] must be a table")
    try:
        CertifyOptions.from_mapping(table, where=f"{where}: [certify]")
    except OptionsError as exc:
        raise SpecError(str(exc)) from None
    return dict(table)


def load_spec(path: str | os.PathLike) -> Spec:
    """Read and validate a TOML spec file."""
    path = os.fspath(path)
    try:
        size = os.path.getsize(path)
    except OSError as exc:
        raise SpecError(f"{path}: cannot read the spec file ({exc.strerror})") from None
    if size > MAX_SPEC_BYTES:
        raise SpecError(f"{path}: {size} bytes is larger than the {MAX_SPEC_BYTES}-byte limit for a spec")
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise SpecError(f"{path}: not UTF-8 text") from None
    spec = parse_spec(data, where=path)
    spec.path = path
    return spec
