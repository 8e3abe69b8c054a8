"""Time of the exact re-check (``sos-sim verify --exact``) on stored certificates.

Each certificate is checked in a fresh process (so import and cache effects are counted once per
file, as a CI run sees them).  Prints, per certificate, whether it was proved, the total time,
the slowest step and the peak memory, for the chosen rational backend.

    python scripts/bench_exact.py [certificates/*.json] [--backend flint|fractions] [--json]
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import subprocess
import sys

CHILD = r"""
import json, resource, sys, time
from sos_sim.exact import check_exact
t = time.perf_counter()
r = check_exact(sys.argv[1])
d = r.to_dict()
d["wall"] = time.perf_counter() - t
d["peak_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(d))
"""


def run(path: str, backend: str | None) -> dict:
    env = dict(os.environ)
    if backend:
        env["SOS_SIM_EXACT_BACKEND"] = backend
    out = subprocess.run([sys.executable, "-c", CHILD, path], capture_output=True, text=True,
                         env=env, check=False)
    if out.returncode:
        return {"path": path, "error": out.stderr.strip().splitlines()[-1:]}
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("certificates", nargs="*")
    ap.add_argument("--backend", choices=["flint", "fractions"])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    paths = args.certificates or sorted(glob.glob("certificates/*.json"))
    rows = [run(p, args.backend) for p in paths]
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    print(f"{'certificate':45s} {'backend':9s} {'proved':6s} {'total s':>8s} {'peak MiB':>9s}  "
          "slowest step")
    for r in rows:
        if "error" in r:
            print(f"{r['path']:45s} ERROR {r['error']}")
            continue
        slow = max(r["steps"], key=lambda s: s["seconds"])
        print(f"{r['path']:45s} {r['backend']:9s} {str(r['proved']):6s} {r['wall']:8.2f} "
              f"{r['peak_mib']:9.0f}  {slow['name']} ({slow['seconds']:.2f} s)")
        if not r["proved"]:
            bad = next(s for s in r["steps"] if not s["passed"])
            print(f"    failed at {bad['name']}: {bad['detail']}")


if __name__ == "__main__":
    main()
