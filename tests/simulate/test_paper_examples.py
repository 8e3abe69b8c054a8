"""The stored certificates of the paper's examples in closed loop: Definition 3 along seeded
random runs, the PVTOL's two panels, and scripts/reproduce_paper.py.

Runs start at the origin (x1(0) = 0, x2(0) = P·0 = 0, b = 0): from a matched non-zero state with
zero input Definition 3 cannot hold when Σ1 ≠ Σ2 (see test_run.py), so that case is not claimed.
"""

import importlib.util
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad_vec

from sos_sim.simulate import DomainWarning, DrivingLaw, Metric, load_certificate, simulate

ROOT = Path(__file__).resolve().parents[2]
CERTIFICATES = sorted((ROOT / "certificates").glob("*.json"))


def _load_script():
    name = "sos_sim_reproduce_paper_script"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" /
                                                      "reproduce_paper.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


script = _load_script()

# Per certificate: horizon and the amplitude bound of each random signal (a number, or one per
# component) chosen so that the runs stay in the certificate's domain.  Signals not listed get
# amplitude 0.1, certificates not listed DEFAULT.
SCENARIOS = {
    "pvtol": (5.0, {"u1": 0.5, "u2": (1.0, 0.005), "d2": 1.0}),   # u21 in [-3, 3]; u22 is /J
    "moore_greitzer_stabilised": (10.0, {"u1": 0.2, "u2": 0.2}),
    "rc_ladder": (3.0, {"u1": 0.5, "u2": 0.5, "d1": 0.5}),
}
DEFAULT = (3.0, {})


def smooth(rng, amplitude, size):
    """A random smooth vector signal, component i bounded by amplitude[i] (4 sinusoids each)."""
    amplitude = np.broadcast_to(np.asarray(amplitude, dtype=float), (size,))
    f, ph = rng.uniform(0.2, 3, (size, 4)), rng.uniform(0, 2 * np.pi, (size, 4))
    c = rng.uniform(-1, 1, (size, 4))
    c *= (amplitude / np.abs(c).sum(axis=1))[:, None]
    return lambda t: np.sum(c * np.sin(f * t + ph), axis=1)


def random_signals(problem, seed, amplitudes):
    rng = np.random.default_rng(seed)
    sizes = {"u1": len(problem["sigma1"]["inputs"]), "u2": len(problem["sigma2"]["inputs"]),
             "d1": len(problem["sigma1"].get("disturbances", [])),
             "d2": len(problem["sigma2"].get("disturbances", []))}
    return {key: smooth(rng, amplitudes.get(key, 0.1), size)
            for key, size in sizes.items() if size}


def run_inside(certificate, t_final, **kwargs):
    """simulate(), failing (not warning) when the run leaves the certificate's domain."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DomainWarning)
        result = simulate(certificate, t_final, **kwargs)
    if caught or not result.inside.all():      # pytest.fail: a domain exit is its own failure
        pytest.fail(f"the run left the domain: {[str(w.message) for w in caught]}")
    return result


def _cases():
    for path in CERTIFICATES:
        for seed in (0, 1):
            yield pytest.param(path, seed, id=f"{path.stem}-{seed}")


def test_every_stored_certificate_is_exercised():
    names = {p.stem for p in CERTIFICATES}
    assert {"pvtol", "moore_greitzer_stabilised", "rc_ladder"} <= names


@pytest.mark.parametrize("path, seed", _cases())
def test_definition_3_holds_along_random_runs(path, seed):
    certificate = load_certificate(path)
    t_final, amplitudes = SCENARIOS.get(path.stem, DEFAULT)
    signals = random_signals(certificate["problem"], seed, amplitudes)
    result = run_inside(certificate, t_final, n_samples=101, **signals)
    assert result.b == 0.0 and result.lhs[-1] > 0 and np.abs(result.ud).max() > 0
    worst = int(np.argmax(result.ratio))
    assert result.holds().all(), (f"lhs {result.lhs[worst]:.4g} > rhs {result.rhs[worst]:.4g} "
                                  f"at t = {result.t[worst]:.3g}")


def test_pvtol_error_grows_without_ud_and_stays_small_with_it():
    """The paper's Fig. 1: wind d2 = 0.8 + 0.2 sin(2πt/10) on the PVTOL, u1 = u2 = 0."""
    runs = script.pvtol_runs(load_certificate(ROOT / "certificates" / "pvtol.json"), 10.0,
                             n_samples=101)
    driven, free = runs["with ud"], runs["ud = 0"]
    assert driven.inside.all() and free.inside.all()
    assert np.abs(driven.y1 - driven.y2).max() < 0.01                  # metres
    assert driven.holds().all()
    px_error = np.abs(free.y1[:, 0] - free.y2[:, 0])
    assert np.all(np.diff(px_error[10:]) > 0)                          # keeps growing
    assert px_error[-1] > 30 and px_error[-1] > 3 * px_error[50]       # about 0.4 t²
    assert not free.holds()[-1] and not free.ud.any()


def test_pvtol_ud_is_the_line_integral_of_K_for_constant_W_and_Y_of_theta():
    """W is constant (straight geodesic) but Y depends on θ: ud = ∫₀¹ K(c(s)) ds (x − x*)."""
    certificate = load_certificate(ROOT / "certificates" / "pvtol.json")
    metric = Metric.from_certificate(certificate)
    assert metric.is_constant and not metric.Y_poly.is_constant
    P = np.asarray(certificate["problem"]["embedding"], dtype=float)
    law = DrivingLaw(metric, 4, P)
    x = np.array([0.3, -0.2, 0.1, 0.05, 0.25, -0.1, 0.2, 0.1, 0.9, 0.3])   # θ = 0.9 rad
    target = np.concatenate([x[:4], P @ x[:4]])
    integral, _ = quad_vec(lambda s: metric.K(target + s * (x - target)), 0.0, 1.0,
                           epsabs=1e-12)
    expected = integral @ (x - target)
    np.testing.assert_allclose(law(x), expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    frozen = metric.K(x) @ (x - target)                     # K at the end point only: differs
    assert np.abs(frozen - expected).max() > 1e-3 * np.abs(expected).max()


def test_reproduce_paper_writes_a_figure_and_prints_definition_3(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    assert script.main(["--only", "moore_greitzer", "--t-final", "3", "--out",
                        str(tmp_path)]) == 0
    png = tmp_path / "moore_greitzer.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = capsys.readouterr().out.splitlines()
    reports = [line for line in lines if "lhs(T) =" in line]
    assert len(reports) == 2 and all("holds at every sample" in line and "stayed in the domain"
                                     in line for line in reports)
