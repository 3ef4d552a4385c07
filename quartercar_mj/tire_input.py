"""The curb input a tire passes on to the car, against the idealized step (report section 5.2).

Section 5.2 says the report's curb "was modeled as a step input to the tire" and that a
physical tire rolling over it "would effectively low-pass filter the curb input". The
input the car receives is read here as the **equivalent road height**

    z_eff(t) = z_u(t) + (F_t(t) - F_static) / k_u

the road that, through the idealized tire spring ``k_u`` (the report's, ``c_u = 0`` on both
presets), would give the same tire load ``F_t`` with the hub at ``z_u``. On the idealized
tire it is the road itself (the step); on the rigid contact wheel it is the height of the
wheel's rigid-circle envelope over the edge (plus the ring's small inertia); on the
radial-spring tire it is what its wrapped springs push with. While a wheel is in the air
(``F_t = 0``) it is the road that would just unload the idealized tire.

The filter is the transfer from the step to that input over the rise window (from the
run's start to :data:`RISE_WINDOW_AFTER_S` after the edge): both signals rise once by
the curb height ``h``, so their
differences sampled at the control rate have finite spectra and

    G(f) = |DFT(diff z_eff)(f)| / |DFT(diff z_step)(f)|

with ``z_step`` the road under the hub at the same ticks (its difference one sample of
``h``, so the denominator is ``h`` at every frequency). ``G(0)`` is the net rise over the
curb height; the corner is the lowest frequency at which ``G`` falls below -3 dB
(``1/sqrt(2)``), searched up to the control rate's Nyquist frequency (the band a run's
trajectory resolves). Geometry predicts it: a rigid wheel of radius ``R`` climbs a step of
height ``h`` along a circular arc of length ``L = sqrt(2 R h - h^2)``, which it covers in
``L / v`` at speed ``v`` (docs/decisions.md#curb-input-through-the-tire).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .roads import CurbRoad

# The window the transfer is computed over ends this long after the hub passes the edge [s]:
# the wheel's settling on the curb top (the wheel-hop period is 0.08-0.09 s) inside the level
# stretch at every speed up to 40 m/s (the drop comes 50 m / v = 1.25 s after the rise). It
# starts at the run's start, on flat road at rest: a tire touches the edge before its hub
# passes it (the rigid wheel L / v earlier, the enveloping tire earlier still).
RISE_WINDOW_AFTER_S = 1.0
# Frequency points of the zero-padded DFT (the content's resolution stays 1 / window).
N_FFT = 8192
# -3 dB.
CORNER_GAIN = 1.0 / math.sqrt(2.0)
# A low-pass filter attenuates from an octave above its corner on: there a first-order one is
# at -7 dB, and one of any order below -3 dB; the gain above is read from here on.
ROLL_OFF_FACTOR = 2.0


def effective_road_m(traj: Any, vehicle: Any) -> np.ndarray:
    """Equivalent road height the tire passes on [m], shape (n,): ``z_u + (F_t - F_static) / k_u``.

    Parameters
    ----------
    traj : Trajectory or mapping
        With columns ``z_u_m`` [m] and ``tire_force_N`` [N], at the control ticks.
    vehicle : Vehicle
        Its ``k_u_Npm`` [N/m] and ``static_tire_load_N`` [N].
    """
    return np.asarray(traj["z_u_m"], float) + (
        np.asarray(traj["tire_force_N"], float) - vehicle.static_tire_load_N
    ) / float(vehicle.k_u_Npm)


def input_gain(
    t_s: np.ndarray, z_eff_m: np.ndarray, z_step_m: np.ndarray, t_rise_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Gain of the effective input over the step, ``G(f)``, over the rise window.

    Parameters
    ----------
    t_s : ndarray, shape (n,)
        Tick times [s], uniformly spaced.
    z_eff_m, z_step_m : ndarray, shape (n,)
        Effective input (:func:`effective_road_m`) and the road under the hub [m].
    t_rise_s : float
        When the hub passes the curb's edge [s].

    Returns
    -------
    f_Hz : ndarray, shape (N_FFT // 2 + 1,)
        Frequencies from 0 to the sampling's Nyquist frequency [Hz].
    gain : ndarray, same shape
        ``G(f)`` [-]; NaN where the window holds no rise of the step.
    """
    t = np.asarray(t_s, float)
    dt = float(t[1] - t[0])
    sel = t <= t_rise_s + RISE_WINDOW_AFTER_S
    f = np.fft.rfftfreq(N_FFT, dt)
    if np.count_nonzero(sel) < 3:
        return f, np.full(f.shape, math.nan)
    num = np.abs(np.fft.rfft(np.diff(np.asarray(z_eff_m, float)[sel]), N_FFT))
    den = np.abs(np.fft.rfft(np.diff(np.asarray(z_step_m, float)[sel]), N_FFT))
    with np.errstate(invalid="ignore", divide="ignore"):
        gain = np.where(den > 0.0, num / den, math.nan)
    return f, gain


def corner_Hz(f_Hz: np.ndarray, gain: np.ndarray) -> float:
    """Lowest frequency [Hz] at which ``gain`` falls below -3 dB, interpolated between the
    points around the crossing; NaN if it stays above up to the last frequency."""
    below = np.flatnonzero(np.asarray(gain) < CORNER_GAIN)
    if below.size == 0 or below[0] == 0:
        return math.nan if below.size == 0 else float(f_Hz[0])
    i = int(below[0])
    g0, g1 = float(gain[i - 1]), float(gain[i])
    return float(f_Hz[i - 1] + (g0 - CORNER_GAIN) / (g0 - g1) * (f_Hz[i] - f_Hz[i - 1]))


def rise_length_m(radius_m: float, height_m: float) -> float:
    """Arc length's horizontal extent ``L = sqrt(2 R h - h^2)`` [m] over which a rigid wheel
    of radius ``R`` climbs a sharp step of height ``h`` (``h < R``; plain geometry)."""
    return math.sqrt(2.0 * radius_m * height_m - height_m * height_m)


def input_history(traj: Any, vehicle: Any, road: CurbRoad, speed_mps: float) -> dict[str, np.ndarray]:
    """What the figure of the curb input draws for one run, over the rise window.

    Parameters
    ----------
    traj : Trajectory or mapping
        Columns ``t_s``, ``z_u_m``, ``tire_force_N``, ``road_m``.
    vehicle : Vehicle
    road : CurbRoad
    speed_mps : float
        Forward speed [m/s].

    Returns
    -------
    dict
        ``t_rel_s`` (time from the hub passing the edge [s]), ``z_eff_m`` and ``z_step_m``
        [m] over the window, ``f_Hz`` and ``gain`` (:func:`input_gain`), and ``touch_s``,
        the time from the edge at which a rigid wheel first touches it, ``-L / v`` [s].
    """
    t = np.asarray(traj["t_s"], float)
    t_rise = road.rise_at_m / speed_mps
    z_eff = effective_road_m(traj, vehicle)
    z_step = np.asarray(traj["road_m"], float)
    f, gain = input_gain(t, z_eff, z_step, t_rise)
    sel = t <= t_rise + RISE_WINDOW_AFTER_S
    h = abs(road.height_step_m)
    length = rise_length_m(vehicle.wheel_radius_m, h) if h < vehicle.wheel_radius_m else math.nan
    return {
        "t_rel_s": t[sel] - t_rise,
        "z_eff_m": z_eff[sel],
        "z_step_m": z_step[sel],
        "f_Hz": f,
        "gain": gain,
        "touch_s": np.array(-length / speed_mps),
    }


def curb_input_metrics(result: Any) -> dict[str, float]:
    """The curb input's filter of one run (empty off a curb).

    Returns
    -------
    dict
        ``curb_input_gain0`` (``G(0)``, the net rise over the curb height: the pass band),
        ``curb_input_corner_Hz`` (-3 dB, :func:`corner_Hz`; NaN: none below the Nyquist
        frequency), ``curb_input_max_above_corner`` (the largest gain above the corner),
        ``curb_input_nyquist_Hz``, ``curb_rise_length_m`` (:func:`rise_length_m` of the
        wheel's radius), and what the car feels of it in the same window: the peak chassis
        acceleration ``curb_rise_peak_zdd_s_mps2`` [m/s^2] and tire load
        ``curb_rise_peak_tire_force_N`` [N] (the drop, later, left out).
    """
    spec = result.spec
    road = spec.road.build(spec.seed)
    if not isinstance(road, CurbRoad) or road.height_step_m == 0.0:
        return {}
    traj = result.trajectory
    veh = spec.vehicle
    t_rise = road.rise_at_m / spec.speed_mps
    t = traj["t_s"]
    if t_rise + RISE_WINDOW_AFTER_S > t[-1]:
        return {}
    f, gain = input_gain(t, effective_road_m(traj, veh), traj["road_m"], t_rise)
    fc = corner_Hz(f, gain)
    above = gain[f >= ROLL_OFF_FACTOR * fc] if math.isfinite(fc) else np.zeros(0)
    h = abs(road.height_step_m)
    window = t <= t_rise + RISE_WINDOW_AFTER_S
    return {
        "curb_rise_peak_zdd_s_mps2": float(np.max(np.abs(traj["zdd_s_mps2"][window]))),
        "curb_rise_peak_tire_force_N": float(np.max(traj["tire_force_N"][window])),
        "curb_input_gain0": float(gain[0]),
        "curb_input_corner_Hz": fc,
        "curb_input_max_above_octave": float(np.max(above)) if above.size else math.nan,
        "curb_input_max_below_corner": float(np.max(gain[f < fc])) if math.isfinite(fc) else float(np.max(gain)),
        "curb_input_nyquist_Hz": float(f[-1]),
        "curb_rise_length_m": rise_length_m(veh.wheel_radius_m, h) if h < veh.wheel_radius_m else math.nan,
    }


__all__ = [
    "RISE_WINDOW_AFTER_S",
    "CORNER_GAIN",
    "ROLL_OFF_FACTOR",
    "effective_road_m",
    "input_gain",
    "corner_Hz",
    "rise_length_m",
    "curb_input_metrics",
    "input_history",
]
