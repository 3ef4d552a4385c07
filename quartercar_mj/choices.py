"""The named options of specs and the command line, in one place that imports nothing.

The command line builds its parser (and answers ``--help``) from these without loading
MuJoCo, SciPy or python-control; the modules that implement each option import its names
from here, so the two cannot drift apart.
"""

from __future__ import annotations

from typing import Literal

# Road profiles (quartercar_mj.roads).
ROAD_KINDS: tuple[str, ...] = ("sine", "curb", "perryman3", "csv")
# Tire models (quartercar_mj.plants): the idealized point follower and the contact tires.
TireKind = Literal["ideal", "contact", "contact-envelope"]
TIRE_KINDS: tuple[str, ...] = ("ideal", "contact", "contact-envelope")
# The tire spring's sides (issue 20): "bilateral" pulls the hub down where its load would go
# negative (the report's idealized tire); "unilateral" leaves the road / platform there.
TireSide = Literal["bilateral", "unilateral"]
TIRE_SIDES: tuple[str, ...] = ("bilateral", "unilateral")
# What the controller drives: the quarter car (tire per ``tire``) or the 2-DOF test rig.
PlantKind = Literal["car", "rig"]
PLANT_KINDS: tuple[str, ...] = ("car", "rig")
# How the rig carries a vehicle (quartercar_mj.rig_spec.represent).
MassMode = Literal["scaled", "vehicle"]
MASS_MODES: tuple[str, ...] = ("scaled", "vehicle")
# The report's controllers (quartercar_mj.registry); users add their own by name.
BUILTIN_CONTROLLERS: tuple[str, ...] = (
    "passive",
    "lqr",
    "lqr-preview",
    "gpc-implicit",
    "gpc-explicit",
    "gpc-preview",
    "skyhook",
    "groundhook",
    "hybrid",
    "lqg",
)
# Vehicle presets (quartercar_mj.params, report table 1).
VEHICLE_PRESETS: tuple[str, ...] = ("light", "heavy")
