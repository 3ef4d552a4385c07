"""Hardware in the loop (docs/hil.md): the wire protocol, a client written from the page
alone, lockstep equal to ``quartercar run``, pacing, misses and the safe stop.

Real-time tests assert on counts with generous margins, never on timings.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest

from quartercar_mj.controllers import Controller
from quartercar_mj.errors import InputError
from quartercar_mj.hil import protocol as wire
from quartercar_mj.hil.client import run_controller
from quartercar_mj.hil.plant import RemoteController, SafeStop, await_controller
from quartercar_mj.params import vehicle
from quartercar_mj.registry import make_controller
from quartercar_mj.sim import simulate
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec

LIMIT = 15000.0


def _spec(controller: str = "passive", duration_s: float = 0.5) -> RunSpec:
    return RunSpec(
        vehicle=vehicle("light"),
        road=RoadSpec(kind="curb"),
        speed_mps=10.0,
        controller=ControllerSpec(name=controller),
        duration_s=duration_s,
    )


# ---------------------------------------------------------------------------------------
# A second client, written only from docs/hil.md's tables (no project code).

HDR = "<4sHHQ"  # magic, version, kind, seq: 16 bytes


def doc_client(
    port: int,
    law,
    misbehave: bool = False,
    answer_ticks: int | None = None,
    stop=None,
    bye_after: int | None = None,
    close_after: int | None = None,
) -> None:
    """Handshake, then answer each measurement with ``law(measurements)``; with
    ``misbehave`` send every malformed kind of reply first, a stale and a duplicate one;
    answer only the first ``answer_ticks`` ticks; say BYE after answering tick ``bye_after``;
    close the socket after answering tick ``close_after``."""
    plant = ("127.0.0.1", port)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.settimeout(0.2)
    hello = struct.pack(HDR, b"QCMJ", 1, 16, 0) + json.dumps({"controller": "doc-client", "protocol": 1}).encode()
    while True:
        s.sendto(hello, plant)
        try:
            data, _ = s.recvfrom(65536)
        except TimeoutError:
            continue
        if struct.unpack_from(HDR, data)[2] == 17:
            break
    ready = struct.pack(HDR, b"QCMJ", 1, 18, 0) + json.dumps({"name": "doc-client", "preview_samples": 0}).encode()
    s.sendto(ready, plant)

    def reply(seq: int, force: float, magic: bytes = b"QCMJ", version: int = 1) -> bytes:
        return struct.pack("<4sHHQd", magic, version, 2, seq, force)

    try:
        while stop is None or not stop.is_set():
            try:
                data, _ = s.recvfrom(65536)
            except TimeoutError:
                continue
            magic, version, kind, seq = struct.unpack_from(HDR, data)
            if kind == 3:
                return
            if kind != 1 or len(data) != 80:
                continue
            t, *y = struct.unpack_from("<8d", data, 16)
            if answer_ticks is not None and seq >= answer_ticks:
                continue
            force = law(y)
            if misbehave:
                for bad in (
                    reply(seq, force)[:20],  # wrong size
                    reply(seq, force) + b"\0",  # wrong size
                    reply(seq, force, magic=b"XXXX"),
                    reply(seq, force, version=2),
                    reply(seq, math.nan),
                    reply(seq, math.inf),
                    reply(seq, 2 * LIMIT),
                    reply(seq - 1, force) if seq else reply(seq + 5, force),  # stale (ahead at tick 0)
                ):
                    s.sendto(bad, plant)
            s.sendto(reply(seq, force), plant)
            if misbehave:
                s.sendto(reply(seq, force), plant)  # duplicate
            if seq == bye_after:
                s.sendto(struct.pack(HDR, b"QCMJ", 1, 19, 0) + json.dumps({"reason": "testing"}).encode(), plant)
                return
            if seq == close_after:
                return
    finally:
        s.close()


def plant_side(spec: RunSpec, client, **proxy_options):
    """Bind, start ``client(port)`` in a thread, handshake, and run ``spec`` with the proxy."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    thread = threading.Thread(target=client, args=(port,), daemon=True)
    thread.start()
    welcome = {
        "vehicle": {"name": spec.vehicle.name},
        "control_dt_s": spec.control_dt_s,
        "speed_mps": spec.speed_mps,
        "force_limit_N": LIMIT,
        "n_ticks": spec.n_ticks,
    }
    welcome["vehicle"] = asdict(spec.vehicle)
    peer, hello, ready = await_controller(sock, welcome, 10.0)
    proxy = RemoteController(sock, peer, ready, control_dt_s=spec.control_dt_s, force_limit_N=LIMIT, **proxy_options)
    try:
        result = simulate(spec, controller=proxy)
    except SafeStop as stop:
        proxy.end("stopped")
        sock.close()
        thread.join(5)
        return stop, proxy
    proxy.end("done")
    thread.join(5)
    sock.close()
    return result, proxy


# ---------------------------------------------------------------------------------------


def test_the_documented_layout():
    m = wire.pack_measurement(7, 0.07, (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0))
    assert len(m) == 80 and m[:4] == b"QCMJ"
    assert struct.unpack("<4sHHQ8d", m) == (b"QCMJ", 1, 1, 7, 0.07, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0)
    r = wire.pack_reply(7, -12.5)
    assert r == struct.pack("<4sHHQd", b"QCMJ", 1, 2, 7, -12.5)
    assert wire.unpack_reply(r, LIMIT) == (7, -12.5)
    got = wire.unpack_measurement(wire.pack_measurement(3, 0.5, tuple(range(7)), (0.1, 0.2)), 2)
    assert got.seq == 3 and got.preview == (0.1, 0.2) and len(got.measured) == 7


@pytest.mark.parametrize(
    "data,reason",
    [
        (wire.pack_reply(1, 1.0)[:23], "size"),
        (wire.pack_reply(1, 1.0) + b"\0", "size"),
        (b"QC", "size"),
        (b"XXXX" + wire.pack_reply(1, 1.0)[4:], "magic"),
        (struct.pack("<4sHHQd", b"QCMJ", 9, 2, 1, 1.0), "version"),
        (struct.pack("<4sHHQd", b"QCMJ", 1, 1, 1, 1.0), "kind"),
        (wire.pack_reply(1, math.nan), "nonfinite"),
        (wire.pack_reply(1, -math.inf), "nonfinite"),
        (wire.pack_reply(1, LIMIT * 1.001), "beyond_actuator"),
    ],
)
def test_a_malformed_reply_is_refused(data, reason):
    with pytest.raises(wire.Malformed) as exc:
        wire.unpack_reply(data, LIMIT)
    assert exc.value.reason == reason


def test_a_client_written_from_the_page_closes_the_loop_and_its_bad_replies_are_never_applied():
    spec = _spec(duration_s=0.3)
    result, proxy = plant_side(
        spec, lambda port: doc_client(port, lambda y: -1000.0 * y[1], misbehave=True), lockstep=True
    )
    n = spec.n_ticks
    c = proxy.counts
    assert c["ok"] == n and c["missed"] == 0
    for reason in ("magic", "version", "beyond_actuator"):
        assert c[reason] == n, reason
    assert c["size"] == c["nonfinite"] == 2 * n
    # The reply to the previous tick again, and this tick's twice: duplicates (the last
    # tick's second reply may come after the end); at tick 0 a reply to a tick not yet sent.
    assert c["ahead"] == 1 and c["stale"] == 0
    assert 2 * n - 2 <= c["duplicate"] <= 2 * n - 1
    # The force applied at every tick is exactly the law on the measurement the client got.
    want = -1000.0 * result.trajectory["zd_s_mps"]
    np.testing.assert_array_equal(result.trajectory["force_N"], want)
    assert result.controller_info == {"name": "doc-client"}


class PythonLoop(Controller):
    """A controller as itself, minus its linear law: the loop's Python path."""

    def __init__(self, inner: Controller) -> None:
        self.inner, self.name, self.preview_samples = inner, inner.name, inner.preview_samples

    def __call__(self, obs):
        return self.inner(obs)

    def reset(self) -> None:
        self.inner.reset()


@pytest.mark.parametrize("controller", ["passive", "lqr"])
def test_lockstep_is_the_run_quartercar_run_computes(controller):
    spec = _spec(controller, duration_s=1.0)
    # The loop's Python path: the compiled one (quartercar run's, for a linear law) sums the
    # same law in another order, ~1 ulp apart (equal in trajectory.csv's 10 digits, the slow test).
    want = simulate(spec, controller=PythonLoop(make_controller(spec.controller, spec.vehicle, 0.01))).trajectory
    got, proxy = plant_side(
        spec, lambda port: run_controller(ControllerSpec(name=controller), "127.0.0.1", port, wait_s=10), lockstep=True
    )
    assert proxy.counts["ok"] == spec.n_ticks
    for name in want.names:
        if name == "force_cmd_N":  # the command as sent: clipped by the controller side
            np.testing.assert_array_equal(got.trajectory[name], np.clip(want[name], -LIMIT, LIMIT))
        else:
            np.testing.assert_array_equal(got.trajectory[name], want[name], err_msg=name)


def test_paced_ticks_are_counted_and_a_held_force_is_the_last_one():
    spec = _spec(duration_s=0.5)
    result, proxy = plant_side(spec, lambda port: doc_client(port, lambda y: 100.0))
    n = spec.n_ticks
    c = proxy.counts
    assert c["ok"] + c["missed"] == n
    assert c["ok"] >= n // 2  # generous: the machine is shared
    assert len(proxy.timing.start_late_us) == n
    assert set(result.trajectory["force_N"][1:]) <= {100.0}


def test_late_replies_are_stale_and_never_applied():
    spec = _spec(duration_s=0.3)

    def late(y):
        time.sleep(0.007)  # past the 5 ms deadline of a 10 ms tick
        return 100.0

    result, proxy = plant_side(spec, lambda port: doc_client(port, late), max_misses=1000)
    c = proxy.counts
    assert c["missed"] >= spec.n_ticks // 2 and c["stale"] >= spec.n_ticks // 3
    assert c["ok"] + c["missed"] == spec.n_ticks
    # Held: zero until a reply made it in time, the replies' force after; a late one never.
    applied = result.trajectory["force_N"]
    assert set(applied.tolist()) <= {0.0, 100.0}
    if c["ok"] == 0:
        assert not applied.any()


def test_consecutive_misses_make_a_safe_stop():
    spec = _spec(duration_s=2.0)
    stop = threading.Event()
    outcome, proxy = plant_side(
        spec, lambda port: doc_client(port, lambda y: 50.0, answer_ticks=20, stop=stop), max_misses=5, hold=False
    )
    stop.set()
    assert isinstance(outcome, SafeStop)
    assert "5 consecutive replies missed" in str(outcome)
    assert proxy.counts["missed"] >= 5 and outcome.tick < spec.n_ticks
    missed = np.asarray(proxy.timing.missed)
    assert missed[-5:].all()
    assert np.asarray(proxy.timing.force_N)[-5:].tolist() == [0.0] * 5  # --on-miss zero


# ---------------------------------------------------------------------------------------
# The two commands, as processes.

QC = [sys.executable, "-m", "quartercar_mj"]


def _serve(tmp_path: Path, *options: str) -> tuple[subprocess.Popen, int]:
    serve = subprocess.Popen(
        [*QC, "hil", "serve", "--port", "0", "--no-log", "--wait", "60", *options],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    assert serve.stdout is not None
    line = serve.stdout.readline()
    assert "listening on 127.0.0.1:" in line, line + serve.stderr.read()
    return serve, int(line.rsplit(":", 1)[1])


@pytest.mark.slow
@pytest.mark.parametrize("plant", ["car", "rig"])
def test_hil_serve_lockstep_writes_the_run_quartercar_run_writes(tmp_path, plant):
    opts = ["--duration", "1", "--road", "curb", "--speed", "10", "--plant", plant]
    serve, port = _serve(tmp_path, "--lockstep", "--out", "hil", *opts)
    control = subprocess.run(
        [*QC, "hil", "control", "--port", str(port), "--controller", "lqr"], capture_output=True, text=True, timeout=120
    )
    out, err = serve.communicate(timeout=120)
    assert control.returncode == 0, control.stderr
    assert serve.returncode == 0, err
    subprocess.run([*QC, "run", "--controller", "lqr", "--no-log", "--out", "run", *opts], check=True, cwd=tmp_path)
    hil = np.genfromtxt(tmp_path / "hil" / "trajectory.csv", delimiter=",", names=True)
    run = np.genfromtxt(tmp_path / "run" / "trajectory.csv", delimiter=",", names=True)
    record = json.loads((tmp_path / "hil" / "run.json").read_text())
    limit = record["spec"]["vehicle"]["actuator_limit_N"]  # the rig's is the represented vehicle's
    assert hil.dtype.names == run.dtype.names
    for name in run.dtype.names:
        want = run[name]
        if name == "force_cmd_N":  # clipped by the controller side, as trajectory.csv writes it
            want = np.array([float(f"{v:.10g}") for v in np.clip(want, -limit, limit)])
        np.testing.assert_array_equal(hil[name], want, err_msg=name)
    assert record["hil"]["handshake"]["ready"]["name"] == "lqr" and record["hil"]["mode"] == "lockstep"
    timing = np.genfromtxt(tmp_path / "hil" / "timing.csv", delimiter=",", names=True)
    assert timing.size == 100 and not timing["missed"].any()
    assert {"timing.csv", "SHA256SUMS", "run.json", "model.xml"} <= {p.name for p in (tmp_path / "hil").iterdir()}


@pytest.mark.slow
def test_a_killed_controller_makes_the_plant_stop_safely_within_3_ticks(tmp_path):
    # issue 23: "the controller process killed mid-run gives a safe stop within 3 ticks".
    # --max-misses far above 3: the stop comes from the closed port (ECONNREFUSED), not
    # from counting misses. The port closes when the kernel has torn the killed process
    # down, before it can be reaped: the stop is within 3 ticks of that (docs/hil.md).
    serve, port = _serve(tmp_path, "--duration", "30", "--out", "hil", "--max-misses", "1000")
    control = subprocess.Popen([*QC, "hil", "control", "--port", str(port)], stdout=subprocess.DEVNULL)
    assert serve.stdout is not None
    line = serve.stdout.readline()  # the handshake done: the ticks are running
    assert line.startswith("hil serve: controller passive"), line
    time.sleep(1.0)
    os.kill(control.pid, signal.SIGKILL)
    control.wait(10)
    reaped_s = time.perf_counter()  # CLOCK_MONOTONIC, the plant's clock too
    out, err = serve.communicate(timeout=60)
    assert serve.returncode == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "safe stop" in lines[0] and "port is closed" in lines[0], err
    record = json.loads((tmp_path / "hil" / "run.json").read_text())
    hil, dt = record["hil"], record["spec"]["control_dt_s"]
    assert "the controller is gone" in hil["stopped"] and hil["counts"]["ok"] >= 1
    assert 0 <= hil["last_reply_tick"] <= hil["last_heard_tick"] < hil["stopped_tick"]
    # The stopping tick was scheduled at most 3 ticks after the dead process was reaped.
    assert hil["t0_monotonic_s"] + dt * hil["stopped_tick"] <= reaped_s + 3 * dt, (hil, reaped_s)
    # The trajectory up to the stop: the ticks before the one that stopped (timing.csv has it too).
    rows = np.genfromtxt(tmp_path / "hil" / "trajectory.csv", delimiter=",", names=True)
    timing = np.genfromtxt(tmp_path / "hil" / "timing.csv", delimiter=",", names=True)
    assert rows.size == timing.size - 1 == hil["stopped_tick"]
    assert timing["missed"][hil["last_reply_tick"] + 1 :].all() and not timing["missed"][hil["last_reply_tick"]]
    check = subprocess.run([*QC, "check", str(tmp_path / "hil")], capture_output=True, text=True)
    assert check.returncode == 0, check.stdout + check.stderr


@pytest.mark.parametrize("lockstep", [False, True])
def test_a_closed_controller_port_stops_the_plant_at_the_next_tick(lockstep):
    # What a killed controller's death looks like to the plant: its socket closed (here
    # right after replying to tick 6). The next measurement is refused (ECONNREFUSED):
    # the stop is at tick 7, with --max-misses far away.
    spec = _spec(duration_s=2.0)
    stop, proxy = plant_side(
        spec, lambda port: doc_client(port, lambda y: 10.0, close_after=6), max_misses=1000, lockstep=lockstep
    )
    assert isinstance(stop, SafeStop) and "port is closed" in str(stop) and stop.tick == 7
    assert proxy.last_heard_tick == 6 and proxy.counts["missed"] <= 7
    assert proxy.timing.missed[-1]  # the stopping tick's row: a miss


def test_a_silent_controller_still_stops_after_max_misses():
    # A hang (the port open, no replies) is not a closed port: --max-misses decides.
    spec = _spec(duration_s=2.0)
    stop, proxy = plant_side(spec, lambda port: doc_client(port, lambda y: 10.0, answer_ticks=5), max_misses=4)
    assert isinstance(stop, SafeStop) and "4 consecutive replies missed" in str(stop)
    # Paced on a loaded machine a reply may miss its deadline: the stop is 4 misses after
    # the last reply applied, whichever that was.
    assert 0 <= proxy.last_reply_tick <= 4 and stop.tick == proxy.last_reply_tick + 4


def test_another_address_than_loopback_warns_and_no_hello_ends_in_one_line(tmp_path, capsys):
    from quartercar_mj.app import cli

    code = cli.main(
        ["hil", "serve", "--host", "127.0.0.2", "--port", "0", "--wait", "0.3", "--out", str(tmp_path / "o")]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1
    assert "not loopback" in err[0] and "no controller completed the handshake within 0.3 s" in err[1]
    assert len(err) == 2 and not (tmp_path / "o").exists()


def test_an_address_it_cannot_listen_on_is_one_line(tmp_path, capsys):
    """``--host 999.1.1.1`` printed the not-loopback warning and then the error: two lines."""
    from quartercar_mj.app import cli

    code = cli.main(["hil", "serve", "--host", "999.1.1.1", "--port", "0", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "cannot listen on 999.1.1.1:0" in err[0], err
    assert not (tmp_path / "o").exists()


def test_the_controller_side_refuses_port_zero_in_one_line(capsys):
    """``hil control --port 0`` ended in the socket's bare 'Invalid argument': 0 means "any
    free port" to a server, and names no plant to send to."""
    from quartercar_mj.app import cli

    try:
        code = cli.main(["hil", "control", "--port", "0", "--controller", "passive"])
    except SystemExit as exc:  # argparse's refusal of a value its type refuses
        code = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "port 0 is not in 1..65535" in err[0], err


def test_the_controller_side_refuses_an_unknown_controller_before_waiting(capsys):
    """``hil control --controller nosuch`` waited 30 s for a plant, then said none answered."""
    from quartercar_mj.app import cli

    code = cli.main(["hil", "control", "--port", "9", "--controller", "nosuch", "--wait", "600"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "unknown controller 'nosuch'" in err[0], err


def test_a_controller_that_must_identify_is_refused_and_the_plant_told_at_once():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    errors = []

    def control():
        try:
            run_controller(ControllerSpec(name="gpc-implicit"), "127.0.0.1", port, wait_s=10)
        except InputError as exc:
            errors.append(str(exc))

    thread = threading.Thread(target=control, daemon=True)
    thread.start()
    spec = _spec()
    welcome = {"vehicle": asdict(spec.vehicle), "control_dt_s": 0.01, "speed_mps": 10.0, "force_limit_N": LIMIT}
    with pytest.raises(SafeStop, match="the controller stopped .*identification experiment"):
        await_controller(sock, welcome, 30.0)
    thread.join(10)
    sock.close()
    assert errors and "identification experiment" in errors[0]


def test_a_controller_that_says_bye_stops_the_plant_at_once():
    spec = _spec(duration_s=2.0)
    stop, proxy = plant_side(spec, lambda port: doc_client(port, lambda y: 10.0, bye_after=9), lockstep=True)
    assert isinstance(stop, SafeStop) and "the controller stopped (testing)" in str(stop)
    assert stop.tick == 10 and proxy.counts["ok"] == 10 and proxy.counts["missed"] == 0
