"""Default output folder names: a readable stem plus a short hash of everything that
changes the result, so that two different results never share a folder by default.

``logs/run-light-curb-lqr-10mps-3f2a9c1e``: the stem names the vehicle, road, controller
and speed (and the tire or plant when not the default); the last 8 hex digits are the
start of the result's key (:meth:`quartercar_mj.spec.RunSpec.key` for a run), which
covers every option (weights, ``--param`` values, ``--set`` overrides, seed, timing).
"""

from __future__ import annotations

import re
from pathlib import Path

HASH_CHARS = 8
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


def safe_name(text: str) -> str:
    """``text`` with every run of characters outside ``[A-Za-z0-9._-]`` (a ``:`` of
    ``module:callable``, ``/``, spaces) replaced by one ``_``; never empty, never a dot name."""
    name = _UNSAFE.sub("_", text).lstrip(".")
    return name or "_"


def default_out(stem: str, *parts: str, key: str) -> Path:
    """``logs/STEM-PART-...-HASH`` (each part made :func:`safe_name`, empty parts left out)."""
    words = [stem, *(p for p in parts if p), key[:HASH_CHARS]]
    return Path("logs") / safe_name("-".join(words))
