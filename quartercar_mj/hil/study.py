"""Each controller's objective against an injected latency and loss rate, without real
time: the runs are the ordinary loop's (:func:`quartercar_mj.sim.simulate`) with the
spec's link (:mod:`quartercar_mj.link`), the same link ``hil serve`` puts between the plant
and its remote controller. ``quartercar hil map`` runs it and draws the figure.

The objective is normalized as the studies normalize it (:mod:`quartercar_mj.metrics`):
``J / J_open``, ``J`` the controller's own objective, ``J_open`` the passive run of the same
spec scored with the same outputs and weights. The passive car has no objective of its own;
it is scored with the reference LQR's (as a study's results table scores it), and a link
changes nothing of a command that is always zero, so its ratio is 1 throughout.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

from ..errors import InputError, UnstableRunError
from ..metrics import objective_J
from ..registry import make_controller
from ..sim import RunResult, simulate
from ..spec import ControllerSpec, RunSpec, check_work

REFERENCE = ControllerSpec(name="lqr")  # the passive car's scoring (a study's reference)


@dataclass(frozen=True)
class LinkPoint:
    """One run of the map.

    Attributes
    ----------
    controller : str
    latency_ticks : int
    loss_rate : float
    J, J_open : float
        The controller's objective and the passive run's scored with its weights (NaN where
        the run diverged).
    status : {"ok", "diverged", "no-design"}
        ``no-design``: the controller could not be designed over the link (a GPC whose
        identification experiment, run over the same link, was too poor).
    detail : str
        Why a run diverged or had no design (empty otherwise).
    """

    controller: str
    latency_ticks: int
    loss_rate: float
    J: float
    J_open: float
    status: str = "ok"
    detail: str = ""

    @property
    def ratio(self) -> float:
        """``J / J_open`` (NaN where either is undefined)."""
        return self.J / self.J_open if self.J_open > 0 and math.isfinite(self.J) else math.nan


def link_map(specs: Sequence[RunSpec], latencies_ticks: Sequence[int], loss_rates: Sequence[float]) -> list[LinkPoint]:
    """Run every spec at each latency (no loss) and each loss rate (no latency).

    Parameters
    ----------
    specs : sequence of RunSpec
        One per controller, alike but for the controller (their link is replaced).
    latencies_ticks : sequence of int
        Latencies [control ticks], at loss rate 0.
    loss_rates : sequence of float
        Loss rates in [0, 1), at latency 0 (each drawn from the spec's seed).

    Returns
    -------
    list of LinkPoint
        Per spec, the latencies then the loss rates (a rate of 0 is the latency-0 run,
        not repeated).

    Raises
    ------
    InputError
        The map's runs together exceed :data:`quartercar_mj.spec.MAX_TOTAL_PHYSICS_STEPS`
        physics steps (checked before any run).
    """
    n_cells = len({int(lat) for lat in latencies_ticks}) + len({float(p) for p in loss_rates if p > 0})
    if specs:
        # Every run at most as long as the longest spec's: the whole map's work is refused
        # before its first run, as a study's grid is (each controller's cells and its passive run).
        check_work(
            "the link map",
            len(specs) * (n_cells + 1),
            max(sp.duration_s for sp in specs),
            min(float(sp.physics_dt_s or math.inf) for sp in specs),  # RunSpec fills it in
            1,
        )
    points: list[LinkPoint] = []
    passive_cache: dict[str, RunResult] = {}
    for spec in specs:
        plain = dataclasses.replace(spec, latency_ticks=0, loss_rate=0.0)
        pkey = dataclasses.replace(plain, controller=ControllerSpec(name="passive")).key()
        if pkey not in passive_cache:
            passive_cache[pkey] = simulate(dataclasses.replace(plain, controller=ControllerSpec(name="passive")))
        passive = passive_cache[pkey]
        cells = [(int(lat), 0.0) for lat in latencies_ticks]
        cells += [(0, float(p)) for p in loss_rates if p > 0 and (0, float(p)) not in cells]
        for lat, loss in cells:
            linked = dataclasses.replace(plain, latency_ticks=lat, loss_rate=loss)
            name = spec.controller.name
            try:
                result = simulate(linked)
            except UnstableRunError as exc:
                points.append(LinkPoint(name, lat, loss, math.nan, math.nan, "diverged", str(exc)))
                continue
            except InputError as exc:
                if not (lat or loss):
                    raise  # the spec itself is bad
                # The link spoilt the identification (its experiment runs over the link too).
                points.append(LinkPoint(name, lat, loss, math.nan, math.nan, "no-design", str(exc)))
                continue
            objective = result.controller_info.get("objective")
            dt = spec.control_dt_s
            if objective:
                J = objective_J(result.trajectory, objective, dt)
                J_open = objective_J(passive.trajectory, objective, dt, passive=True)
            else:
                # The passive car: scored with the reference's outputs and weights.
                ref = make_controller(REFERENCE, spec.vehicle, dt).describe()["objective"]
                J = objective_J(result.trajectory, ref, dt, passive=True)
                J_open = objective_J(passive.trajectory, ref, dt, passive=True)
            points.append(LinkPoint(name, lat, loss, J, J_open))
    return points


__all__ = ["LinkPoint", "link_map"]
