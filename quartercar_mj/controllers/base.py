"""The contract between the simulator (or a physical rig) and a controller.

A controller sees only measurements (:class:`Observation`) and returns an actuator
force [N]. It never imports MuJoCo, so the same object can drive the linear model,
the MuJoCo models and later the hardware rig.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import DesignError

# Road disturbances an identification experiment can prescribe.
ID_DISTURBANCES: tuple[str, ...] = ("sine", "white", "multisine", "none", "operating")


@dataclass(frozen=True, slots=True)
class Observation:
    """What a controller measures at one control tick.

    Sensor values are sampled at the tick *before* the new command is applied, so the
    chassis acceleration still reflects the previous force (a causal accelerometer).

    Attributes
    ----------
    t_s : float
        Time of the tick [s].
    z_s_m, zd_s_mps, zdd_s_mps2 : float
        Chassis height [m] (from static equilibrium), vertical velocity [m/s] and
        acceleration [m/s^2].
    z_u_m, zd_u_mps : float
        Hub (unsprung mass) height [m] and velocity [m/s].
    road_m, road_rate_mps : float
        Road height [m] and rate [m/s] under the tire: the measured disturbance.
    preview_m : ndarray, shape (N,)
        Road heights [m] at the next ``N`` control ticks (``k+1 .. k+N``), where
        ``N`` is the controller's ``preview_samples``; empty when it asks for none.
    speed_mps : float
        Forward speed [m/s].
    """

    t_s: float
    z_s_m: float
    zd_s_mps: float
    zdd_s_mps2: float
    z_u_m: float
    zd_u_mps: float
    road_m: float
    road_rate_mps: float
    preview_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    speed_mps: float = 0.0

    @property
    def absolute_state(self) -> np.ndarray:
        """``[z_s, zd_s, z_u, zd_u]``, shape (4,): the report's state vector."""
        return np.array([self.z_s_m, self.zd_s_mps, self.z_u_m, self.zd_u_mps])


# The observation as a vector, in this order, for a :class:`LinearLaw`'s taps.
OBSERVED: tuple[str, ...] = ("z_s_m", "zd_s_mps", "zdd_s_mps2", "z_u_m", "zd_u_mps", "road_m", "road_rate_mps")


@dataclass(frozen=True, eq=False)
class LinearLaw:
    """A controller's law for a whole run, when it is linear and time-invariant.

    With ``o_k`` the observation at tick ``k`` as a vector (:data:`OBSERVED` order),
    ``a_k`` the force the controller counts as applied (its command clipped to
    ``+-force_limit_N``) and ``p_k`` the previewed road heights ``z_r(k+1..k+N)``::

        u_k = sum_j taps[j] . o_{k-j} + sum_j force_taps[j] . a_{k-1-j} + f_k
        f_k = feedforward_taps . o_k + preview . p_k

    with every lag before the run's first tick zero. It is the same law the controller's
    ``__call__`` evaluates, written as numbers, so that a simulator can evaluate it in
    compiled code without a Python call per tick; a controller offers it through
    ``linear_law()`` (``None`` when its law is not such over the coming run, e.g. while
    it still identifies). The controller's own state is not advanced by a run evaluated
    this way.

    Attributes
    ----------
    taps : ndarray, shape (L, 7)
        Gains on ``o_k .. o_{k-L+1}`` [N per unit of each observed quantity].
    force_taps : ndarray, shape (M,)
        Gains on ``a_{k-1} .. a_{k-M}`` [N/N].
    feedforward_taps : ndarray, shape (7,)
        Gains on ``o_k`` of the part logged as ``feedforward_name``.
    preview : ndarray, shape (N,)
        Gains on the previewed heights [N/m]; ``N`` is the controller's ``preview_samples``.
    force_limit_N : float
        Clip of the command in ``a_k`` [N] (``inf``: no force taps to feed).
    feedforward_name : str or None
        Internal signal (:meth:`Controller.internals`) that logs ``f_k`` each tick.
    constant_internals : tuple of (str, float)
        Internal signals that stay constant over the run.
    """

    taps: np.ndarray
    force_taps: np.ndarray
    feedforward_taps: np.ndarray
    preview: np.ndarray
    force_limit_N: float = float("inf")
    feedforward_name: str | None = None
    constant_internals: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        n_obs = len(OBSERVED)
        for name, shape in (
            ("taps", (-1, n_obs)),
            ("force_taps", (-1,)),
            ("feedforward_taps", (n_obs,)),
            ("preview", (-1,)),
        ):
            value = np.ascontiguousarray(getattr(self, name), dtype=float)
            if value.ndim != len(shape) or any(s not in (-1, v) for s, v in zip(shape, value.shape, strict=True)):
                raise DesignError(f"LinearLaw {name} has shape {value.shape}, expected {shape} (-1: any)")
            if not np.isfinite(value).all():
                raise DesignError(f"LinearLaw {name} is not finite")
            object.__setattr__(self, name, value)
        if self.taps.shape[0] < 1:
            raise DesignError("LinearLaw taps needs at least the current tick's row")


@dataclass(frozen=True)
class IdentificationRequest:
    """An identification experiment a controller asks the simulator to run first.

    The simulator runs it on the same plant, at rest, before the main run: for
    ``n_samples`` control ticks it prescribes this road disturbance in time and applies
    whatever the controller commands (its excitation), then calls the controller's
    ``finish_identification()`` and resets the plant. A controller that asks for one
    (:attr:`Controller.identification_request`) overrides
    :meth:`Controller.begin_identification` and :meth:`Controller.finish_identification`.

    Attributes
    ----------
    n_samples : int
        Ticks of the experiment.
    disturbance : {"sine", "white", "multisine", "none"}
        Road height during the experiment: a sine of ``frequency_Hz``; white noise at
        the control rate (linearly interpolated between ticks); the report's 1, 5, 7,
        11, 17 Hz composite; or a flat road.
    frequency_Hz : float
        Frequency of the ``sine`` [Hz].
    amplitude_m : float
        Sine amplitude, white-noise standard deviation, or multisine total amplitude [m].
    """

    n_samples: int
    disturbance: str
    frequency_Hz: float
    amplitude_m: float

    def __post_init__(self) -> None:
        if isinstance(self.n_samples, bool) or not isinstance(self.n_samples, (int, np.integer)) or self.n_samples < 1:
            raise DesignError(f"identification n_samples={self.n_samples!r} must be an integer >= 1")
        if self.disturbance not in ID_DISTURBANCES:
            raise DesignError(
                f"unknown identification disturbance {self.disturbance!r}; choose from {', '.join(ID_DISTURBANCES)}"
            )
        for label, value, low in (("frequency_Hz", self.frequency_Hz, 0.0), ("amplitude_m", self.amplitude_m, 0.0)):
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not np.isfinite(value)
                or value < low
                or (label == "frequency_Hz" and value == low)
            ):
                raise DesignError(
                    f"identification {label}={value!r} must be a finite number "
                    f"{'>' if label == 'frequency_Hz' else '>='} 0"
                )

    def as_dict(self) -> dict[str, Any]:
        return {
            "n_samples": self.n_samples,
            "disturbance": self.disturbance,
            "frequency_Hz": self.frequency_Hz,
            "amplitude_m": self.amplitude_m,
        }


# The attribute by which a callable declares itself a controller factory, so that a name
# ``module:callable`` may call it (:func:`controller_factory` sets it).
FACTORY_MARK = "quartercar_controller_factory"


def controller_factory(factory):
    """Declare ``factory`` a controller factory (a decorator): the registry calls a
    ``module:callable`` named in a run, a study or a rig file only if the callable says it
    is one, so that naming an arbitrary installed function (``logging:basicConfig``) runs
    nothing. Sets the attribute :data:`FACTORY_MARK` to ``True``, which a module that does
    not import this package can also set by hand.

    Parameters
    ----------
    factory : callable
        Called as ``factory(vehicle=Vehicle, control_dt_s=float, **params)``.

    Returns
    -------
    callable
        ``factory`` itself, marked.
    """
    setattr(factory, FACTORY_MARK, True)
    return factory


def is_controller_factory(obj: object) -> bool:
    """Whether ``obj`` declares itself a controller factory (:func:`controller_factory`)."""
    try:
        return getattr(obj, FACTORY_MARK, False) is True
    except Exception:  # an object whose attribute lookup itself fails is no factory
        return False


# What a controller must have; every other member of :class:`Controller` has a default.
REQUIRED: tuple[str, ...] = ("name", "__call__")


class Controller(abc.ABC):
    """An active-suspension controller: every member the simulator uses, with its default.

    The simulator (or a rig) calls only these members and never probes for others. A
    controller must give :attr:`name` and :meth:`__call__` (:data:`REQUIRED`); each other
    member has the default documented here, which a subclass overrides where it needs to
    (as dm_control's ``Task`` states its hooks). An object that does not derive from this
    class but has the required members is accepted too: :func:`conform` wraps it with these
    defaults for whatever it lacks.

    Attributes
    ----------
    name : str
        Registry name, e.g. ``"passive"`` (required).
    preview_samples : int
        How many future road samples (at the control rate) it wants in
        :attr:`Observation.preview_m`; default 0.
    identification_request : IdentificationRequest or None
        The identification experiment to run on the plant before the main run
        (:meth:`begin_identification`, :meth:`finish_identification`); default ``None``:
        none.
    """

    name: str
    preview_samples: int = 0
    identification_request: IdentificationRequest | None = None

    @abc.abstractmethod
    def __call__(self, obs: Observation) -> float:
        """Commanded actuator force [N] for this tick (before saturation); required."""

    def reset(self) -> None:  # noqa: B027 (optional hook)
        """Clear internal state before a run; default: nothing to clear."""

    def internals(self) -> Mapping[str, float]:
        """Per-tick internal signals to log (e.g. the preview feedforward term); default none."""
        return {}

    def describe(self) -> dict[str, Any]:
        """Static design information for the run record (gains, weights, an ``"objective"``
        entry so the run's ``J`` can be scored); default ``{"name": name}``."""
        return {"name": self.name}

    def linear_law(self) -> LinearLaw | None:
        """The law over the coming run as numbers (:class:`LinearLaw`), for the compiled
        loop; default ``None``: the simulator calls the controller every tick."""
        return None

    def begin_identification(self, seed: int) -> None:  # noqa: B027 (optional hook)
        """Start the identification experiment (its excitation seeded by ``seed``); default:
        nothing. Called only when :attr:`identification_request` is set."""

    def finish_identification(self) -> None:  # noqa: B027 (optional hook)
        """Fit to the experiment's data (after its last tick); default: nothing. May raise
        :class:`DesignError` when the data cannot support the controller's model."""

    def identification_forces(self, seed: int, n_samples: int) -> np.ndarray | None:
        """The forces [N] the identification experiment seeded by ``seed`` will command,
        shape (n_samples,), when they do not depend on what the controller observes (an
        open-loop excitation); default ``None``: they may.

        A simulator may then run the experiment with these forces prescribed (in compiled
        code) and feed the controller the observations afterwards; it still checks that
        the controller commands exactly these forces, tick by tick, and runs the experiment
        calling the controller if not.
        """
        return None


def missing(obj: object) -> list[str]:
    """The :data:`REQUIRED` members ``obj`` lacks (empty: it can be a controller)."""
    return [m for m in REQUIRED if not (callable(obj) if m == "__call__" else hasattr(obj, m))]


class _Conformed(Controller):
    """A duck-typed controller with :class:`Controller`'s defaults for what it lacks.

    Attributes are read from the object on every access (it may change them); its
    methods are looked up once, here, the one place the contract's defaults are filled.
    """

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        base = Controller
        # The object's own method where it has one, the base class's default otherwise.
        for member in (
            "reset",
            "internals",
            "describe",
            "linear_law",
            "begin_identification",
            "finish_identification",
            "identification_forces",
        ):
            own = getattr(inner, member, None)
            setattr(self, member, own if own is not None else getattr(base, member).__get__(self))
        self._call = inner

    @property
    def name(self) -> str:  # type: ignore[override]
        return self.inner.name

    @property
    def preview_samples(self) -> int:  # type: ignore[override]
        return getattr(self.inner, "preview_samples", 0)

    @property
    def identification_request(self) -> IdentificationRequest | None:  # type: ignore[override]
        return getattr(self.inner, "identification_request", None)

    def __call__(self, obs: Observation) -> float:
        return self._call(obs)

    def __repr__(self) -> str:
        return repr(self.inner)


def conform(obj: Any) -> Controller:
    """``obj`` as a :class:`Controller`: itself if it derives from it, else wrapped with the
    defaults for the optional members it lacks.

    Raises
    ------
    TypeError
        ``obj`` lacks a :data:`REQUIRED` member (the message names them).
    """
    if isinstance(obj, Controller):
        return obj
    lacks = missing(obj)
    if lacks:
        raise TypeError(f"{obj!r} lacks {', '.join(lacks)}")
    return _Conformed(obj)
