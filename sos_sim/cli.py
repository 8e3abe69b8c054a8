"""The ``sos-sim`` command line: certify, verify, check, inspect, simulate.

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
    for key in ("method", "solver", "W_degree", "Y_degree", "margin", "route", "rate"):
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
    from .certificate import CertificateError, write_certificate
    from .similarity import SimilarityError, certify
    from .verify import verify_certificate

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
        report = None
        if result.certified:
            log.info("independent check of the certificate (sos_sim.verify)")
            certificate = result.certificate()
            report = verify_certificate(certificate)
            log.info("independent check: %s", "passed" if report.passed else "FAILED")
    payload: dict[str, Any] = {"spec": args.spec, "status": result.status, "summary": result.summary()}
    if report is None:
        _emit(args, payload, result.summary())
        return 1
    payload["verify"] = report.to_dict()
    if not report.passed:
        payload["written"] = None
        _emit(args, payload, result.summary() + "\nindependent check FAILED, certificate not written: "
              + report.summary())
        return 1
    try:
        write_certificate(certificate, args.output)
    except (CertificateError, OSError) as exc:
        raise InputError(f"cannot write {args.output}: {exc}") from None
    payload["written"] = args.output
    _emit(args, payload, result.summary() + f"\nindependent check: {report.summary()}\nwritten: {args.output}")
    return 0


def cmd_verify(args) -> int:
    from .certificate import CertificateError
    from .verify import VerificationError, VerifyOptions, verify_certificate

    extra = {"samples": args.samples} if args.samples else {}
    if args.default_bound is not None:
        extra["default_bound"] = args.default_bound
    options = VerifyOptions(seed=args.seed, **extra)
    rows, worst = [], 0
    for path in args.certificates:
        try:
            report = verify_certificate(path, options)
        except (CertificateError, VerificationError, OSError) as exc:
            rows.append({"certificate": path, "status": "unreadable", "error": str(exc)})
            if not args.json:
                print(f"ERROR {path}: {exc}")
            worst = max(worst, 2)
            continue
        rows.append({"certificate": path, "status": "pass" if report.passed else "fail", **report.to_dict()})
        if not args.json:
            print(f"{path}: {report.summary()}")
        worst = max(worst, 0 if report.passed else 1)
    counts = {s: sum(r["status"] == s for r in rows) for s in ("pass", "fail", "unreadable")}
    summary = f"{counts['pass']} passed, {counts['fail']} failed, {counts['unreadable']} unreadable"
    if args.json:
        print(json.dumps({"certificates": rows, "summary": counts}, indent=1, allow_nan=False, default=str))
    else:
        print(summary)
    return worst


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
    from .simulate.run import DomainWarning

    kwargs = {name: _signal(getattr(args, name)) for name in ("u1", "u2", "d1", "d2")}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DomainWarning)
        try:
            result = simulate(args.certificate, args.t_final, use_driving=not args.no_driving, **kwargs)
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
    p.add_argument("--verbose", action="store_true", help="show the solver's iterations "
                   "(on stderr with --json)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=cmd_certify)

    p = sub.add_parser("verify", help="re-check stored certificates by sampling")
    p.add_argument("certificates", nargs="+")
    p.add_argument("--samples", type=int, help="Sobol points per certificate")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--default-bound", type=float,
                   help="sample names the domain leaves unbounded in [-B, B] (otherwise refused)")
    p.set_defaults(func=cmd_verify)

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
    p.add_argument("--plot", help="write a PNG of both outputs and the error")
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
