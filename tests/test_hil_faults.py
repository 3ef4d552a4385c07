"""HIL faults (docs/hil.md "Faults"): the packet parser fuzzed (hypothesis), the plant gone
while the controller runs, Ctrl-C on either side, and a safe-stopped run folder holding the
trajectory up to the stop.

Timing is never asserted: a process "exits" within a generous timeout.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import struct
import subprocess
import threading
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_hil import QC, _serve, doc_client, plant_side

from quartercar_mj.hil import protocol as wire
from quartercar_mj.hil.client import PlantLost, run_controller
from quartercar_mj.hil.plant import SafeStop
from quartercar_mj.params import vehicle
from quartercar_mj.sim import simulate
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec

LIMIT = 15000.0
HDR = struct.Struct("<4sHHQ")

# Datagrams near the valid ones as well as arbitrary bytes: a valid header (or one field
# off) with any payload, so the fuzzer gets past the magic.
_magic = st.sampled_from([b"QCMJ", b"QCMK", b"\0\0\0\0"])
_version = st.sampled_from([1, 0, 2, 65535])
_kind = st.sampled_from(
    [wire.MEASUREMENT, wire.REPLY, wire.END, wire.HELLO, wire.WELCOME, wire.READY, wire.BYE, 0, 999]
)
_seq = st.integers(0, 2**64 - 1)
_near = st.builds(
    lambda m, v, k, s, tail: HDR.pack(m, v, k, s) + tail, _magic, _version, _kind, _seq, st.binary(max_size=200)
)
_force = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [LIMIT, -LIMIT, math.nextafter(LIMIT, math.inf)]
)
_reply = st.builds(lambda s, f: struct.pack("<4sHHQd", b"QCMJ", 1, 2, s, f), _seq, _force)
DATAGRAMS = st.binary(max_size=120) | _near | _reply


@settings(max_examples=200, deadline=None)
@given(data=DATAGRAMS)
def test_the_reply_parser_raises_only_its_error_and_accepts_only_a_valid_reply(data):
    try:
        seq, force = wire.unpack_reply(data, LIMIT)
    except wire.Malformed as exc:
        assert exc.reason in ("size", "magic", "version", "kind", "nonfinite", "beyond_actuator")
        return
    # Accepted: exactly the documented 24-byte reply with an applicable force.
    assert len(data) == 24
    assert struct.unpack_from("<4sHH", data) == (b"QCMJ", 1, 2)
    assert math.isfinite(force) and abs(force) <= LIMIT
    assert wire.pack_reply(seq, force) == data


@settings(max_examples=150, deadline=None)
@given(data=DATAGRAMS, n_preview=st.integers(0, 4))
def test_the_other_parsers_raise_only_their_error(data, n_preview):
    for parse in (
        lambda: wire.header(data),
        lambda: wire.unpack_measurement(data, n_preview),
        lambda: wire.unpack_json(data, wire.HELLO),
        lambda: wire.unpack_json(data, wire.BYE),
    ):
        try:
            parse()
        except wire.Malformed:
            pass
    try:
        m = wire.unpack_measurement(data, n_preview)
    except wire.Malformed:
        return
    assert len(data) == 80 + 8 * n_preview and data[:8] == b"QCMJ\x01\x00\x01\x00"
    assert wire.pack_measurement(m.seq, m.t_s, m.measured, m.preview) == data


def _spec(controller: str = "passive", duration_s: float = 2.0) -> RunSpec:
    return RunSpec(
        vehicle=vehicle("light"),
        road=RoadSpec(kind="curb"),
        speed_mps=10.0,
        controller=ControllerSpec(name=controller),
        duration_s=duration_s,
    )


def test_a_safe_stop_keeps_the_trajectory_up_to_the_stop():
    spec = _spec()
    stop, proxy = plant_side(spec, lambda port: doc_client(port, lambda y: -800.0 * y[1], bye_after=24), lockstep=True)
    assert isinstance(stop, SafeStop) and stop.tick == 25
    got = stop.result.trajectory
    assert len(got["t_s"]) == 25
    # The same ticks of the loop under the same law, computed in one process.
    from quartercar_mj.controllers import Controller

    class Law(Controller):
        name = "law"

        def __call__(self, obs):
            return -800.0 * obs.zd_s_mps

    want = simulate(spec, controller=Law()).trajectory
    for name in ("z_s_m", "z_u_m", "force_N", "tire_force_N"):
        np.testing.assert_array_equal(got[name], want[name][:25], err_msg=name)


def _fake_plant(close_after: int, vanish: str):
    """A plant that hands out ``close_after`` measurements, then closes its socket
    (``vanish="close"``) or falls silent with it open (``"silent"``)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]

    def serve():
        data, peer = sock.recvfrom(65536)  # HELLO
        welcome = {"vehicle": {"name": "light"}, "control_dt_s": 0.01, "speed_mps": 10.0, "force_limit_N": LIMIT}
        from dataclasses import asdict

        welcome["vehicle"] = asdict(vehicle("light"))
        sock.sendto(wire.pack_json(wire.WELCOME, welcome), peer)
        while wire.header(sock.recvfrom(65536)[0])[0] != wire.READY:
            pass
        for k in range(close_after):
            sock.sendto(wire.pack_measurement(k, 0.01 * k, (0.0,) * 7), peer)
            sock.recvfrom(65536)
        if vanish == "close":
            sock.close()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    return port, sock, thread


@pytest.mark.parametrize("vanish", ["close", "silent"])
def test_the_controller_exits_when_the_plant_is_gone(vanish):
    port, sock, thread = _fake_plant(5, vanish)
    outcome = []

    def control():
        try:
            run_controller(ControllerSpec(name="passive"), "127.0.0.1", port, wait_s=10)
        except PlantLost as exc:
            outcome.append(str(exc))

    worker = threading.Thread(target=control, daemon=True)
    worker.start()
    worker.join(20)  # generous: a loaded machine; docs/hil.md gives the measured time
    assert not worker.is_alive() and outcome, "the controller did not notice the plant was gone"
    # A closed port is heard only when the controller sends (it answers measurements):
    # both ways end as silence here.
    assert "went silent mid-run" in outcome[0] or (vanish == "close" and "port is closed" in outcome[0])
    thread.join(5)
    sock.close()


# ---------------------------------------------------------------------------------------
# The two commands as processes: Ctrl-C and SIGKILL.


def _sigint_default() -> None:
    """In the child: SIGINT at its default, whatever this test runner was started with (a
    job started with ``&`` by a shell without job control ignores SIGINT, and its children
    inherit that: their Ctrl-C would never arrive)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(tmp_path, *serve_options):
    serve, port = _serve(tmp_path, "--duration", "30", "--out", "hil", *serve_options)
    control = subprocess.Popen(
        [*QC, "hil", "control", "--port", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_sigint_default,
    )
    assert serve.stdout is not None
    line = serve.stdout.readline()
    assert line.startswith("hil serve: controller passive"), line
    time.sleep(1.0)  # ticks running
    return serve, control


@pytest.mark.slow
def test_ctrl_c_on_the_plant_stops_both_and_leaves_a_checkable_folder(tmp_path):
    serve, control = _start(tmp_path)
    serve.send_signal(signal.SIGINT)
    _, err = serve.communicate(timeout=60)
    c_out, c_err = control.communicate(timeout=30)
    assert serve.returncode == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "safe stop" in lines[0] and "interrupted (SIGINT)" in lines[0]
    assert control.returncode == 0 and "interrupted (SIGINT)" in c_out, c_err
    folder = tmp_path / "hil"
    record = json.loads((folder / "run.json").read_text())
    assert record["hil"]["stopped"] == "interrupted (SIGINT)"
    rows = np.genfromtxt(folder / "trajectory.csv", delimiter=",", names=True)
    assert 0 < rows.size < 3000 and rows["t_s"][-1] == pytest.approx(0.01 * (rows.size - 1))
    check = subprocess.run([*QC, "check", str(folder)], capture_output=True, text=True)
    assert check.returncode == 0, check.stdout + check.stderr


@pytest.mark.slow
def test_ctrl_c_on_the_controller_stops_both(tmp_path):
    serve, control = _start(tmp_path)
    control.send_signal(signal.SIGINT)
    c_out, c_err = control.communicate(timeout=30)
    _, err = serve.communicate(timeout=60)
    assert control.returncode == 130 and len(c_err.strip().splitlines()) == 1 and "interrupted" in c_err
    assert serve.returncode == 1 and "the controller stopped" in err
    assert subprocess.run([*QC, "check", str(tmp_path / "hil")], capture_output=True).returncode == 0


@pytest.mark.slow
def test_a_killed_plant_ends_the_controller_in_one_line(tmp_path):
    serve, control = _start(tmp_path)
    os.kill(serve.pid, signal.SIGKILL)
    serve.wait(10)
    _, c_err = control.communicate(timeout=30)
    lines = c_err.strip().splitlines()
    assert control.returncode == 1 and len(lines) == 1, c_err
    assert "went silent mid-run" in lines[0] or "port is closed" in lines[0]


def test_replies_past_the_deadline_are_counted_late_and_never_applied():
    # A deadline no reply can meet stands for a plant behind its schedule: every reply is
    # read and counted late (stale), none applied, every tick a miss with the zero held.
    spec = _spec(duration_s=0.3)
    result, proxy = plant_side(spec, lambda port: doc_client(port, lambda y: 500.0), deadline_s=1e-9, max_misses=1000)
    c = proxy.counts
    n = spec.n_ticks
    assert c["ok"] == 0 and c["missed"] == n
    assert c["stale"] >= n - 2  # the last replies may come after the run
    assert not result.trajectory["force_N"].any()
