"""PNG figures of a simulation (matplotlib is the optional ``plot`` extra, imported lazily)."""

from __future__ import annotations

import importlib.util
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .result import SimulationResult

MISSING_MATPLOTLIB = ("plotting needs matplotlib, which is not installed; install the plot "
                      "extra: pip install 'sos-sim[plot]'")


def _pyplot():
    if importlib.util.find_spec("matplotlib") is None:
        raise ImportError(MISSING_MATPLOTLIB)
    import matplotlib

    matplotlib.use("Agg")  # files only; never needs a display
    import matplotlib.pyplot as plt

    return plt


def _label(name: str, units: Mapping[str, str]) -> str:
    return f"{name} [{units[name]}]" if name in units else name


def plot_outputs(result: SimulationResult, path: str | Path,
                 units: Mapping[str, str] | None = None, time_unit: str = "s",
                 title: str | None = None) -> Path:
    """Save a PNG: outputs y1 (solid) and y2 (dashed), the driving input, Definition 3's sides.

    ``units`` maps output (or ud) names to unit texts for the axis labels; ``time_unit`` labels t.
    """
    plt = _pyplot()
    units = dict(units or {})
    names1 = result.names.get("outputs1") or [f"y1[{i}]" for i in range(result.y1.shape[1])]
    names2 = result.names.get("outputs2") or [f"y2[{i}]" for i in range(result.y2.shape[1])]
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True, constrained_layout=True)
    t = result.t
    for i, color in zip(range(result.y1.shape[1]), plt.rcParams["axes.prop_cycle"].by_key()
                        ["color"] * (1 + result.y1.shape[1])):
        axes[0].plot(t, result.y1[:, i], color=color, label=f"Σ1: {_label(names1[i], units)}")
        axes[0].plot(t, result.y2[:, i], "--", color=color,
                     label=f"Σ2: {_label(names2[i], units)}")
    shared = {units[n] for n in names1 if n in units}
    axes[0].set_ylabel("outputs" + (f" [{shared.pop()}]" if len(shared) == 1 else ""))
    axes[0].legend(loc="best", fontsize="small")
    axes[0].set_title(title or ("Σ1 and Σ2 " + ("with" if result.use_driving else "without")
                                + " the driving input ud"))
    if result.ud.shape[1]:
        for j in range(result.ud.shape[1]):
            axes[1].plot(t, result.ud[:, j], label=_label(f"ud[{j}]", units))
        axes[1].legend(loc="best", fontsize="small")
    else:
        axes[1].text(0.5, 0.5, "no driving input (qd = 0)", ha="center", va="center",
                     transform=axes[1].transAxes)
    axes[1].set_ylabel("driving input ud")
    axes[2].plot(t, result.lhs, label="lhs: ∫‖y1−y2‖²")
    axes[2].plot(t, result.rhs, "--", label="rhs: γ∫‖u1−u2‖² + δ∫‖u‖² + μ∫‖d‖² − η∫‖ud‖² + b")
    outside = ~np.asarray(result.inside, dtype=bool)
    if outside.any():
        axes[2].fill_between(t, 0, 1, where=outside, color="red", alpha=0.15,
                             transform=axes[2].get_xaxis_transform(), label="outside domain")
    axes[2].set_ylabel("Definition 3 (integrals)")
    axes[2].set_xlabel(f"time t [{time_unit}]" if time_unit else "time t")
    axes[2].legend(loc="best", fontsize="small")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    out = Path(path)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
