"""A run's recording in the real Rerun viewer (native, headless, 127.0.0.1), and `quartercar view`.

The screenshot check counts pixels drawn in each plot's series colours
(``viz.rrd.COLORS``); the control is the same layout with NaN signals (legend, axes
and grid drawn, no lines). Needs Mesa's Vulkan driver: ``make sysdeps``.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from quartercar_mj import params, viz
from quartercar_mj.app.cli import main
from quartercar_mj.app.output import write_run
from quartercar_mj.sim import Trajectory, simulate
from quartercar_mj.spec import RoadSpec, RunSpec
from quartercar_mj.viz.rrd import CHASSIS_RGB, COLORS, write_run_rrd
from quartercar_mj.viz.viewer import free_ports, recordings_in, screenshots, web_viewer_url

# The series each main plot must show, by colour.
PLOTS = {
    "Heights [m]": ("z_s_m", "z_u_m"),
    "Chassis acceleration [m/s²]": ("zdd_s_mps2",),
    "Hub acceleration [m/s²]": ("zdd_u_mps2",),
    "Forces [N]": ("tire_force_N",),
}
SCENE = "Scene: light vehicle, curb road, passive, 10 m/s"
# A drawn 12 s trace covers hundreds of pixels; a legend dot about 50.
MIN_TRACE_PX = 200


def _pixels_like(png: Path, rgb, tol: int = 30) -> int:
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    return int((np.abs(img - np.array(rgb)).max(axis=2) < tol).sum())


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    result = simulate(RunSpec(vehicle=params.vehicle("light"), road=RoadSpec("curb"), speed_mps=10.0))
    return write_run(result, tmp_path_factory.mktemp("view") / "run"), result


@pytest.mark.slow
def test_headless_viewer_draws_the_plots(run, tmp_path):
    out, result = run
    shots = screenshots(out / viz.RUN_RRD, tmp_path / "shots", time_s=0.12)
    assert Image.open(shots["viewer"]).size == (1600, 900)
    for view, series in PLOTS.items():
        for name in series:
            assert _pixels_like(shots[view], COLORS[name]) > MIN_TRACE_PX, (view, name)
    assert _pixels_like(shots[SCENE], CHASSIS_RGB, tol=40) > 100  # the chassis box is in view

    # Control: same blueprint, NaN signals: the same check finds no traces.
    nan = {k: (v if k in ("t_s", "x_m") else np.full_like(v, np.nan)) for k, v in result.trajectory.columns.items()}
    blank = dataclasses.replace(result, trajectory=Trajectory(nan))
    write_run_rrd(blank, tmp_path / "blank.rrd", record={})
    empty = screenshots(tmp_path / "blank.rrd", tmp_path / "blank", time_s=0.12)
    for view, series in PLOTS.items():
        for name in series:
            assert _pixels_like(empty[view], COLORS[name]) < MIN_TRACE_PX, (view, name)


@pytest.mark.slow
def test_stuck_headless_session_is_killed(run, tmp_path, monkeypatch):
    """A session that outlasts SESSION_TIMEOUT_S (here: settling longer than it) is killed and
    fails with a clear error instead of waiting on the viewer forever."""

    monkeypatch.setattr(viz.viewer, "SESSION_TIMEOUT_S", 0.5)
    with pytest.raises(RuntimeError, match="exceeded 0.5 s; killed"):
        screenshots(run[0] / viz.RUN_RRD, tmp_path / "shots", settle_s=3.0)


@pytest.mark.slow
def test_screenshots_have_no_notification_toasts(run, tmp_path, monkeypatch):
    """Rerun 0.41 shows the viewer's INFO/WARN log lines as toasts (filled #212121) over the
    top-right corner; the headless viewer logs errors only, so none cover a screenshot."""
    corner = (slice(30, 330), slice(1100, 1600))

    def toast_px(png: Path) -> int:
        img = np.asarray(Image.open(png).convert("RGB")).astype(int)[corner]
        return int((np.abs(img - 33).max(axis=2) <= 1).sum())

    shots = screenshots(run[0] / viz.RUN_RRD, tmp_path / "shots", settle_s=2.0)
    assert toast_px(shots["viewer"]) < 2_000  # measured 226-362 (widget edges); toasts 48 800-73 500

    # The toasts' source: the log lines the viewer keeps. None but errors are left...
    def levels() -> set[str]:
        with viz.viewer.headless_viewer() as client:
            client.open(str((run[0] / viz.RUN_RRD).resolve()))
            time.sleep(1.0)
            return {e.level for e in client.get_logs()}

    assert levels() <= {"ERROR"}
    # ...while at the viewer's usual level the "Software rasterizer detected" warning is there.
    monkeypatch.setattr(viz.viewer, "HEADLESS_RUST_LOG", "info")
    assert {"INFO", "WARN"} <= levels()


def test_view_resolves_paths(run, tmp_path):
    out, _ = run
    assert recordings_in(out) == [out / viz.RUN_RRD]
    assert recordings_in(out / viz.RUN_MCAP) == [out / viz.RUN_MCAP]
    assert recordings_in(out.parent) == [out / viz.RUN_RRD]
    # An interrupted write's hidden ".<name>.partial-*" folder is never opened.
    partial = out.parent / ".other.partial-x1"
    partial.mkdir()
    (partial / viz.RUN_RRD).write_bytes(b"")
    assert recordings_in(out.parent) == [out / viz.RUN_RRD]
    (tmp_path / "x.csv").write_text("")
    for bad in (tmp_path / "missing", tmp_path / "x.csv", tmp_path):
        assert main(["view", str(bad)]) == 2


def test_view_without_display_is_an_input_error(run, monkeypatch, capsys):
    """No X11/Wayland display: one error line pointing to --web, not the viewer's own crash."""
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", str(run[0])]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--web" in err[0]


def _listening(port: int) -> set[str]:
    """Local addresses (hex, /proc/net/tcp form) listening on ``port``."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as f:
            for line in f.readlines()[1:]:
                local, state = line.split()[1], line.split()[3]
                addr, p = local.rsplit(":", 1)
                if state == "0A" and int(p, 16) == port:
                    found.add(addr)
    return found


def test_view_web_serves_on_loopback_only(run):
    out, _ = run
    port, web_port = free_ports(2)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parent.parent)}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "quartercar_mj",
            "view",
            str(out),
            "--web",
            "--port",
            str(port),
            "--web-viewer-port",
            str(web_port),
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        # The printed URL carries the data source (the web page reads it from ?url= only).
        printed = proc.stdout.readline().split()
        assert printed[:2] == ["web", "viewer:"]
        assert printed[2] == web_viewer_url(port, web_port)
        deadline, status = time.monotonic() + 30, None
        while status is None and time.monotonic() < deadline:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{web_port}/", timeout=2) as resp:
                    status = resp.status
            except OSError:
                time.sleep(0.3)
        assert status == 200
        assert _listening(web_port) == {"0100007F"} and _listening(port) == {"0100007F"}  # 127.0.0.1
    finally:
        proc.terminate()
        proc.wait(20)
    # The viewer the command started ended with it.
    assert not _listening(web_port) and not _listening(port)


@pytest.mark.slow
def test_sweep_plots_draw_against_speed(tmp_path):
    """sweep.rrd opens on its speed timeline with every metric plot drawn."""
    from quartercar_mj.viz.rrd import PALETTE
    from quartercar_mj.viz.sweep import write_sweep_rrd

    speeds = np.geomspace(1.0, 30.0, 8)
    rows = [
        {
            "label": lab,
            "speed_mps": float(v),
            "vehicle.name": "light",
            "road.kind": "sine",
            "rms_zdd_s_mps2": gain * v,
            "peak_tire_force_N": 1e3 * gain * np.sqrt(v),
        }
        for lab, gain in (("passive", 1.0), ("lqr", 0.5))
        for v in speeds
    ]
    shots = screenshots(write_sweep_rrd(rows, tmp_path / "sweep.rrd"), tmp_path / "shots")
    assert {"rms_zdd_s_mps2", "peak_tire_force_N"} <= set(shots)
    for metric in ("rms_zdd_s_mps2", "peak_tire_force_N"):
        for color in PALETTE[:2]:
            assert _pixels_like(shots[metric], color) > MIN_TRACE_PX, (metric, color)


def test_viewer_commands_bind_loopback(tmp_path):
    from quartercar_mj.viz.viewer import viewer_command

    f = tmp_path / "run.rrd"
    native = viewer_command([f], port=9001)
    assert native[1:] == ["--bind", "127.0.0.1", "--port", "9001", str(f.resolve())]
    web = viewer_command([f], web=True, port=9001, web_port=9002)
    assert web[1:] == [
        "--web-viewer",
        "--bind",
        "127.0.0.1",
        "--port",
        "9001",
        "--web-viewer-port",
        "9002",
        str(f.resolve()),
    ]
    assert Path(native[0]).name == "rerun" and Path(native[0]).parent.name == "rerun_cli"  # the binary, not the wrapper
