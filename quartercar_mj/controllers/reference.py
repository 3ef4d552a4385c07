"""The classical reference laws: skyhook, groundhook, their hybrid, and LQG.

Sign conventions are the simulator's: the actuator force ``F`` [N] lifts the chassis and
pushes the hub down (it acts on the suspension, between the two masses); ``zd_s`` and
``zd_u`` are the chassis and hub velocities [m/s].

* **Skyhook** (Karnopp, Crosby and Harwood 1974): a damper from the chassis to an inertial
  "sky", ``F = -c_sky zd_s``.
* **Groundhook** (Valasek et al. 1997): a damper from the hub to the ground, whose force on
  the hub is ``-c_gnd zd_u``; the actuator pushes the hub with ``-F``, so ``F = c_gnd zd_u``.
* **Hybrid** (Ahmadian and Pare 2000): ``F = G [alpha sigma_sky + (1 - alpha) sigma_gnd]``
  with ``sigma_sky = -zd_s`` and ``sigma_gnd = zd_u``: ``alpha = 1`` is skyhook,
  ``alpha = 0`` groundhook, both with coefficient ``G`` [N s/m].
* **LQG**: the LQR of the relative state ``x = [z_s - z_u, zd_s, z_u - z_r, zd_u]`` (the
  state the report's relative convention weighs, and one the road drives only through its
  rate) on a steady-state Kalman filter over the sensors a car has: the chassis
  accelerometer and the suspension travel sensor (:class:`LQG`).

Each law is linear and time-invariant, so each offers its :class:`~.base.LinearLaw`
(frequency response, random-road covariance, the compiled loop).
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Mapping
from typing import Any

import control as ct
import numpy as np
from scipy import linalg, optimize

from .base import OBSERVED, Controller, LinearLaw, Observation
from .errors import DesignError
from .weights import check_weight, serial_blas

_COL = {name: i for i, name in enumerate(OBSERVED)}


def _positive(name: str, value: Any, *, strict: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise DesignError(f"{name}={value!r} must be a finite number")
    if value < 0 or (strict and value == 0):
        raise DesignError(f"{name}={value!r} must be {'>' if strict else '>='} 0")
    return float(value)


class VelocityFeedback(Controller):
    """``F = -g_s zd_s + g_u zd_u``: the common form of skyhook, groundhook and hybrid.

    Parameters
    ----------
    gain_s_Nspm : float
        Gain on the chassis velocity [N s/m] (skyhook's ``c_sky``).
    gain_u_Nspm : float
        Gain on the hub velocity [N s/m] (groundhook's ``c_gnd``).
    name : str
        Registry name.
    params : mapping
        The parameters as given, for the run record.
    """

    def __init__(self, gain_s_Nspm: float, gain_u_Nspm: float, name: str, params: Mapping[str, float]) -> None:
        self.gain_s_Nspm = float(gain_s_Nspm)
        self.gain_u_Nspm = float(gain_u_Nspm)
        self.name = name
        self.params = dict(params)

    def __call__(self, obs: Observation) -> float:
        return -self.gain_s_Nspm * obs.zd_s_mps + self.gain_u_Nspm * obs.zd_u_mps

    def linear_law(self) -> LinearLaw:
        """The two velocity gains as a :class:`~.base.LinearLaw` (one tap row)."""
        taps = np.zeros((1, len(OBSERVED)))
        taps[0, _COL["zd_s_mps"]] = -self.gain_s_Nspm
        taps[0, _COL["zd_u_mps"]] = self.gain_u_Nspm
        return LinearLaw(taps, np.zeros(0), np.zeros(len(OBSERVED)), np.zeros(0))

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.name,
            **self.params,
            "gain_zd_s_Nspm": -self.gain_s_Nspm,
            "gain_zd_u_Nspm": self.gain_u_Nspm,
        }


def skyhook(c_sky_Nspm: float, name: str = "skyhook") -> VelocityFeedback:
    """``F = -c_sky zd_s`` (``c_sky_Nspm`` [N s/m], >= 0)."""
    c = _positive("c_sky_Nspm", c_sky_Nspm)
    return VelocityFeedback(c, 0.0, name, {"c_sky_Nspm": c})


def groundhook(c_gnd_Nspm: float, name: str = "groundhook") -> VelocityFeedback:
    """``F = c_gnd zd_u`` (``c_gnd_Nspm`` [N s/m], >= 0): the hub's force ``-c_gnd zd_u``."""
    c = _positive("c_gnd_Nspm", c_gnd_Nspm)
    return VelocityFeedback(0.0, c, name, {"c_gnd_Nspm": c})


def tire_load_variance(
    c_gnd_Nspm: float, m_s_kg: float, m_u_kg: float, k_s_Npm: float, c_s_Nspm: float, k_u_Npm: float
) -> float:
    """Dynamic tire load variance per unit road-velocity intensity under groundhook.

    The continuous quarter car (no tire damping) with its passive suspension and the
    groundhook force ``F = c_gnd zd_u``, driven by a white road velocity of unit intensity
    (``E[zd_r(t) zd_r(s)] = delta(t - s)``, the velocity-input road of ISO 8608), from the
    continuous Lyapunov equation on the state ``[z_s - z_u, zd_s, z_u - z_r, zd_u]``. Tire
    damping is left out: with it the load's variance under a white road velocity is unbounded.

    Parameters
    ----------
    c_gnd_Nspm : float
        Groundhook gain [N s/m].
    m_s_kg, m_u_kg : float
        Sprung and unsprung mass [kg].
    k_s_Npm, c_s_Nspm : float
        Suspension spring [N/m] and damper [N s/m].
    k_u_Npm : float
        Tire stiffness [N/m].

    Returns
    -------
    float
        ``var(k_u (z_r - z_u))`` [N^2 s/m^2]; ``inf`` where the loop is unstable.
    """
    c_hub = c_s_Nspm + c_gnd_Nspm  # the gain acts on the hub's velocity only
    a = np.array(
        [
            [0.0, 1.0, 0.0, -1.0],
            [-k_s_Npm / m_s_kg, -c_s_Nspm / m_s_kg, 0.0, c_hub / m_s_kg],
            [0.0, 0.0, 0.0, 1.0],
            [k_s_Npm / m_u_kg, c_s_Nspm / m_u_kg, -k_u_Npm / m_u_kg, -c_hub / m_u_kg],
        ]
    )
    if np.linalg.eigvals(a).real.max() >= 0:
        return float("inf")
    g = np.array([0.0, 0.0, -1.0, 0.0])
    p = linalg.solve_continuous_lyapunov(a, -np.outer(g, g))
    return float(k_u_Npm**2 * p[2, 2])


def groundhook_tire_optimum_Nspm(
    m_s_kg: float, m_u_kg: float, k_s_Npm: float, c_s_Nspm: float, k_u_Npm: float
) -> float:
    """The groundhook gain of least dynamic tire load RMS on a random road [N s/m].

    The minimum over ``c_gnd`` in ``[0, 2 sqrt(k_u m_u)]`` (the wheel's critical damping on
    its tire) of :func:`tire_load_variance`. Under the velocity-input road the variance is
    the road's intensity times that function, so the optimum is the same for every ISO 8608
    class and speed. Parameters as :func:`tire_load_variance`.
    """
    args = (m_s_kg, m_u_kg, k_s_Npm, c_s_Nspm, k_u_Npm)
    crit = 2.0 * float(np.sqrt(k_u_Npm * m_u_kg))
    res = optimize.minimize_scalar(
        lambda c: tire_load_variance(c, *args), bounds=(0.0, crit), method="bounded", options={"xatol": 1e-6 * crit}
    )
    return float(res.x)


def hybrid(gain_Nspm: float, alpha: float, name: str = "hybrid") -> VelocityFeedback:
    """Ahmadian's hybrid ``F = G [alpha (-zd_s) + (1 - alpha) zd_u]``.

    Parameters
    ----------
    gain_Nspm : float
        ``G`` [N s/m], >= 0.
    alpha : float
        Skyhook share, in [0, 1].
    """
    g = _positive("gain_Nspm", gain_Nspm)
    a = _positive("alpha", alpha)
    if a > 1:
        raise DesignError(f"alpha={alpha!r} must be in [0, 1] (1: skyhook, 0: groundhook)")
    return VelocityFeedback(a * g, (1.0 - a) * g, name, {"gain_Nspm": g, "alpha": a})


# absolute -> relative state: [z_s - z_u, zd_s, z_u (- z_r), zd_u].
_TO_RELATIVE = np.array([[1.0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def relative_model(model: ct.StateSpace, dt_s: float) -> tuple[np.ndarray, ...]:
    """The quarter car in the relative state, discretized for the filter.

    Parameters
    ----------
    model : control.StateSpace
        Continuous quarter car (``linear.continuous``): state ``[z_s, zd_s, z_u, zd_u]``,
        inputs ``[F, z_r, zd_r]``, outputs ``linear.OUTPUTS`` (row 4 the chassis acceleration).
    dt_s : float
        Control period [s].

    Returns
    -------
    A : ndarray, shape (4, 4)
    B : ndarray, shape (4,)
        Force held over the tick [N].
    G : ndarray, shape (4, 1)
        Road rate held over the tick [m/s] (the road a ramp within the tick, as the loop
        drives it; its height does not enter the relative state).
    C : ndarray, shape (2, 4)
        ``[zdd_s, z_s - z_u]`` on the relative state.
    D : ndarray, shape (2,)
        Their feedthrough of the force [1/kg, 0].

    Raises
    ------
    DesignError
        ``model`` is not the quarter car of that shape.
    """
    if not model.isctime(strict=True) or model.nstates != 4 or model.ninputs != 3 or model.noutputs != 7:
        raise DesignError("the LQG model must be the continuous quarter car (linear.continuous)")
    a, b, c, d = (np.asarray(m, dtype=float) for m in (model.A, model.B, model.C, model.D))
    t, ti = _TO_RELATIVE, np.linalg.inv(_TO_RELATIVE)
    e3 = np.array([0.0, 0.0, 1.0, 0.0])
    a_r = t @ a @ ti
    # x_rel = T x - e3 z_r: the height's column, A_r e3 + T b_zr, vanishes (a common shift
    # of both masses and the road moves no spring); the rate's is T b_zdr - e3.
    if np.abs(a_r @ e3 + t @ b[:, 1]).max() > 1e-9 * np.abs(a).max():
        raise DesignError("the LQG model's road height does not leave the relative state alone")
    g_r = t @ b[:, 2] - e3
    cont = ct.ss(a_r, np.column_stack([t @ b[:, 0], g_r]), np.eye(4), np.zeros((4, 2)))
    disc = ct.c2d(cont, dt_s, method="zoh")
    bd = np.asarray(disc.B)
    c_out = np.zeros((2, 4))
    c_out[0] = c[4] @ ti
    c_out[1, 0] = 1.0
    return np.asarray(disc.A), bd[:, 0], bd[:, 1:2], c_out, np.array([d[4, 0], 0.0])


class LQG(Controller):
    """LQR on a steady-state Kalman filter over the chassis accelerometer and the travel sensor.

    Model (:func:`relative_model`; the LQR's relative convention): ``x(k+1) = A x(k)
    + B a(k) + G w(k)`` with ``x = [z_s - z_u, zd_s, z_u - z_r, zd_u]``, ``a`` the applied
    force and ``w`` the road rate held over the tick, taken as white noise of variance
    ``road_rate_std_mps**2`` (the velocity-input road of ISO 8608). Measurements at tick
    ``k``, as the loop takes them (:class:`~.base.Observation`: the accelerometer still under
    the previous force)::

        y(k) = [zdd_s, z_s - z_u] = C x(k) + D a(k-1) + v(k),
        cov v = diag(acc_noise_std_mps2**2, travel_noise_std_m**2)

    The filter gain is python-control's ``dlqe(A, G, C, QN, RN)``: its ``L`` is the
    predictor gain; this controller runs the current estimator with ``M = P C' (C P C' +
    RN)^-1`` (``P`` from ``dlqe``, ``L = A M``), so the force at tick ``k`` uses ``y(k)``::

        x^(k|k-1) = A x^(k-1|k-1) + B a(k-1)
        x^(k|k)   = x^(k|k-1) + M (y(k) - C x^(k|k-1) - D a(k-1))
        u(k)      = -K x^(k|k)

    with ``a(k-1)`` the previous command. Written out (Cayley-Hamilton on ``F = (I - M C)
    A``) this is a finite difference equation in the observations and the past commands,
    the :class:`~.base.LinearLaw` that ``__call__`` evaluates (``force_limit_N`` infinite:
    its force taps are on the commands)::

        u(k) = sum_{m<n} T_m y(k-m) + sum_{m<n} (S_m - d_{m+1}) u(k-1-m)

    where ``d`` are the coefficients of ``det(zI - F)`` and ``T_m = -K H_m M``, ``S_m = -K
    H_m h`` with ``H_m = sum_{j<=m} d_j F^(m-j)``, ``h = (I - M C) B - M D``. It is
    ``-K x^(k|k)`` exactly, always. The filter takes the commanded force as the applied
    one: where the actuator saturates, the estimate is off by the force the actuator did
    not deliver until the filter's poles forget it (no anti-windup; the slowest, the
    chassis velocity's, has a time constant of seconds: ``describe()["observer_poles_abs"]``).

    Parameters
    ----------
    model : control.StateSpace
        Continuous quarter car (``linear.continuous(vehicle)``), see :func:`relative_model`.
    dt_s : float
        Control period [s].
    Q : array_like, shape (4, 4)
        LQR weight on the relative state.
    R : float
        LQR force weight [1/N^2].
    acc_noise_std_mps2, travel_noise_std_m, road_rate_std_mps : float
        Noise standard deviations: accelerometer [m/s^2], travel sensor [m] (both > 0),
        road rate per tick [m/s] (> 0).
    name : str

    Raises
    ------
    DesignError
        Bad weights or noise levels, or no stabilizing filter or regulator.
    """

    def __init__(
        self,
        model: ct.StateSpace,
        dt_s: float,
        Q,
        R,
        acc_noise_std_mps2: float = 0.05,
        travel_noise_std_m: float = 1e-3,
        road_rate_std_mps: float = 0.2,
        name: str = "lqg",
    ) -> None:
        self.name = name
        self.Q = check_weight("Q", Q, 4, definite=False)
        self.R = check_weight("R", R, 1, definite=True)
        self.noise = {
            "acc_noise_std_mps2": _positive("acc_noise_std_mps2", acc_noise_std_mps2, strict=True),
            "travel_noise_std_m": _positive("travel_noise_std_m", travel_noise_std_m, strict=True),
            "road_rate_std_mps": _positive("road_rate_std_mps", road_rate_std_mps, strict=True),
        }
        for key, std in self.noise.items():
            # The design works with the variances: a standard deviation whose square is no
            # positive normal float (past ~1.3e154, below ~1.5e-154) is not the noise stated.
            var = std * std
            if not (np.isfinite(var) and var >= sys.float_info.min):
                raise DesignError(
                    f"{key}={std!r}: its variance {var!r} is not a positive normal float "
                    "(the Kalman design needs one: about 1.5e-154 to 1.3e154)"
                )
        self.dt_s = _positive("dt_s", dt_s, strict=True)
        a, b, g, self.C, self.D = relative_model(model, self.dt_s)
        self._a, self._b, self._g = a, b[:, None], g
        qn = np.array([[self.noise["road_rate_std_mps"] ** 2]])
        rn = np.diag([self.noise["acc_noise_std_mps2"] ** 2, self.noise["travel_noise_std_m"] ** 2])
        try:
            with serial_blas(), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                k, _, eig_c = ct.dlqr(a, self._b, self.Q, self.R)
                l_pred, p, eig_o = ct.dlqe(a, g, self.C, qn, rn)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise DesignError(f"LQG design failed: {exc}") from None
        self.K = np.asarray(k)[0]
        self.L = np.asarray(l_pred)
        self.P = np.asarray(p)
        self.M = self.P @ self.C.T @ np.linalg.inv(self.C @ self.P @ self.C.T + rn)
        self.closed_loop_poles = np.asarray(eig_c)
        self.observer_poles = np.asarray(eig_o)
        self._law = self._difference_equation()
        self.reset()

    def _difference_equation(self) -> LinearLaw:
        """The estimator and regulator as the :class:`~.base.LinearLaw` of the class docstring."""
        a, b, c, d, m, k = self._a, self._b[:, 0], self.C, self.D, self.M, self.K
        n = a.shape[0]
        f = (np.eye(n) - m @ c) @ a
        h = (np.eye(n) - m @ c) @ b - m @ d  # on a(k-1)
        coef = np.real(np.poly(f))  # det(zI - F) = z^n + d1 z^(n-1) + ...
        # x^(k) = F x^(k-1) + h a(k-1) + M y(k); sum_j d_j x^(k-j) is finite (Cayley-Hamilton).
        mats = []
        for lag in range(n):
            acc = np.zeros((n, n))
            for j in range(lag + 1):
                acc += coef[j] * np.linalg.matrix_power(f, lag - j)
            mats.append(acc)
        taps = np.zeros((n, len(OBSERVED)))
        force_taps = np.zeros(n)
        for lag, hm in enumerate(mats):
            ty = -k @ hm @ m  # on y(k - lag) = [zdd_s, z_s - z_u]
            taps[lag, _COL["zdd_s_mps2"]] = ty[0]
            taps[lag, _COL["z_s_m"]] = ty[1]
            taps[lag, _COL["z_u_m"]] = -ty[1]
            force_taps[lag] = float(-k @ hm @ h) - coef[lag + 1]
        return LinearLaw(taps, force_taps, np.zeros(len(OBSERVED)), np.zeros(0))

    def reset(self) -> None:
        n = self._a.shape[0]
        self._obs = np.zeros((n, len(OBSERVED)))
        self._commands = np.zeros(n)
        self._x = np.zeros(n)

    def _estimate(self, obs: Observation) -> None:
        """Advance the filter to ``obs``: ``x^(k|k)`` from the previous command."""
        u_prev = float(self._commands[0])
        x_pred = self._a @ self._x + self._b[:, 0] * u_prev
        y = np.array([obs.zdd_s_mps2, obs.z_s_m - obs.z_u_m])
        self._x = x_pred + self.M @ (y - self.C @ x_pred - self.D * u_prev)

    @property
    def state_estimate(self) -> np.ndarray:
        """``x^(k|k)`` of the last tick, shape (4,): ``[z_s - z_u, zd_s, z_u - z_r, zd_u]``."""
        return self._x.copy()

    def __call__(self, obs: Observation) -> float:
        self._estimate(obs)  # for internals(); the force is the difference equation's
        self._obs = np.roll(self._obs, 1, axis=0)
        self._obs[0] = [getattr(obs, name) for name in OBSERVED]
        law = self._law
        u = float(np.sum(law.taps * self._obs) + law.force_taps @ self._commands)
        self._commands = np.roll(self._commands, 1)
        self._commands[0] = u
        return u

    def internals(self) -> Mapping[str, float]:
        x = self._x
        return {"est_susp_defl_m": x[0], "est_zd_s_mps": x[1], "est_tire_defl_m": x[2], "est_zd_u_mps": x[3]}

    def linear_law(self) -> LinearLaw:
        """The estimator and regulator as a difference equation (class docstring)."""
        return self._law

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "state_convention": "relative",
            "sensors": ["zdd_s_mps2", "susp_defl_m"],
            **self.noise,
            "K": self.K.tolist(),
            "kalman_gain_L": self.L.tolist(),
            "closed_loop_poles_abs": np.abs(self.closed_loop_poles).tolist(),
            "observer_poles_abs": np.abs(self.observer_poles).tolist(),
            "objective": {
                "outputs": ["susp_defl_m", "zd_s_mps", "tire_defl_m", "zd_u_mps"],
                "Q": self.Q.tolist(),
                "R": self.R.tolist(),
            },
        }
