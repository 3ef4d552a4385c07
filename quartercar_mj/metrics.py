"""Scalar metrics of a run's trajectory (ride, packaging, road holding, actuator).

Two families:

- the report's objective ``J`` and its normalizations (section 6), scored with each
  algorithm's own outputs and weights (:func:`objective_J`, :func:`normalized`);
- the metrics users of the field expect beside them (:func:`run_metrics`): ISO 2631-1
  Wk-weighted RMS chassis acceleration and VDV, suspension working space, dynamic tire
  load ratio, wheel lift-off, actuator peak force, power and saturation time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from functools import lru_cache
from typing import Any

import numpy as np
from scipy import signal

# Cut-off of the first-order low-pass applied to the per-tick objective before it is
# averaged over the run [Hz]. The report says only "low pass". The filter has unit DC
# gain, so the run average depends on the cut-off only through the lag at the end of
# the run (time constant 1/(2 pi f_c) = 0.16 s against a 12 s run).
J_CUTOFF_HZ = 1.0

# The Wk filter is evaluated at no less than this rate [Hz]: the bilinear transform of
# its analogue sections is within 0.3 % of the ISO table up to 31.5 Hz at 1 kHz, but off
# by 37 % at 31.5 Hz when applied directly at the 100 Hz control rate.
WK_MIN_RATE_HZ = 1000.0


def rms(x: np.ndarray) -> float:
    """Root mean square of a signal."""
    x = np.asarray(x, float)
    return float(np.sqrt(np.mean(x * x)))


# --- ISO 2631-1 frequency weighting Wk (vertical, seated) ----------------------------


def wk_sections() -> list[tuple[list[float], list[float]]]:
    """The four sections of :func:`wk_analog`, each ``(numerator, denominator)`` in ``s``."""
    w1, w2, w3, w4, w5, w6 = (2 * math.pi * f for f in (0.4, 100.0, 12.5, 12.5, 2.37, 3.35))
    q_butter, q4, q5, q6 = 1 / math.sqrt(2), 0.63, 0.91, 0.91
    return [
        ([1.0, 0.0, 0.0], [1.0, w1 / q_butter, w1**2]),  # high-pass
        ([w2**2], [1.0, w2 / q_butter, w2**2]),  # low-pass
        ([1 / w3, 1.0], [1 / w4**2, 1 / (q4 * w4), 1.0]),  # a-v transition
        (
            [(w5 / w6) ** 2 / w5**2, (w5 / w6) ** 2 / (q5 * w5), (w5 / w6) ** 2],
            [1 / w6**2, 1 / (q6 * w6), 1.0],
        ),  # upward step
    ]


def wk_analog() -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator (in ``s`` [rad/s]) of the ISO 2631-1 Wk weighting.

    Product of the standard's four sections: 2nd-order Butterworth high-pass at 0.4 Hz
    and low-pass at 100 Hz, the acceleration-velocity transition (f3 = f4 = 12.5 Hz,
    Q4 = 0.63) and the upward step (f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91).

    Returns
    -------
    b, a : ndarray
        Polynomial coefficients, highest power first (``scipy.signal.freqs`` form).
    """
    sections = wk_sections()
    b, a = np.array([1.0]), np.array([1.0])
    for num, den in sections:
        b, a = np.polymul(b, num), np.polymul(a, den)
    return b, a


@lru_cache(maxsize=8)
def wk_sos(fs_hz: float) -> np.ndarray:
    """Digital Wk filter at sample rate ``fs_hz`` [Hz] (bilinear transform), SOS form."""
    z, p, k = signal.tf2zpk(*wk_analog())
    return signal.zpk2sos(*signal.bilinear_zpk(z, p, k, fs_hz))


def wk_weighted(acc_mps2: np.ndarray, dt_s: float) -> tuple[np.ndarray, float]:
    """Wk-weighted acceleration.

    The signal is first upsampled by an integer factor (``scipy.signal.resample_poly``)
    to at least :data:`WK_MIN_RATE_HZ` so the digital filter follows the analogue one.

    Parameters
    ----------
    acc_mps2 : ndarray, shape (n,)
        Vertical acceleration [m/s^2] sampled every ``dt_s``.
    dt_s : float
        Sample period [s].

    Returns
    -------
    a_w : ndarray, shape (n * factor,)
        Weighted acceleration [m/s^2] at the upsampled rate.
    dt_w : float
        Its sample period [s].
    """
    factor = max(1, math.ceil(WK_MIN_RATE_HZ * dt_s - 1e-9))
    acc = np.asarray(acc_mps2, float)
    up = signal.resample_poly(acc, factor, 1, window=_upsampling_fir(factor)) if factor > 1 else acc
    dt_w = dt_s / factor
    return signal.sosfilt(wk_sos(1.0 / dt_w), up), dt_w


@lru_cache(maxsize=8)
def _upsampling_fir(factor: int) -> np.ndarray:
    # resample_poly's own anti-imaging filter for this factor (its default Kaiser window,
    # beta 5, 10 zero crossings per side), designed once: passing it gives the same samples.
    h = signal.firwin(2 * 10 * factor + 1, 1.0 / factor, window=("kaiser", 5.0))
    h.flags.writeable = False
    return h


def iso2631(acc_mps2: np.ndarray, dt_s: float) -> dict[str, float]:
    """ISO 2631-1 Wk-weighted RMS acceleration [m/s^2] and vibration dose value [m/s^1.75]."""
    a_w, dt_w = wk_weighted(acc_mps2, dt_s)
    return {"wk_rms_zdd_s_mps2": rms(a_w), "vdv_mps175": float(np.sum(a_w**4) * dt_w) ** 0.25}


# --- event and time-domain helpers -------------------------------------------------


def count_events(mask: np.ndarray) -> int:
    """Number of separate stretches where ``mask`` is true (rising edges, incl. a start)."""
    m = np.asarray(mask, bool)
    if m.size == 0:
        return 0
    return int(m[0]) + int(np.count_nonzero(m[1:] & ~m[:-1]))


def settling_time_s(
    t_s: np.ndarray, x: np.ndarray, t_event_s: float, band: float, t_end_s: float | None = None
) -> float:
    """Time after ``t_event_s`` until ``x`` stays within ``band`` of its final value.

    The final value is the mean over the last 10 % of the window ``[t_event_s, t_end_s]``.

    Parameters
    ----------
    t_s, x : ndarray, shape (n,)
        Sample times [s] and signal.
    t_event_s : float
        Start of the transient [s] (e.g. the time the tire reaches the curb).
    band : float
        Half-width of the settling band, in the units of ``x``.
    t_end_s : float, optional
        End of the window (default: the end of the signal).

    Returns
    -------
    float
        Settling time [s]; ``nan`` if the window is empty, the window length if it
        never settles.
    """
    t = np.asarray(t_s, float)
    x = np.asarray(x, float)
    end = t[-1] if t_end_s is None else t_end_s
    sel = (t >= t_event_s) & (t <= end)
    if np.count_nonzero(sel) < 2:
        return float("nan")
    tw, xw = t[sel], x[sel]
    final = float(np.mean(xw[int(0.9 * len(xw)) :]))
    outside = np.flatnonzero(np.abs(xw - final) > band)
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    return float((tw[last + 1] if last + 1 < len(tw) else tw[-1] + (tw[1] - tw[0])) - t_event_s)


def mean_abs_power_W(force_N: np.ndarray, rel_velocity_mps: np.ndarray) -> float:
    """Mean absolute mechanical power of the actuator [W]: ``mean |F (zd_s - zd_u)|``."""
    return float(np.mean(np.abs(np.asarray(force_N) * np.asarray(rel_velocity_mps))))


# --- the report's objective and normalizations --------------------------------------


def objective_series(traj, objective: Mapping[str, Any], *, passive: bool = False) -> np.ndarray:
    """Per-tick ``sqrt(y'Qy + u'Ru)`` with an algorithm's outputs and weights.

    Parameters
    ----------
    traj : Trajectory or mapping of column name to ndarray
        Needs the ``objective["outputs"]`` columns and ``force_N``.
    objective : mapping
        ``{"outputs": [column names], "Q": (p, p) weights, "R": (1, 1) weight}``, as in
        a controller's ``describe()["objective"]``.
    passive : bool
        Score with ``u = 0`` (the open-loop run, whose actuator does nothing).

    Returns
    -------
    ndarray, shape (n_ticks,)
    """
    outputs: Sequence[str] = objective["outputs"]
    q = np.atleast_2d(np.asarray(objective["Q"], float))
    r = np.atleast_2d(np.asarray(objective["R"], float))
    if q.shape != (len(outputs), len(outputs)):
        raise ValueError(f"objective Q has shape {q.shape} for {len(outputs)} outputs")
    y = np.column_stack([np.asarray(traj[name], float) for name in outputs])
    u = np.zeros((len(y), 1)) if passive else np.asarray(traj["force_N"], float)[:, None]
    cost = np.einsum("ki,ij,kj->k", y, q, y) + np.einsum("ki,ij,kj->k", u, r, u)
    return np.sqrt(np.maximum(cost, 0.0))


def objective_J(
    traj,
    objective: Mapping[str, Any],
    dt_s: float,
    *,
    passive: bool = False,
    cutoff_hz: float = J_CUTOFF_HZ,
    from_s: float = 0.0,
) -> float:
    """The report's ``J``: per-tick objective, first-order low-passed, averaged over the run.

    Parameters
    ----------
    traj, objective, passive
        See :func:`objective_series`; ``traj`` needs ``t_s`` when ``from_s`` is above 0.
    dt_s : float
        Tick period [s].
    cutoff_hz : float
        Low-pass cut-off [Hz] (:data:`J_CUTOFF_HZ`); zero initial filter state, as the
        report starts from rest.
    from_s : float
        Average only the ticks at or after this time [s] (a scoring window that ends with
        the run). The filter still runs from the start, so the window's first ticks carry
        what came before it for about its time constant (0.16 s at 1 Hz).
    """
    b, a = _j_lowpass(cutoff_hz, 1.0 / dt_s)
    filtered = signal.lfilter(b, a, objective_series(traj, objective, passive=passive))
    if from_s > 0:
        filtered = filtered[np.asarray(traj["t_s"], float) >= from_s - 1e-9]
    return float(np.mean(filtered)) if filtered.size else float("nan")


@lru_cache(maxsize=8)
def _j_lowpass(cutoff_hz: float, fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    # Designing the filter costs more than filtering a run with it; a study has one rate.
    b, a = signal.butter(1, cutoff_hz, fs=fs_hz)
    b.flags.writeable = a.flags.writeable = False
    return b, a


def normalized(
    J: float, J_open: float, force_rms_N: float, ref_force_rms_N: float, power_W: float, ref_power_W: float
) -> dict[str, float]:
    """The report's normalized response, actuator and effectiveness (section 6).

    Parameters
    ----------
    J, J_open : float
        The algorithm's objective and that of the passive run at the same speed scored
        with the same outputs and weights.
    force_rms_N, ref_force_rms_N : float
        Actuator force RMS of the algorithm and of the reference LQR with R = 1 [N].
    power_W, ref_power_W : float
        Mean absolute actuator power of the algorithm and of the reference [W].

    Returns
    -------
    dict
        ``norm_response = 1 - J/J_open``; ``norm_actuator = force_rms / ref``;
        ``norm_actuator_power = power / ref``; ``norm_effectiveness = response /
        actuator`` (``nan`` where a denominator is zero, e.g. for the passive car).
    """

    def ratio(a: float, b: float) -> float:
        return a / b if b > 0 and math.isfinite(b) else float("nan")

    response = 1.0 - ratio(J, J_open)
    actuator = ratio(force_rms_N, ref_force_rms_N)
    return {
        "norm_response": response,
        "norm_actuator": actuator,
        "norm_actuator_power": ratio(power_W, ref_power_W),
        "norm_effectiveness": ratio(response, actuator) if actuator > 0 else float("nan"),
    }


def against_reference(
    metrics: Mapping[str, float], ref_metrics: Mapping[str, float] | None, *, passive: bool
) -> dict[str, float]:
    """A run's metrics with the entries that depend on its study's reference run.

    The same run (one store key) can belong to groups with different references (another
    reading profile's LQR): its own metrics are its own, while these are computed per group
    from the reference run's stored metrics, so a run shared that way is right in each.

    Parameters
    ----------
    metrics : mapping
        The run's metrics with its own ``J``, ``J_open``, ``J_sensor`` (its objective; for
        the passive car any value), ``rms_force_N`` and ``mean_abs_power_W``.
    ref_metrics : mapping or None
        The reference run's metrics (``None`` or empty: no reference, or it failed).
    passive : bool
        The run is the passive car: it has no objective of its own and is scored with the
        reference's, so its ``J = J_open = J_sensor`` is the reference's ``J_open`` (the
        passive run scored with the reference's outputs and weights, ``u = 0``).

    Returns
    -------
    dict
        ``metrics`` with ``J``, ``J_open``, ``J_sensor`` (passive car), ``ref_rms_force_N``,
        ``ref_mean_abs_power_W``, :func:`normalized`'s entries and ``norm_sensor_response``.
    """
    nan = float("nan")
    ref = ref_metrics or {}
    out = dict(metrics)
    ref_force, ref_power = ref.get("rms_force_N", nan), ref.get("mean_abs_power_W", nan)
    if passive:
        J = J_open = J_sensor = ref.get("J_open", nan)
    else:
        J, J_open, J_sensor = out["J"], out["J_open"], out["J_sensor"]
    out.update(J=J, J_open=J_open, ref_rms_force_N=ref_force, ref_mean_abs_power_W=ref_power)
    out.update(normalized(J, J_open, out["rms_force_N"], ref_force, out["mean_abs_power_W"], ref_power))
    out.update(J_sensor=J_sensor, norm_sensor_response=1.0 - J_sensor / J_open if J_open > 0 else nan)
    return out


def run_metrics(traj, spec) -> dict[str, float]:
    """Per-run metrics (SI units in the names).

    Returns
    -------
    dict
        Peak and RMS chassis acceleration, ISO 2631-1 Wk-weighted RMS and VDV,
        suspension working space (RMS and peak travel), dynamic tire load ratio
        ``rms(F_t - F_static) / F_static``, lift-off time and count (tire load <= 0),
        actuator RMS and peak force, mean absolute power and saturation time.
    """
    dt = spec.control_dt_s
    acc = traj["zdd_s_mps2"]
    travel = traj["susp_defl_m"]
    tire = traj["tire_force_N"]
    force = traj["force_N"]
    static = spec.vehicle.static_tire_load_N
    lim = spec.vehicle.actuator_limit_N
    lifted = traj["liftoff"] > 0.5 if "liftoff" in traj else tire <= 0.0
    return {
        "peak_z_s_m": float(np.max(np.abs(traj["z_s_m"]))),
        "peak_z_u_m": float(np.max(np.abs(traj["z_u_m"]))),
        "rms_zdd_s_mps2": rms(acc),
        "peak_zdd_s_mps2": float(np.max(np.abs(acc))),
        **iso2631(acc, dt),
        "rms_susp_travel_m": rms(travel),
        "peak_susp_travel_m": float(np.max(np.abs(travel))),
        "peak_tire_force_N": float(np.max(tire)),
        "dynamic_tire_load_ratio": rms(tire - static) / static,
        "liftoff_time_s": float(np.count_nonzero(lifted) * dt),
        "liftoff_count": float(count_events(lifted)),
        "rms_force_N": rms(force),
        "peak_force_N": float(np.max(np.abs(force))),
        "mean_abs_power_W": mean_abs_power_W(force, traj["zd_s_mps"] - traj["zd_u_mps"]),
        "saturation_time_s": float(np.count_nonzero(np.abs(traj["force_cmd_N"]) > lim) * dt),
    }
