"""The plant side of HIL: a controller proxy that the one stepping loop
(:func:`quartercar_mj.loop.drive`) calls like any controller.

Each call forwards the tick's :class:`~quartercar_mj.controllers.Observation` over UDP
(:mod:`.protocol`) and returns the force of the reply carrying the tick's sequence
number. Paced (the default), the tick starts at ``t0 + k * dt`` on the wall clock
(``time.perf_counter``: sleep to 300 us before, then spin) and a reply counts only if it
arrives before the tick's deadline; a missing one holds the last force (or zero) and is
counted, and :attr:`RemoteController.max_misses` consecutive misses (a controller hung
silent) raise :class:`SafeStop`. The socket is connected to the controller, so a
controller whose port closed (killed: on loopback the kernel answers the next measurement
with ICMP port unreachable, ECONNREFUSED on the connected socket) stops the run at that
tick.
In lockstep the plant waits for every reply (retransmitting the measurement), so the run
is the one ``quartercar run`` computes. The proxy offers no linear law, so ``drive``
takes its Python loop; physics are never duplicated here.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
import os
import select
import socket
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..controllers import Controller, Observation
from ..loop import Halt
from ..plants.base import Plant
from . import protocol as wire

SPIN_S = 300e-6  # sleep to this long before a tick's start, spin the rest
RETRANSMIT_S = 0.2  # lockstep: resend a measurement not answered within this


class SafeStop(Halt):
    """The plant stopped the run safely (actuator to zero, road to rest); the message says why."""

    def __init__(self, reason: str, tick: int) -> None:
        super().__init__(reason)
        self.tick = tick


COUNTERS = (
    "ok",
    "missed",
    "stale",
    "duplicate",
    "ahead",
    "size",
    "magic",
    "version",
    "kind",
    "json",
    "nonfinite",
    "beyond_actuator",
    "foreign",
)


# The counters of datagrams refused as malformed (never applied).
MALFORMED = ("ahead", "size", "magic", "version", "kind", "json", "nonfinite", "beyond_actuator", "foreign")


@dataclass
class Timing:
    """Per-tick timing: scheduled start [s from the run's start], its lateness, the
    request-to-reply latency (NaN on a miss) [us], whether the reply was missed, the force applied [N]."""

    scheduled_s: list[float] = field(default_factory=list)
    start_late_us: list[float] = field(default_factory=list)
    latency_us: list[float] = field(default_factory=list)
    missed: list[bool] = field(default_factory=list)
    force_N: list[float] = field(default_factory=list)

    def write_csv(self, path) -> None:
        data = np.column_stack(
            [
                np.arange(len(self.missed)),
                self.scheduled_s,
                self.start_late_us,
                self.latency_us,
                np.asarray(self.missed, int),
                self.force_N,
            ]
        )
        np.savetxt(
            path,
            data.reshape(-1, 6),
            delimiter=",",
            header="tick,scheduled_s,start_late_us,latency_us,missed,force_N",
            comments="",
            fmt=["%d", "%.6f", "%.1f", "%.1f", "%d", "%.10g"],
        )

    def summary(self) -> dict[str, Any]:
        """Percentiles of the lateness and latency [us] (NaN-free samples)."""

        def pct(values: list[float]) -> dict[str, float]:
            v = np.asarray(values, float)
            v = v[np.isfinite(v)]
            if not v.size:
                return {}
            return {k: float(np.percentile(v, q)) for k, q in (("p50", 50), ("p99", 99))} | {"max": float(v.max())}

        return {"start_late_us": pct(self.start_late_us), "latency_us": pct(self.latency_us)}


def safe_stop(plant: Plant, road_m: float) -> None:
    """Actuator to zero and the road to rest at height ``road_m`` [m] (where the road is an
    input: the rig's shaker held, no rate); the run steps no further."""
    plant.set_force(0.0)
    if plant.road_input:
        plant.set_road(road_m, 0.0, 0.0)


def realtime_grants() -> dict[str, str]:
    """Try ``SCHED_FIFO`` and ``mlockall``; what was granted (or why not), never an error."""
    out = {}
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))  # type: ignore[attr-defined]
        out["sched_fifo"] = "granted"
    except (AttributeError, OSError) as exc:
        out["sched_fifo"] = f"not granted ({getattr(exc, 'strerror', None) or exc})"
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        if libc.mlockall(3) == 0:  # MCL_CURRENT | MCL_FUTURE
            out["mlockall"] = "granted"
        else:
            out["mlockall"] = f"not granted ({os.strerror(ctypes.get_errno())})"
    except (AttributeError, OSError) as exc:
        out["mlockall"] = f"not granted ({exc})"
    return out


def await_controller(sock: socket.socket, welcome: dict[str, Any], wait_s: float) -> tuple[Any, dict, dict]:
    """The handshake on a bound socket: a HELLO, the WELCOME answered, a READY.

    Returns ``(peer address, hello, ready)``.

    Raises
    ------
    SafeStop
        No controller completed the handshake within ``wait_s``.
    """
    end = time.monotonic() + wait_s
    peer, hello = None, {}
    while True:
        left = end - time.monotonic()
        if left <= 0:
            raise SafeStop(f"no controller completed the handshake within {wait_s:g} s", 0)
        sock.settimeout(left)
        try:
            data, addr = sock.recvfrom(65536)
        except TimeoutError:
            continue
        try:
            kind, _ = wire.header(data)
            if kind == wire.HELLO:
                hello, peer = wire.unpack_json(data, wire.HELLO), addr
                sock.sendto(wire.pack_json(wire.WELCOME, welcome), addr)
            elif kind == wire.READY and addr == peer:
                return peer, hello, wire.unpack_json(data, wire.READY)
            elif kind == wire.BYE and addr == peer:
                raise SafeStop(_left(data), 0)
        except wire.Malformed:
            continue


def _left(data: bytes) -> str:
    """The safe stop's reason for a controller's BYE."""
    try:
        reason = wire.unpack_json(data, wire.BYE).get("reason", "")
    except wire.Malformed:
        reason = ""
    return f"the controller stopped ({reason or 'no reason given'})"


class RemoteController(Controller):
    """The controller of the other process, as :func:`~quartercar_mj.loop.drive` calls it.

    Parameters
    ----------
    sock : socket.socket
        Bound, the handshake done (:func:`await_controller`).
    peer : address
        The controller's address; datagrams from elsewhere are counted (``foreign``).
    ready : dict
        The controller's READY (``name``, ``describe``, ``preview_samples``).
    control_dt_s, force_limit_N : float
    lockstep : bool
        Wait for every reply instead of pacing to the wall clock.
    deadline_s : float
        Paced: a reply counts if it arrives this long after the tick's scheduled start.
    max_misses : int
        Consecutive misses (paced), or seconds without an answer (lockstep), before :class:`SafeStop`.
    hold : bool
        On a miss hold the last applied force (``False``: apply zero).

    The socket is connected to ``peer`` here: the kernel then drops another address's
    datagrams, and reports the controller's closed port (ECONNREFUSED), on which the run
    stops safely at the tick it is heard.
    """

    def __init__(
        self,
        sock: socket.socket,
        peer: Any,
        ready: dict[str, Any],
        *,
        control_dt_s: float,
        force_limit_N: float,
        lockstep: bool = False,
        deadline_s: float | None = None,
        max_misses: int = 10,
        hold: bool = True,
        lockstep_timeout_s: float = 5.0,
    ) -> None:
        self.sock, self.peer, self.ready = sock, peer, ready
        self.name = str(ready.get("name", "remote"))
        self.preview_samples = int(ready.get("preview_samples", 0))
        self.dt, self.limit, self.lockstep = control_dt_s, force_limit_N, lockstep
        self.deadline_s = control_dt_s / 2 if deadline_s is None else deadline_s
        self.max_misses, self.hold, self.lockstep_timeout_s = max_misses, hold, lockstep_timeout_s
        sock.connect(peer)
        self.reset()

    def reset(self) -> None:
        self.interrupted = ""  # the signal's name once hil serve is interrupted: a safe stop at the next tick
        self.k = 0
        self.t0: float | None = None
        self.last_force = 0.0
        self.consecutive = 0
        self.answered: set[int] = set()
        self.counts = dict.fromkeys(COUNTERS, 0)
        self.timing = Timing()
        self.road_m = 0.0  # the road height of the last tick, where a safe stop holds it
        self.last_reply_tick = -1  # the last tick whose reply was applied
        self.last_heard_tick = -1  # the last tick a reply arrived for, in time or late

    def describe(self) -> dict[str, Any]:
        info = self.ready.get("describe")
        return dict(info) if isinstance(info, dict) else {"name": self.name}

    def _send(self, k: int, obs: Observation) -> None:
        measured = (
            obs.z_s_m,
            obs.zd_s_mps,
            obs.zdd_s_mps2,
            obs.z_u_m,
            obs.zd_u_mps,
            obs.road_m,
            obs.road_rate_mps,
        )
        self.sock.sendto(wire.pack_measurement(k, obs.t_s, measured, obs.preview_m.tolist()), self.peer)

    def _receive(self, k: int, timeout_s: float) -> float | None:
        """The force of the reply to tick ``k`` arriving within ``timeout_s``; every
        other datagram read meanwhile is counted, none applied."""
        end = time.perf_counter() + timeout_s
        while True:
            left = end - time.perf_counter()
            if left <= 0 and self.lockstep:
                return None
            # Paced, past the deadline (a plant behind its schedule) the datagrams already
            # in are still read and counted (a reply then is late), never applied.
            ready, _, _ = select.select([self.sock], [], [], max(left, 0.0))
            if not ready:
                return None
            data, addr = self.sock.recvfrom(65536)
            if addr != self.peer:
                self.counts["foreign"] += 1
                continue
            try:
                kind, _ = wire.header(data)
                if kind in (wire.HELLO, wire.READY):
                    continue  # a repeated handshake datagram, not a reply
                if kind == wire.BYE:
                    raise SafeStop(_left(data), k)
                seq, force = wire.unpack_reply(data, self.limit)
            except wire.Malformed as exc:
                self.counts[exc.reason] += 1
                continue
            if seq <= k:
                self.last_heard_tick = max(self.last_heard_tick, seq)
            if seq == k and left > 0:
                self.answered.add(seq)
                return force
            if seq == k:
                self.answered.add(seq)  # in, but after its deadline: late
                self.counts["stale"] += 1
                continue
            if seq in self.answered:
                self.counts["duplicate"] += 1
            elif seq < k:
                self.counts["stale"] += 1
            else:
                self.counts["ahead"] += 1

    def _exchange(self, k: int, obs: Observation, scheduled: float, sent: float) -> float | None:
        """Send tick ``k``'s measurement and wait for its reply (lockstep: retransmitting);
        the force, or ``None`` on a miss.

        Raises
        ------
        ConnectionRefusedError
            The controller's port is closed.
        SafeStop
            Interrupted, a BYE, or no reply in lockstep within its timeout.
        """
        self._send(k, obs)
        if not self.lockstep:
            return self._receive(k, scheduled + self.deadline_s - time.perf_counter())
        force = self._receive(k, RETRANSMIT_S)
        while force is None:
            if self.interrupted:
                raise SafeStop(f"interrupted ({self.interrupted})", k)
            if time.perf_counter() - sent > self.lockstep_timeout_s:
                raise SafeStop(f"no reply to tick {k} within {self.lockstep_timeout_s:g} s (lockstep)", k)
            self._send(k, obs)
            force = self._receive(k, RETRANSMIT_S)
        return force

    def _bye_before_close(self, k: int) -> None:
        """After the closed port is reported: a BYE the controller sent before it closed
        (still queued behind the error) gives the stop its reason.

        Raises
        ------
        SafeStop
            A BYE was queued.
        """
        # select, not MSG_DONTWAIT: the handshake left the socket a timeout, and Python waits
        # that long for a socket with a timeout to be readable before the call, whatever the
        # flags (a killed controller's stop came up to --wait seconds late).
        while select.select([self.sock], [], [], 0.0)[0]:
            try:
                data = self.sock.recv(65536)
            except OSError:  # the error that made the socket readable: no BYE
                return
            try:
                if wire.header(data)[0] == wire.BYE:
                    raise SafeStop(_left(data), k)
            except wire.Malformed:
                continue

    def __call__(self, obs: Observation) -> float:
        k = self.k
        if self.interrupted:
            raise SafeStop(f"interrupted ({self.interrupted})", k)
        self.k += 1
        self.road_m = obs.road_m
        now = time.perf_counter()
        if self.t0 is None:
            self.t0 = now
        scheduled = self.t0 + k * self.dt
        if not self.lockstep:
            remaining = scheduled - now - SPIN_S
            if remaining > 0:
                time.sleep(remaining)
            while time.perf_counter() < scheduled:
                pass
        sent = time.perf_counter()
        gone = False
        try:
            force = self._exchange(k, obs, scheduled, sent)
        except ConnectionRefusedError:
            force, gone = None, True
            self._bye_before_close(k)
        got = time.perf_counter()
        t = self.timing
        t.scheduled_s.append(scheduled - self.t0)
        t.start_late_us.append(math.nan if self.lockstep else (sent - scheduled) * 1e6)
        t.missed.append(force is None)
        if force is None:
            self.counts["missed"] += 1
            self.consecutive += 1
            t.latency_us.append(math.nan)
            force = self.last_force if self.hold else 0.0
            t.force_N.append(force)
            if gone:
                raise SafeStop(
                    f"the controller's port is closed (ECONNREFUSED at tick {k}; last reply "
                    f"heard at tick {self.last_heard_tick}): the controller is gone",
                    k,
                )
            if self.consecutive >= self.max_misses:
                raise SafeStop(
                    f"{self.consecutive} consecutive replies missed (ticks {k - self.consecutive + 1}..{k})", k
                )
        else:
            self.counts["ok"] += 1
            self.consecutive = 0
            self.last_reply_tick = k
            t.latency_us.append((got - sent) * 1e6)
            t.force_N.append(force)
        self.last_force = force
        return force

    def end(self, reason: str) -> None:
        """Tell the controller the run is over (three times: UDP may drop one); a controller
        already gone (its port closed) is not an error."""
        for _ in range(3):
            try:
                self.sock.sendto(wire.pack_json(wire.END, {"reason": reason}, self.k), self.peer)
            except OSError:
                return
