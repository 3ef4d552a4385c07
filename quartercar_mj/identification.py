"""The identification experiment a GPC controller asks for, run on the MuJoCo plant.

Measured, not computed: the controller's excitation drives the same plant as the main
run, over a road disturbance prescribed in time, and the controller fits its model to
what the sensors read (report section 4.3; docs/decisions.md#id-run).
"""

from __future__ import annotations

import numpy as np

from .controllers import DesignError, IdentificationRequest
from .errors import InputError
from .loop import RoadInput, drive
from .plants.base import Plant
from .roads import linear_integral
from .spec import RunSpec

# The report's composite identification disturbance (section 6.3) [Hz].
MULTISINE_HZ = (1.0, 5.0, 7.0, 11.0, 17.0)


def disturbance_road(
    req: IdentificationRequest, t_s: np.ndarray, control_dt_s: float, seed: int, integral: bool = False
) -> np.ndarray:
    """Road height [m] of the identification experiment at times ``t_s`` (or, with
    ``integral``, its running integral from 0 [m s]).

    White noise is drawn at the control ticks (seeded with ``[seed, 1]``) and linearly
    interpolated in between, so the road rate stays finite.
    """
    a = req.amplitude_m
    if req.disturbance in ("sine", "multisine"):
        freqs = (req.frequency_Hz,) if req.disturbance == "sine" else MULTISINE_HZ
        gain = a / len(freqs)
        w = 2 * np.pi * np.asarray(freqs)[:, None]
        if integral:
            return gain * np.sum((1.0 - np.cos(w * t_s)) / w, axis=0)
        return gain * np.sum(np.sin(w * t_s), axis=0)
    if req.disturbance == "white":
        n = int(np.ceil(t_s[-1] / control_dt_s)) + 2
        ticks = a * np.random.default_rng([seed, 1]).standard_normal(n)
        grid = control_dt_s * np.arange(n)
        return linear_integral(t_s, grid, ticks) if integral else np.interp(t_s, grid, ticks)
    if req.disturbance == "none":
        return np.zeros_like(t_s)
    raise InputError(f"unknown identification disturbance {req.disturbance!r}")


def run_identification(spec: RunSpec, plant: Plant, ctrl, req: IdentificationRequest) -> None:
    """Run the experiment on ``plant`` and let ``ctrl`` identify; leaves the plant reset.

    Raises
    ------
    InputError
        The controller refuses the data (see :func:`controllers.sysid.identify`), or the
        plant's road is geometry (contact tires) rather than prescribed.
    UnstableRunError
        The plant diverged during the experiment.
    """
    if not plant.road_input or plant.tire != "ideal":
        raise InputError(
            f"the identification experiment prescribes the road in time, which needs tire='ideal'; "
            f"tire {plant.tire!r} rolls over road geometry"
        )
    n, sub, dt_c, dt_p = req.n_samples, spec.substeps, spec.control_dt_s, spec.physics_dt_s
    n_prev = int(getattr(ctrl, "preview_samples", 0))
    road = RoadInput.from_function(
        lambda t: disturbance_road(req, t, dt_c, spec.seed),
        lambda t: disturbance_road(req, t, dt_c, spec.seed, integral=True),
        disturbance_road(req, dt_c * np.arange(n + n_prev + 1), dt_c, spec.seed),  # observed as in the main run
        n_ticks=n,
        physics_dt_s=dt_p,
        control_dt_s=dt_c,
        substeps=sub,
    )
    plant.reset()
    ctrl.begin_identification(spec.seed)
    # The experiment stands still: the disturbance is prescribed in time (speed 0).
    drive(
        plant,
        ctrl,
        road,
        n_ticks=n,
        substeps=sub,
        control_dt_s=dt_c,
        speed_mps=0.0,
        force_limit_N=spec.vehicle.actuator_limit_N,
        n_preview=n_prev,
        record_internals=False,
    )
    try:
        ctrl.finish_identification()
    except DesignError as exc:  # the data cannot support the controller's model
        raise InputError(str(exc)) from None
    plant.reset()
