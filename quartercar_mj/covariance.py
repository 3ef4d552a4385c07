"""RMS responses to ISO 8608 random roads by covariance, and by Monte Carlo.

Road model (velocity-input white noise with a low-frequency cut; ISO 8608 above it): in
distance ``dz_r/dx = -2 pi n1 z_r + white``, so in time at speed ``v``
``zd_r = -alpha z_r + w`` with ``alpha = 2 pi n1 v`` and ``w`` white of intensity
``W = 2 pi^2 n0^2 G_d(n0) v`` [m^2/s^3] (``E[w(t) w(s)] = W delta(t - s)``). Its one-sided
displacement PSD is ``G_d(n) = G_d(n0) n0^2 / (n^2 + n1^2)``: ISO 8608's
``G_d(n0) (n/n0)^-2`` for ``n >> n1`` (``n0 = 0.1``, ``n1 = 0.011`` cycles/m, the ISO
band's lower edge; class values the geometric means, :data:`~quartercar_mj.roads.ISO8608_CLASS_GD_M3`).

Covariance (:func:`rms_by_covariance`): the continuous quarter car, the road state and the
ISO 2631-1 Wk filter (an 8-state realization of :func:`~quartercar_mj.metrics.wk_analog`
driven by the continuous chassis acceleration) discretized at the control period (zero-order
hold on the force; the noise's covariance over a tick by Van Loan's method); the
controller's :class:`~quartercar_mj.controllers.LinearLaw` closed in discrete time on the
observation the loop gives it, its lags carried as states; a preview of ``N`` ticks is a
delay chain of the ``N`` future road samples (the plant's noise over a tick conditioned on
the road sample it ends at, so the chain is exact). The stationary covariance solves the
discrete Lyapunov equation ``P = Phi P Phi' + Q``; each RMS is ``sqrt(c P c')`` of the tick
samples (the accelerometer under ``u_{k-1}``, as the loop records it).

Monte Carlo (:func:`rms_by_monte_carlo`): MuJoCo runs through :func:`~quartercar_mj.sim.simulate`
on roads drawn from the same model (the Ornstein-Uhlenbeck profile sampled exactly every
``dx``, linear between samples, written as a CSV road), one seed a run; RMS over the run
after a settling time; the 95 % interval from the spread of the runs' mean squares
(Student t).
"""

from __future__ import annotations

import functools
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import linalg, signal, stats

from .controllers import LinearLaw
from .controllers.weights import serial_blas
from .errors import InputError
from .linear import matrices
from .metrics import wk_sections
from .params import Vehicle
from .roads import ISO8608_BAND_CPM, ISO8608_CLASS_GD_M3, ISO8608_N0_CPM

QUANTITIES: tuple[str, ...] = ("chassis_acc", "chassis_acc_wk", "susp_travel", "tire_load")
N1_CPM = ISO8608_BAND_CPM[0]


@dataclass(frozen=True)
class RoadModel:
    """The white-noise road of one ISO 8608 class at one speed (module docstring)."""

    iso_class: str
    speed_mps: float

    def __post_init__(self) -> None:
        if self.iso_class not in ISO8608_CLASS_GD_M3:
            raise InputError(f"unknown ISO 8608 class {self.iso_class!r}; choose from A-H")
        if not (isinstance(self.speed_mps, (int, float)) and math.isfinite(self.speed_mps) and self.speed_mps > 0):
            raise InputError(f"speed {self.speed_mps!r} must be a finite number > 0")

    @property
    def gd_n0_m3(self) -> float:
        return ISO8608_CLASS_GD_M3[self.iso_class]

    @property
    def alpha_per_s(self) -> float:
        return 2 * math.pi * N1_CPM * self.speed_mps

    @property
    def intensity(self) -> float:
        """``W`` [m^2/s^3]: the road velocity's two-sided PSD per rad/s times 2 pi."""
        return 2 * math.pi**2 * ISO8608_N0_CPM**2 * self.gd_n0_m3 * self.speed_mps

    @property
    def height_rms_m(self) -> float:
        return math.sqrt(self.intensity / (2 * self.alpha_per_s))


@functools.cache
def _wk_ss() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Wk as ``(A, b, c)`` (strictly proper): its four second-order sections in series,
    each section's companion form scaled to unit steady gain, which keeps the states of
    comparable size (one companion form of the whole filter spans 12 decades).

    Built once (a constant; read-only arrays)."""
    sos = wk_sections()
    a = np.zeros((0, 0))
    b = np.zeros(0)
    c = np.zeros(0)
    d = 1.0
    for num, den in sos:
        sa, sb, sc, sd = signal.tf2ss(num, den)
        sb, sc = sb[:, 0], sc[0]
        wn2 = -sa[0, 1]  # monic denominator s^2 + a1 s + wn^2: states ~ s X and X
        t = np.diag([math.sqrt(wn2), wn2])
        sa2, sb2, sc2 = t @ sa @ np.linalg.inv(t), t @ sb, sc @ np.linalg.inv(t)
        n_old = a.shape[0]
        na = np.zeros((n_old + 2, n_old + 2))
        na[:n_old, :n_old] = a
        na[n_old:, n_old:] = sa2
        na[n_old:, :n_old] = np.outer(sb2, c)
        b = np.r_[b * 1.0, sb2 * d]
        c = np.r_[float(sd[0, 0]) * c, sc2]
        d = d * float(sd[0, 0])
        a = na
    if abs(d) > 0:
        raise AssertionError("Wk is strictly proper")
    for arr in (a, b, c):
        arr.flags.writeable = False
    return a, b, c


def _discretize(ac: np.ndarray, bu: np.ndarray, ew: np.ndarray, w: float, dt: float):
    n = ac.shape[0]
    m = np.zeros((n + 1, n + 1))
    m[:n, :n], m[:n, n] = ac, bu
    em = linalg.expm(m * dt)
    phi, gam = em[:n, :n], em[:n, n]
    vl = np.zeros((2 * n, 2 * n))
    vl[:n, :n] = -ac
    vl[:n, n:] = w * np.outer(ew, ew)
    vl[n:, n:] = ac.T
    ev = linalg.expm(vl * dt)
    q = ev[n:, n:].T @ ev[:n, n:]
    return phi, gam, 0.5 * (q + q.T)


def rms_by_covariance(veh: Vehicle, law: LinearLaw, control_dt_s: float, road: RoadModel) -> dict[str, float]:
    """Stationary RMS of the tick samples of :data:`QUANTITIES` (module docstring).

    The dynamic tire load with tire damping ``c_u > 0`` has unbounded variance under a white
    road velocity: its RMS is then ``nan``.
    """
    with serial_blas():  # small dense matrices: a BLAS thread pool only contends (controllers.weights)
        return _rms_by_covariance(veh, law, control_dt_s, road)


def _rms_by_covariance(veh: Vehicle, law: LinearLaw, control_dt_s: float, road: RoadModel) -> dict[str, float]:
    a, b, _c, _d = matrices(veh)
    ms, ku, cu, dt = veh.sprung_mass_kg, veh.k_u_Npm, veh.c_u_Nspm, control_dt_s
    aw, bw, cw = _wk_ss()
    nw = aw.shape[0]
    # Continuous augmented state [x (4), r, wk (nw)].
    n = 5 + nw
    ac = np.zeros((n, n))
    alpha = road.alpha_per_s
    ac[:4, :4] = a
    ac[:4, 4] = b[:, 1] - alpha * b[:, 2]
    ac[4, 4] = -alpha
    ac[5:, :4] = np.outer(bw, a[1])
    ac[5:, 5:] = aw
    bu = np.zeros(n)
    bu[:4] = b[:, 0]
    bu[5:] = bw / ms
    ew = np.zeros(n)
    ew[:4] = b[:, 2]
    ew[4] = 1.0
    phi_c, gam_c, q_c = _discretize(ac, bu, ew, road.intensity, dt)

    lag = law.taps.shape[0]
    n_prev = law.preview.size
    mu = max(law.force_taps.size, lag)
    # Discrete state S = [y_k (x, wk), r_{k-lag}..r_{k+N}, u_{k-1}..u_{k-mu}, x_{k-1}..x_{k-lag+1}]:
    # the law's lags read the plant's past states only, so the Wk filter's are not carried.
    ny = 4 + nw
    r_off = -lag
    n_r = lag + n_prev + 1
    i_r0 = ny
    i_u = i_r0 + n_r
    i_yl = i_u + mu
    ns = i_yl + 4 * (lag - 1)

    def y_idx(j: int) -> np.ndarray:  # y_{k-j}; x_{k-j} only for j >= 1
        return np.arange(ny) if j == 0 else i_yl + 4 * (j - 1) + np.arange(4)

    def r_idx(offset: int) -> int:  # r_{k+offset}
        return i_r0 + offset - r_off

    def u_idx(j: int) -> int:  # u_{k-j}, j >= 1
        return i_u + j - 1

    def obs_rows(j: int) -> np.ndarray:
        rows = np.zeros((7, ns))
        yi = y_idx(j)
        rows[0, yi[0]] = rows[1, yi[1]] = rows[3, yi[2]] = rows[4, yi[3]] = 1.0
        rows[2, yi[:4]] = a[1]
        rows[2, u_idx(j + 1)] += 1.0 / ms
        rows[5, r_idx(-j)] = 1.0
        rows[6, r_idx(-j)] += 1.0 / dt
        rows[6, r_idx(-j - 1)] -= 1.0 / dt
        return rows

    k_row = law.feedforward_taps @ obs_rows(0)
    for j in range(lag):
        k_row = k_row + law.taps[j] @ obs_rows(j)
    for j in range(law.force_taps.size):
        k_row[u_idx(j + 1)] += law.force_taps[j]
    for i in range(n_prev):
        k_row[r_idx(i + 1)] += law.preview[i]

    # The plant's noise over a tick split into its part along the road's innovation nu
    # (r_{k+1} = phi_r r_k + nu) and the independent rest eps.
    ir = 4
    yc = np.r_[0:4, 5:n]
    q_rr = q_c[ir, ir]
    g = q_c[yc, ir] / q_rr
    q_eps = q_c[np.ix_(yc, yc)] - np.outer(g, g) * q_rr
    phi_r = phi_c[ir, ir]

    phi = np.zeros((ns, ns))
    yk = y_idx(0)
    phi[np.ix_(yk, yk)] = phi_c[np.ix_(yc, yc)]
    phi[yk, r_idx(0)] += phi_c[yc, ir]
    phi[yk] += np.outer(gam_c[yc], k_row)
    # Road: shift the chain; the newest sample r_{k+N+1} = phi_r r_{k+N} + nu.
    for off in range(r_off, n_prev):
        phi[r_idx(off), r_idx(off + 1)] = 1.0
    new_r = r_idx(n_prev)
    phi[new_r, new_r] = phi_r
    if n_prev:
        # nu of this tick is r_{k+1} - phi_r r_k, already in the chain.
        phi[yk, r_idx(1)] += g
        phi[yk, r_idx(0)] -= g * phi_r
    phi[u_idx(1)] = k_row
    for j in range(2, mu + 1):
        phi[u_idx(j), u_idx(j - 1)] = 1.0
    for j in range(1, lag):
        phi[np.ix_(y_idx(j), y_idx(j - 1)[:4])] = np.eye(4)
    # Noise: [eps (ny), nu].
    gam_n = np.zeros((ns, ny + 1))
    gam_n[yk, :ny] = np.eye(ny)
    gam_n[new_r, ny] = 1.0
    if not n_prev:
        gam_n[yk, ny] = g
    qn = np.zeros((ny + 1, ny + 1))
    qn[:ny, :ny] = q_eps
    qn[ny, ny] = q_rr
    rho = float(np.max(np.abs(np.linalg.eigvals(phi))))
    if rho >= 1.0:
        raise InputError(f"the closed loop is not stable (spectral radius {rho:.6f}); no stationary covariance")
    p = stationary_covariance(phi, gam_n @ qn @ gam_n.T)

    def rms(row: np.ndarray) -> float:
        return math.sqrt(max(float(row @ p @ row), 0.0))

    acc = obs_rows(0)[2]
    wk = np.zeros(ns)
    wk[yk[4:]] = cw
    travel = np.zeros(ns)
    travel[yk[0]], travel[yk[2]] = 1.0, -1.0
    tire = np.zeros(ns)
    tire[r_idx(0)], tire[yk[2]] = ku, -ku
    return {
        "chassis_acc": rms(acc),
        "chassis_acc_wk": rms(wk),
        "susp_travel": rms(travel),
        "tire_load": rms(tire) if cu == 0 else float("nan"),
    }


def stationary_covariance(phi: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``P = Phi P Phi' + Q`` for a stable ``Phi`` by doubling (Smith 1968):
    ``P_{2k} = P_k + Phi^k P_k Phi^k'``, ``Phi^{2k} = (Phi^k)^2``.

    Every term added is positive semidefinite, so nothing cancels.
    ``scipy.linalg.solve_discrete_lyapunov`` (its bilinear method beyond 10 states) maps
    the loop to continuous time through ``(Phi + I)^-1``, and loses the answer when the
    closed loop has a pole near ``z = -1``, as the GPC laws do (force taps of alternating
    sign). Measured on the light vehicle's implicit GPC, class A at 15 m/s: relative
    residual ``|P - Phi P Phi' - Q| / |Q|`` 4.9 by the bilinear method, 4.7e-7 here; passive,
    LQR and LQR with preview agree with it within 1e-10 in every RMS. Stops when an
    increment is below 1e-16 of ``P`` (at most 64 doublings: ``2^64`` ticks).

    Parameters
    ----------
    phi : ndarray, shape (n, n)
        Spectral radius below 1.
    q : ndarray, shape (n, n)
        Symmetric positive semidefinite.

    Returns
    -------
    ndarray, shape (n, n)
    """
    p = np.array(q, float)
    ak = np.array(phi, float)
    for _ in range(64):
        inc = ak @ p @ ak.T
        p = p + inc
        if np.max(np.abs(inc)) <= 1e-16 * np.max(np.abs(p)):
            break
        ak = ak @ ak
    return 0.5 * (p + p.T)


def road_profile(road: RoadModel, seed: int, length_m: float, dx_m: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """A profile of the road model: the Ornstein-Uhlenbeck process sampled exactly every ``dx_m``,
    starting from its stationary distribution; ``(distance_m, height_m)``."""
    n = int(math.ceil(length_m / dx_m)) + 1
    beta = 2 * math.pi * N1_CPM  # per metre
    decay = math.exp(-beta * dx_m)
    sigma = road.height_rms_m
    rng = np.random.default_rng(seed)
    e = rng.standard_normal(n) * sigma * math.sqrt(1 - decay**2)
    e[0] = rng.standard_normal() * sigma
    z = signal.lfilter([1.0], [1.0, -decay], e)
    return np.arange(n) * dx_m, z


def write_road_csv(road: RoadModel, seed: int, length_m: float, path: str | Path) -> Path:
    """:func:`road_profile` of ``seed`` over ``length_m`` [m] as a CSV road (``distance_m,height_m``),
    the same bytes for the same arguments."""
    x, z = road_profile(road, seed, length_m)
    np.savetxt(path, np.column_stack([x, z]), delimiter=",", fmt="%.9g", header="distance_m,height_m")
    return Path(path)


@dataclass(frozen=True)
class MonteCarlo:
    """RMS estimates of :data:`QUANTITIES` with their 95 % intervals over ``n_runs`` seeds."""

    rms: dict[str, float]
    low: dict[str, float]
    high: dict[str, float]
    n_runs: int
    peak_command_N: float
    force_limit_N: float


def rms_by_monte_carlo(
    spec_base,
    road: RoadModel,
    n_runs: int,
    *,
    controller=None,
    duration_s: float = 30.0,
    settle_s: float = 5.0,
    first_seed: int = 0,
) -> MonteCarlo:
    """MuJoCo runs on ``n_runs`` seeds of ``road`` (module docstring)."""
    import dataclasses

    from .sim import simulate
    from .spec import RoadSpec

    if isinstance(n_runs, bool) or not isinstance(n_runs, int) or n_runs < 2:
        raise InputError(f"--monte-carlo {n_runs!r} must be an integer >= 2 (the interval needs a spread)")
    if duration_s <= settle_s:
        raise InputError(f"duration {duration_s} s must exceed the settling time {settle_s} s")
    v = road.speed_mps
    ms_runs: dict[str, list[float]] = {q: [] for q in QUANTITIES}
    peak = 0.0
    limit = spec_base.vehicle.actuator_limit_N
    with tempfile.TemporaryDirectory(prefix="quartercar-mc-") as tmp:
        for i in range(n_runs):
            seed = first_seed + i
            path = write_road_csv(road, seed, v * (duration_s + 1.0), Path(tmp) / f"road-{seed}.csv")
            spec = dataclasses.replace(
                spec_base,
                road=RoadSpec(kind="csv", csv_path=str(path)),
                speed_mps=v,
                duration_s=duration_s,
                seed=seed,
                physics_dt_s=None,
            )
            res = simulate(spec, controller=controller)
            tr = res.trajectory
            for q, value in mean_squares(tr, spec.control_dt_s, spec.vehicle.static_tire_load_N, settle_s).items():
                ms_runs[q].append(value)
            peak = max(peak, float(np.max(np.abs(tr["force_cmd_N"]))))
    rms, low, high = interval(ms_runs)
    return MonteCarlo(rms, low, high, n_runs, peak, limit)


def mean_squares(trajectory, control_dt_s: float, static_load_N: float, settle_s: float) -> dict[str, float]:
    """Mean squares of one run's :data:`QUANTITIES` after ``settle_s`` [s].

    Parameters
    ----------
    trajectory : Trajectory or mapping of column name to ndarray, shape (n_ticks,)
        Needs ``t_s``, ``zdd_s_mps2``, ``susp_defl_m`` and ``tire_force_N``.
    control_dt_s : float
        Tick period [s] (the Wk filter's sampling).
    static_load_N : float
        Subtracted from the tire force: the dynamic tire load [N].
    settle_s : float
        Samples before this time [s] are left out (the start from rest).

    Returns
    -------
    dict
        Quantity to mean square ([m^2/s^4], [m^2], [N^2]); the Wk value is
        :func:`~quartercar_mj.metrics.wk_weighted` of the tick samples.
    """
    from .metrics import wk_weighted

    keep = trajectory["t_s"] >= settle_s
    acc = trajectory["zdd_s_mps2"]
    a_w, dt_w = wk_weighted(acc, control_dt_s)
    t_w = np.arange(a_w.size) * dt_w
    return {
        "chassis_acc": float(np.mean(acc[keep] ** 2)),
        "chassis_acc_wk": float(np.mean(a_w[t_w >= settle_s] ** 2)),
        "susp_travel": float(np.mean(trajectory["susp_defl_m"][keep] ** 2)),
        "tire_load": float(np.mean((trajectory["tire_force_N"][keep] - static_load_N) ** 2)),
    }


def interval(samples: dict[str, list[float]]) -> tuple[dict[str, float], dict[str, float], dict[str, float]]:
    """RMS and its 95 % interval from runs' mean squares (Student t on their spread).

    Parameters
    ----------
    samples : dict
        Quantity to the mean squares of at least two runs.

    Returns
    -------
    rms, low, high : dict
        Quantity to ``sqrt(mean)`` and to the square roots of the interval's ends.
    """
    rms, low, high = {}, {}, {}
    for q, vals in samples.items():
        arr = np.array(vals)
        n = arr.size
        t = float(stats.t.ppf(0.975, n - 1))
        mean, half = float(arr.mean()), t * float(arr.std(ddof=1)) / math.sqrt(n)
        rms[q] = math.sqrt(mean)
        low[q] = math.sqrt(max(mean - half, 0.0))
        high[q] = math.sqrt(mean + half)
    return rms, low, high


RMS_FIELDS: tuple[str, ...] = ("controller", "iso_class", "quantity", "source", "rms", "low_95", "high_95")


def rms_table(spec_base, ctrl, classes, monte_carlo: int = 0, duration_s: float = 30.0) -> list[dict]:
    """Rows (:data:`RMS_FIELDS`) of RMS by covariance (and Monte Carlo over ``monte_carlo``
    seeds when > 0) for each ISO 8608 class at the spec's speed."""
    from .frequency_response import law_of

    law = law_of(ctrl)
    name = spec_base.controller.name
    rows: list[dict] = []
    for c in classes:
        road = RoadModel(c, spec_base.speed_mps)
        cov = rms_by_covariance(spec_base.vehicle, law, spec_base.control_dt_s, road)
        rows += [dict(zip(RMS_FIELDS, (name, c, q, "covariance", cov[q], cov[q], cov[q]), strict=True)) for q in cov]
        if monte_carlo:
            mc = rms_by_monte_carlo(spec_base, road, monte_carlo, controller=ctrl, duration_s=duration_s)
            source = "monte_carlo_saturated" if mc.peak_command_N > mc.force_limit_N else "monte_carlo"
            rows += [
                dict(zip(RMS_FIELDS, (name, c, q, source, mc.rms[q], mc.low[q], mc.high[q]), strict=True))
                for q in QUANTITIES
            ]
    return rows
