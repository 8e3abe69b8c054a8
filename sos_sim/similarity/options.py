"""Typed keyword options of :func:`~sos_sim.similarity.certify.certify`, and their checking.

:class:`CertifyOptions` has one field per keyword parameter of ``certify`` (every parameter
after ``sigma1, sigma2, domain``), with the same names and defaults, so that a spec file's
``[certify]`` table, the command line and Python callers share one list of keywords; a test
compares the fields with certify's signature so that the two cannot drift apart.

:meth:`CertifyOptions.from_mapping` checks a mapping (typically a TOML table) for unknown
names and for basic type mistakes such as ``W_degree = "2"``, naming the field and the fix.
What the values mean (method names, constant names, matrix shapes, ranges) is left to
``certify``, which checks it with its own messages; duplicating those rules here would let
the two disagree.
"""

from __future__ import annotations

import dataclasses
import difflib
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from numbers import Integral, Real
from typing import Any, NamedTuple

import sympy as sp

from .errors import SimilarityError
from .lmi import Congruence


class OptionsError(SimilarityError):
    """Options that ``certify`` cannot take; the message names the field and the fix."""


class Kind(NamedTuple):
    """What an option accepts: a predicate, and its description for error messages."""

    accepts: Callable[[Any], bool]
    expected: str


def _is_list(value: Any) -> bool:
    return isinstance(value, Sequence) and not isinstance(value, str)


def _is_integer(value: Any) -> bool:
    return isinstance(value, Integral) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool)


def _is_text(value: Any) -> bool:
    return isinstance(value, str)


def _is_boolean(value: Any) -> bool:
    return isinstance(value, bool)


def _is_names(value: Any) -> bool:
    return _is_list(value) and all(isinstance(v, (str, sp.Symbol)) for v in value)


def _is_weights(value: Any) -> bool:
    return isinstance(value, Mapping) and all(
        isinstance(k, str) and _is_number(w) for k, w in value.items())


def _is_objective(value: Any) -> bool:
    return _is_text(value) or _is_weights(value)


def _is_eta(value: Any) -> bool:
    return isinstance(value, str) and value == "eta"


def _is_row(row: Any, width: int) -> bool:
    return _is_list(row) and len(row) == width and all(_is_number(x) for x in row)


def _is_matrix(value: Any) -> bool:
    """A non-empty rectangular list of lists of numbers, or an array-like with two axes."""
    if hasattr(value, "shape"):  # numpy array, sympy Matrix: certify checks the entries
        return len(value.shape) == 2
    if not (_is_list(value) and value and _is_list(value[0]) and value[0]):
        return False
    return all(_is_row(row, len(value[0])) for row in value)


def _is_grid(value: Any) -> bool:
    return _is_integer(value) or (isinstance(value, Mapping) and all(
        isinstance(k, str) and _is_integer(n) for k, n in value.items()))


def _is_interval(value: Any) -> bool:
    return _is_list(value) and len(value) == 2 and all(_is_number(x) for x in value)


def _is_bounds(value: Any) -> bool:
    return isinstance(value, Mapping) and all(
        isinstance(k, (str, sp.Basic)) and _is_interval(v) for k, v in value.items())


def _is_conditioning(value: Any) -> bool:
    return isinstance(value, (str, Congruence))


def _is_table(value: Any) -> bool:
    return isinstance(value, Mapping) and all(isinstance(k, str) for k in value)


INTEGER = Kind(_is_integer, "an integer")
NUMBER = Kind(_is_number, "a number")
TEXT = Kind(_is_text, "a string")
BOOLEAN = Kind(_is_boolean, "true or false")
NAMES = Kind(_is_names, "a list of state names")
WEIGHTS = Kind(_is_weights, "a table of constant names to numbers")
OBJECTIVE = Kind(_is_objective, "a string ('gamma', 'gamma+delta', 'sum') or a table of weights")
ETA = Kind(_is_eta, "\"eta\" (the only constant that is maximised)")
MATRIX = Kind(_is_matrix, "a matrix: a list of rows of numbers, all of the same length")
GRID = Kind(_is_grid, "an integer (points per axis) or a table of state names to integers")
BOUNDS = Kind(_is_bounds, "a table of sub-expressions to [lo, hi] pairs of numbers")
CONDITIONING = Kind(_is_conditioning, "a string (\"auto\" or \"none\") or a Congruence")
TABLE = Kind(_is_table, "a table of solver options")


def _toml_literal(value: Any) -> str:
    """``value`` as written in a TOML file (for the examples of error messages)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    return repr(value)


def _option(default: Any, kind: Kind, example: str | None = None) -> Any:
    """A dataclass field with its accepted ``kind`` and a TOML ``example`` of a valid value."""
    example = example if example is not None else _toml_literal(default)
    return field(default=default, metadata={"kind": kind, "example": example})


@dataclass(frozen=True, kw_only=True)
class CertifyOptions:
    """The keyword options of :func:`~sos_sim.similarity.certify.certify`, one field each.

    Names and defaults are certify's own (a test compares them with its signature); see
    certify's docstring for what each one does.  Build one from a spec file's ``[certify]``
    table with :meth:`from_mapping`, and pass it on with ``certify(..., **opts.to_kwargs())``.

    Attributes
    ----------
    W_degree, Y_degree : degree of the metric W(x) and of the multiplier Y(x)
        (None: chosen automatically).
    W_variables, Y_variables : state names that W and Y may depend on (None: certify's choice).
    method : "sos", "vertex", "grid" or "auto".
    minimize, fixed, maximize : the objective over γ, δ, μ, η (maximize may only be "eta").
    embedding : the embedding P (n2 × n1), a list of rows.
    margin : the PSD margin required of M and W.
    solver : "auto" or a solver name of the SOS engine.
    grid : points per axis of method "grid" (or a table per state).
    vertices : use the exact vertices where M is multi-affine.
    schur : eliminate the constant Q block by a Schur complement.
    precheck : run Theorem 2's exact necessary tests first.
    check_points, seed : points and seed of the sampled re-check (0 points skips it).
    user_bounds : intervals for abstracted sub-expressions (keyed by their text).
    max_vertices : the most vertices taken.
    conditioning : "auto", "none", or a Congruence (Python only).
    search : how an optimised constant is found: "direct", "bisection" or "auto".
    solve_options : options passed to the SOS engine's solve.
    route, rate : "theorem1" or "theorem3", and λ of route "theorem3".
    store_identity : record the SOS identity for an exact re-check.
    interior : relative back-off of an optimum before the re-solve.
    verify : run the independent verifier before answering "certified".
    time_limit : seconds per solver attempt (None: the engine's default; 0: none).
    budget : seconds for the degree escalation of method "auto" (None: certify's default).
    """

    W_degree: int | None = _option(None, INTEGER, "2")
    Y_degree: int | None = _option(None, INTEGER, "2")
    Y_variables: Sequence[str] | None = _option(None, NAMES, '["x1"]')
    method: str = _option("sos", TEXT)
    minimize: str | Mapping[str, float] | None = _option(None, OBJECTIVE, '"gamma"')
    fixed: Mapping[str, float] | None = _option(
        None, WEIGHTS, "{ gamma = 0.1, delta = 0.1, mu = 0.1, eta = 1.0 }")
    embedding: Sequence[Sequence[float]] | Any | None = _option(None, MATRIX, "[[1.0], [0.0]]")
    margin: float = _option(1e-6, NUMBER)
    solver: str = _option("auto", TEXT)
    W_variables: Sequence[str] | None = _option(None, NAMES, '["x1"]')
    maximize: str | None = _option(None, ETA, '"eta"')
    grid: int | Mapping[str, int] = _option(7, GRID)
    vertices: bool = _option(True, BOOLEAN)
    schur: bool = _option(True, BOOLEAN)
    precheck: bool = _option(True, BOOLEAN)
    check_points: int = _option(2000, INTEGER)
    seed: int = _option(0, INTEGER)
    user_bounds: Mapping[str, Sequence[float]] | None = _option(
        None, BOUNDS, '{ "sin(x1)" = [-1, 1] }')
    max_vertices: int = _option(64, INTEGER)
    conditioning: str | Congruence = _option("auto", CONDITIONING)
    search: str = _option("auto", TEXT)
    solve_options: Mapping[str, Any] | None = _option(None, TABLE, "{ verbose = true }")
    route: str = _option("theorem1", TEXT)
    rate: float | None = _option(None, NUMBER, "0.5")
    store_identity: bool = _option(True, BOOLEAN)
    interior: float = _option(1e-3, NUMBER)
    verify: bool = _option(True, BOOLEAN)
    time_limit: float | None = _option(None, NUMBER, "600")
    budget: float | None = _option(None, NUMBER, "300")

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Every option name, in certify's order (the keys a ``[certify]`` table may use)."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], where: str = "[certify]") -> CertifyOptions:
        """Options from a mapping such as a TOML table, with names and basic types checked.

        Parameters
        ----------
        data : option names to values; missing names keep their defaults.
        where : prefix of error messages, e.g. ``"spec.toml: [certify]"``.

        Raises
        ------
        OptionsError
            On an unknown name (the message suggests the nearest known one) or a value of the
            wrong type (the message names the field, what it accepts and how to write it).
        """
        if not isinstance(data, Mapping):
            raise OptionsError(f"{where} must be a table of certify's options, got "
                               f"{type(data).__name__}")
        known = {f.name: f for f in dataclasses.fields(cls)}
        for key in data:
            if key not in known:
                raise OptionsError(unknown_key(where, key, known))
        for key, value in data.items():
            _check(known[key], value, where)
        return cls(**data)

    def to_kwargs(self) -> dict[str, Any]:
        """The options that differ from the defaults, as keyword arguments of certify.

        Only the changed ones: certify then applies its own defaults to the rest, and a
        keyword nobody changed is never passed (so an options object also works with a
        certify that lacks one of its newer keywords).
        """
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if not _is_default(getattr(self, f.name), f.default)}


def unknown_key(where: str, key: Any, known: Sequence[str] | Mapping[str, Any]) -> str:
    """The message for an unknown ``key``: the nearest known name, or the list of them."""
    names = sorted(known)
    close = difflib.get_close_matches(str(key), names, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else f"; known: {', '.join(names)}"
    return f"{where}: unknown key {key!r}{hint}"


def _check(option: dataclasses.Field, value: Any, where: str) -> None:
    """Raise :class:`OptionsError` when ``value`` is not of the kind ``option`` accepts."""
    kind: Kind = option.metadata["kind"]
    if (value is None and option.default is None) or kind.accepts(value):
        return
    got = f"{value!r} ({type(value).__name__})"
    raise OptionsError(f"{where} {option.name}: must be {kind.expected}, got {got}; "
                       f"{_fix(option, value)}")


def _fix(option: dataclasses.Field, value: Any) -> str:
    """How to write the option: drop the quotes when that gives a valid value, else an example."""
    if isinstance(value, str):
        try:
            unquoted = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            unquoted = None
        if unquoted is not None and option.metadata["kind"].accepts(unquoted):
            return f"write {option.name} = {value} without the quotes"
    return f"for example {option.name} = {option.metadata['example']}"


def _is_default(value: Any, default: Any) -> bool:
    """Whether ``value`` is the field's default (scalars by value, objects by identity)."""
    if value is default:
        return True
    return (isinstance(default, (bool, int, float, str)) and type(value) is type(default)
            and value == default)
