"""Declarative run specifications: everything that determines a run's numbers."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field
from typing import Any, Literal

from .errors import InputError
from .params import Vehicle
from .roads import ROAD_KINDS, Road, make_road

TireKind = Literal["ideal"]
TIRE_KINDS: tuple[str, ...] = ("ideal",)


@dataclass(frozen=True)
class RoadSpec:
    """Which road to drive: a named profile plus its options.

    Attributes
    ----------
    kind : {"sine", "curb", "perryman3", "csv"}
    iso_class : str
        ISO 8608 class of the ``perryman3`` stand-in.
    csv_path : str, optional
        Profile file for ``csv``.
    """

    kind: str = "curb"
    iso_class: str = "D"
    csv_path: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in ROAD_KINDS:
            raise InputError(f"unknown road {self.kind!r}; choose from {', '.join(ROAD_KINDS)}")

    def build(self, seed: int) -> Road:
        """The road object, seeded with the run's seed."""
        return make_road(self.kind, seed=seed, csv_path=self.csv_path, iso_class=self.iso_class)


@dataclass(frozen=True)
class ControllerSpec:
    """Which controller and its options; ``quartercar_mj.registry`` builds it.

    Attributes
    ----------
    name : str
        Registry name, e.g. ``"passive"``.
    """

    name: str = "passive"


@dataclass(frozen=True)
class RunSpec:
    """One run: vehicle, road, speed, controller, tire model, timing, seed.

    Attributes
    ----------
    vehicle : Vehicle
    road : RoadSpec
    speed_mps : float
        Constant forward speed [m/s].
    controller : ControllerSpec
    tire : {"ideal"}
        Tire model (``ideal``: the report's point follower).
    duration_s : float
        Run length [s] (report: 12 s).
    seed : int
        Seed of every random element (random road, excitation).
    control_dt_s : float
        Control and measurement period [s] (report: 0.01 s).
    physics_dt_s : float
        MuJoCo step [s]; must divide ``control_dt_s`` into an integer number of substeps.
    mjcf_path : str, optional
        Alternative MJCF scene for the model.
    """

    vehicle: Vehicle
    road: RoadSpec = field(default_factory=RoadSpec)
    speed_mps: float = 10.0
    controller: ControllerSpec = field(default_factory=ControllerSpec)
    tire: str = "ideal"
    duration_s: float = 12.0
    seed: int = 0
    control_dt_s: float = 0.01
    physics_dt_s: float = 0.001
    mjcf_path: str | None = None

    def __post_init__(self) -> None:
        for name in ("speed_mps", "duration_s", "control_dt_s", "physics_dt_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise InputError(f"{name}={value!r} must be a finite number > 0")
        if self.tire not in TIRE_KINDS:
            raise InputError(f"unknown tire {self.tire!r}; choose from {', '.join(TIRE_KINDS)}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(f"seed={self.seed!r} must be a non-negative integer")
        if self.duration_s < self.control_dt_s:
            raise InputError(f"duration_s={self.duration_s} is shorter than one control tick ({self.control_dt_s} s)")
        ratio = self.control_dt_s / self.physics_dt_s
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise InputError(
                f"physics_dt_s={self.physics_dt_s} does not divide control_dt_s={self.control_dt_s} "
                f"into an integer number of substeps (ratio {ratio:.6g})")

    @property
    def substeps(self) -> int:
        """Physics steps per control tick."""
        return int(round(self.control_dt_s / self.physics_dt_s))

    @property
    def n_ticks(self) -> int:
        """Control ticks in the run."""
        return int(math.floor(self.duration_s / self.control_dt_s + 1e-9))

    def to_dict(self) -> dict[str, Any]:
        """JSON-serializable form (nested dataclasses as dicts)."""
        return dataclasses.asdict(self)

    def key(self) -> str:
        """Stable hash of the full spec (hex SHA-256), e.g. for a results store."""
        blob = json.dumps(self.to_dict(), sort_keys=True, default=str).encode()
        return hashlib.sha256(blob).hexdigest()
