"""The passive suspension: no actuator force. The report's open-loop baseline."""

from __future__ import annotations

import numpy as np

from .base import OBSERVED, Controller, LinearLaw, Observation


class Passive(Controller):
    """Zero force every tick (no state, no internals: the :class:`Controller` defaults)."""

    name = "passive"

    def __call__(self, obs: Observation) -> float:
        return 0.0

    def linear_law(self) -> LinearLaw:
        """Zero gains (:class:`~controllers.base.LinearLaw`)."""
        n = len(OBSERVED)
        return LinearLaw(np.zeros((1, n)), np.zeros(0), np.zeros(n), np.zeros(0))
