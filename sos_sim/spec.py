"""Spec files: a TOML description of a similarity problem (two systems, a domain, options).

    [sigma1]   states, inputs, disturbances, parameters, dynamics, outputs, name
    [sigma2]   the same, plus driving (n2 × qd matrix of expressions)
    [domain]   box = { name = [lo, hi] }, constraints = ["g(x) >= 0" written as "g(x)"]
    [certify]  method, solver, W_degree, Y_degree, W_variables, Y_variables, fixed, minimize,
               margin, embedding, route ("theorem1" | "theorem3"), rate (λ of route "theorem3"),
               interior (back-off of an optimum before the re-solve for the exact check)

Expressions are strings parsed by the whitelist parser of :mod:`sos_sim.systems.parse`; the file
itself is read with :mod:`tomllib`.  Unknown tables or keys are errors (typos must not pass
silently), each naming the field and the nearest known name.
"""

from __future__ import annotations

import difflib
import os
import tomllib
from dataclasses import dataclass, field
from typing import Any

from .systems import Domain, System, SystemsError

MAX_SPEC_BYTES = 5_000_000
SYSTEM_KEYS = {"name", "states", "inputs", "disturbances", "parameters", "dynamics", "outputs", "driving"}
DOMAIN_KEYS = {"box", "constraints"}
CERTIFY_KEYS = {"method", "solver", "W_degree", "Y_degree", "W_variables", "Y_variables", "fixed",
                "minimize", "margin", "embedding", "route", "rate", "interior"}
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
            close = difflib.get_close_matches(key, sorted(allowed), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else f"; known: {', '.join(sorted(allowed))}"
            raise SpecError(f"{where}: unknown key {key!r}{hint}")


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
    options = dict(data.get("certify", {}))
    if not isinstance(data.get("certify", {}), dict):
        raise SpecError(f"{where}: [certify] must be a table")
    _unknown(f"{where}: [certify]", options.keys(), CERTIFY_KEYS)
    return Spec(systems[0], systems[1], domain, options)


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
