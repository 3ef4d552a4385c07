"""The controller side of HIL: any controller the registry builds, in its own process,
answering the plant's measurements over UDP (:mod:`.protocol`, docs/hil.md). A controller
side that stops on an error or an interrupt says BYE, so the plant stops at once.

The plant's WELCOME names the vehicle, the control period, the speed and the actuator
limit (and on the rig how it carries the vehicle); the controller is built for them
(``make_controller``, represented on the rig as ``quartercar run`` does it), reset, and each
measurement answered with its command clipped to the actuator limit. A measurement seen
again (the plant retransmits in lockstep) is answered with the same reply, never computed
twice. The run ends at the plant's END.
"""

from __future__ import annotations

import dataclasses
import socket
import time
from typing import Any

import numpy as np

from ..controllers import Observation
from ..errors import InputError
from ..params import Vehicle
from ..registry import make_controller
from ..rig_spec import RigSpec
from ..spec import ControllerSpec, represent_controller
from . import protocol as wire

# Once the ticks run, a plant silent this long is gone (killed, or its machine): the
# controller exits rather than wait (a paced plant sends every tick, a lockstep one
# retransmits every 0.2 s).
RUN_SILENCE_S = 0.5


class PlantLost(RuntimeError):
    """The plant went silent mid-run or refused the link (its port closed): it is gone."""


def from_json(cls: Any, payload: dict[str, Any]) -> Any:
    """The dataclass ``cls`` (:class:`Vehicle`, :class:`RigSpec`) of a WELCOME's object (its lists as tuples)."""
    names = {f.name for f in dataclasses.fields(cls)}
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in payload.items() if k in names})


def vehicle_from(payload: dict[str, Any]) -> Vehicle:
    """The :class:`Vehicle` of a WELCOME's ``vehicle`` object."""
    return from_json(Vehicle, payload)


def controller_for(spec: ControllerSpec, welcome: dict[str, Any]) -> ControllerSpec:
    """``spec`` as ``quartercar run`` applies it to the plant the WELCOME describes: on the
    rig, represented for how the rig carries the vehicle (:func:`represent_controller`)."""
    rep = welcome.get("represent")
    if not isinstance(rep, dict):
        return spec
    return represent_controller(spec, vehicle_from(rep["vehicle"]), from_json(RigSpec, rep["rig"]), rep["masses"])


def run_controller(spec: ControllerSpec, host: str, port: int, wait_s: float = 30.0, idle_s: float = 30.0) -> str:
    """Answer the plant at ``host:port`` with the controller ``spec`` names until it ends the run.

    Returns
    -------
    str
        The plant's reason for ending the run.

    Raises
    ------
    InputError
        No plant answered within ``wait_s``, or the controller cannot run over the link
        (it asks for an identification experiment).
    PlantLost
        The plant went away: silent for :data:`RUN_SILENCE_S` once the ticks run (for
        ``idle_s`` before the first), or its port closed.
    """
    plant = (host, port)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.settimeout(0.2)
        hello = wire.pack_json(wire.HELLO, {"controller": spec.name, "protocol": wire.VERSION})
        end = time.monotonic() + wait_s
        welcome = None
        while welcome is None:
            if time.monotonic() > end:
                raise InputError(f"no plant answered at {host}:{port} within {wait_s:g} s")
            sock.sendto(hello, plant)
            try:
                data, addr = sock.recvfrom(65536)
                welcome = wire.unpack_json(data, wire.WELCOME)
            except (TimeoutError, ConnectionRefusedError, wire.Malformed):
                continue
        # From here on only the plant's address: a closed port (the plant killed) then
        # comes back as ECONNREFUSED on loopback, at once.
        sock.connect(plant)
        try:
            return _answer(sock, plant, spec, welcome, idle_s)
        except PlantLost:
            raise  # no one to say BYE to
        except BaseException as exc:
            # The plant stops at once rather than after its missed replies.
            bye = wire.pack_json(wire.BYE, {"reason": str(exc) or type(exc).__name__})
            for _ in range(3):
                try:
                    sock.sendto(bye, plant)
                except OSError:
                    break  # the plant is gone too
            raise


def _answer(
    sock: socket.socket, plant: tuple[str, int], spec: ControllerSpec, welcome: dict[str, Any], idle_s: float
) -> str:
    """The run after the WELCOME: build the controller, READY, answer until END."""
    veh = vehicle_from(welcome["vehicle"])
    dt, speed, limit = float(welcome["control_dt_s"]), float(welcome["speed_mps"]), float(welcome["force_limit_N"])
    ctrl = make_controller(controller_for(spec, welcome), veh, dt)
    if ctrl.identification_request is not None:
        raise InputError(f"controller {spec.name!r} asks for an identification experiment, which HIL v1 cannot run")
    ctrl.reset()
    n_prev = int(ctrl.preview_samples)
    ready = wire.pack_json(wire.READY, {"name": ctrl.name, "describe": ctrl.describe(), "preview_samples": n_prev})
    sock.sendto(ready, plant)
    # Short polls once the ticks run, so a silent plant is noticed within RUN_SILENCE_S.
    sock.settimeout(0.1)
    last_seq, last_reply = -1, b""
    started = False
    quiet_since = time.monotonic()
    while True:
        try:
            data, addr = sock.recvfrom(65536)
        except TimeoutError:
            quiet = time.monotonic() - quiet_since
            if started and quiet > RUN_SILENCE_S:
                raise PlantLost(f"the plant at {plant[0]}:{plant[1]} went silent mid-run ({quiet:.2f} s)") from None
            if not started:
                try:
                    sock.sendto(ready, plant)
                except ConnectionRefusedError:
                    raise PlantLost(f"the plant at {plant[0]}:{plant[1]} is gone (its port is closed)") from None
            if quiet > idle_s:
                raise PlantLost(f"the plant at {plant[0]}:{plant[1]} was silent for {idle_s:g} s") from None
            continue
        except ConnectionRefusedError:
            raise PlantLost(f"the plant at {plant[0]}:{plant[1]} is gone (its port is closed)") from None
        if addr != plant:
            continue
        quiet_since = time.monotonic()
        try:
            kind, seq = wire.header(data)
            if kind == wire.END:
                return str(wire.unpack_json(data, wire.END).get("reason", ""))
            if kind == wire.WELCOME:
                sock.sendto(ready, plant)
                continue
            m = wire.unpack_measurement(data, n_prev)
        except wire.Malformed:
            continue
        started = True
        if m.seq == last_seq:
            try:
                sock.sendto(last_reply, plant)
            except ConnectionRefusedError:
                raise PlantLost(f"the plant at {plant[0]}:{plant[1]} is gone (its port is closed)") from None
            continue
        if m.seq < last_seq:
            continue
        y = m.measured
        obs = Observation(m.t_s, y[0], y[1], y[2], y[3], y[4], y[5], y[6], np.array(m.preview), speed)
        u = float(ctrl(obs))
        if u == u:  # a NaN goes as it is: the plant counts and refuses it
            u = min(max(u, -limit), limit)
        last_seq, last_reply = m.seq, wire.pack_reply(m.seq, u)
        try:
            sock.sendto(last_reply, plant)
        except ConnectionRefusedError:
            raise PlantLost(f"the plant at {plant[0]}:{plant[1]} is gone (its port is closed)") from None
