"""Families of certificates: one spec certified over a grid of parameter values.

    certify_family(spec, {"m": [0.4, 0.5], "eta": [1e-3, 1e-2]}, "out/", jobs=2)

Every point of the cartesian product is a copy of the spec with the swept values substituted:
a name declared in ``parameters`` of [sigma1] and/or [sigma2] gets the value in every system
that declares it, and ``eta`` replaces ``fixed["eta"]`` of [certify].  Each point is certified,
re-checked with the independent verifier and, only if that passes, written to ``out_dir`` under
a name made from the point's values (``m=0.4_eta=0.001.json``).  ``summary.csv`` and
``summary.json`` are rewritten (atomically) after every finished point, so a killed run loses
nothing that finished; a rerun reuses every point whose file exists, belongs to that point and
passes the verifier, and redoes the others.

Points run in worker processes when ``jobs > 1`` (spawned, so that no solver thread is forked)
or on any :class:`concurrent.futures.Executor` given (:func:`dask_executor` makes one on a dask
cluster); workers receive the spec as its plain
TOML mapping, never sympy objects.  Spawned workers re-import the caller's main module, so a
script that calls this with ``jobs > 1`` needs the ``if __name__ == "__main__":`` guard.  :func:`verify_many` does the same for stored certificates.
"""

from __future__ import annotations

import contextlib
import copy
import csv
import io
import itertools
import json
import math
import multiprocessing
import os
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from .spec import Spec, SpecError, load_spec, parse_spec

CONSTANTS = ("gamma", "delta", "mu", "eta")
CERTIFY_CONSTANTS = ("eta",)
SUMMARY_FIELDS = ("status", *CONSTANTS, "seconds", "file", "reused", "error")

ProgressFn = Callable[[dict[str, Any], int, int], None]


class FamilyError(ValueError):
    """A sweep that cannot be run as given (unknown parameter, empty grid, name collision)."""


# --- the grid --------------------------------------------------------------------------------
def spec_data(spec: Spec | Mapping[str, Any] | str | os.PathLike) -> dict[str, Any]:
    """The plain TOML mapping of ``spec`` (a path, a mapping or a parsed :class:`Spec`)."""
    if isinstance(spec, Spec):
        return {"sigma1": spec.sigma1.to_dict(), "sigma2": spec.sigma2.to_dict(),
                "domain": spec.domain.to_dict(), "certify": copy.deepcopy(spec.options)}
    if isinstance(spec, Mapping):
        data = copy.deepcopy(dict(spec))
        parse_spec(data)  # validate once, before any worker starts
        return data
    path = os.fspath(spec)
    load_spec(path)
    import tomllib

    with open(path, "rb") as fh:
        return tomllib.load(fh)


def grid_points(params: Mapping[str, Sequence[float]]) -> list[dict[str, float]]:
    """The cartesian product of ``params`` (name -> values), first name varying slowest."""
    if not params:
        raise FamilyError("no parameter to sweep: give at least one name -> list of values")
    for name, values in params.items():
        if isinstance(values, (str, bytes)) or not isinstance(values, Sequence) or not values:
            raise FamilyError(f"parameter {name!r}: expected a non-empty list of numbers, "
                              f"got {values!r}")
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise FamilyError(f"parameter {name!r}: {v!r} is not a finite number")
    names = list(params)
    return [dict(zip(names, map(float, combo))) for combo in itertools.product(*params.values())]


def point_name(point: Mapping[str, float]) -> str:
    """The certificate file name of a point: ``name=value`` pairs (10 significant digits)."""
    return "_".join(f"{k}={v:.10g}" for k, v in point.items()) + ".json"


def point_data(data: Mapping[str, Any], point: Mapping[str, float]) -> dict[str, Any]:
    """A copy of the spec mapping ``data`` with the values of ``point`` substituted."""
    out = copy.deepcopy(dict(data))
    for name, value in point.items():
        if name in CERTIFY_CONSTANTS:
            certify = out.setdefault("certify", {})
            certify["fixed"] = {**dict(certify.get("fixed") or {}), name: value}
            continue
        owners = [t for t in ("sigma1", "sigma2") if name in (out[t].get("parameters") or {})]
        if not owners:
            declared = sorted({p for t in ("sigma1", "sigma2")
                               for p in (out[t].get("parameters") or {})})
            raise FamilyError(f"cannot sweep {name!r}: it is neither a parameter of [sigma1] or "
                              f"[sigma2] (declared: {declared or 'none'}) nor one of "
                              f"{list(CERTIFY_CONSTANTS)}")
        for table in owners:
            out[table]["parameters"] = {**out[table]["parameters"], name: value}
    return out


# --- one point (runs in a worker) ------------------------------------------------------------
def _matches(raw: Mapping[str, Any], spec: Spec) -> bool:
    """Whether a stored certificate was made for this point's spec: the same two systems
    (parameters included) and domain, and the constants the spec fixes."""
    problem = raw.get("problem", {})
    if (problem.get("sigma1") != spec.sigma1.to_dict() or problem.get("sigma2") != spec.sigma2.to_dict()
            or problem.get("domain") != spec.domain.to_dict()):
        return False
    constants = raw.get("constants", {})
    fixed = spec.options.get("fixed") or {}
    return all(k in constants and math.isclose(float(constants[k]), float(v), rel_tol=1e-12)
               for k, v in fixed.items())


def _reusable(path: Path, spec: Spec, verify_options) -> dict[str, Any] | None:
    """The constants of an existing certificate at ``path`` if it is this point's and verifies."""
    from .certificate import CertificateError, read_certificate
    from .verify import VerificationError, verify_certificate

    if not path.is_file():
        return None
    try:
        cert = read_certificate(path)
        if not _matches(cert.raw, spec) or not verify_certificate(cert, verify_options).passed:
            return None
    except (CertificateError, VerificationError, OSError, ValueError, KeyError, TypeError):
        return None
    return dict(cert.raw["constants"])


def run_point(data: dict[str, Any], point: dict[str, float], out_dir: str,
              verify_options=None, exact: bool = False) -> dict[str, Any]:
    """Certify one grid point and write its certificate; returns its summary row.

    Module-level (picklable) so that worker processes can run it.  A point whose certificate
    file already exists, was made for this point's systems, domain and fixed constants and
    passes the verifier is reused (``reused`` True; ``seconds`` is then the re-check's time).
    New certificates are written through :func:`sos_sim.similarity.pipeline.accept` (the
    verifier, and the exact re-check with ``exact``), as ``sos-sim certify`` writes them.
    """
    from .certificate import CertificateError
    from .similarity import SimilarityError, certify
    from .similarity.pipeline import accept
    from .verify import VerificationError

    t0 = time.perf_counter()
    name = point_name(point)
    path = Path(out_dir) / name
    row: dict[str, Any] = {**point, "status": "", "file": "", "reused": False, "error": ""}
    try:
        spec = parse_spec(point_data(data, point), where=name)
        constants = _reusable(path, spec, verify_options)
        if constants is not None:
            row.update(constants, status="certified", file=name, reused=True,
                       seconds=time.perf_counter() - t0)
            return row
        result = certify(spec.sigma1, spec.sigma2, spec.domain, **spec.options)
        row.update({k: (float(v) if math.isfinite(v) else None) for k, v in result.constants.items()},
                   status=result.status)
        if result.certified:
            outcome = accept(result, path, verify_options=verify_options, exact=exact)
            if outcome.accepted:
                row["file"] = name
            elif outcome.exact is not None and not outcome.exact.proved:
                row.update(status="exact_failed", error=outcome.refused)
            else:
                row.update(status="verify_failed", error=outcome.refused)
        elif result.diagnosis:
            row["error"] = result.diagnosis.splitlines()[0][:500]
    except (SpecError, SimilarityError, ValueError, CertificateError, VerificationError,
            OSError) as exc:
        row.update(status="error", error=f"{type(exc).__name__}: {exc}")
    except Exception as exc:  # noqa: BLE001 - one point's unexpected failure must not end the sweep
        row.update(status="error", error=f"unexpected {type(exc).__name__}: {exc}")
    row["seconds"] = time.perf_counter() - t0
    return row


# --- the summary -----------------------------------------------------------------------------
def _atomic_write(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_summary(rows: Sequence[Mapping[str, Any]], names: Sequence[str], out_dir: str | os.PathLike) -> None:
    """Write ``summary.csv`` and ``summary.json`` (atomically) for the finished ``rows``."""
    out = Path(out_dir)
    fields = [*names, *(f for f in SUMMARY_FIELDS if f not in names)]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=fields, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in fields})
    _atomic_write(out / "summary.csv", buf.getvalue())
    payload = {"parameters": list(names), "points": [{k: row.get(k) for k in fields} for row in rows]}
    _atomic_write(out / "summary.json", json.dumps(payload, indent=1, allow_nan=False) + "\n")


# --- the family ------------------------------------------------------------------------------
def _executor(jobs: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"))


def certify_family(spec: Spec | Mapping[str, Any] | str | os.PathLike,
                   params: Mapping[str, Sequence[float]], out_dir: str | os.PathLike,
                   jobs: int = 1, *, executor: Executor | None = None,
                   verify_options=None, progress: ProgressFn | None = None,
                   exact: bool = False) -> list[dict[str, Any]]:
    """Certify ``spec`` at every point of the grid ``params`` and write the certificates.

    Returns the summary table in grid order: one dict per point with the swept values, status
    ("certified", "infeasible", "solver_failed", "grid_feasible", "verify_failed",
    "exact_failed", "error"), gamma/delta/mu/eta, seconds, file ("" when nothing was written),
    reused, error.  ``exact``: a certificate is written only if the exact re-check proves it too.
    ``progress(row, done, total)`` is called after each point.  ``executor`` (e.g. a dask
    ``Client.get_executor()``) overrides ``jobs``.  Raises :class:`FamilyError` or
    :class:`~sos_sim.spec.SpecError` before any work when the sweep cannot be run.
    """
    if not isinstance(jobs, int) or isinstance(jobs, bool) or jobs < 1:
        raise FamilyError(f"jobs must be an integer >= 1, got {jobs!r}")
    data = spec_data(spec)
    points = grid_points(params)
    names = [point_name(p) for p in points]
    for p in points:
        parse_spec(point_data(data, p), where=point_name(p))
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise FamilyError(f"two grid points share the file name {dup!r} (values equal to 10 "
                          "significant digits)")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any] | None] = [None] * len(points)

    def finished(i: int, row: dict[str, Any]) -> None:
        rows[i] = row
        write_summary([r for r in rows if r is not None], list(params), out)
        if progress is not None:
            progress(row, sum(r is not None for r in rows), len(points))

    if executor is None and jobs == 1:
        for i, p in enumerate(points):
            finished(i, run_point(data, p, str(out), verify_options, exact))
        return [r for r in rows if r is not None]
    own = executor is None
    pool = _executor(jobs) if own else executor
    try:
        futures: dict[Future, int] = {pool.submit(run_point, data, p, str(out), verify_options,
                                                  exact): i for i, p in enumerate(points)}
        for fut in as_completed(futures):
            finished(futures[fut], fut.result())
    finally:
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
    return [r for r in rows if r is not None]


# --- a dask cluster --------------------------------------------------------------------------
@contextlib.contextmanager
def dask_executor(address: str, timeout: float = 10.0) -> Iterator[Executor]:
    """A :class:`concurrent.futures.Executor` running on the dask scheduler at ``address``
    (optional extra ``dask``), for ``executor=`` of :func:`certify_family` / :func:`verify_many`.

    The workers must be able to import sos_sim.  Raises FamilyError without the extra and
    OSError when the scheduler cannot be reached within ``timeout`` seconds."""
    try:
        from distributed import Client
    except ImportError:
        raise FamilyError("a dask scheduler needs the dask extra: pip install 'sos-sim[dask]' "
                          "(dask and distributed)") from None
    client = Client(address, timeout=timeout)
    try:
        yield client.get_executor(pure=False)
    finally:
        client.close()


# --- batch verification ----------------------------------------------------------------------
def verify_one(path: str, options=None) -> dict[str, Any]:
    """Verify one stored certificate: a row with status pass / fail / unreadable, and ``line``
    (the text ``sos-sim verify`` prints for it)."""
    from .certificate import CertificateError
    from .verify import VerificationError, verify_certificate

    try:
        report = verify_certificate(path, options)
    except (CertificateError, VerificationError, OSError) as exc:
        return {"certificate": path, "status": "unreadable", "error": str(exc),
                "line": f"ERROR {path}: {exc}"}
    return {"certificate": path, "status": "pass" if report.passed else "fail",
            **report.to_dict(), "line": f"{path}: {report.summary()}"}


def verify_many(paths: Sequence[str], options=None, jobs: int = 1, *,
                executor: Executor | None = None) -> Iterator[dict[str, Any]]:
    """The rows of :func:`verify_one` for ``paths``, in input order, computed by ``jobs``
    worker processes (or ``executor``) when more than one; yielded as soon as each is next."""
    if executor is None and jobs <= 1:
        for path in paths:
            yield verify_one(path, options)
        return
    own = executor is None
    pool = _executor(jobs) if own else executor
    try:
        futures = [pool.submit(verify_one, path, options) for path in paths]
        for fut in futures:
            yield fut.result()
    finally:
        if own:
            pool.shutdown(wait=True, cancel_futures=True)


# --- the trade-off plot ----------------------------------------------------------------------
def plot_family(rows: Sequence[Mapping[str, Any]], names: Sequence[str], path: str | os.PathLike) -> list[str]:
    """A PNG of each constant that varies over the certified points against the first swept
    name (one line per combination of the others); returns the constants plotted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r.get("status") == "certified"]
    varying = [c for c in CONSTANTS if c not in names and
               len({r.get(c) for r in ok if r.get(c) is not None}) > 1]
    shown = varying or [c for c in CONSTANTS if c not in names and any(r.get(c) is not None for r in ok)]
    x_name, others = names[0], list(names[1:])
    fig, axes = plt.subplots(len(shown) or 1, 1, figsize=(6, 2.6 * max(1, len(shown))), squeeze=False)
    for ax, const in zip(axes[:, 0], shown):
        groups: dict[tuple, list] = {}
        for r in ok:
            groups.setdefault(tuple(r[o] for o in others), []).append((r[x_name], r[const]))
        for key, pts in groups.items():
            pts.sort()
            label = ", ".join(f"{o}={v:g}" for o, v in zip(others, key)) or None
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", label=label)
        if x_name == "eta":
            ax.set_xscale("log")
        values = [r[const] for r in ok if r.get(const) is not None]
        if values and min(values) > 0 and max(values) / min(values) > 100:
            ax.set_yscale("log")
        ax.set_xlabel(x_name)
        ax.set_ylabel(const)
        if others and groups:
            ax.legend(fontsize="small")
    axes[0, 0].set_title(f"certified points: {len(ok)} of {len(rows)}")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return shown
