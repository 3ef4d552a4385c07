"""Least-squares ARX / observer-Markov identification (report section 4.3; Juang 1994).

Model of order ``p`` with ``q`` outputs ``y``, ``m`` inputs ``u`` and, for the explicit
form, ``r`` measured disturbances ``d``::

    y(k) = sum_{i=1}^p alpha_i y(k-i) + sum_{i=1}^p beta_i u(k-i) + sum_{i=0}^p gamma_i d(k-i)

There is no ``u(k)`` term: the simulator (and a rig) read the sensors before the tick's
force is applied, so ``y(k)`` cannot depend on ``u(k)``. The coefficients are the
minimum-norm least-squares solution (the report's pseudo-inverse). With noise-free data
the regressor is rank deficient whenever ``p q`` exceeds the plant order, and any exact
fit then gives the same input-output behaviour, so the quality of the data is judged by
the persistency of excitation of the actuator input, by the one-step prediction error on
held-out samples and by the *effective* condition number of the column-scaled data matrix
(largest over smallest nonzero singular value, after dividing each column by its RMS), not
by the raw regressor's condition number (which is only logged: it is infinite for every
rank-deficient fit and mixes metres, m/s^2 and newtons).

The effective condition number is what decides whether the data determine the exact fit.
Noise-free data are exact only to rounding; the fit's coefficients carry that rounding
amplified by it. A disturbance with more modes than the model's lags resolve makes it
explode: the explicit model's ``p + 1`` road samples cannot represent the road between
samples (what the plant feels) once the road has more than ``p + 1`` modes, and the exact
fit then rebuilds the rest from the outputs' lags (docs/decisions.md#identification-quality).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import DesignError

# Identification data are refused above these values.
PE_CONDITION_MAX = 1e3  # condition number of the (p+1)-row Hankel matrix of u
HOLDOUT_ERROR_MAX = 0.5  # one-step prediction RMS error / output RMS, worst output
HOLDOUT_FRACTION = 0.25  # last part of the record kept out of the fit for that check
# Effective condition number of the column-scaled data matrix of rank-deficient (exact-fit)
# data (docs/decisions.md#identification-quality): the exact fit carries the data's rounding
# amplified by it (about 1e6 * eps = 2e-10 here).
# Measured: every sine (0.25-40 Hz) and white-noise identification of either vehicle <= 2.2e3;
# the 1-5-7-11-17 Hz multi-sine at p = 6 >= 4e8 (explicit) and >= 1.4e11 (implicit), its
# Markov parameters then moving by 5e-3 and its law by O(1) with the road amplitude.
FIT_CONDITION_MAX = 1e6
EPS = float(np.finfo(float).eps)  # rounding of double-precision data


@dataclass(frozen=True)
class ArxModel:
    """An identified ARX model.

    Attributes
    ----------
    alpha : ndarray, shape (p, q, q)
        Output coefficients, lag 1..p.
    beta : ndarray, shape (p, q, m)
        Input coefficients, lag 1..p.
    gamma : ndarray, shape (p + 1, q, r)
        Disturbance coefficients, lag 0..p (``r = 0`` for the implicit form).
    """

    alpha: np.ndarray
    beta: np.ndarray
    gamma: np.ndarray

    @property
    def order(self) -> int:
        """ARX order ``p``."""
        return self.alpha.shape[0]

    @property
    def n_outputs(self) -> int:
        """Number of outputs ``q``."""
        return self.alpha.shape[1]

    def markov(self, n: int) -> np.ndarray:
        """System Markov parameters (impulse response) from ``u`` to ``y``.

        Returns
        -------
        ndarray, shape (n + 1, q, m)
            ``h[0] = 0`` (no feedthrough), ``h[j] = beta_j + sum_i alpha_i h[j-i]``.
        """
        return _impulse(self.alpha, np.concatenate([np.zeros((1,) + self.beta.shape[1:]), self.beta]), n)

    def disturbance_markov(self, n: int) -> np.ndarray:
        """Markov parameters from ``d`` to ``y``, shape (n + 1, q, r)."""
        return _impulse(self.alpha, self.gamma, n)

    def predict(self, y: np.ndarray, u: np.ndarray, d: np.ndarray | None = None) -> np.ndarray:
        """One-step predictions of ``y[p:]`` from measured data, shape (l - p, q)."""
        phi, _ = regressor(y, u, d, self.order)
        return phi @ self.coefficients().T

    def coefficients(self) -> np.ndarray:
        """``[alpha_1..alpha_p, beta_1..beta_p, gamma_0..gamma_p]`` side by side, shape (q, n_reg)."""
        p = self.order
        blocks = [self.alpha[i] for i in range(p)] + [self.beta[i] for i in range(p)]
        blocks += [self.gamma[i] for i in range(self.gamma.shape[0])] if self.gamma.shape[2] else []
        return np.hstack(blocks)


def _impulse(alpha: np.ndarray, direct: np.ndarray, n: int) -> np.ndarray:
    p = alpha.shape[0]
    h = np.zeros((n + 1,) + direct.shape[1:])
    for j in range(n + 1):
        acc = direct[j].copy() if j < direct.shape[0] else np.zeros(direct.shape[1:])
        for i in range(1, min(j, p) + 1):
            acc += alpha[i - 1] @ h[j - i]
        h[j] = acc
    return h


def _as_2d(name: str, a, length: int | None = None) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    arr = arr[:, None] if arr.ndim == 1 else arr
    if arr.ndim != 2 or not np.isfinite(arr).all():
        raise DesignError(f"identification data {name} must be a finite (samples, channels) array")
    if length is not None and arr.shape[0] != length:
        raise DesignError(f"identification data {name} has {arr.shape[0]} samples, expected {length}")
    return arr


def regressor(y, u, d, p: int) -> tuple[np.ndarray, np.ndarray]:
    """Regressor rows for ``k = p .. l-1`` and the targets ``y[p:]``.

    Row ``k``: ``[y(k-1)..y(k-p), u(k-1)..u(k-p), d(k)..d(k-p)]``.
    """
    y = _as_2d("y", y)
    u = _as_2d("u", u, len(y))
    l = len(y)
    cols = [y[p - i : l - i] for i in range(1, p + 1)] + [u[p - i : l - i] for i in range(1, p + 1)]
    if d is not None:
        d = _as_2d("d", d, l)
        cols += [d[p - i : l - i] for i in range(0, p + 1)]
    return np.hstack(cols), y[p:]


def resolved(phi: np.ndarray, cutoff: float) -> np.ndarray:
    """The data matrix without its directions below ``cutoff``.

    The directions are the singular vectors of the column-scaled matrix (each column over
    its RMS, as :func:`fit_condition`); those whose singular value is below ``cutoff``
    times the largest are removed, the rest is scaled back.

    Parameters
    ----------
    phi : ndarray, shape (rows, columns)
    cutoff : float
        Relative singular value, in [0, 1); 0 returns ``phi`` itself.
    """
    return phi if cutoff <= 0 else _ScaledSvd.of(phi, vectors=True).resolved(cutoff)


def fit_arx(y, u, d=None, order: int = 6, fit: str = "pinv", cutoff: float = 0.0) -> ArxModel:
    """Minimum-norm least-squares ARX fit (pseudo-inverse of the data matrix).

    With ``fit="scaled"`` each regressor column is first divided by its RMS, so the
    minimum-norm solution among the exact fits of rank-deficient data does not depend on
    the units of the channels, and singular values below the rank tolerance
    ``max(rows, columns) * eps`` of the scaled matrix are cut. The RMS depends on the
    excitation amplitudes, so that solution (not its Markov parameters) does too; the
    report's fit is the plain pseudo-inverse (``"pinv"``), which is the same exact fit at
    every amplitude (docs/decisions.md#identification-quality).

    With ``cutoff`` above 0 the data's directions below the data's resolution are removed
    first (:func:`resolved`): a plant with more dynamics than the model it stands for (a
    test rig's shaker servo and guide friction under the vehicle) adds directions far below
    the model's, and an exact fit would take them as data. Where the data have no
    direction between ``cutoff`` and the rounding level (every noise-free record of the
    model itself), the fit is the same.

    Parameters
    ----------
    y : array_like, shape (l, q)
        Measured outputs.
    u : array_like, shape (l,) or (l, m)
        Applied inputs.
    d : array_like, shape (l,) or (l, r), optional
        Measured disturbances (explicit form).
    order : int
        ``p``.
    fit : {"pinv", "scaled"}
    cutoff : float
        Resolution of the data: relative singular value of the column-scaled data matrix
        below which a direction is not fitted (0: every direction, the report's fit).
    """
    phi, target = regressor(y, u, d, order)
    m, r = _as_2d("u", u).shape[1], 0 if d is None else _as_2d("d", d).shape[1]
    return _model(phi, target, m, r, order, fit, cutoff)


def _model(
    phi: np.ndarray,
    target: np.ndarray,
    m: int,
    r: int,
    p: int,
    fit: str,
    cutoff: float,
    factored: _ScaledSvd | None = None,
) -> ArxModel:
    """:func:`fit_arx` of regressor ``phi`` (``m`` inputs, ``r`` disturbances, order ``p``);
    ``factored``: ``phi`` already scaled and factored with its vectors (:func:`identify`)."""
    if fit not in ("pinv", "scaled"):
        raise DesignError(f"unknown identification fit {fit!r}; choose from pinv, scaled")
    if cutoff > 0:
        phi = (factored or _ScaledSvd.of(phi, vectors=True)).resolved(cutoff)
        factored = None  # the scaled fit factors the resolved matrix, another one
    if fit == "scaled":
        coef = (factored or _ScaledSvd.of(phi, vectors=True)).solve(target)
    else:
        coef = (np.linalg.pinv(phi) @ target).T
    q = target.shape[1]
    alpha = np.stack([coef[:, i * q : (i + 1) * q] for i in range(p)])
    off = p * q
    beta = np.stack([coef[:, off + i * m : off + (i + 1) * m] for i in range(p)])
    off += p * m
    gamma = np.stack([coef[:, off + i * r : off + (i + 1) * r] for i in range(p + 1)]) if r else np.zeros((p + 1, q, 0))
    return ArxModel(alpha=alpha, beta=beta, gamma=gamma)


@dataclass(frozen=True)
class IdQuality:
    """How good the identification data were.

    Attributes
    ----------
    n_samples : int
    pe_condition : float
        Condition number of the ``(p+1)``-row Hankel matrix of the actuator input
        (persistency of excitation of order ``p+1``); judged against :data:`PE_CONDITION_MAX`.
    regressor_condition : float
        Condition number of the whole data matrix (logged only; see module docstring).
    fit_condition : float
        Effective condition number of the column-scaled data matrix at its numerical rank
        (:func:`fit_condition`); judged against :data:`FIT_CONDITION_MAX`.
    fit_rank : int
        That numerical rank (of ``n_reg`` columns).
    unsupported : str
        Empty if the data support the model; otherwise why not (rank-deficient data above
        :data:`FIT_CONDITION_MAX`). Such a model is returned, flagged: the caller must not
        use it silently (``as_dict()["supported"]`` is False, and a study records the run
        as refused).
    holdout_error : tuple of float
        Per output, RMS one-step prediction error over RMS output on the held-out last
        :data:`HOLDOUT_FRACTION` of the record, model fitted on the rest.
    """

    n_samples: int
    pe_condition: float
    regressor_condition: float
    holdout_error: tuple[float, ...]
    fit_condition: float = float("nan")
    fit_rank: int = 0
    unsupported: str = ""

    def as_dict(self) -> dict:
        return {
            "n_samples": self.n_samples,
            "pe_condition": self.pe_condition,
            "regressor_condition": self.regressor_condition,
            "fit_condition": self.fit_condition,
            "fit_rank": self.fit_rank,
            "supported": not self.unsupported,
            **({"unsupported_reason": self.unsupported} if self.unsupported else {}),
            "holdout_error": list(self.holdout_error),
        }


def _condition(a: np.ndarray) -> float:
    s = np.linalg.svd(a, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


@dataclass(frozen=True)
class _ScaledSvd:
    """Singular value decomposition of a data matrix with each column divided by its RMS.

    The column scaling (a zero column stays zero) and the rank tolerance live here alone:
    :func:`fit_condition`, :func:`resolved` and the ``"scaled"`` fit (:func:`fit_arx`) all
    use them, and :func:`identify` factors the scaled matrix once for all of them.

    Attributes
    ----------
    shape : tuple of int
        ``(rows, columns)`` of the data matrix.
    scale : ndarray, shape (columns,)
        The columns' RMS (1 for a zero column).
    s : ndarray
        Singular values of the scaled matrix, largest first.
    u, vt : ndarray or None
        Its singular vectors (``full_matrices=False``); ``None`` unless asked for.
    """

    shape: tuple[int, int]
    scale: np.ndarray
    s: np.ndarray
    u: np.ndarray | None = None
    vt: np.ndarray | None = None

    @classmethod
    def of(cls, phi: np.ndarray, vectors: bool = False) -> _ScaledSvd:
        """Scale and factor ``phi``; ``vectors``: keep the singular vectors (to solve or resolve)."""
        scale = np.sqrt(np.mean(phi**2, axis=0))
        scale[scale == 0] = 1.0
        if not vectors:
            return cls(phi.shape, scale, np.linalg.svd(phi / scale, compute_uv=False))
        u, s, vt = np.linalg.svd(phi / scale, full_matrices=False)
        return cls(phi.shape, scale, s, u, vt)

    @property
    def tolerance(self) -> float:
        """``max(rows, columns) * eps``: numpy's rank tolerance relative to the largest
        singular value, the rounding level of the data."""
        return max(self.shape) * EPS

    def condition(self, cutoff: float = 0.0) -> tuple[float, int]:
        """Effective condition number and numerical rank (see :func:`fit_condition`)."""
        s = self.s
        if not s.size or s[0] == 0:
            return float("inf"), 0
        rank = int(np.sum(s > max(self.tolerance, cutoff) * s[0]))
        return float(s[0] / s[rank - 1]), rank

    def _vectors(self) -> tuple[np.ndarray, np.ndarray]:
        if self.u is None or self.vt is None:
            raise ValueError("the singular vectors were not kept: _ScaledSvd.of(phi, vectors=True)")
        return self.u, self.vt

    def resolved(self, cutoff: float) -> np.ndarray:
        """The data matrix without its directions below ``cutoff`` (:func:`resolved`)."""
        left, right = self._vectors()
        keep = self.s > cutoff * self.s[0]
        return ((left[:, keep] * self.s[keep]) @ right[keep]) * self.scale

    def solve(self, target: np.ndarray) -> np.ndarray:
        """Minimum-norm least-squares coefficients of ``target`` on the unscaled columns,
        shape (targets, columns), singular values at or below the rank tolerance cut.

        Scaled, the rounding of noise-free data sits at 1e-15..1e-14 of the largest singular
        value, above pinv's default cut-off (1e-15): cut at the rank tolerance instead, or
        those directions enter the fit (Markov parameters off by 3e-3..9e-3, measured).
        """
        left, right = self._vectors()
        # np.linalg.pinv(phi / scale, rcond=tolerance) on these factors, operation for
        # operation, so the fit is bit-identical to it without a second factorization.
        if not self.s.size:
            return np.zeros((target.shape[1], self.shape[1]))
        large = self.s > self.tolerance * np.max(self.s)
        inv = np.zeros_like(self.s)
        np.divide(1, self.s, where=large, out=inv)
        pinv = right.T @ (inv[:, None] * left.T)
        return ((pinv @ target) / self.scale[:, None]).T


def fit_condition(phi: np.ndarray, cutoff: float = 0.0) -> tuple[float, int]:
    """Effective condition number and numerical rank of a data matrix, free of its units.

    Each column is divided by its RMS (a zero column stays zero), so the number does not
    depend on the units of ``y``, ``u`` and ``d``; the rank counts the singular values
    above ``max(rows, columns) * eps`` (numpy's rank tolerance, the rounding level of the
    data) or ``cutoff``, whichever is larger, times the largest, and the condition number
    is the largest over the smallest of those.

    Parameters
    ----------
    phi : ndarray, shape (rows, columns)
    cutoff : float
        Resolution of the data (:func:`fit_arx`): directions below it are not fitted.

    Returns
    -------
    condition : float
        ``s_1 / s_rank`` (1 for a single nonzero direction; inf for an all-zero matrix).
    rank : int
    """
    return _ScaledSvd.of(phi).condition(cutoff)


def identify(
    y,
    u,
    d=None,
    order: int = 6,
    pe_condition_max: float = PE_CONDITION_MAX,
    holdout_error_max: float = HOLDOUT_ERROR_MAX,
    fit: str = "pinv",
    fit_condition_max: float = FIT_CONDITION_MAX,
    cutoff: float = 0.0,
) -> tuple[ArxModel, IdQuality]:
    """Fit an ARX model and check that the data support it.

    ``cutoff`` is the data's resolution (:func:`fit_arx`), for the fits and the effective
    condition number alike.

    The returned model is fitted on all samples; the hold-out check fits on the first
    ``1 - HOLDOUT_FRACTION`` of them.

    Raises
    ------
    DesignError
        Too few samples for the regressor, an input that is not persistently exciting,
        or a hold-out prediction error above the threshold (values and thresholds named).
        Rank-deficient (exact-fit) data that do not determine the exact fit beyond
        rounding (effective condition number of the column-scaled data matrix above
        ``fit_condition_max``) are not refused here but flagged in the returned quality
        (:attr:`IdQuality.unsupported`).
    """
    y = _as_2d("y", y)
    u = _as_2d("u", u, len(y))
    l, p = len(y), order
    n_reg = p * (y.shape[1] + u.shape[1]) + (0 if d is None else (p + 1) * _as_2d("d", d, l).shape[1])
    n_fit = int(round(l * (1.0 - HOLDOUT_FRACTION)))
    if n_fit - p < n_reg or l - n_fit < p + 1:
        raise DesignError(
            f"identification needs more samples: {l} samples for an order-{p} model with "
            f"{n_reg} regressors (need >= {int(np.ceil((n_reg + p) / (1.0 - HOLDOUT_FRACTION)))})"
        )
    hankel = np.hstack([u[p - i : l - i] for i in range(0, p + 1)])
    pe = _condition(hankel)
    if not pe <= pe_condition_max:
        raise DesignError(
            f"identification input is not persistently exciting: condition number {pe:.3g} of its "
            f"order-{p + 1} Hankel matrix exceeds {pe_condition_max:g}"
        )
    d_all = None if d is None else _as_2d("d", d, l)
    trial = fit_arx(y[:n_fit], u[:n_fit], None if d_all is None else d_all[:n_fit], p, fit, cutoff)
    # Hold-out predictions use the measured history just before the held-out part.
    lo = n_fit - p
    pred = trial.predict(y[lo:], u[lo:], None if d_all is None else d_all[lo:])
    actual = y[n_fit:]
    err = tuple(
        float(np.sqrt(np.mean((pred[:, j] - actual[:, j]) ** 2)) / max(np.sqrt(np.mean(actual[:, j] ** 2)), 1e-300))
        for j in range(y.shape[1])
    )
    if not max(err) <= holdout_error_max:
        worst = int(np.argmax(err))
        raise DesignError(
            f"identification data too poor: one-step prediction error on held-out samples "
            f"{err[worst]:.3g} (output {worst}) exceeds {holdout_error_max:g} of the output RMS"
        )
    phi, target = regressor(y, u, d_all, p)
    # One factorization of the scaled matrix: its singular values judge the data, and the
    # fit resolves it or solves on it with its vectors. (Asked for the vectors, LAPACK takes
    # another path: the singular values, so fit_condition, then agree with those of
    # fit_condition(phi) to rounding.)
    factored = _ScaledSvd.of(phi, vectors=fit == "scaled" or cutoff > 0)
    kappa, rank = factored.condition(cutoff)
    unsupported = ""
    # Only an exact fit (rank-deficient data) must be determined beyond rounding: full-rank
    # data (model mismatch or noise) have one least-squares fit, judged by the hold-out check.
    if rank < phi.shape[1] and not kappa <= fit_condition_max:
        unsupported = (
            f"identification data cannot determine the order-{p} model: the column-scaled data matrix has "
            f"effective condition number {kappa:.3g} (rank {rank} of {phi.shape[1]} columns), above "
            f"{fit_condition_max:g}, so the fit is rounding, not data (it changes with the excitation "
            f"amplitude); a disturbance with more modes than the model's lags resolve does this (the "
            f"1-5-7-11-17 Hz multi-sine at order 6): identify on a sine or white noise, or raise the order"
        )
    model = _model(phi, target, u.shape[1], 0 if d_all is None else d_all.shape[1], p, fit, cutoff, factored)
    return model, IdQuality(
        n_samples=l,
        pe_condition=pe,
        regressor_condition=_condition(phi),
        holdout_error=err,
        fit_condition=kappa,
        fit_rank=rank,
        unsupported=unsupported,
    )
