"""The link between a controller and its actuator as a study dimension: an injected latency
(whole control ticks) and a seeded packet-loss rate, on the plant side.

:class:`LinkedController` wraps any controller, as :func:`quartercar_mj.sim.simulate` does
for a :class:`~quartercar_mj.spec.RunSpec` with ``latency_ticks`` or ``loss_rate`` set, so
the ordinary loop, a sweep and ``quartercar hil serve`` (whose remote controller it wraps
the same way) compute the same run. Each tick the wrapped controller sees the measurement
and commands; the command is lost with probability ``loss_rate`` (one draw per tick from a
generator seeded by the run's seed, so every controller of one seed loses the same ticks),
and otherwise reaches the actuator ``latency_ticks`` ticks later. A tick at which no
command arrives (the first ``latency_ticks``, or a lost one's) holds the force last
applied (zero at the start), as ``hil serve`` holds it on a missed reply. A controller that
identifies first (GPC) commands its experiment over the same link, which runs on from the
experiment into the main run (it is reset with the controller).

One tick of latency is then the one-tick-late run of ``validate-rig``
(:class:`quartercar_mj.rig.cases.OneTickLate`).
"""

from __future__ import annotations

import collections
import math
from typing import Any

import numpy as np

from .controllers import Controller, Observation
from .errors import InputError

# The most ticks of latency a run may ask for (a queue of this many floats per run).
MAX_LATENCY_TICKS = 10_000
# Mixed into the run's seed for the loss draws, so they are independent of the road's.
LOSS_STREAM = 0x4C4F5353  # "LOSS"


def check_link(latency_ticks: Any, loss_rate: Any) -> None:
    """Raise :class:`InputError` unless ``latency_ticks`` is an integer in
    [0, :data:`MAX_LATENCY_TICKS`] and ``loss_rate`` a number in [0, 1)."""
    if isinstance(latency_ticks, bool) or not isinstance(latency_ticks, int):
        raise InputError(f"latency_ticks={latency_ticks!r} must be a whole number of control ticks")
    if not 0 <= latency_ticks <= MAX_LATENCY_TICKS:
        raise InputError(f"latency_ticks={latency_ticks} must be in [0, {MAX_LATENCY_TICKS}]")
    if isinstance(loss_rate, bool) or not isinstance(loss_rate, (int, float)) or not math.isfinite(loss_rate):
        raise InputError(f"loss_rate={loss_rate!r} must be a finite number")
    if not 0 <= loss_rate < 1:
        raise InputError(f"loss_rate={loss_rate!r} must be in [0, 1) (1 would lose every command)")


class LinkedController(Controller):
    """``inner`` behind an injected latency and packet loss (module docstring).

    Parameters
    ----------
    inner : Controller
    latency_ticks : int
        Control ticks between a command and the actuator.
    loss_rate : float
        Probability that a tick's command is lost, in [0, 1).
    seed : int
        The run's seed; the loss draws restart from it at every :meth:`reset`.

    Attributes
    ----------
    lost : int
        Commands lost since the last reset.
    """

    def __init__(self, inner: Controller, latency_ticks: int, loss_rate: float, seed: int) -> None:
        check_link(latency_ticks, loss_rate)
        self._inner = inner
        self.latency_ticks, self.loss_rate, self.seed = latency_ticks, float(loss_rate), seed
        self.name = inner.name
        self.preview_samples = inner.preview_samples
        self.identification_request = inner.identification_request
        # The identification hooks are the wrapped controller's; its experiment's commands
        # go over the link too (a bench identifies through its own link), and the link runs
        # on from the experiment into the main run, as OneTickLate does.
        self.internals = inner.internals  # type: ignore[method-assign]
        self.begin_identification = inner.begin_identification  # type: ignore[method-assign]
        self.finish_identification = inner.finish_identification  # type: ignore[method-assign]
        self.reset_link()

    def reset_link(self) -> None:
        """The link at the run's start: nothing in flight, no force applied, the loss draws from the seed."""
        self._queue: collections.deque[float | None] = collections.deque([None] * self.latency_ticks)
        self._applied = 0.0
        self._rng = np.random.default_rng([self.seed, LOSS_STREAM])
        self.lost = 0

    def reset(self) -> None:
        self._inner.reset()
        self.reset_link()

    def __call__(self, obs: Observation) -> float:
        command: float | None = float(self._inner(obs))
        # One draw every tick, lost or not, so the lost ticks do not depend on the law.
        if self.loss_rate > 0 and self._rng.random() < self.loss_rate:
            command = None
            self.lost += 1
        self._queue.append(command)
        arrived = self._queue.popleft()
        if arrived is not None:
            self._applied = arrived
        return self._applied

    def describe(self) -> dict[str, Any]:
        link = {"latency_ticks": self.latency_ticks, "loss_rate": self.loss_rate, "lost_commands": self.lost}
        return {**self._inner.describe(), "link": link}


__all__ = ["LOSS_STREAM", "MAX_LATENCY_TICKS", "LinkedController", "check_link"]
