"""The ``sos-sim`` command line: certify, verify, check, inspect, simulate, sweep, tradeoff.

Exit codes: 0 success (certified, all passed, condition holds), 1 a negative answer (not
certified, a certificate failed, the necessary condition fails), 2 an input that cannot be used.

``certify`` shows its progress (the INFO lines of the "sos_sim" logger, with the elapsed time)
on stderr unless ``--quiet``; stdout carries only the result (text or ``--json``).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import sys
import time
import warnings
from typing import Any

from . import __version__

EXAMPLES = """examples:
  sos-sim check examples/moore_greitzer.toml           # Theorem 2 on sigma1, with a diagnosis
  sos-sim certify examples/moore_greitzer_stabilised.toml -o cert.json
  sos-sim verify certificates/*.json                    # exit 1 if any fails
  sos-sim sweep examples/moore_greitzer_stabilised.toml --eta 1e-3:1:7 -o sweep/ --jobs 2
  sos-sim tradeoff examples/moore_greitzer_stabilised.toml -o curve/
  sos-sim inspect cert.json
  sos-sim simulate cert.json --t-final 10 --plot run.png
"""


class InputError(Exception):
    """An input the command cannot use (exit status 2)."""


def _emit(args, payload: dict, text: str) -> None:
    if getattr(args, "json", False):
        print(json.dumps(payload, indent=1, allow_nan=False, default=str))
    else:
        print(text)


def _load_spec(path: str):
    from .spec import SpecError, load_spec

    try:
        return load_spec(path)
    except SpecError as exc:
        raise InputError(str(exc)) from None


def _certify_options(spec, args) -> dict[str, Any]:
    options = dict(spec.options)
    for key in ("method", "solver", "W_degree", "Y_degree", "margin", "route", "rate",
                "time_limit"):
        value = getattr(args, key, None)
        if value is not None:
            options[key] = value
    return options


class _Elapsed(logging.Formatter):
    """``[  12.3s] message``: seconds since the command started."""

    def __init__(self, start: float):
        super().__init__()
        self.start = start

    def format(self, record: logging.LogRecord) -> str:
        return f"[{record.created - self.start:7.1f}s] {record.getMessage()}"


@contextlib.contextmanager
def progress(enabled: bool, stream=None):
    """Show the INFO lines of the "sos_sim" logger on ``stream`` (stderr) while active; the
    logger's level and handlers are restored afterwards."""
    if not enabled:
        yield
        return
    logger = logging.getLogger("sos_sim")
    handler = logging.StreamHandler(stream if stream is not None else sys.stderr)
    handler.setFormatter(_Elapsed(time.time()))
    handler.setLevel(logging.INFO)
    level = logger.level
    logger.addHandler(handler)
    if logger.getEffectiveLevel() > logging.INFO:
        logger.setLevel(logging.INFO)
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)


@contextlib.contextmanager
def _stdout_to_stderr(enabled: bool):
    """Send what writes to file descriptor 1 (a solver's own log, printed by native code) to
    stderr, so that ``--json`` output on stdout stays parseable."""
    if not enabled:
        yield
        return
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no usable descriptor 1 (embedded interpreters): nothing to protect
        yield
        return
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def cmd_certify(args) -> int:
    from .certificate import CertificateError
    from .similarity import SimilarityError, certify
    from .similarity.pipeline import accept

    spec = _load_spec(args.spec)
    options = _certify_options(spec, args)
    if args.verbose:
        options.setdefault("solve_options", {})["verbose"] = True
    log = logging.getLogger("sos_sim.cli")
    with progress(not args.quiet):
        log.info("certifying %s (route %s, method %s)", args.spec,
                 options.get("route", "theorem1"), options.get("method", "sos"))
        try:
            with _stdout_to_stderr(args.verbose and args.json):
                result = certify(spec.sigma1, spec.sigma2, spec.domain, **options)
        except (SimilarityError, ValueError) as exc:
            raise InputError(f"{args.spec}: {exc}") from None
        if args.exact and result.certified:
            log.info("exact re-check of the certificate (sos_sim.exact)")
        try:
            outcome = accept(result, args.output, exact=args.exact)
        except (CertificateError, OSError) as exc:
            raise InputError(f"cannot write {args.output}: {exc}") from None
    payload = {"spec": args.spec, **outcome.to_dict()}
    _emit(args, payload, outcome.summary())
    return 0 if outcome.accepted else 1


@contextlib.contextmanager
def _executor(args):
    """The dask executor of ``--dask ADDRESS`` (None without it: local processes)."""
    if not getattr(args, "dask", None):
        yield None
        return
    from .family import FamilyError, dask_executor

    with contextlib.ExitStack() as stack:
        try:
            executor = stack.enter_context(dask_executor(args.dask))
        except FamilyError as exc:
            raise InputError(str(exc)) from None
        except OSError as exc:
            raise InputError(f"--dask {args.dask}: cannot reach the scheduler ({exc})") from None
        yield executor


def cmd_verify(args) -> int:
    from .family import verify_many
    from .verify import VerifyOptions

    extra = {"samples": args.samples} if args.samples else {}
    if args.default_bound is not None:
        extra["default_bound"] = args.default_bound
    options = VerifyOptions(seed=args.seed, **extra)
    if args.jobs < 1:
        raise InputError(f"--jobs must be >= 1, got {args.jobs}")
    rows, worst = [], 0
    with _executor(args) as executor:
        for row in verify_many(args.certificates, options, jobs=args.jobs, executor=executor):
            line = row.pop("line")
            rows.append(row)
            if not args.json:
                print(line, flush=args.jobs > 1 or executor is not None)
            worst = max(worst, {"pass": 0, "fail": 1, "unreadable": 2}[row["status"]])
    counts = {s: sum(r["status"] == s for r in rows) for s in ("pass", "fail", "unreadable")}
    summary = f"{counts['pass']} passed, {counts['fail']} failed, {counts['unreadable']} unreadable"
    if args.exact:
        worst = max(worst, _verify_exact(args, rows))
        proved = sum(bool(r.get("exact", {}).get("proved")) for r in rows)
        summary += f"; exact: {proved} proved, {len(rows) - proved} not proved"
    if args.json:
        print(json.dumps({"certificates": rows, "summary": counts}, indent=1, allow_nan=False, default=str))
    else:
        print(summary)
    return worst


def _verify_exact(args, rows: list[dict]) -> int:
    """The exact re-check of every readable certificate (``verify --exact``); 1 if any fails."""
    from .exact import check_exact

    worst = 0
    for row in rows:
        if row["status"] == "unreadable":
            continue
        report = check_exact(row["certificate"], bits=args.bits)
        row["exact"] = report.to_dict()
        if not args.json:
            print(report.summary(), flush=True)
        worst = max(worst, 0 if report.proved else 1)
    return worst


def parse_range(option: str, text: str, log: bool = False) -> tuple[str, list[float]]:
    """``NAME=lo:hi:count`` (``--param``) or ``lo:hi:count`` (``--eta``, log-spaced) -> values.

    Raises InputError naming the option and the expected form."""
    import numpy as np

    form = "lo:hi:count" if option == "--eta" else "NAME=lo:hi:count"
    name = "eta"
    body = text
    if option != "--eta":
        name, sep, body = text.partition("=")
        name = name.strip()
        if not sep or not name.isidentifier():
            raise InputError(f"{option} {text!r}: expected {form} (e.g. m=0.4:0.6:11)")
    parts = body.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        lo, hi, count = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise InputError(f"{option} {text!r}: expected {form} with numbers lo, hi and an "
                         "integer count >= 1 (e.g. " + ("1e-3:1:7" if option == "--eta" else "m=0.4:0.6:11") + ")") from None
    if count < 1 or not (np.isfinite(lo) and np.isfinite(hi)):
        raise InputError(f"{option} {text!r}: expected {form} with finite lo, hi and count >= 1")
    if count > 1 and lo == hi:
        raise InputError(f"{option} {text!r}: lo = hi with count {count} repeats one value")
    if log:
        if lo <= 0 or hi <= 0:
            raise InputError(f"{option} {text!r}: log-spaced values need lo > 0 and hi > 0")
        values = np.geomspace(lo, hi, count) if count > 1 else np.array([lo])
    else:
        values = np.linspace(lo, hi, count) if count > 1 else np.array([lo])
    return name, [float(v) for v in values]


def cmd_sweep(args) -> int:
    from .family import FamilyError, certify_family, plot_family
    from .spec import SpecError

    params: dict[str, list[float]] = {}
    for text in args.param or []:
        name, values = parse_range("--param", text)
        if name in params:
            raise InputError(f"--param {text!r}: {name!r} is swept twice")
        params[name] = values
    if args.eta is not None:
        if "eta" in params:
            raise InputError("--eta and --param eta=...: give eta once")
        params["eta"] = parse_range("--eta", args.eta, log=True)[1]
    if not params:
        raise InputError("nothing to sweep: give --param NAME=lo:hi:count and/or --eta lo:hi:count")
    if args.jobs < 1:
        raise InputError(f"--jobs must be >= 1, got {args.jobs}")
    failures = 0

    def show(row, done, total):
        nonlocal failures
        failures += row["status"] != "certified"
        if args.quiet:
            return
        point = ", ".join(f"{k} = {row[k]:g}" for k in params)
        extra = " (reused)" if row.get("reused") else ""
        print(f"[{done}/{total}] {point}: {row['status']}{extra}, {failures} failed so far",
              file=sys.stderr, flush=True)

    try:
        with _executor(args) as executor:
            rows = certify_family(args.spec, params, args.output, jobs=args.jobs,
                                  executor=executor, progress=show, exact=args.exact)
    except (FamilyError, SpecError) as exc:
        raise InputError(str(exc)) from None
    except OSError as exc:
        raise InputError(f"cannot write into {args.output}: {exc}") from None
    plot = None
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        pass
    else:
        plot = os.path.join(args.output, "tradeoff.png")
        plot_family(rows, list(params), plot)
    ok = sum(r["status"] == "certified" for r in rows)
    payload = {"spec": args.spec, "directory": args.output, "points": rows,
               "certified": ok, "total": len(rows), "plot": plot}
    _emit(args, payload, f"{ok} of {len(rows)} points certified; summary: "
          f"{os.path.join(args.output, 'summary.csv')}" + (f"; plot: {plot}" if plot else ""))
    return 0 if ok == len(rows) else 1


def cmd_tradeoff(args) -> int:
    from .similarity import SimilarityError, trade_off

    spec = _load_spec(args.spec)
    options = _certify_options(spec, args)
    fixed = dict(options.pop("fixed", None) or {})
    fixed.pop("eta", None)
    options.pop("maximize", None)
    etas = parse_range("--eta", args.eta, log=True)[1] if args.eta else None
    if args.points < 2:
        raise InputError(f"--points must be >= 2, got {args.points}")

    def show(i, total, eta, result):
        if not args.quiet:
            value = ", ".join(f"{k} = {v:.4g}" for k, v in result.constants.items()) \
                if result.certified else result.status
            print(f"[{i}/{total}] eta = {eta:.4g}: {value}", file=sys.stderr, flush=True)

    with progress(not args.quiet):
        try:
            curve = trade_off(spec.sigma1, spec.sigma2, spec.domain, etas, points=args.points,
                              fixed=fixed, progress=show, **options)
        except (SimilarityError, ValueError) as exc:
            raise InputError(f"{args.spec}: {exc}") from None
    try:
        paths = curve.write(args.output)
    except OSError as exc:
        raise InputError(f"cannot write into {args.output}: {exc}") from None
    ok = len(curve.certified)
    payload = {"spec": args.spec, "objective": curve.objective, "eta_found": curve.eta_found,
               "points": curve.rows(), "certified": ok, "seconds": curve.seconds, **paths}
    _emit(args, payload, f"{ok} of {len(curve.results)} points certified ({curve.objective} "
          f"against eta) in {curve.seconds:.1f} s; " + ", ".join(paths.values()))
    return 0 if ok else 1


def cmd_check(args) -> int:
    from .similarity import check_necessary

    spec = _load_spec(args.spec)
    try:
        result = check_necessary(spec.sigma1, spec.domain)
    except ValueError as exc:
        raise InputError(f"{args.spec}: {exc}") from None
    payload = {"spec": args.spec, "holds": result.holds, "text": str(result)}
    _emit(args, payload, str(result))
    return 0 if result.holds else 1


def cmd_inspect(args) -> int:
    from .certificate import CertificateError, read_certificate

    try:
        cert = read_certificate(args.certificate)
    except (CertificateError, OSError) as exc:
        raise InputError(f"{args.certificate}: {exc}") from None
    raw = cert.raw
    prob = raw["problem"]
    lines = [f"certificate {args.certificate} (format v{raw['version']}, sos_sim {raw.get('sos_sim_version', '?')})"]
    for key in ("sigma1", "sigma2"):
        s = prob[key]
        lines.append(
            f"  {key}{' (' + s['name'] + ')' if s.get('name') else ''}: states {s['states']}, inputs {s['inputs']}, "
            f"disturbances {s.get('disturbances', [])}, outputs {s['outputs']}"
        )
    lines.append(f"  domain: {prob['domain']}")
    lines.append("  constants: " + ", ".join(f"{k} = {v:.6g}" for k, v in raw["constants"].items()))
    for name in ("W", "Y"):
        m = raw[name]
        degree = max((sum(t["exponent"]) for t in m["terms"]), default=0)
        lines.append(f"  {name}: {m['shape'][0]}x{m['shape'][1]}, variables {m['variables']}, degree {degree}, "
                     f"{len(m['terms'])} terms")
    method = raw.get("method", {})
    lines.append("  method: " + ", ".join(f"{k} {v}" for k, v in method.items()))
    for key in ("margin", "degrees", "abstractions"):
        if key in raw:
            lines.append(f"  {key}: {raw[key]}")
    ident = raw.get("sos_identity")
    if isinstance(ident, dict):
        lmis = ident.get("lmis", [])
        grams = sorted({len(r["gram"]["basis"]["blocks"]) for r in lmis if r.get("kind") == "sos"})
        lines.append(f"  sos_identity: {len(lmis)} LMI record(s) ({', '.join(sorted({r.get('kind', '?') for r in lmis}))})"
                     + (f", Gram sizes {grams}" if grams else "")
                     + (", congruence" if ident.get("congruence") else "")
                     + (f", {len(ident['schur_rows'])} Schur-eliminated rows" if ident.get("schur_rows") else "")
                     + "; re-check with sos-sim verify --exact")
    else:
        lines.append("  sos_identity: none (sos-sim verify --exact needs it; re-run certify)")
    _emit(args, {"certificate": args.certificate, "raw": raw}, "\n".join(lines))
    return 0


def _signal(text: str | None):
    if text is None:
        return 0.0
    try:
        return float(text)
    except ValueError:
        return text


def cmd_simulate(args) -> int:
    from .simulate import simulate
    from .simulate import DomainWarning, EarlyStopWarning

    kwargs = {name: _signal(getattr(args, name)) for name in ("u1", "u2", "d1", "d2")}
    if getattr(args, "embedding", None) is not None:
        from .simulate import load_certificate
        from .simulate.driving import as_embedding

        try:  # the sizes, to name the expected shape (a bad certificate: simulate says so)
            problem = load_certificate(args.certificate)["problem"]
            n1, n2 = len(problem["sigma1"]["states"]), len(problem["sigma2"]["states"])
            shape = f"an n2 x n1 = {n2} x {n1} matrix"
        except (OSError, ValueError, KeyError, TypeError):
            n1 = n2 = None
            shape = "an n2 x n1 matrix"
        try:
            value = json.loads(args.embedding)
        except ValueError as exc:
            raise InputError(f"--embedding {args.embedding!r}: not valid JSON ({exc}); expected "
                             f"{shape} as a JSON array of rows, e.g. '[[1,0,0],[0,1,0]]'") from None
        if n1 is not None:
            try:
                value = as_embedding(value, n1, n2, f"--embedding {args.embedding!r}").tolist()
            except ValueError as exc:
                raise InputError(str(exc)) from None
        kwargs["embedding"] = value
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DomainWarning)
        warnings.simplefilter("ignore", EarlyStopWarning)  # the summary says it
        try:
            result = simulate(args.certificate, args.t_final, use_driving=not args.no_driving,
                              blowup=args.blowup if args.blowup > 0 else None,
                              max_seconds=args.max_seconds if args.max_seconds > 0 else None,
                              **kwargs)
        except (ValueError, OSError) as exc:
            raise InputError(f"{args.certificate}: {exc}") from None
    if args.plot:
        from .simulate import plot_outputs

        plot_outputs(result, args.plot)
    _emit(args, result.to_dict(), result.summary() + (f"\nplot: {args.plot}" if args.plot else ""))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sos-sim",
        description="Sum-of-squares certificates of (Te, gamma, delta)-similarity between control systems.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"sos-sim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("certify", help="certify a spec file into a JSON certificate", epilog=EXAMPLES,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec")
    p.add_argument("-o", "--output", required=True, help="certificate to write (atomically)")
    p.add_argument("--method", choices=["sos", "grid", "vertex", "auto"])
    p.add_argument("--solver", help="auto (default: Clarabel, or SCS for programs of large "
                   "constant LMIs), clarabel, scs, or any cvxpy solver name")
    p.add_argument("--W-degree", dest="W_degree", type=int)
    p.add_argument("--Y-degree", dest="Y_degree", type=int)
    p.add_argument("--margin", type=float)
    p.add_argument("--route", choices=["theorem1", "theorem3"],
                   help="theorem1 (default: W, Y and the constants in one program) or theorem3 "
                   "(a contraction metric with --rate first, then the constants)")
    p.add_argument("--rate", type=float, help="the contraction rate lambda > 0 of --route "
                   "theorem3 (default 0.1)")
    p.add_argument("--time-limit", dest="time_limit", type=float, metavar="SECONDS",
                   help="seconds per solver attempt (default: from the program's size; 0: none)")
    p.add_argument("--verbose", action="store_true", help="show the solver's iterations "
                   "(on stderr with --json)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--exact", action="store_true", help="write the certificate only if it is "
                   "also proved in exact arithmetic (as sos-sim verify --exact)")
    p.set_defaults(func=cmd_certify)

    p = sub.add_parser("verify", help="re-check stored certificates by sampling")
    p.add_argument("certificates", nargs="+")
    p.add_argument("--samples", type=int, help="Sobol points per certificate")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--default-bound", type=float,
                   help="sample names the domain leaves unbounded uniformly in [-B, B] (by "
                   "default they are drawn from the law the certificate records, N(0, 1))")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default 1); the "
                   "lines still come in input order")
    p.add_argument("--dask", metavar="ADDRESS", help="run on the dask scheduler at ADDRESS "
                   "(e.g. tcp://host:8786; needs the dask extra; --jobs is then ignored)")
    p.add_argument("--exact", action="store_true", help="also prove each certificate in exact "
                   "rational arithmetic from its stored SOS identity (sos_sim.exact); exit 1 "
                   "unless every one is proved")
    p.add_argument("--bits", type=int, default=40, help="--exact: round Gram matrices to "
                   "2**-BITS of their largest entry before the projection (default 40)")
    p.set_defaults(func=cmd_verify)

    p = sub.add_parser("sweep", help="certify a spec over a grid of parameter values")
    p.add_argument("spec")
    p.add_argument("--param", action="append", metavar="NAME=lo:hi:count",
                   help="a parameter of [sigma1]/[sigma2] on count evenly spaced values "
                   "(repeatable; the grid is the cartesian product)")
    p.add_argument("--eta", metavar="lo:hi:count", help="eta on count log-spaced values "
                   "(replaces fixed.eta of [certify])")
    p.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="directory for the certificates, summary.csv, summary.json "
                   "(and tradeoff.png with the plot extra); a rerun reuses what verifies")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--dask", metavar="ADDRESS", help="run the points on the dask scheduler at "
                   "ADDRESS (e.g. tcp://host:8786; needs the dask extra; --jobs is then ignored)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--exact", action="store_true", help="write a point's certificate only if it "
                   "is also proved in exact arithmetic (as sos-sim verify --exact)")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("tradeoff", help="the bound (gamma + delta + mu) against eta: one "
                       "verified certificate per point, a CSV/JSON table and a plot")
    p.add_argument("spec")
    p.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="directory for eta=*.json, tradeoff.csv, tradeoff.json, tradeoff.png")
    p.add_argument("--eta", metavar="lo:hi:count", help="these eta values (log-spaced) "
                   "instead of a range found around the eta certify chooses")
    p.add_argument("--points", type=int, default=10, help="points of the found range "
                   "(default 10)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=cmd_tradeoff)

    p = sub.add_parser("check", help="the necessary condition (Theorem 2) on sigma1")
    p.add_argument("spec")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("inspect", help="a human summary of a certificate")
    p.add_argument("certificate")
    p.set_defaults(func=cmd_inspect)

    p = sub.add_parser("simulate", help="simulate both systems with the certificate's driving input")
    p.add_argument("certificate")
    p.add_argument("--t-final", type=float, default=10.0)
    for name in ("u1", "u2", "d1", "d2"):
        p.add_argument(f"--{name}", help=f"{name}(t): a number or an expression in t, e.g. 'sin(t)'")
    p.add_argument("--no-driving", action="store_true", help="ud = 0 (to compare)")
    p.add_argument("--blowup", type=float, default=1e6, metavar="NORM",
                   help="stop when the state norm exceeds NORM (default 1e6; 0: never)")
    p.add_argument("--max-seconds", type=float, default=60.0, metavar="S",
                   help="stop the integration after S seconds of wall-clock time (default 60; "
                   "0: no limit)")
    p.add_argument("--plot", help="write a PNG of both outputs and the error")
    p.add_argument("--embedding", metavar="JSON",
                   help="the embedding P of the target x* = (x1, P x1), an n2 x n1 JSON matrix, "
                   "e.g. '[[1,0,0],[0,1,0]]'; overrides the certificate's (required when it has "
                   "none and n2 < n1)")
    p.set_defaults(func=cmd_simulate)

    for action in sub.choices.values():
        action.add_argument("--json", action="store_true", help="machine-readable output")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return args.func(args)
    except InputError as exc:
        if getattr(args, "json", False):
            print(json.dumps({"error": str(exc)}))
        else:
            print(f"sos-sim {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
