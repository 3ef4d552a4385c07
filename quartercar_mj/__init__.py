"""quartercar-mj: MuJoCo quarter-car models and the ARL-TR-5524 controller studies.

The public API is what ``__all__`` lists; each name loads its module on first use, so
``import quartercar_mj`` stays cheap (no MuJoCo, SciPy or python-control until needed).
Everything else is internal and may change. See docs/python-api.md.

>>> import quartercar_mj as qc
>>> result = qc.simulate(qc.RunSpec(vehicle=qc.vehicle("light"), road=qc.RoadSpec("curb"), speed_mps=10.0))
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

# Public name -> module (relative to this package) that defines it.
_API = {
    # vehicles, roads, specs
    "Vehicle": "params",
    "vehicle": "params",
    "RoadSpec": "spec",
    "ControllerSpec": "spec",
    "RunSpec": "spec",
    "RigSpec": "rig_spec",
    # one run
    "simulate": "sim",
    "RunResult": "sim",
    "Trajectory": "sim",
    "build_plant": "plants.build",
    "Plant": "plants.base",
    # controllers
    "register_controller": "registry",
    "make_controller": "registry",
    # studies and results
    "Study": "studies.grid",
    "Variant": "studies.grid",
    "make_executor": "studies.execute",
    "run_studies": "studies.execute",
    "study_rows": "studies.table",
    "Store": "store",
    # the tire comparison and the rig validation
    "TireComparison": "tire_comparison",
    "ValidationPlan": "rig.plan",
    "validate_rig": "rig.validate",
    # errors
    "InputError": "errors",
    "UnstableRunError": "errors",
}
# Public names whose attribute in the module has another name.
_RENAMED = {"register_controller": "register"}

__all__ = sorted(_API)


def __getattr__(name: str) -> Any:
    try:
        module = _API[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    value = getattr(importlib.import_module(f".{module}", __name__), _RENAMED.get(name, name))
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
