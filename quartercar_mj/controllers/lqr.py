"""Discrete LQR and LQR with preview (report sections 4.1-4.2).

Design model: the quarter car discretized with a zero-order hold at the control period,
``x(k+1) = A x(k) + B u(k) + E w(k)`` with ``w(k) = [z_r(k), zd_r(k)]`` (the design
model's inputs 2-3). Over one tick the road rate is taken as the forward difference
``zd_r(k) = (z_r(k+1) - z_r(k)) / dt``, so a preview of ``N`` road heights
``z_r(k+1..k+N)`` together with the current ``z_r(k)`` fixes ``w(k..k+N-1)`` exactly.

Preview law (discrete Riccati solution ``P`` of the regulator, ``A_c = A - B K``)::

    u(k) = -K x(k) - sum_{j=0}^{N-1} K_w(j) w(k+j),
    K_w(j) = (R + B'PB)^-1 B' (A_c')^j P E

which is the optimal law of the augmented system whose state carries the previewed
disturbances in a shift register (``N = 0`` is plain LQR).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any, Literal

import control as ct
import numpy as np

from .base import OBSERVED, Controller, LinearLaw, Observation
from .errors import DesignError
from .weights import check_weight, serial_blas

StateConvention = Literal["absolute", "relative"]

# Trajectory columns holding each convention's state (the report's objective outputs).
STATE_COLUMNS = {
    "absolute": ["z_s_m", "zd_s_mps", "z_u_m", "zd_u_mps"],
    "relative": ["susp_defl_m", "zd_s_mps", "tire_defl_m", "zd_u_mps"],
}

# absolute -> relative: [z_s - z_u, zd_s, z_u (- z_r), zd_u]
_TO_RELATIVE = np.array([[1.0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def design_matrices(design: ct.StateSpace, convention: StateConvention) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, E)`` of the discrete design model in the chosen state convention.

    Parameters
    ----------
    design : control.StateSpace
        Discrete quarter car, state ``[z_s, zd_s, z_u, zd_u]``, inputs ``[F, z_r, zd_r]``.
    convention : {"absolute", "relative"}

    Returns
    -------
    A : ndarray, shape (4, 4)
    B : ndarray, shape (4, 1)
        Force input [N].
    E : ndarray, shape (4, 2)
        Road input ``w = [z_r, zd_r]`` (forward-difference rate, see module docstring).
    """
    if not design.isdtime(strict=True):
        raise DesignError("the LQR design model must be discrete-time (linear.discrete)")
    if design.nstates != 4 or design.ninputs != 3:
        raise DesignError(
            f"the LQR design model must have 4 states and 3 inputs, got {design.nstates} and {design.ninputs}"
        )
    a, b_all = np.asarray(design.A), np.asarray(design.B)
    b, e = b_all[:, :1], b_all[:, 1:3]
    if convention == "absolute":
        return a, b, e
    if convention != "relative":
        raise DesignError(f"unknown state_convention {convention!r}; choose from absolute, relative")
    # x_rel = T x - e3 z_r; with z_r(k+1) = z_r(k) + dt zd_r(k) the relative state obeys
    # x_rel(k+1) = A_r x_rel + B_r u + E_r w, E_r = T E + [(A_r - I) e3, -dt e3].
    t = _TO_RELATIVE
    a_r = t @ a @ np.linalg.inv(t)
    e3 = np.array([0.0, 0.0, 1.0, 0.0])
    e_r = t @ e + np.column_stack([(a_r - np.eye(4)) @ e3, -float(design.dt) * e3])
    return a_r, t @ b, e_r


class LQR(Controller):
    """State feedback ``u = -K x`` with an optional road-preview feedforward.

    Parameters
    ----------
    design : control.StateSpace
        Discrete design model (``quartercar_mj.linear.discrete(vehicle, dt)``).
    Q : array_like, shape (4, 4)
        State weight (symmetric positive semidefinite), in the chosen convention.
    R : float or array_like, shape (1, 1)
        Force weight [1/N^2] (positive).
    preview_samples : int
        ``N`` future road samples used (0: plain LQR).
    state_convention : {"absolute", "relative"}
    name : str
        Registry name for the run record.

    Raises
    ------
    DesignError
        Bad weights, negative preview length, a design model of the wrong shape, or
        weights for which the Riccati equation has no finite solution.
    """

    def __init__(
        self,
        design: ct.StateSpace,
        Q,
        R,
        preview_samples: int = 0,
        state_convention: StateConvention = "absolute",
        name: str = "lqr",
    ) -> None:
        if (
            isinstance(preview_samples, bool)
            or not isinstance(preview_samples, (int, np.integer))
            or preview_samples < 0
        ):
            raise DesignError(f"preview_samples={preview_samples!r} must be an integer >= 0")
        self.name = name
        self.preview_samples = int(preview_samples)
        self.state_convention = state_convention
        self.Q = check_weight("Q", Q, 4, definite=False)
        self.R = check_weight("R", R, 1, definite=True)
        self.dt_s = float(design.dt)
        a, b, e = design_matrices(design, state_convention)
        try:
            # Extreme weights make SciPy warn on its way to the error reported here.
            with serial_blas(), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                k, p, eig = ct.dlqr(a, b, self.Q, self.R)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise DesignError(
                f"LQR design failed for Q scale {np.max(self.Q):.3g}, R {self.R[0, 0]:.3g}: {exc}"
            ) from None
        self.K = np.asarray(k)[0]
        self.P = np.asarray(p)
        self.closed_loop_poles = np.asarray(eig)
        self.K_w = preview_gains(a, b, e, self.K[None, :], self.P, self.R, self.preview_samples)
        self._ff = height_weights(self.K_w, self.dt_s)
        self._ff0, self._ff_rest = float(self._ff[0]), self._ff[1:].copy()
        self._last_ff = 0.0

    def reset(self) -> None:
        self._last_ff = 0.0

    def state(self, obs: Observation) -> np.ndarray:
        """The feedback state in this controller's convention, shape (4,)."""
        if self.state_convention == "absolute":
            return np.array([obs.z_s_m, obs.zd_s_mps, obs.z_u_m, obs.zd_u_mps])
        return np.array([obs.z_s_m - obs.z_u_m, obs.zd_s_mps, obs.z_u_m - obs.road_m, obs.zd_u_mps])

    def __call__(self, obs: Observation) -> float:
        u = -float(self.K @ self.state(obs))
        if self.preview_samples:
            # Heights z_r(k..k+N) weighted so that the sum equals sum_j K_w(j) w(k+j).
            self._last_ff = -(self._ff0 * obs.road_m + float(self._ff_rest @ obs.preview_m))
            u += self._last_ff
        return u

    def internals(self) -> Mapping[str, float]:
        return {"feedforward_N": self._last_ff} if self.preview_samples else {}

    def linear_law(self) -> LinearLaw:
        """This law as numbers (:class:`~controllers.base.LinearLaw`): ``-K`` on the
        state in its convention, the preview feedforward on the road heights."""
        col = {name: i for i, name in enumerate(OBSERVED)}
        taps = np.zeros((1, len(OBSERVED)))
        k = self.K
        if self.state_convention == "absolute":
            for gain, name in zip(k, ("z_s_m", "zd_s_mps", "z_u_m", "zd_u_mps"), strict=True):
                taps[0, col[name]] = -gain
        else:  # [z_s - z_u, zd_s, z_u - z_r, zd_u]
            taps[0, col["z_s_m"]] = -k[0]
            taps[0, col["zd_s_mps"]] = -k[1]
            taps[0, col["z_u_m"]] = k[0] - k[2]
            taps[0, col["road_m"]] = k[2]
            taps[0, col["zd_u_mps"]] = -k[3]
        ff = np.zeros(len(OBSERVED))
        if not self.preview_samples:
            return LinearLaw(taps, np.zeros(0), ff, np.zeros(0))
        ff[col["road_m"]] = -self._ff0
        return LinearLaw(taps, np.zeros(0), ff, -self._ff_rest, feedforward_name="feedforward_N")

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "state_convention": self.state_convention,
            "K": self.K.tolist(),
            "closed_loop_poles_abs": np.abs(self.closed_loop_poles).tolist(),
            "preview_samples": self.preview_samples,
            "preview_height_gains": self._ff.tolist(),
            "objective": {"outputs": STATE_COLUMNS[self.state_convention], "Q": self.Q.tolist(), "R": self.R.tolist()},
        }


def preview_gains(
    a: np.ndarray, b: np.ndarray, e: np.ndarray, k: np.ndarray, p: np.ndarray, r: np.ndarray, n: int
) -> np.ndarray:
    """Preview feedforward gains ``K_w(j) = (R + B'PB)^-1 B' (A_c')^j P E``, j = 0..n-1.

    Returns
    -------
    ndarray, shape (n, m, n_w)
        ``m`` force inputs, ``n_w`` disturbance inputs.
    """
    gain = np.linalg.solve(r + b.T @ p @ b, b.T)
    ac_t = (a - b @ k).T
    out = np.empty((n, b.shape[1], e.shape[1]))
    m = p @ e
    for j in range(n):
        out[j] = gain @ m
        m = ac_t @ m
    return out


def height_weights(k_w: np.ndarray, dt_s: float) -> np.ndarray:
    """Weights ``g`` on road heights ``z_r(k..k+N)`` with ``g @ h == sum_j K_w(j) w(k+j)``.

    ``w(j) = [z_r(k+j), (z_r(k+j+1) - z_r(k+j)) / dt]``; shape (N + 1,) for one force.
    """
    n = k_w.shape[0]
    g = np.zeros(n + 1)
    if n:
        kz, kv = k_w[:, 0, 0], k_w[:, 0, 1] / dt_s
        g[:n] += kz - kv
        g[1:] += kv
    return g
