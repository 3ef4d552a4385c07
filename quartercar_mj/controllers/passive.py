"""The passive suspension: no actuator force. The report's open-loop baseline."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from .base import OBSERVED, LinearLaw, Observation


class Passive:
    """Zero force every tick."""

    name = "passive"
    preview_samples = 0

    def reset(self) -> None:
        pass

    def __call__(self, obs: Observation) -> float:
        return 0.0

    def internals(self) -> Mapping[str, float]:
        return {}

    def describe(self) -> dict[str, Any]:
        return {"name": self.name}

    def linear_law(self) -> LinearLaw:
        """Zero gains (:class:`~controllers.base.LinearLaw`)."""
        n = len(OBSERVED)
        return LinearLaw(np.zeros((1, n)), np.zeros(0), np.zeros(n), np.zeros(0))
