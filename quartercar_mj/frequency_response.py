"""Closed-loop transmissibility from road height, analytic and measured.

Outputs (:data:`OUTPUTS`), each per metre of road height: ``chassis_acc`` [s^-2], the
same ISO 2631-1 Wk-weighted ``chassis_acc_wk`` [s^-2], ``susp_travel`` ``z_s - z_u``
[m/m] and ``tire_load``, the dynamic tire load ``k_u (z_r - z_u) + c_u (zd_r - zd_u)``
(compression positive) [N/m].

*Analytic* (:func:`analytic`): the vehicle's continuous model (:mod:`quartercar_mj.linear`)
discretized at the control period with a zero-order hold on the force (``control.c2d``),
the road entering each tick as the exact integral of the continuous sine road over it
(``(jwI - A)^-1 (e^{jw dt} I - A_d) B_r [1, jw]``: the road is not held, as in the
MuJoCo loop), and the controller's :class:`~quartercar_mj.controllers.LinearLaw` closed
in discrete time on the observation the loop gives it (the accelerometer under
``u_{k-1}``, the road rate a backward difference, the preview ``z_r(k+1..k+N)``). The
preview is a delay chain: the road the law previews reaches the tire ``N`` ticks later,
so in steady state the previewed height ``i`` ticks ahead is the present height times
``e^{jw i dt}``. The steady state at each frequency is one 5 x 5 complex linear solve
for the sampled state and force phasors; the outputs are the *continuous-time
fundamentals* (the force's fundamental is its staircase's, ``U (1 - e^{-jw dt})/(jw dt)``),
so the invariant points hold exactly (Hrovat 1997).

*Measured* (:func:`measured`): a stepped sine through the ordinary loop
(:func:`quartercar_mj.sim.simulate`, sine road of wavelength ``v / f``): after a settling
time, a least-squares fit of ``a cos + b sin + c`` to the tick samples of chassis height
(acceleration ``-w^2`` times it), suspension travel and tire load; Wk applied at the
frequency. The largest command is compared with the actuator limit (``saturated``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .controllers import Controller, LinearLaw
from .controllers.weights import serial_blas
from .errors import InputError
from .linear import discrete, matrices
from .metrics import wk_analog
from .params import Vehicle

OUTPUTS: tuple[str, ...] = ("chassis_acc", "chassis_acc_wk", "susp_travel", "tire_load")
# A measured sine needs at least this many control ticks per period.
MIN_TICKS_PER_PERIOD = 4


def invariant_points(veh: Vehicle) -> dict[str, float]:
    """Hrovat's invariant points (no tire damping): frequencies [Hz] and values.

    ``f1 = sqrt(k_t/m_u)/(2 pi)``: chassis acceleration ``k_t/m_s`` per metre;
    ``f2 = sqrt(k_t/(m_s+m_u))/(2 pi)``: suspension travel ``(m_s+m_u)/m_s`` per metre.
    """
    ms, mu, kt = veh.sprung_mass_kg, veh.unsprung_mass_kg, veh.k_u_Npm
    return {
        "f1_Hz": math.sqrt(kt / mu) / (2 * math.pi),
        "acc_at_f1": kt / ms,
        "f2_Hz": math.sqrt(kt / (ms + mu)) / (2 * math.pi),
        "travel_at_f2": (ms + mu) / ms,
    }


def wk_response(freq_Hz: np.ndarray) -> np.ndarray:
    """ISO 2631-1 Wk at ``freq_Hz`` (complex)."""
    b, a = wk_analog()
    s = 2j * np.pi * np.asarray(freq_Hz, float)
    return np.polyval(b, s) / np.polyval(a, s)


def check_frequencies(freq_Hz, control_dt_s: float, *, measured: bool) -> np.ndarray:
    """The frequencies as an array, or :class:`InputError` where the step does not resolve them.

    Analytic: ``0 < f <= 1/(2 dt)`` (Nyquist); measured: ``f <= 1/(MIN_TICKS_PER_PERIOD dt)``.
    """
    f = np.asarray(freq_Hz, float)
    limit = 1.0 / ((MIN_TICKS_PER_PERIOD if measured else 2) * control_dt_s)
    if f.size == 0 or not np.isfinite(f).all() or (f <= 0).any():
        raise InputError("frequencies must be finite numbers > 0")
    if (f > limit * (1 + 1e-12)).any():
        what = f"{MIN_TICKS_PER_PERIOD} ticks a period" if measured else "the Nyquist frequency"
        raise InputError(
            f"frequency {f.max():g} Hz is beyond what the {control_dt_s:g} s control step resolves "
            f"({what}: at most {limit:g} Hz)"
        )
    return f


def law_of(ctrl: Controller) -> LinearLaw:
    """The controller's linear law, or :class:`InputError` if it has none."""
    law = ctrl.linear_law()
    if law is None:
        raise InputError(
            f"controller {ctrl.name!r} has no linear law (LinearLaw) for an analytic response; use --source measured"
        )
    return law


@dataclass(frozen=True)
class Response:
    """Complex transmissibility per output, shape (n_freq,) each, at ``freq_Hz``."""

    freq_Hz: np.ndarray
    values: dict[str, np.ndarray]
    force: np.ndarray  # sampled force phasor per metre [N/m]


def analytic(veh: Vehicle, law: LinearLaw, control_dt_s: float, freq_Hz) -> Response:
    """Closed-loop transmissibility of ``law`` on ``veh`` (module docstring)."""
    f = check_frequencies(freq_Hz, control_dt_s, measured=False)
    with serial_blas():  # small dense solves: a BLAS thread pool only contends (controllers.weights)
        return _analytic(veh, law, control_dt_s, f)


def _analytic(veh: Vehicle, law: LinearLaw, control_dt_s: float, f: np.ndarray) -> Response:
    # Every frequency at once: stacked (n_freq, ., .) solves, each the 5 x 5 and 4 x 4 of the
    # module docstring.
    a, b, _c, _d = matrices(veh)
    dsys = discrete(veh, control_dt_s)
    ad, bd = np.asarray(dsys.A), np.asarray(dsys.B)[:, 0]
    bf, br = b[:, 0], b[:, 1:]
    ms, ku, cu, dt = veh.sprung_mass_kg, veh.k_u_Npm, veh.c_u_Nspm, control_dt_s
    eye = np.eye(4)
    w = 2 * np.pi * f
    z = np.exp(1j * w * dt)
    n = f.size
    road = np.stack([np.ones(n), 1j * w], axis=1)  # (n, 2): height and rate phasors
    s_minus_a = 1j * w[:, None, None] * eye - a
    g_r = np.linalg.solve(s_minus_a, ((z[:, None, None] * eye - ad) @ (road @ br.T)[:, :, None]))[:, :, 0]
    # Observation phasor o = Mx X + mu U + o_r (OBSERVED order).
    mx = np.zeros((7, 4), complex)
    mx[0, 0] = mx[1, 1] = mx[3, 2] = mx[4, 3] = 1.0
    mx[2] = a[1]
    mu = np.zeros((n, 7), complex)
    mu[:, 2] = 1.0 / (ms * z)
    o_r = np.zeros((n, 7), complex)
    o_r[:, 5] = 1.0
    o_r[:, 6] = (1.0 - 1.0 / z) / dt
    zc = z[:, None]
    taps = 0
    for j in range(law.taps.shape[0]):
        taps = taps + law.taps[j] * zc ** (-j)
    tz = law.feedforward_taps.astype(complex) + taps
    fz = 0
    for j in range(law.force_taps.size):
        fz = fz + law.force_taps[j] * z ** (-1 - j)
    pz = 0
    for j in range(law.preview.size):
        pz = pz + law.preview[j] * z ** (j + 1)
    m = np.zeros((n, 5, 5), complex)
    rhs = np.zeros((n, 5), complex)
    m[:, :4, :4] = z[:, None, None] * eye - ad
    m[:, :4, 4] = -bd
    rhs[:, :4] = g_r
    m[:, 4, :4] = -(tz @ mx)
    m[:, 4, 4] = 1.0 - fz - np.sum(tz * mu, axis=1)
    rhs[:, 4] = np.sum(tz * o_r, axis=1) + pz
    u = np.linalg.solve(m, rhs[:, :, None])[:, 4, 0]
    u_f = u * (1.0 - 1.0 / z) / (1j * w * dt)
    xc = np.linalg.solve(s_minus_a, (u_f[:, None] * bf + road @ br.T)[:, :, None])[:, :, 0]
    acc = xc @ a[1] + u_f / ms
    out = {
        "chassis_acc": acc,
        "chassis_acc_wk": acc * wk_response(f),
        "susp_travel": xc[:, 0] - xc[:, 2],
        "tire_load": ku * (1.0 - xc[:, 2]) + cu * (1j * w - xc[:, 3]),
    }
    force = u
    return Response(f, out, force)


@dataclass(frozen=True)
class Measured:
    """One stepped-sine point: the transmissibilities and whether the force saturated."""

    freq_Hz: float
    values: dict[str, complex]
    peak_command_N: float
    force_limit_N: float

    @property
    def saturated(self) -> bool:
        return self.peak_command_N > self.force_limit_N


def fit_phasor(t_s: np.ndarray, y: np.ndarray, freq_Hz: float) -> complex:
    """Least-squares ``Y`` with ``y ~ Re(Y e^{jwt}) + c``."""
    w = 2 * np.pi * freq_Hz
    basis = np.column_stack([np.cos(w * t_s), np.sin(w * t_s), np.ones_like(t_s)])
    (ca, sb, _), *_ = np.linalg.lstsq(basis, y, rcond=None)
    return complex(ca, -sb)


def measured(
    spec_base,
    freq_Hz: float,
    *,
    controller: Controller | None = None,
    amplitude_m: float = 1e-3,
    settle_s: float = 4.0,
    fit_s: float = 1.0,
) -> Measured:
    """Stepped-sine point at ``freq_Hz`` through :func:`~quartercar_mj.sim.simulate`.

    ``spec_base`` is a :class:`~quartercar_mj.spec.RunSpec` whose road, duration and
    physics step are replaced: sine road of wavelength ``speed / f``, ``settle_s`` plus a
    whole number of periods of at least ``fit_s`` fitted.
    """
    import dataclasses

    from .sim import simulate
    from .spec import RoadSpec

    f = float(check_frequencies([freq_Hz], spec_base.control_dt_s, measured=True)[0])
    periods = max(1, math.ceil(fit_s * f))
    fit_len = periods / f
    spec = dataclasses.replace(
        spec_base,
        road=RoadSpec(kind="sine", sine_wavelength_m=spec_base.speed_mps / f, sine_amplitude_m=amplitude_m),
        duration_s=settle_s + fit_len,
        physics_dt_s=None,
    )
    res = simulate(spec, controller=controller)
    tr = res.trajectory
    t = tr["t_s"]
    keep = t >= settle_s - 1e-9
    tk = t[keep]
    road_phasor = -1j * amplitude_m  # A sin(wt) = Re(-jA e^{jwt})
    w = 2 * np.pi * f
    zs = fit_phasor(tk, tr["z_s_m"][keep], f) / road_phasor
    acc = -(w**2) * zs
    vals = {
        "chassis_acc": acc,
        "chassis_acc_wk": acc * complex(wk_response(np.array([f]))[0]),
        "susp_travel": fit_phasor(tk, tr["susp_defl_m"][keep], f) / road_phasor,
        "tire_load": fit_phasor(tk, tr["tire_force_N"][keep], f) / road_phasor,
    }
    peak = float(np.max(np.abs(tr["force_cmd_N"])))
    return Measured(f, vals, peak, spec.vehicle.actuator_limit_N)


def magnitude_phase(h: complex | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Magnitude and phase [deg, in (-180, 180]] of a transmissibility."""
    h = np.asarray(h, complex)
    return np.abs(h), np.degrees(np.angle(h))


def controller_for(spec) -> Controller:
    """The spec's controller, identified first when it asks for an identification run
    (a GPC's law is linear once identified), on the idealized car as a run would."""
    from .identification import run_identification
    from .plants.ideal import build_ideal
    from .registry import make_controller

    ctrl = make_controller(spec.controller, spec.vehicle, spec.control_dt_s)
    req = ctrl.identification_request
    if req is not None:
        run_identification(spec, build_ideal(spec.vehicle, spec.physics_dt_s), ctrl, req)
    return ctrl


ROW_FIELDS: tuple[str, ...] = ("controller", "output", "frequency_Hz", "magnitude", "phase_deg", "source")


def table(
    spec_base,
    analytic_Hz,
    measured_Hz,
    *,
    amplitude_m: float = 1e-3,
    settle_s: float = 8.0,
) -> tuple[list[dict], list[Measured], Controller]:
    """Rows (:data:`ROW_FIELDS`) of one controller's transmissibility from both sources.

    ``analytic_Hz`` or ``measured_Hz`` empty: that source left out. Checks every frequency
    and the law's linearity before any run.
    """
    dt = spec_base.control_dt_s
    fa = check_frequencies(analytic_Hz, dt, measured=False) if len(analytic_Hz) else np.zeros(0)
    fm = check_frequencies(measured_Hz, dt, measured=True) if len(measured_Hz) else np.zeros(0)
    ctrl = controller_for(spec_base)
    name = spec_base.controller.name
    rows: list[dict] = []
    if fa.size:
        resp = analytic(spec_base.vehicle, law_of(ctrl), dt, fa)
        for out in OUTPUTS:
            mag, ph = magnitude_phase(resp.values[out])
            rows += [
                dict(zip(ROW_FIELDS, (name, out, float(f), float(m), float(p), "analytic"), strict=True))
                for f, m, p in zip(fa, mag, ph, strict=True)
            ]
    points = [measured(spec_base, float(f), controller=ctrl, amplitude_m=amplitude_m, settle_s=settle_s) for f in fm]
    for pt in points:
        for out in OUTPUTS:
            mag, ph = magnitude_phase(pt.values[out])
            rows.append(dict(zip(ROW_FIELDS, (name, out, pt.freq_Hz, float(mag), float(ph), "measured"), strict=True)))
    return rows, points, ctrl


def agreement(veh: Vehicle, ctrl: Controller, control_dt_s: float, point: Measured) -> tuple[float, float]:
    """Largest relative magnitude deviation and phase deviation [deg] of a measured point
    from the analytic response, over :data:`OUTPUTS`."""
    resp = analytic(veh, law_of(ctrl), control_dt_s, [point.freq_Hz])
    ratios = [point.values[k] / resp.values[k][0] for k in OUTPUTS]
    return max(abs(abs(r) - 1) for r in ratios), max(abs(math.degrees(np.angle(r))) for r in ratios)
