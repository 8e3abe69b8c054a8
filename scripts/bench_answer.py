"""Benchmark: answering the question without constants (issue "Answer the user's question").

Side by side, in one process, on this machine:
  * PVTOL at the paper's γ, δ, μ with η fixed (1e-5, the shipped spec) and with η maximised;
  * the Moore–Greitzer variant: one certify of the shipped spec, one with no constants at all,
    and ``trade_off`` over a range it finds itself (10 points, each a verified certificate).

    python scripts/bench_answer.py [--repeat 2] [--cases pvtol mg]
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

from sos_sim.similarity import certify, trade_off
from sos_sim.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]


def _timed(label: str, fn):
    t = time.perf_counter()
    out = fn()
    seconds = time.perf_counter() - t
    return label, seconds, out


def pvtol(repeat: int) -> None:
    spec = load_spec(ROOT / "examples" / "pvtol.toml")
    fixed_eta = dict(spec.options)
    free_eta = dict(spec.options, fixed={k: v for k, v in spec.options["fixed"].items()
                                         if k != "eta"})
    for _ in range(repeat):
        a = _timed("PVTOL, eta fixed at 1e-5", lambda: certify(
            spec.sigma1, spec.sigma2, spec.domain, **fixed_eta))
        b = _timed("PVTOL, eta maximised", lambda: certify(
            spec.sigma1, spec.sigma2, spec.domain, **free_eta))
        for label, seconds, r in (a, b):
            print(f"{label:<34} {seconds:7.2f} s  {r.status}  eta = {r.constants.get('eta', 0):.4g}")
        print(f"{'ratio (maximised / fixed)':<34} {b[1] / a[1]:7.2f}")


def moore_greitzer(repeat: int) -> None:
    spec = load_spec(ROOT / "examples" / "moore_greitzer_stabilised.toml")
    bare = {k: v for k, v in spec.options.items() if k not in ("fixed", "minimize")}
    for _ in range(repeat):
        a = _timed("MG, shipped spec", lambda: certify(
            spec.sigma1, spec.sigma2, spec.domain, **spec.options))
        b = _timed("MG, no constants", lambda: certify(
            spec.sigma1, spec.sigma2, spec.domain, **bare))
        c = _timed("MG, trade_off (10 points)", lambda: trade_off(
            spec.sigma1, spec.sigma2, spec.domain, **bare))
        print(f"{a[0]:<34} {a[1]:7.2f} s  {a[2].status}")
        print(f"{b[0]:<34} {b[1]:7.2f} s  {b[2].status}  {b[2].constants}")
        print(f"{c[0]:<34} {c[1]:7.2f} s  {len(c[2].certified)} certified of "
              f"{len(c[2].results)}; ratio to the shipped spec {c[1] / a[1]:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--cases", nargs="+", default=["pvtol", "mg"], choices=["pvtol", "mg"])
    args = parser.parse_args()
    print(f"{platform.node()} {platform.processor() or platform.machine()}, "
          f"python {platform.python_version()}, {time.strftime('%Y-%m-%d %H:%M')}")
    if "pvtol" in args.cases:
        pvtol(args.repeat)
    if "mg" in args.cases:
        moore_greitzer(args.repeat)


if __name__ == "__main__":
    main()
