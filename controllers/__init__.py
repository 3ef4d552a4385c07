"""Controllers that see only measurements and return actuator forces (no MuJoCo here)."""

from .base import Controller, IdentificationRequest, Observation
from .errors import DesignError
from .gpc import GPC
from .lqr import LQR
from .passive import Passive

__all__ = ["Controller", "DesignError", "GPC", "IdentificationRequest", "LQR", "Observation", "Passive"]
