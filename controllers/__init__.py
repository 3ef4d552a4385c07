"""Controllers that see only measurements and return actuator forces (no MuJoCo here)."""

from .base import Controller, Observation
from .lqr import LQR
from .passive import Passive

__all__ = ["Controller", "LQR", "Observation", "Passive"]
