"""Reproduce the simulation figures of the paper's Sec. VI from the stored certificates.

    python scripts/reproduce_paper.py --out docs/figures          # all three figures
    python scripts/reproduce_paper.py --only moore_greitzer --t-final 10

Each figure compares a run with the certificate's driving input ud (Theorem 1's law, as
implemented in sos_sim.simulate: ud = ∫ K(c) c' ds from x* = (x1, P x1) to x) with a run
with ud = 0, and the script prints Definition 3 for every run: both sides at the final time T,
whether lhs <= rhs at every sample, and whether the trajectory stayed in the certificate's
domain (the bound is only claimed there).  The paper gives no initial states; ours are below.

* PVTOL vs LQR double integrator (certificates/pvtol.json, paper Fig. 1).  Σ1 = double
  integrator under its LQR loop, Σ2 = PVTOL, d2 = 0.8 + 0.2 sin(2πt/10) the wind on Σ2,
  u1 = u2 = 0 (as in the paper).  Start: x1(0) = (px, pz, vx, vz) = (1, 0.5, 0, 0) m, m/s, and
  x2(0) = P x1(0) (same position, at rest, θ = θ' = 0): on the target, so b = 0.  Inside the
  domain (θ ∈ [−π/3, π/3], u21 = 0 ∈ [−3, 3]).  T = 20 s (two wind periods).
* Moore–Greitzer, the certified contracting variant (certificates/moore_greitzer_stabilised.json,
  paper Fig. 2; the paper's open-loop case has no certificate: Theorem 2 fails).  Σ1 the
  nonlinear model, Σ2 its linearisation at 0; x(0) = 0 and u1 = u2 = 0.2 sin t, which keeps
  x1, z1 in [−1/4, 1/4] and x2, z2 in [−1, 1].  T = 20 (the model's time is dimensionless).
* RC ladder (certificates/rc_ladder.json, paper Fig. 3): FOM Σ1 (n = 100), ROM Σ2 (balanced
  truncation, order 4) with ud = 0 and the enhanced ROM (with ud).  d1 = sin(0.2πt) in every
  one of the 100 entries (then E1 d1 = 0.1 A1 1 sin(0.2πt) = −0.1 (e1 + e100) sin(0.2πt): the
  disturbance acts on both end nodes); x(0) = 0, u1 = u2 = 0.  T = 30 s (unit R and C: s, V).
  The stored ladder leaves out the paper's column of ones (a constant −1 per node; see
  scripts/build_rc_ladder.py): with it, Σ1 drifts and ud, which pulls z towards P x1, drove
  the ROM far from the FOM (measured by an earlier version of this script: ∫‖y1 − y2‖² =
  1.84e4 against a right-hand side of −8869, so Definition 3 failed).

Run time: about 10 s in all on the project's 2-core machine (the script prints its own).
"""

from __future__ import annotations

import argparse
import os
import time
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

if __name__ == "__main__":
    # The batched 10×10 … 104×104 solves gain nothing from BLAS threads; on a shared 2-core
    # machine threads only contend (measured: K at 301 RC-ladder samples 0.07 s vs 0.15–2.4 s).
    # Set before numpy is imported, and only when run as a script (not when a test imports it).
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from sos_sim.simulate import (DomainWarning, SimulationResult, load_certificate,  # noqa: E402
                              simulate)

ROOT = Path(__file__).resolve().parents[1]
CERTIFICATES = ROOT / "certificates"
DEFAULT_T = {"pvtol": 20.0, "moore_greitzer": 20.0, "rc_ladder": 30.0}
PVTOL_X1_0 = (1.0, 0.5, 0.0, 0.0)
Runs = dict[str, SimulationResult]


def wind(t: float) -> float:
    """The paper's wind on the PVTOL: d2(t) = 0.8 + 0.2 sin(2πt/10)."""
    return 0.8 + 0.2 * np.sin(2 * np.pi * t / 10)


def mg_input(t: float) -> float:
    """The Moore–Greitzer input u1 = u2 = 0.2 sin t (small enough to stay in the domain)."""
    return 0.2 * np.sin(t)


def rc_disturbance(t: float) -> float:
    """The paper's d1 = sin(0.2πt); simulate() broadcasts it to all 100 entries of d1."""
    return float(np.sin(0.2 * np.pi * t))


def run(certificate: Mapping[str, Any], t_final: float, **kwargs: Any) -> SimulationResult:
    """simulate() with a domain exit recorded in ``result.warnings`` instead of warned."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DomainWarning)
        return simulate(certificate, t_final, **kwargs)


def pvtol_runs(certificate: Mapping[str, Any], t_final: float, n_samples: int = 401) -> Runs:
    """PVTOL with and without ud: d2 = wind, u1 = u2 = 0, from PVTOL_X1_0 on the target."""
    common = dict(d2=wind, x1_0=PVTOL_X1_0, n_samples=n_samples)
    return {"with ud": run(certificate, t_final, **common),
            "ud = 0": run(certificate, t_final, use_driving=False, **common)}


def mg_runs(certificate: Mapping[str, Any], t_final: float, n_samples: int = 401) -> Runs:
    """Moore–Greitzer vs its linearisation with and without ud: x(0) = 0, u = mg_input."""
    common = dict(u1=mg_input, u2=mg_input, n_samples=n_samples)
    return {"with ud": run(certificate, t_final, **common),
            "ud = 0": run(certificate, t_final, use_driving=False, **common)}


def rc_runs(certificate: Mapping[str, Any], t_final: float, n_samples: int = 301) -> Runs:
    """RC ladder with and without ud: d1 = rc_disturbance, x(0) = 0, u = 0."""
    common = dict(d1=rc_disturbance, n_samples=n_samples)
    return {"with ud": run(certificate, t_final, **common),
            "ud = 0": run(certificate, t_final, use_driving=False, **common)}


def definition3_report(label: str, result: SimulationResult) -> str:
    """One line: Definition 3's sides at T, whether it holds throughout, domain, max error."""
    holds = result.holds()
    verdict = ("holds at every sample" if holds.all() else
               f"FAILS (from t = {result.t[int(np.argmin(holds))]:.3g})")
    domain = ("stayed in the domain" if result.inside.all() else
              f"LEFT the domain at t = {result.t[int(np.argmin(result.inside))]:.3g}")
    worst = ", ".join(f"{v:.4g}" for v in np.abs(result.y1 - result.y2).max(axis=0))
    return (f"  {label}: lhs(T) = {result.lhs[-1]:.4g}, rhs(T) = {result.rhs[-1]:.4g}, "
            f"{verdict}; {domain}; max |y1 - y2| per output: {worst}")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _shade_outside(ax: Any, result: SimulationResult) -> None:
    outside = ~np.asarray(result.inside, dtype=bool)
    if outside.any():
        ax.fill_between(result.t, 0, 1, where=outside, color="grey", alpha=0.2,
                        transform=ax.get_xaxis_transform(), label="outside the domain")


def _finish(fig: Any, axes: Any, path: Path) -> Path:
    for ax in np.ravel(axes):
        ax.grid(True, alpha=0.3)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    _pyplot().close(fig)
    return path


def plot_pvtol(runs: Runs, path: Path) -> Path:
    """Position errors y1 − y2 (px blue, pz red) with ud (left) and with ud = 0 (right)."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    titles = {"with ud": "with the certificate's driving input ud",
              "ud = 0": "without it (ud = 0)"}
    for ax, key in zip(axes, ("with ud", "ud = 0")):
        r = runs[key]
        e = r.y1 - r.y2
        ax.plot(r.t, e[:, 0], color="tab:blue", label="$p_x^D - p_x^Q$")
        ax.plot(r.t, e[:, 1], color="tab:red", label="$p_z^D - p_z^Q$")
        _shade_outside(ax, r)
        ax.set_title(f"PVTOL vs double integrator, {titles[key]}")
        ax.set_xlabel("time t [s]")
        ax.set_ylabel("position error [m]")
        ax.legend(loc="best")
    fig.suptitle("Wind d2 = 0.8 + 0.2 sin(2πt/10) on the PVTOL, u1 = u2 = 0, "
                 "x1(0) = (1, 0.5, 0, 0), x2(0) = P x1(0)", fontsize="medium")
    return _finish(fig, axes, path)


def plot_moore_greitzer(runs: Runs, path: Path) -> Path:
    """Outputs of Σ1, the linearisation and the enhanced one; both errors beneath each other."""
    plt = _pyplot()
    fig, axes = plt.subplot_mosaic([["out", "plain"], ["out", "enhanced"]], figsize=(11, 5),
                                   constrained_layout=True)
    driven, plain = runs["with ud"], runs["ud = 0"]
    ax = axes["out"]
    ax.plot(driven.t, driven.y1[:, 0], color="black", label="Σ1: Moore–Greitzer (contracting)")
    ax.plot(plain.t, plain.y2[:, 0], ":", color="tab:blue", label="Σ2: linearisation (ud = 0)")
    ax.plot(driven.t, driven.y2[:, 0], "--", color="tab:red", label="Σ2 with ud (enhanced)")
    ax.set_title("Outputs y = x1, u1 = u2 = 0.2 sin t, x(0) = 0")
    ax.set_ylabel("output y (dimensionless)")
    ax.legend(loc="best", fontsize="small")
    limit = 1.05 * max(np.abs(plain.y1 - plain.y2).max(), np.abs(driven.y1 - driven.y2).max())
    for key, r, label in (("plain", plain, "linearisation (ud = 0)"),
                          ("enhanced", driven, "enhanced linearisation (with ud)")):
        axes[key].plot(r.t, (r.y1 - r.y2)[:, 0], color="tab:blue" if key == "plain"
                       else "tab:red")
        axes[key].set_ylim(-limit, limit)
        axes[key].set_ylabel("y1 − y2")
        axes[key].set_title(f"Error of the {label}", fontsize="medium")
        _shade_outside(axes[key], r)
    for key in ("out", "enhanced"):
        axes[key].set_xlabel("time t (dimensionless)")
    return _finish(fig, list(axes.values()), path)


def plot_rc_ladder(runs: Runs, path: Path) -> Path:
    """FOM, ROM (ud = 0) and enhanced ROM outputs."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(10, 4.5), constrained_layout=True)
    driven, plain = runs["with ud"], runs["ud = 0"]
    ax.plot(driven.t, driven.y1[:, 0], color="black", label="FOM Σ1 (n = 100)")
    ax.plot(plain.t, plain.y2[:, 0], ":", color="tab:blue", lw=2, label="ROM Σ2 (ud = 0)")
    ax.plot(driven.t, driven.y2[:, 0], "--", color="tab:red", label="enhanced ROM (with ud)")
    _shade_outside(ax, driven)
    ax.set_title("RC ladder vs its order-4 balanced truncation, d1 = sin(0.2πt) in all entries",
                 fontsize="medium")
    ax.set_ylabel("output y = x¹ [V]")
    ax.set_xlabel("time t [s]")
    ax.legend(loc="best", fontsize="small")
    return _finish(fig, [ax], path)


FIGURES: dict[str, tuple[str, Callable[..., Runs], Callable[[Runs, Path], Path], str]] = {
    "pvtol": ("pvtol.json", pvtol_runs, plot_pvtol, "pvtol_errors.png"),
    "moore_greitzer": ("moore_greitzer_stabilised.json", mg_runs, plot_moore_greitzer,
                       "moore_greitzer.png"),
    "rc_ladder": ("rc_ladder.json", rc_runs, plot_rc_ladder, "rc_ladder.png"),
}


def main(argv: list[str] | None = None) -> int:
    """Simulate, print Definition 3 per run, and write one PNG per figure."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "figures",
                        help="folder for the PNGs (default: docs/figures)")
    parser.add_argument("--certificates", type=Path, default=CERTIFICATES,
                        help="folder of the stored certificates (default: certificates/)")
    parser.add_argument("--t-final", type=float, help="horizon of every figure (defaults: "
                        + ", ".join(f"{k} {v:g}" for k, v in DEFAULT_T.items()) + ")")
    parser.add_argument("--only", choices=sorted(FIGURES), action="append",
                        help="make only this figure (repeatable)")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    for name in args.only or list(FIGURES):
        file, make_runs, plot, png = FIGURES[name]
        t0 = time.perf_counter()
        certificate = load_certificate(args.certificates / file)
        runs = make_runs(certificate, args.t_final or DEFAULT_T[name])
        out = plot(runs, args.out / png)
        print(f"{name} ({file}): {out} in {time.perf_counter() - t0:.1f} s; Definition 3:")
        for label, result in runs.items():
            print(definition3_report(label, result))
    print(f"total {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
