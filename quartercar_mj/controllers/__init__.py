"""Controllers that see only measurements and return actuator forces (no MuJoCo here).

The names below load on first use (PEP 562), so importing the package, or just its
:class:`DesignError`, does not pull in python-control and SciPy.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .base import Controller, IdentificationRequest, LinearLaw, Observation, conform, controller_factory
    from .errors import DesignError
    from .gpc import GPC
    from .lqr import LQR
    from .passive import Passive
    from .reference import LQG, VelocityFeedback

_WHERE = {
    "Controller": "base",
    "IdentificationRequest": "base",
    "LinearLaw": "base",
    "Observation": "base",
    "conform": "base",
    "controller_factory": "base",
    "DesignError": "errors",
    "GPC": "gpc",
    "LQR": "lqr",
    "Passive": "passive",
    "LQG": "reference",
    "VelocityFeedback": "reference",
}

__all__ = [
    "Controller",
    "DesignError",
    "GPC",
    "IdentificationRequest",
    "LQG",
    "LQR",
    "LinearLaw",
    "Observation",
    "Passive",
    "VelocityFeedback",
    "conform",
    "controller_factory",
]


def __getattr__(name: str) -> Any:
    try:
        module = _WHERE[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value
