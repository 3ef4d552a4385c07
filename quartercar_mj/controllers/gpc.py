"""Generalized predictive control from an identified ARX model (report sections 4.3-4.4, 8).

Three forms share one law:

- ``implicit``: the road is not measured; its effect is absorbed by the ARX fit.
- ``explicit``: the measured road height ``d = z_r`` enters the ARX model; the future
  road over the horizon is taken as its last measured value.
- ``preview``: the explicit model fed with the previewed road heights ``z_r(k+1..k+N)``
  (the report's future work, section 8); beyond the preview the last sample is held.

At tick ``k`` (sensors ``y(k) = [z_s, z_u, zdd_s]`` just read) the ARX model stacked
over the horizon ``s`` predicts ``y_f = [y(k+1)..y(k+s)] = P z_p + T u_f + T_w d_f``
from the past data ``z_p``, the future forces ``u_f = [u(k)..u(k+s-1)]`` and the future
road ``d_f``. Minimizing ``y_f' Q y_f + u_f' R u_f`` gives
``u_f = -(T'QT + R)^-1 T'Q (P z_p + T_w d_f)`` (docs/decisions.md#gpc-law; the report's formula swaps
``Q`` and ``R``), and the first force is applied (receding horizon).

Identification: the controller injects band-limited white noise (held at the control
rate, so band-limited to the Nyquist frequency) into the actuator for ``id_samples``
ticks, in a separate experiment the simulator runs on the plant before the main run
(:class:`~controllers.base.IdentificationRequest`), then fits the ARX model
(:mod:`controllers.sysid`). Closed-loop re-identification adds the same excitation to
the running law, refits at the current operating point and switches laws.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any, Literal

import numpy as np
import scipy.linalg

from .base import OBSERVED, Controller, IdentificationRequest, LinearLaw, Observation
from .errors import DesignError
from .sysid import ArxModel, identify
from .weights import check_weight, serial_blas

GpcForm = Literal["implicit", "explicit", "preview"]

# Trajectory columns of the three GPC sensors (report: 3 sensors; docs/decisions.md#gpc-sensors).
OUTPUT_COLUMNS = ["z_s_m", "z_u_m", "zdd_s_mps2"]
# With ``tire_sensor="deflection"`` the wheel height is replaced by the tire deflection z_u - z_r.
DEFLECTION_OUTPUT_COLUMNS = ["z_s_m", "tire_defl_m", "zdd_s_mps2"]
TireSensor = Literal["height", "deflection"]
# PBH test of :meth:`GPC.loop_modes`: a mode whose left eigenvector's projection on the force
# direction is below this fraction of the two norms is one the force cannot affect.
UNCONTROLLABLE_TOL = 1e-7

PHASE_IDENTIFYING, PHASE_CONTROL = 0, 1

# The excitation's stream of the seed (with the seed, the generator's entropy).
EXCITATION_STREAM = 0xC0


def predictor(model: ArxModel, s: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ARX model stacked over ``s`` steps: ``y_f = P z_p + T u_f + T_w d_f``.

    Past data ``z_p = [y(k)..y(k-p+1), u(k-1)..u(k-p+1), d(k)..d(k-p+1)]``; future
    ``u_f = [u(k)..u(k+s-1)]``, ``d_f = [d(k+1)..d(k+s)]``; ``y_f = [y(k+1)..y(k+s)]``.

    Returns
    -------
    P : ndarray, shape (s q, p q + (p-1) m + p r)
    T : ndarray, shape (s q, s m)
    T_w : ndarray, shape (s q, s r)
    """
    p, q = model.order, model.n_outputs
    m, r = model.beta.shape[2], model.gamma.shape[2]
    n_py, n_pu, n_pd = p * q, (p - 1) * m, p * r
    n_past = n_py + n_pu + n_pd
    o_u, o_d = n_past, n_past + s * m
    n_basis = o_d + s * r
    rows: list[np.ndarray] = []

    def coef_y(t: int) -> np.ndarray:
        if t >= 1:
            return rows[t - 1]
        c = np.zeros((q, n_basis))
        c[:, -t * q : (-t + 1) * q] = np.eye(q)
        return c

    def coef_u(t: int) -> np.ndarray:
        c = np.zeros((m, n_basis))
        start = o_u + t * m if t >= 0 else n_py + (-t - 1) * m
        c[:, start : start + m] = np.eye(m)
        return c

    def coef_d(t: int) -> np.ndarray:
        c = np.zeros((r, n_basis))
        start = o_d + (t - 1) * r if t >= 1 else n_py + n_pu + (-t) * r
        c[:, start : start + r] = np.eye(r)
        return c

    for j in range(1, s + 1):
        g = np.zeros((q, n_basis))
        for i in range(1, p + 1):
            g += model.alpha[i - 1] @ coef_y(j - i) + model.beta[i - 1] @ coef_u(j - i)
        if r:
            for i in range(0, p + 1):
                g += model.gamma[i] @ coef_d(j - i)
        rows.append(g)
    full = np.vstack(rows)
    return full[:, :n_past], full[:, o_u:o_d], full[:, o_d:]


class GPC(Controller):
    """Generalized predictive controller with an identification phase.

    Parameters
    ----------
    Q : array_like, shape (3, 3)
        Weight on ``y = [z_s, z_u, zdd_s]`` (symmetric positive semidefinite).
    R : float or array_like, shape (1, 1)
        Force weight [1/N^2] (positive).
    form : {"implicit", "explicit", "preview"}
    arx_order : int
        ``p``.
    horizon : int
        Prediction and control horizon ``s`` [ticks].
    identification : IdentificationRequest
        The identification experiment this controller asks the simulator for.
    excitation_N : float
        Standard deviation [N] of the white-noise actuator excitation.
    force_limit_N : float
        Actuator saturation [N]; the force history the law uses is the saturated one.
    preview_samples : int
        ``N`` for the ``preview`` form (``<= horizon``); ignored otherwise.
    reidentify_at_s : tuple of float
        Main-run times [s] at which to start a closed-loop re-identification.
    name : str
    id_fit : {"pinv", "scaled"}
        Fit of the rank-deficient identification (:func:`controllers.sysid.fit_arx`).
    id_cutoff : float
        Resolution of the identification data: relative singular value of the
        column-scaled data matrix below which a direction is not fitted
        (:func:`controllers.sysid.fit_arx`); 0 (default): every direction, the report's fit.
    """

    def __init__(
        self,
        Q,
        R,
        form: GpcForm,
        arx_order: int,
        horizon: int,
        identification: IdentificationRequest,
        excitation_N: float,
        force_limit_N: float,
        preview_samples: int = 0,
        reidentify_at_s: tuple[float, ...] = (),
        name: str = "gpc",
        id_fit: str = "pinv",
        id_cutoff: float = 0.0,
        tire_sensor: TireSensor = "height",
    ) -> None:
        if form not in ("implicit", "explicit", "preview"):
            raise DesignError(f"unknown GPC form {form!r}; choose from implicit, explicit, preview")
        for label, value, low in (
            ("arx_order", arx_order, 1),
            ("horizon", horizon, 1),
            ("preview_samples", preview_samples, 0),
        ):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise DesignError(f"{label}={value!r} must be an integer >= {low}")
        if form == "preview" and preview_samples > horizon:
            raise DesignError(f"preview_samples={preview_samples} exceeds the GPC horizon {horizon}")
        for label, amount in (("id_excitation_N", excitation_N), ("force_limit_N", force_limit_N)):
            if (
                isinstance(amount, bool)
                or not isinstance(amount, (int, float, np.floating, np.integer))
                or not np.isfinite(amount)
                or amount <= 0
            ):
                raise DesignError(f"{label}={amount!r} must be a finite number > 0")
        if np.ndim(reidentify_at_s) != 1 or isinstance(reidentify_at_s, (str, bytes)):
            raise DesignError(f"reidentify_at_s={reidentify_at_s!r} must be a sequence of times [s]")
        self.name = name
        self.form = form
        self.Q = check_weight("Q", Q, 3, definite=False)
        self.R = check_weight("R", R, 1, definite=True)
        self.order, self.horizon = int(arx_order), int(horizon)
        # Always set (the Controller contract allows None: no experiment).
        self.identification_request: IdentificationRequest = identification
        self.excitation_N = float(excitation_N)
        self.force_limit_N = float(force_limit_N)
        self.preview_samples = int(preview_samples) if form == "preview" else 0
        self.reidentify_at_s = tuple(sorted(float(t) for t in reidentify_at_s))
        if id_fit not in ("pinv", "scaled"):
            raise DesignError(f"unknown identification fit {id_fit!r}; choose from pinv, scaled")
        self.id_fit = id_fit
        if isinstance(id_cutoff, bool) or not isinstance(id_cutoff, (int, float)) or not 0 <= id_cutoff < 1:
            raise DesignError(f"id_cutoff={id_cutoff!r} must be a number in [0, 1)")
        self.id_cutoff = float(id_cutoff)
        if tire_sensor not in ("height", "deflection"):
            raise DesignError(f"unknown tire sensor {tire_sensor!r}; choose from height, deflection")
        self.tire_sensor = tire_sensor
        self.outputs = DEFLECTION_OUTPUT_COLUMNS if tire_sensor == "deflection" else OUTPUT_COLUMNS
        self._explicit = form != "implicit"
        self._rng = np.random.default_rng(0)
        self.reset()

    # -- run lifecycle -------------------------------------------------------------
    def reset(self) -> None:
        """Forget any identified law: the next run identifies again."""
        self.model: ArxModel | None = None
        self.history: list[dict[str, Any]] = []
        self._k_past = np.zeros(0)
        self._k_prev = np.zeros(0)
        self._phase = self._tick_phase = PHASE_IDENTIFYING
        self._tick_laws = 0
        self._switch_pending = False
        self._pending = list(self.reidentify_at_s)
        self._clear_buffers()

    def _clear_buffers(self) -> None:
        p = self.order
        n_y, n_u, n_d = 3 * p, max(p - 1, 0), p if self._explicit else 0
        # One buffer holds the law's regressor [y lags, u lags, d lags] in the order of
        # k_past; _y, _u and _d are views into it, so the law reads it without assembling it.
        self._regressor = np.zeros(n_y + n_u + n_d)
        self._bind_lags(np.zeros(p))
        self._data: list[tuple[float, float, float, float, float]] = []
        self._collect_start_s: float | None = None
        self._excitation = 0.0

    def _bind_lags(self, implicit_d: np.ndarray) -> None:
        """Make ``_y``, ``_u`` (and, explicit, ``_d``) the views into ``_regressor``."""
        p = self.order
        n_y, n_u = 3 * p, max(p - 1, 0)
        self._y = self._regressor[:n_y].reshape(p, 3)  # y(k), y(k-1), ...
        self._u = self._regressor[n_y : n_y + n_u]  # u(k-1), ..., u(k-p+1)
        self._d = self._regressor[n_y + n_u :] if self._explicit else implicit_d  # d(k), ..., d(k-p+1)

    # A copy (deepcopy, pickle: a study's identified controllers are copies) copies each
    # array apart, views included: the views are rebuilt into the copied regressor, or the
    # law would read a regressor nothing writes.
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        for view in ("_y", "_u") + (("_d",) if self._explicit else ()):
            state.pop(view, None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        if "_regressor" in state:
            self._bind_lags(state.get("_d", np.zeros(self.order)))

    def begin_identification(self, seed: int) -> None:
        """Start the open-loop identification experiment (excitation seeded by ``seed``)."""
        self._rng = np.random.default_rng([seed, EXCITATION_STREAM])
        self._phase = PHASE_IDENTIFYING
        self._clear_buffers()
        self._collect_start_s = None

    def identification_forces(self, seed: int, n_samples: int) -> np.ndarray | None:
        """The experiment's excitation [N], shape (n_samples,): seeded white noise, whatever
        the controller observes (``None`` once a model is identified: its excitation then
        rides on the law)."""
        if self.model is not None:
            return None
        # The stream begin_identification() draws from, one number a tick as __call__ does.
        return self.excitation_N * np.random.default_rng([seed, EXCITATION_STREAM]).standard_normal(int(n_samples))

    def finish_identification(self) -> None:
        """Fit the ARX model to the experiment's data and switch to control.

        Raises
        ------
        DesignError
            The data are too poor to identify (see :func:`controllers.sysid.identify`).
        """
        self._fit(t_start_s=None, t_switch_s=0.0)
        self._clear_buffers()

    # -- per tick ----------------------------------------------------------------
    def __call__(self, obs: Observation) -> float:
        wheel = obs.z_u_m - obs.road_m if self.tire_sensor == "deflection" else obs.z_u_m
        y = np.array([obs.z_s_m, wheel, obs.zdd_s_mps2])
        self._y[1:] = self._y[:-1]
        self._y[0] = y
        self._d[1:] = self._d[:-1]
        self._d[0] = obs.road_m
        if self._switch_pending:
            # The re-identified law acts from this tick on.
            self.history[-1]["t_switch_s"] = obs.t_s
            self._switch_pending = False
        if self.model is None:
            self._excitation = self.excitation_N * float(self._rng.standard_normal())
            u = self._excitation
        else:
            if self._pending and self._phase == PHASE_CONTROL and obs.t_s >= self._pending[0] - 1e-9:
                self._pending.pop(0)
                self._phase = PHASE_IDENTIFYING
                self._collect_start_s = obs.t_s
                self._data = []
            u = self._law(obs)
            self._excitation = 0.0
            if self._phase == PHASE_IDENTIFYING:
                self._excitation = self.excitation_N * float(self._rng.standard_normal())
                u += self._excitation
        applied = min(max(u, -self.force_limit_N), self.force_limit_N)
        self._tick_phase, self._tick_laws = self._phase, len(self.history)
        if self._phase == PHASE_IDENTIFYING:
            self._data.append((y[0], y[1], y[2], applied, obs.road_m))
            if self.model is not None and len(self._data) >= self.identification_request.n_samples:
                self._fit(t_start_s=self._collect_start_s, t_switch_s=float("nan"))
                self._switch_pending = True
        if self._u.size:
            self._u[1:] = self._u[:-1]
            self._u[0] = applied
        return u

    def _law(self, obs: Observation) -> float:
        u = float(self._k_past @ self._regressor)
        if self.preview_samples:
            u += float(self._k_prev @ obs.preview_m)
        return u

    def internals(self) -> Mapping[str, float]:
        return {"phase": float(self._tick_phase), "laws": float(self._tick_laws), "excitation_N": self._excitation}

    def linear_law(self) -> LinearLaw | None:
        """The identified law as numbers (:class:`~controllers.base.LinearLaw`), or
        ``None`` where the coming run is not one linear law: before the identification,
        with a closed-loop re-identification to come (its excitation and the law's
        switch), or with lag histories already filled (mid-run)."""
        if (
            self.model is None
            or self._phase != PHASE_CONTROL
            or self._pending
            or self._switch_pending
            or self._regressor.any()
        ):
            return None
        p, col = self.order, {name: i for i, name in enumerate(OBSERVED)}
        k = self._k_past
        n_y, n_u = 3 * p, max(p - 1, 0)
        taps = np.zeros((p, len(OBSERVED)))
        for j, name in enumerate(OUTPUT_COLUMNS):  # y = [z_s, z_u, zdd_s], lags j = 0..p-1
            taps[:, col[name]] = k[j:n_y:3]
        if self.tire_sensor == "deflection":  # y[1] = z_u - z_r: the same taps on z_r, negated
            taps[:, col["road_m"]] -= k[1:n_y:3]
        if self._explicit:
            taps[:, col["road_m"]] += k[n_y + n_u :]
        return LinearLaw(
            taps,
            k[n_y : n_y + n_u].copy(),
            np.zeros(len(OBSERVED)),
            self._k_prev.copy() if self.preview_samples else np.zeros(0),
            force_limit_N=self.force_limit_N,
            constant_internals=(
                ("phase", float(PHASE_CONTROL)),
                ("laws", float(len(self.history))),
                ("excitation_N", 0.0),
            ),
        )

    # -- design ------------------------------------------------------------------
    def _fit(self, t_start_s: float | None, t_switch_s: float) -> None:
        data = np.asarray(self._data)
        with serial_blas():
            model, quality = identify(
                data[:, :3],
                data[:, 3],
                data[:, 4] if self._explicit else None,
                self.order,
                fit=self.id_fit,
                cutoff=self.id_cutoff,
            )
            self._design(model)
        self.history.append(
            {
                "t_start_s": t_start_s,
                "t_switch_s": t_switch_s,
                **quality.as_dict(),
                "closed_loop": t_start_s is not None,
                # What the experiment asked of the actuator (a rig must deliver it too).
                "peak_force_N": float(np.max(np.abs(data[:, 3]))) if data.size else 0.0,
            }
        )
        self._phase = PHASE_CONTROL
        self._data = []

    def _design(self, model: ArxModel) -> None:
        s = self.horizon
        p_mat, t_mat, tw_mat = predictor(model, s)
        qs = np.kron(np.eye(s), self.Q)
        rs = np.kron(np.eye(s), self.R)
        gain = -np.linalg.solve(t_mat.T @ qs @ t_mat + rs, t_mat.T @ qs)[0]
        k_past = gain @ p_mat
        if self._explicit:
            k_future = gain @ tw_mat  # on d(k+1..k+s)
            n = self.preview_samples
            n_y_u = k_past.size - self.order
            if n:
                # Preview fixes d(k+1..k+N); later samples hold d(k+N).
                self._k_prev = k_future[:n].copy()
                self._k_prev[-1] += k_future[n:].sum()
            else:
                # No preview: the future road holds the current measurement d(k).
                k_past = k_past.copy()
                k_past[n_y_u] += k_future.sum()
        self.model = model
        self._k_past = k_past

    def _loop(self) -> tuple[np.ndarray, np.ndarray]:
        """The identified model's closed loop under the current law, and the force's input direction.

        The loop state is the past-data vector ``z_p`` (road held at zero); the input
        vector is where a force added to the law's command enters it.
        """
        assert self.model is not None  # the callers return early without a model
        p, q = self.order, 3
        n_y, n_u = p * q, p - 1
        k = self._k_past
        n = k.size
        p1, t1, _ = predictor(self.model, 1)
        m = np.zeros((n, n))
        m[:q] = p1 + t1[:, :1] @ k[None, :]  # y(k+1)
        m[q:n_y, : n_y - q] = np.eye(n_y - q)  # y(k)..y(k-p+2)
        if n_u:
            m[n_y] = k  # u(k)
            m[n_y + 1 : n_y + n_u, n_y : n_y + n_u - 1] = np.eye(n_u - 1)
        if self._explicit:
            m[n_y + n_u + 1 :, n_y + n_u : n - 1] = np.eye(p - 1)  # d shifts in zeros
        b = np.zeros(n)
        b[:q] = t1[:, 0]
        if n_u:
            b[n_y] = 1.0
        return m, b

    def nominal_spectral_radius(self) -> float:
        """Largest closed-loop pole magnitude of the identified model under the current law.

        Every mode counts, including those the force cannot affect (see
        :meth:`loop_modes`); a value below 1 means the law stabilizes the model it was
        designed on.
        """
        if self.model is None:
            return float("nan")
        return _spectral_radius(self._loop()[0])

    def loop_modes(self, tol: float = UNCONTROLLABLE_TOL) -> dict[str, Any]:
        """The identified model's closed-loop modes, split by whether the force can affect them.

        A mode whose left eigenvector ``w`` is orthogonal to the force's input direction
        ``b`` (PBH test on the balanced loop, ``|w^H b| <= tol |w| |b|``) is one no law can
        move: for an implicit law identified on a sine, the absorbed disturbance mode on the
        unit circle. The law's stability is judged on the others; an unaffected mode
        outside the unit circle means the identified model itself is unstable where no
        force reaches, which the data cannot support.

        Returns
        -------
        dict
            ``spectral_radius_controllable`` (largest ``|z|`` of the modes the force
            affects), ``uncontrollable_modes_abs`` (``|z|`` of the others above 0.5,
            largest first) and ``stabilizes_model`` (the first below 1 and none of the
            others above 1 + 1e-9).
        """
        if self.model is None:
            return {
                "spectral_radius_controllable": float("nan"),
                "uncontrollable_modes_abs": [],
                "stabilizes_model": False,
            }
        return _loop_modes(*self._loop(), tol)

    def describe(self) -> dict[str, Any]:
        m = self.model
        info: dict[str, Any] = {
            "name": self.name,
            "form": self.form,
            "sensors": self.outputs,
            "arx_order": self.order,
            "horizon": self.horizon,
            "preview_samples": self.preview_samples,
            "excitation_N": self.excitation_N,
            "identification_request": self.identification_request.as_dict(),
            **({"id_fit": self.id_fit} if self.id_fit != "pinv" else {}),
            **({"id_cutoff": self.id_cutoff} if self.id_cutoff else {}),
            "identifications": self.history,
            "objective": {"outputs": self.outputs, "Q": self.Q.tolist(), "R": self.R.tolist()},
        }
        if m is not None:
            info.update(
                {
                    "K_past": self._k_past.tolist(),
                    "K_preview": self._k_prev.tolist(),
                    # False if any identification's data could not support the model (run.json).
                    "identification_supported": all(h.get("supported", True) for h in self.history),
                    **copy.deepcopy(self._analysis()),
                }
            )
        return info

    def _analysis(self) -> dict[str, Any]:
        """The identified model's and its law's figures in :meth:`describe` (the loop's
        eigenvalues, the ARX coefficients, the Markov parameters), computed once per law:
        a study describes every run, and its identified controllers are copies of one."""
        assert self.model is not None  # describe() asks only with a model
        cached = getattr(self, "_analysed", None)
        if cached is not None and cached[0] is self.model and cached[1] is self._k_past:
            return cached[2]
        m = self.model
        loop, force_in = self._loop()  # once, for both of the loop's figures below
        figures = {
            "nominal_spectral_radius": _spectral_radius(loop),
            **_loop_modes(loop, force_in, UNCONTROLLABLE_TOL),
            "arx": {"alpha": m.alpha.tolist(), "beta": m.beta.tolist(), "gamma": m.gamma.tolist()},
            "markov_u_to_y": m.markov(10)[:, :, 0].tolist(),
        }
        # Keyed by the objects themselves: _design() makes new ones, and a deep copy keeps
        # the key's identity with the copied model and gains.
        self._analysed = (m, self._k_past, figures)
        return figures


def _spectral_radius(loop: np.ndarray) -> float:
    """Largest pole magnitude of a closed loop (:meth:`GPC.nominal_spectral_radius`)."""
    return float(np.max(np.abs(np.linalg.eigvals(loop))))


def _loop_modes(loop: np.ndarray, force_in: np.ndarray, tol: float) -> dict[str, Any]:
    """:meth:`GPC.loop_modes` of the closed loop ``loop`` whose force enters along ``force_in``."""
    # Balancing first: the loop mixes metres, m/s^2 and newtons.
    m_bal, scale = scipy.linalg.matrix_balance(loop, permute=False, separate=True)
    b_bal = force_in / scale[0]
    z, w = np.linalg.eig(m_bal.T)  # left eigenvectors of the loop
    reach = np.abs(w.conj().T @ b_bal) / (np.linalg.norm(w, axis=0) * np.linalg.norm(b_bal))
    free = reach > tol
    radius = float(np.max(np.abs(z[free]))) if free.any() else 0.0
    fixed = sorted((float(a) for a in np.abs(z[~free]) if a > 0.5), reverse=True)
    return {
        "spectral_radius_controllable": radius,
        "uncontrollable_modes_abs": fixed,
        "stabilizes_model": bool(radius < 1.0 and (not fixed or fixed[0] <= 1.0 + 1e-9)),
    }
