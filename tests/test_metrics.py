"""Metric functions on analytic signals, and Wk against the ISO 2631-1 table.

References: ISO 2631-1:1997 table 3 (Wk), its sections and table values as written in
docs/decisions.md ("Ride and road-holding metrics"); closed-form RMS, fourth-power mean and first-order step responses.
"""

import math

import numpy as np
import pytest
from scipy import signal

from quartercar_mj import metrics

# ISO 2631-1 Wk magnitudes at one-third-octave centre frequencies [Hz].
ISO_WK = {0.5: 0.418, 1.0: 0.482, 2.0: 0.531, 4.0: 0.967, 5.0: 1.039, 6.3: 1.054, 10.0: 0.988, 31.5: 0.405, 80.0: 0.132}


def test_rms_of_sine_is_amplitude_over_root_two():
    t = np.arange(0, 10, 0.001)
    assert metrics.rms(3.0 * np.sin(2 * np.pi * 2.0 * t)) == pytest.approx(3.0 / math.sqrt(2), rel=1e-9)


@pytest.mark.parametrize("f_hz", list(ISO_WK))
def test_wk_analogue_matches_iso_table(f_hz):
    _, h = signal.freqs(*metrics.wk_analog(), worN=[2 * np.pi * f_hz])
    # rel 5e-3: the table has 3 digits (0.132 is +-0.4 %); measured within 0.3 %.
    assert abs(h[0]) == pytest.approx(ISO_WK[f_hz], rel=5e-3)


@pytest.mark.parametrize("f_hz", [f for f in ISO_WK if f < 50.0])
def test_wk_weighted_rms_of_a_sine_sampled_at_the_control_rate(f_hz):
    """The whole pipeline (100 Hz samples -> upsampling -> digital Wk) scales a sine by |Wk(f)|."""
    dt = 0.01
    t = np.arange(0, 40, dt)
    a_w, dt_w = metrics.wk_weighted(np.sin(2 * np.pi * f_hz * t), dt)
    steady = a_w[len(a_w) // 2 :]  # past the high-pass transient
    assert metrics.rms(steady) * math.sqrt(2) == pytest.approx(ISO_WK[f_hz], rel=5e-3)
    assert dt_w * 1000.0 <= 1.0 + 1e-12


def test_vdv_of_a_sine_is_its_fourth_power_integral():
    """VDV of A sin(wt) over T is (3/8 T)^(1/4) A |Wk| for a steady sine."""
    dt, duration, f_hz = 0.01, 120.0, 6.3
    t = np.arange(0, duration, dt)
    vdv = metrics.iso2631(2.0 * np.sin(2 * np.pi * f_hz * t), dt)["vdv_mps175"]
    assert vdv == pytest.approx((3 / 8 * duration) ** 0.25 * 2.0 * ISO_WK[f_hz], rel=0.02)


def test_count_events_counts_separate_stretches():
    assert metrics.count_events(np.array([0, 1, 1, 0, 0, 1, 0, 1], bool)) == 3
    assert metrics.count_events(np.array([1, 1, 0], bool)) == 1
    assert metrics.count_events(np.zeros(5, bool)) == 0


def test_settling_time_of_a_first_order_step():
    """x = 1 - exp(-t/tau) enters and stays in a 2 % band at tau ln 50."""
    tau, dt = 0.3, 0.001
    t = np.arange(0, 10, dt)
    x = np.where(t >= 1.0, 1 - np.exp(-(t - 1.0) / tau), 0.0)
    assert metrics.settling_time_s(t, x, 1.0, 0.02) == pytest.approx(tau * math.log(50), abs=2 * dt)


def test_objective_of_constant_signals_is_their_norm_less_the_filter_lag():
    """Constant y, u: the low-passed objective is c (1 - exp(-t/tau)); its mean over T is
    c (1 - tau/T (1 - exp(-T/tau))) with tau = 1/(2 pi f_c)."""
    dt, n = 0.01, 1200
    traj = {"a": np.full(n, 0.1), "b": np.full(n, -0.2), "force_N": np.full(n, 50.0)}
    objective = {"outputs": ["a", "b"], "Q": [[1e4, 0], [0, 1e4]], "R": [[1.0]]}
    c = math.sqrt(1e4 * 0.01 + 1e4 * 0.04 + 2500.0)
    duration, tau = n * dt, 1 / (2 * math.pi * metrics.J_CUTOFF_HZ)
    want = c * (1 - tau / duration * (1 - math.exp(-duration / tau)))
    assert metrics.objective_J(traj, objective, dt) == pytest.approx(want, rel=2e-3)
    passive_want = math.sqrt(500.0) * (1 - tau / duration * (1 - math.exp(-duration / tau)))
    assert metrics.objective_J(traj, objective, dt, passive=True) == pytest.approx(passive_want, rel=2e-3)


def test_objective_rejects_mismatched_weights():
    with pytest.raises(ValueError, match="shape"):
        metrics.objective_series(
            {"a": np.zeros(3), "force_N": np.zeros(3)}, {"outputs": ["a"], "Q": np.eye(2), "R": [[1.0]]}
        )


def test_normalizations():
    out = metrics.normalized(
        J=2.0, J_open=4.0, force_rms_N=300.0, ref_force_rms_N=100.0, power_W=10.0, ref_power_W=20.0
    )
    assert out == {
        "norm_response": 0.5,
        "norm_actuator": 3.0,
        "norm_actuator_power": 0.5,
        "norm_effectiveness": pytest.approx(0.5 / 3.0),
    }
    passive = metrics.normalized(
        J=4.0, J_open=4.0, force_rms_N=0.0, ref_force_rms_N=100.0, power_W=0.0, ref_power_W=20.0
    )
    assert passive["norm_response"] == 0.0 and passive["norm_actuator"] == 0.0
    assert math.isnan(passive["norm_effectiveness"])


def test_mean_abs_power():
    t = np.linspace(0, 1, 1001)[:-1]
    f = 100 * np.sin(2 * np.pi * t)
    v = 0.5 * np.sin(2 * np.pi * t)
    assert metrics.mean_abs_power_W(f, v) == pytest.approx(25.0, rel=1e-9)
