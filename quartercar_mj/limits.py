"""What a run did beyond the physical limits its plant states (issue 20).

Every run checks its trajectory against the limits its plant states and records one
:class:`Crossing` per limit, crossed or not (``run.json``'s ``limits`` section and the
``quartercar run`` summary line):

* ``actuator clamp``: the command at or beyond the actuator's saturation (the vehicle's
  ``actuator_limit_N``; on the rig also the actuator's peak force), peak ``|command|``;
* ``suspension travel``: ``|z_s - z_u|`` beyond the stated stroke (the vehicle's
  ``suspension_stroke_m`` on the car, the rig's ``suspension_stroke_m`` on the rig);
* the tire: ``tire tension`` for a bilateral tire spring (the idealized tire, the rig's
  tire spring, by default), which pulls the hub down where a real tire would have left the
  road, or ``tire lift-off`` for a tire that leaves it (a contact tire, a unilateral tire
  spring: ``RunSpec.tire_spring``, ``RigSpec.tire``; its load at zero); both a lower limit of 0 N on
  the tire load, the peak being the lowest load;
* on the rig (:class:`~quartercar_mj.rig_spec.RigSpec`), from the per-tick peaks the
  rig plant records over its physics steps: ``shaker stroke``, ``shaker velocity``,
  ``shaker acceleration``, ``shaker force`` (the servo at its clamp), ``actuator
  velocity``, ``floor load``, ``frame load`` and ``end stops`` (a stop carrying load:
  peak stop force, limit 0 N, events the impacts).

Durations count the control ticks beyond the limit (``duration_s`` = ticks times the
control period); ``events`` counts the separate spells (a run of ticks beyond it).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .sim import Trajectory
    from .spec import RunSpec

# Relative margin under a clamp at which a value counts as at the clamp (the clamped
# value itself, up to rounding).
AT_CLAMP = 1e-9


@dataclass(frozen=True)
class Crossing:
    """One stated limit and how far (and how long) a run went beyond it.

    Attributes
    ----------
    name : str
        The limit, e.g. ``"shaker velocity"``.
    peak : float
        The run's extreme: the largest magnitude for an upper limit, the lowest value for
        a lower one (the tire load).
    limit : float
        The stated limit, in ``unit``.
    unit : str
    duration_s : float
        Time beyond (or, for a clamp, at) the limit [s].
    events : int
        Separate spells beyond the limit (for the end stops: the impacts).
    lower : bool
        True for a lower limit (``peak`` below ``limit`` crosses it).
    """

    name: str
    peak: float
    limit: float
    unit: str
    duration_s: float
    events: int
    lower: bool = False

    @property
    def crossed(self) -> bool:
        """Whether the run went beyond the limit at all."""
        return self.events > 0

    def to_dict(self) -> dict[str, Any]:
        """JSON form, with ``crossed``."""
        return {**asdict(self), "crossed": self.crossed}

    def describe(self) -> str:
        """One phrase, e.g. ``shaker velocity 7.367 m/s > 2 m/s for 0.08 s (2x)``."""
        if self.name == "end stops":
            return f"end stops hit {self.events}x, peak {_num(self.peak)} N, {self.duration_s:.3g} s in contact"
        if self.name == "tire lift-off":  # its load is 0 N off the road: no amount to state
            return f"tire lift-off for {self.duration_s:.3g} s ({self.events}x)"
        if self.name in CLAMPS:
            return (
                f"{self.name} at its {_num(self.limit)} {self.unit} clamp for {self.duration_s:.3g} s "
                f"({self.events}x), peak {_num(self.peak)} {self.unit}"
            )
        sign = "<" if self.lower else ">"
        return (
            f"{self.name} {_num(self.peak)} {self.unit} {sign} {_num(self.limit)} {self.unit} "
            f"for {self.duration_s:.3g} s ({self.events}x)"
        )


def _num(value: float) -> str:
    """Four significant digits, whole numbers from 1000 on (``25000``, not ``2.5e+04``)."""
    return f"{value:.0f}" if abs(value) >= 1000 else f"{value:.4g}"


# Limits whose value is clamped there (the model saturates): at the clamp counts.
CLAMPS = ("actuator clamp", "shaker force")


def spells(mask: np.ndarray) -> int:
    """Number of runs of true entries."""
    m = np.asarray(mask, bool)
    return int(m[0]) + int(np.count_nonzero(m[1:] & ~m[:-1])) if len(m) else 0


def crossing(
    name: str, values: np.ndarray, limit: float, unit: str, dt_s: float, *, clamp: bool = False, lower: bool = False
) -> Crossing:
    """The :class:`Crossing` of per-tick ``values`` against ``limit``.

    Upper limits compare ``|values|`` (beyond: ``> limit``; for a ``clamp``:
    ``>= limit (1 - AT_CLAMP)``); a ``lower`` limit compares the values themselves
    (beyond: ``<= limit``, e.g. a tire load of 0 N or less).
    """
    v = np.asarray(values, float)
    if lower:
        beyond = v <= limit
        peak = float(v.min()) if len(v) else float("nan")
    else:
        a = np.abs(v)
        beyond = a >= limit * (1 - AT_CLAMP) if clamp else a > limit
        peak = float(a.max()) if len(a) else float("nan")
    return Crossing(name, peak, float(limit), unit, float(np.count_nonzero(beyond)) * dt_s, spells(beyond), lower)


def check_limits(traj: Trajectory, spec: RunSpec) -> tuple[Crossing, ...]:
    """Every stated limit of ``spec``'s plant checked on its trajectory, one :class:`Crossing` each."""
    dt = spec.control_dt_s
    veh = spec.vehicle
    rig = spec.rig if spec.plant == "rig" else None
    clamp = veh.actuator_limit_N if rig is None else min(veh.actuator_limit_N, rig.actuator_peak_force_N)
    out = [crossing("actuator clamp", traj["force_cmd_N"], clamp, "N", dt, clamp=True)]
    stroke = veh.suspension_stroke_m if rig is None else rig.suspension_stroke_m
    out.append(crossing("suspension travel", traj["susp_defl_m"], stroke, "m", dt))
    # A tire spring that pulls is in tension below 0 N; one that can leave (a contact tire,
    # a unilateral spring) is off the road / platform at 0 N.
    tire = "tire tension" if spec.tire == "ideal" and not spec.unilateral_tire else "tire lift-off"
    out.append(crossing(tire, traj["tire_force_N"], 0.0, "N", dt, lower=True))
    if rig is not None:
        for name, column, limit, unit, is_clamp in (
            ("shaker stroke", "shaker_z_m", rig.shaker_stroke_m, "m", False),
            ("shaker velocity", "peak_shaker_zd_mps", rig.shaker_velocity_limit_mps, "m/s", False),
            ("shaker acceleration", "peak_shaker_zdd_mps2", rig.shaker_acceleration_limit_mps2, "m/s^2", False),
            ("shaker force", "peak_shaker_force_N", rig.shaker_force_limit_N, "N", True),
            ("actuator velocity", "peak_actuator_rate_mps", rig.actuator_velocity_limit_mps, "m/s", False),
            ("floor load", "peak_floor_load_N", rig.floor_load_limit_N, "N", False),
            ("frame load", "peak_frame_load_N", rig.frame_load_limit_N, "N", False),
        ):
            out.append(crossing(name, traj[column], limit, unit, dt, clamp=is_clamp))
        stop = np.asarray(traj["peak_stop_force_N"], float)
        impacts = int(round(float(np.asarray(traj["stop_impacts"], float).sum())))
        touching = stop > 0
        out.append(
            Crossing(
                "end stops",
                float(stop.max()) if len(stop) else 0.0,
                0.0,
                "N",
                float(np.count_nonzero(touching)) * dt,
                impacts if impacts else spells(touching),
            )
        )
    return tuple(out)


def crossed(crossings: tuple[Crossing, ...] | list[Crossing]) -> list[Crossing]:
    """The crossings the run went beyond."""
    return [c for c in crossings if c.crossed]


def summary(crossings: tuple[Crossing, ...] | list[Crossing]) -> str:
    """``within all stated limits``, or ``beyond stated limits: `` and each crossing."""
    beyond = crossed(crossings)
    if not beyond:
        return "within all stated limits"
    return "beyond stated limits: " + "; ".join(c.describe() for c in beyond)


def limits_record(crossings: tuple[Crossing, ...] | list[Crossing]) -> dict[str, Any]:
    """``run.json``'s ``limits`` section: the summary, the crossed limits' names, every limit checked."""
    return {
        "within_all": not crossed(crossings),
        "summary": summary(crossings),
        "crossed": [c.name for c in crossed(crossings)],
        "checked": [c.to_dict() for c in crossings],
    }
