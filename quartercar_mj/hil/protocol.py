"""The HIL wire protocol, version 1 (docs/hil.md is its reference).

Every datagram starts with the same little-endian header: magic ``b"QCMJ"``, the protocol
version (uint16), the kind (uint16) and a sequence number (uint64). A measurement (plant
to controller) adds the tick time and the seven measurements (float64, the
:data:`~quartercar_mj.controllers.base.OBSERVED` order) and the road preview agreed in the
handshake; a reply (controller to plant) adds the force (float64). The handshake and the
end of a run carry a UTF-8 JSON object after the header.
"""

from __future__ import annotations

import json
import math
import struct
from dataclasses import dataclass
from typing import Any

MAGIC = b"QCMJ"
VERSION = 1

# Kinds.
MEASUREMENT = 1  # plant -> controller: a tick's measurements
REPLY = 2  # controller -> plant: the force for a tick
END = 3  # plant -> controller: the run is over (JSON: {"reason": ...})
HELLO = 16  # controller -> plant: JSON {"controller": name, "protocol": VERSION}
WELCOME = 17  # plant -> controller: JSON: vehicle, control period, speed, force limit, ticks
READY = 18  # controller -> plant: JSON {"name", "describe", "preview_samples"}
BYE = 19  # controller -> plant: JSON {"reason": ...}; the controller stopped

HEADER = struct.Struct("<4sHHQ")  # 16 bytes
MEASURE = struct.Struct("<4sHHQd7d")  # 80 bytes, then preview float64s
REPLY_FMT = struct.Struct("<4sHHQd")  # 24 bytes
N_MEASURED = 7


class Malformed(ValueError):
    """A datagram that is not a valid one of the kind expected; ``reason`` is its counter name."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(detail)
        self.reason = reason


def header(data: bytes) -> tuple[int, int]:
    """``(kind, seq)`` of a datagram whose header is valid.

    Raises
    ------
    Malformed
        Shorter than the header (``size``), wrong magic (``magic``) or version (``version``).
    """
    if len(data) < HEADER.size:
        raise Malformed("size", f"{len(data)} bytes, shorter than the {HEADER.size}-byte header")
    magic, version, kind, seq = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise Malformed("magic", f"magic {magic!r}, not {MAGIC!r}")
    if version != VERSION:
        raise Malformed("version", f"protocol version {version}, not {VERSION}")
    return kind, seq


def expect(data: bytes, kind: int) -> int:
    """The sequence number of ``data``, a datagram of ``kind`` with a valid header.

    Raises
    ------
    Malformed
        A bad header (:func:`header`), or another kind (``kind``).
    """
    got, seq = header(data)
    if got != kind:
        raise Malformed("kind", f"kind {got}, not {kind}")
    return seq


def pack_measurement(seq: int, t_s: float, measured: tuple[float, ...] | list[float], preview=()) -> bytes:
    """A measurement datagram: 80 bytes and 8 per previewed road height."""
    n = len(preview)
    return MEASURE.pack(MAGIC, VERSION, MEASUREMENT, seq, t_s, *measured) + struct.pack(f"<{n}d", *preview)


@dataclass(frozen=True)
class Measurement:
    seq: int
    t_s: float
    measured: tuple[float, ...]
    preview: tuple[float, ...]


def unpack_measurement(data: bytes, n_preview: int) -> Measurement:
    """The measurement datagram ``data`` with ``n_preview`` road heights.

    Raises
    ------
    Malformed
    """
    expect(data, MEASUREMENT)
    if len(data) != MEASURE.size + 8 * n_preview:
        raise Malformed("size", f"{len(data)} bytes, not {MEASURE.size + 8 * n_preview}")
    fields = MEASURE.unpack_from(data)
    preview = struct.unpack_from(f"<{n_preview}d", data, MEASURE.size)
    return Measurement(fields[3], fields[4], tuple(fields[5:]), preview)


def pack_reply(seq: int, force_N: float) -> bytes:
    """A reply datagram (24 bytes)."""
    return REPLY_FMT.pack(MAGIC, VERSION, REPLY, seq, force_N)


def unpack_reply(data: bytes, force_limit_N: float) -> tuple[int, float]:
    """``(seq, force_N)`` of a reply datagram whose force is applicable.

    Raises
    ------
    Malformed
        Wrong size, magic, version or kind; a force that is not finite (``nonfinite``) or
        beyond ``force_limit_N`` (``beyond_actuator``).
    """
    expect(data, REPLY)
    if len(data) != REPLY_FMT.size:
        raise Malformed("size", f"{len(data)} bytes, not {REPLY_FMT.size}")
    _, _, _, seq, force = REPLY_FMT.unpack(data)
    if not math.isfinite(force):
        raise Malformed("nonfinite", f"force {force!r} is not finite")
    if abs(force) > force_limit_N:
        raise Malformed("beyond_actuator", f"force {force:g} N beyond the actuator's {force_limit_N:g} N")
    return seq, force


def pack_json(kind: int, payload: dict[str, Any], seq: int = 0) -> bytes:
    """A handshake or end datagram: the header and a UTF-8 JSON object."""
    return HEADER.pack(MAGIC, VERSION, kind, seq) + json.dumps(payload).encode()


def unpack_json(data: bytes, kind: int) -> dict[str, Any]:
    """The JSON object of a datagram of ``kind``.

    Raises
    ------
    Malformed
    """
    expect(data, kind)
    try:
        payload = json.loads(data[HEADER.size :].decode())
    except (UnicodeDecodeError, ValueError):
        raise Malformed("json", "its payload is not UTF-8 JSON") from None
    if not isinstance(payload, dict):
        raise Malformed("json", "its payload is not a JSON object")
    return payload
