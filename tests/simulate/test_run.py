"""Closed-loop runs of hand-made certificates: Definition 3 along the trajectory, domain exits."""

import importlib.util
import json
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sos_sim.simulate import DomainWarning, simulate
from sos_sim.simulate.run import EarlyStopWarning
from sos_sim.simulate import plot as plot_module
from sos_sim.simulate.signals import as_signal


def _load_pair():
    name = "sos_sim_simulate_linear_pair"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name(
            "linear_pair.py"))
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


pair = _load_pair()


def smooth(rng, amplitude):
    """A random smooth signal with |s(t)| <= amplitude (sum of 4 sinusoids)."""
    f, ph, c = rng.uniform(0.2, 3, 4), rng.uniform(0, 2 * np.pi, 4), rng.uniform(-1, 1, 4)
    c *= amplitude / np.abs(c).sum()
    return lambda t: float(np.sum(c * np.sin(f * t + ph)))


def steps(rng, amplitude, period=0.7):
    """A random piecewise-constant signal with |s(t)| <= amplitude."""
    levels = rng.uniform(-amplitude, amplitude, 64)
    return lambda t: float(levels[min(int(t / period), 63)])


@pytest.mark.parametrize("name", ["MATCHED", "MISMATCHED"])
def test_hand_made_certificates_satisfy_theorem_1(name):
    M = pair.lmi_matrix(**getattr(pair, name))
    d = np.sqrt(np.diag(M))
    assert np.linalg.eigvalsh(M / np.outer(d, d)).min() > 1e-3    # margin after normalising


@pytest.mark.parametrize("seed", range(4))
def test_definition_3_holds_for_the_matched_pair(seed):
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-1, 1, 2)
    signals = dict(u1=smooth(rng, 1.0), u2=steps(rng, 1.0), d1=smooth(rng, 0.5),
                   d2=steps(rng, 0.5))
    result = simulate(pair.certificate(**pair.MATCHED), 8.0, x1_0=x0[0], x2_0=x0[1],
                      **signals)
    assert result.holds().all() and result.max_ratio <= 1.0
    assert result.b == pytest.approx((x0[1] - x0[0]) ** 2)        # W = I
    assert not result.warnings and result.inside.all()
    assert result.lhs[-1] > 0 and result.t[-1] == 8.0


@pytest.mark.parametrize("seed", range(3))
def test_mismatched_pair_needs_the_driving_input(seed):
    rng = np.random.default_rng(10 + seed)
    signals = dict(u1=smooth(rng, 1.0), u2=smooth(rng, 1.0), d1=smooth(rng, 0.3),
                   d2=smooth(rng, 0.3))
    cert = pair.certificate(**pair.MISMATCHED, box=1e3)
    x0 = dict(x1_0=0.5, x2_0=-0.5)       # x1 x2 <= 0: b covers the storage x(0)ᵀ W⁻¹ x(0)
    driven = simulate(cert, 8.0, **x0, **signals)
    assert driven.holds().all() and driven.max_ratio < 1.0
    free = simulate(cert, 8.0, **x0, use_driving=False, **signals)  # Σ2's pole +0.5
    assert not free.holds()[-50:].any() and free.lhs[-1] > 2 * free.rhs[-1]
    assert np.all(np.diff(free.lhs[100:]) > 0) and not free.ud.any()


def test_mismatched_pair_from_a_matched_nonzero_state_is_not_covered():
    """Definition 3 with b(x, x) = 0 needs y1 ≡ y2, ud ≡ 0 from x1(0) = x2(0) under zero input,
    impossible when the poles differ: Theorem 1 (M ⪰ 0 holds) does not deliver it there."""
    result = simulate(pair.certificate(**pair.MISMATCHED), 4.0, x1_0=1.0, x2_0=1.0)
    assert result.b == 0.0 and result.lhs[-1] > 0 > result.rhs[-1]
    assert not result.holds()[1:].any()


def test_target_tangent_diagnostic():
    matched = simulate(pair.certificate(**pair.MATCHED), 0.5, n_samples=3)
    assert matched.diagnostics["K_target_tangent"] == 0.0          # K [1; 1] = 0
    cert = pair.certificate(**pair.MATCHED)
    cert["Y"]["terms"][0]["coefficients"] = [[0.5, -1.0]]
    skew = simulate(cert, 0.5, n_samples=3)
    assert skew.diagnostics["K_target_tangent"] == pytest.approx(0.5 / np.hypot(0.5, 1.0))


def test_leaving_the_domain_warns():
    cert = pair.certificate(**pair.MATCHED, box=2.0)
    with pytest.warns(DomainWarning, match=r"leaves the certificate's domain at t = .*x1 = "):
        result = simulate(cert, 5.0, u1=4.0, u2=4.0)
    assert result.warnings and "outside [-2, 2]" in result.warnings[0]
    assert result.inside[0] and not result.inside[-1]
    assert json.loads(json.dumps(result.to_dict(), allow_nan=False))["left_domain"] is True


def test_state_dependent_metric_in_the_loop():
    cert = pair.certificate(**pair.MATCHED)
    cert["W"] = {"variables": ["x2"], "shape": [2, 2], "terms": [
        {"exponent": [0], "coefficients": [[1, 0], [0, 1]]},
        {"exponent": [1], "coefficients": [[0, -2], [-2, 0]]},
        {"exponent": [2], "coefficients": [[4, 0], [0, 0]]}]}   # geodesics: see test_driving
    result = simulate(cert, 1.5, u1="0.5*sin(t)", x1_0=0.5, x2_0=-0.5, n_samples=16)
    x1, x2 = result.x1[:, 0], result.x2[:, 0]
    d1, d2 = x2 ** 2 - x1 ** 2, x2 - x1
    expected = d1 - ((x1 + x2) * d1 + d2)       # Y = [1, −1]: ud = Y [Δ1, (x1 + x2) Δ1 + Δ2]
    np.testing.assert_allclose(result.ud[:, 0], expected, rtol=1e-6, atol=1e-9)
    assert result.b == pytest.approx(1.0, rel=1e-9)   # Δ(0) = φ(x) − φ(x*) = (0, −1)
    np.testing.assert_allclose(result.u1[:, 0], 0.5 * np.sin(result.t))


def test_signals_and_certificate_files(tmp_path):
    np.testing.assert_array_equal(as_signal(2.0, 3, "u")(0.0), [2.0, 2.0, 2.0])
    np.testing.assert_array_equal(as_signal([1, 2], 2, "u")(0.0), [1.0, 2.0])
    np.testing.assert_allclose(as_signal(["t", "2*cos(t)"], 2, "u")(0.5), [0.5, 2 * np.cos(0.5)])
    assert as_signal(0.0, 0, "d")(1.0).shape == (0,)
    with pytest.raises(ValueError, match="size 2"):
        as_signal(lambda t: [1, 2, 3], 2, "u1")(0.0)
    with pytest.raises(ValueError, match="3 constant values"):
        as_signal([1, 2, 3], 2, "u1")
    path = tmp_path / "cert.json"
    path.write_text(json.dumps(pair.certificate(**pair.MATCHED)))
    result = simulate(path, 1.0, u1=0.2, n_samples=11)
    assert result.t.shape == (11,) and result.y1.shape == (11, 1) and result.ud.shape == (11, 1)
    summary = json.loads(json.dumps(result.to_dict(), allow_nan=False))
    assert summary["holds_everywhere"] and summary["names"]["outputs2"] == ["x2"]
    assert "holds at every sample" in result.summary()


def test_plot_outputs_writes_a_png(tmp_path):
    pytest.importorskip("matplotlib")
    result = simulate(pair.certificate(**pair.MATCHED), 2.0, u1="sin(t)", x1_0=0.5,
                      n_samples=41)
    out = plot_module.plot_outputs(result, tmp_path / "out.png", units={"x1": "m", "x2": "m"})
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_without_matplotlib_says_how_to_install(monkeypatch, tmp_path):
    monkeypatch.setattr(plot_module.importlib.util, "find_spec", lambda name: None)
    with pytest.raises(ImportError, match=r"pip install 'sos-sim\[plot\]'"):
        plot_module.plot_outputs(None, tmp_path / "x.png")


def unstable(box=1e9):
    """The matched pair with Σ1 mutated to x1' = x1 + u1 + d1 (pole +1)."""
    cert = pair.certificate(**pair.MATCHED, box=box)
    cert["problem"]["sigma1"]["dynamics"] = ["x1 + u1 + d1"]
    return cert


def test_an_unstable_system_stops_where_the_state_norm_crosses_the_bound():
    with pytest.warns(EarlyStopWarning, match=r"state norm exceeded 1e6 at t = 13\.76\d*: the "
                                              r"system blew up"):
        result = simulate(unstable(), 1000.0, x1_0=1.0)
    # x1 = e^t, x2 = (2 e^-2t + e^t) / 3 (ud = x1 − x2): ‖x‖ ≈ e^t √(10/9) reaches 1e6 at
    t_stop = np.log(1e6) - 0.5 * np.log(10 / 9)
    assert result.stop_reason == "blowup" and result.stopped_early
    assert result.t[-1] == pytest.approx(t_stop, rel=1e-6)
    assert np.hypot(result.x1[-1, 0], result.x2[-1, 0]) == pytest.approx(1e6, rel=1e-6)
    np.testing.assert_array_equal(result.t[:-1], [0.0, 5.0, 10.0])   # the grid, then the stop
    assert len(result.lhs) == len(result.ud) == len(result.inside) == len(result.t)
    assert not result.holds()[-1] and result.inside.all()
    assert "STOPPED EARLY: state norm exceeded 1e6" in result.summary()
    out = json.loads(json.dumps(result.to_dict(), allow_nan=False))
    assert out["stopped_early"] and out["t_final"] == 1000.0
    assert out["stop"]["reason"] == "blowup" and out["stop"]["t"] == result.t[-1]
    assert out["limits"] == {"blowup": 1e6, "max_seconds": 60.0}
    assert out["warnings"] == [result.stop_message] and out["series"]["t"][-1] == result.t[-1]


def test_the_blowup_bound_is_a_keyword_and_none_disables_it():
    with pytest.warns(EarlyStopWarning, match=r"state norm exceeded 1000 at t = 6\.85"):
        low = simulate(unstable(), 1000.0, x1_0=1.0, blowup=1e3)
    assert low.t[-1] == pytest.approx(np.log(1e3) - 0.5 * np.log(10 / 9), rel=1e-5)
    free = simulate(unstable(), 20.0, x1_0=1.0, blowup=None, n_samples=5)
    assert free.t[-1] == 20.0 and free.x1[-1, 0] > 1e8 and not free.stopped_early
    assert free.to_dict()["limits"]["blowup"] is None and free.to_dict()["stop"] is None
    with pytest.raises(ValueError, match="initial state has norm .* >= blowup = 1e6"):
        simulate(unstable(), 1.0, x1_0=2e6)
    with pytest.raises(ValueError, match="max_seconds must be positive"):
        simulate(unstable(), 1.0, max_seconds=0.0)


def test_a_tiny_wall_clock_budget_stops_a_long_run():
    with pytest.warns(EarlyStopWarning, match=r"wall-clock limit of 0\.001 s reached at t = "):
        result = simulate(pair.certificate(**pair.MATCHED), 1e6, u1="sin(t)", max_seconds=1e-3,
                          n_samples=11)
    assert result.stop_reason == "max_seconds" and 0.0 <= result.t[-1] < 1e6
    assert result.holds().all()
    out = json.loads(json.dumps(result.to_dict(), allow_nan=False))
    assert out["stop"]["reason"] == "max_seconds" and out["limits"]["max_seconds"] == 1e-3
    assert "STOPPED EARLY: wall-clock limit of 0.001 s" in result.summary()


def test_a_slow_step_cannot_outlast_the_budget():
    """Past the budget the right-hand side stops evaluating the systems, so the step in progress
    ends at once (RK45 without that: 8 calls of 50 ms here, instead of 3)."""
    calls = []

    def slow(t):
        calls.append(t)
        time.sleep(0.05)
        return 0.0

    with pytest.warns(EarlyStopWarning, match="wall-clock limit of 0.12 s"):
        result = simulate(pair.certificate(**pair.MATCHED), 100.0, u1=slow, max_seconds=0.12,
                          n_samples=2, method="RK45")
    assert len(calls) - len(result.t) <= 4            # the rest: one call per sample


def test_runs_within_the_limits_record_them_and_do_not_stop():
    result = simulate(pair.certificate(**pair.MATCHED), 2.0, u1="sin(t)", n_samples=5)
    assert result.t[-1] == 2.0 and len(result.t) == 5 and result.stop_reason is None
    assert (result.blowup, result.max_seconds, result.t_final) == (1e6, 60.0, 2.0)
    assert not result.warnings and "STOPPED" not in result.summary()
    assert result.to_dict()["limits"] == {"blowup": 1e6, "max_seconds": 60.0}
