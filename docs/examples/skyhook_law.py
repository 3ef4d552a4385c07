"""A user's controller for quartercar-mj: skyhook damping (Karnopp 1974), outside the package.

Run it by name, with its parameters, wherever a controller is taken::

    PYTHONPATH=docs/examples quartercar run --controller skyhook_law:skyhook --param c_sky_Nspm=3000

and in a study TOML, run with ``--allow-module skyhook_law`` (a file that names a module
runs its code)::

    controllers = [{ label = "skyhook", name = "skyhook_law:skyhook", params = { c_sky_Nspm = 3000 } }]

The factory gets the vehicle and the control period by keyword and returns an object with
the controller protocol of ``quartercar_mj.controllers.Controller``; it sees only the
measurements in each ``Observation``, so the same object can drive the physical rig.
"""

from __future__ import annotations

from quartercar_mj.controllers import controller_factory


class Skyhook:
    """``F = -c_sky * zd_s``: a damper from the chassis to an inertial "sky"."""

    preview_samples = 0

    def __init__(self, c_sky_Nspm: float, name: str = "skyhook") -> None:
        self.c_sky_Nspm = float(c_sky_Nspm)
        self.name = name
        self._last_N = 0.0

    def reset(self) -> None:
        self._last_N = 0.0

    def __call__(self, obs) -> float:
        self._last_N = -self.c_sky_Nspm * obs.zd_s_mps
        return self._last_N

    def internals(self) -> dict[str, float]:
        return {"skyhook_N": self._last_N}

    def describe(self) -> dict:
        return {"name": self.name, "c_sky_Nspm": self.c_sky_Nspm}


@controller_factory  # says "a controller factory": a name module:callable may call only such
def skyhook(*, vehicle, control_dt_s: float, c_sky_Nspm: float = 2000.0) -> Skyhook:
    """The factory quartercar-mj calls: ``skyhook(vehicle=..., control_dt_s=..., **params)``."""
    return Skyhook(c_sky_Nspm)
