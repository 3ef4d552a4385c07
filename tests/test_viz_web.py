"""`quartercar view --web` in a real browser: the printed URL opens the recording, not the
welcome screen.

Headless Chromium (Debian's ``chromium``, installed by ``make sysdeps``) is driven over
the DevTools protocol: it loads the printed URL and, as the control, the same page without
its ``?url=`` parameter (what ``view --web`` printed before: Rerun's welcome screen). The
check counts pixels in the series colours of the heights plot (``viz.rrd.COLORS``), as
``test_viz_viewer`` does for the native viewer. The web viewer renders with WebGL on
SwiftShader, so the page takes 10-30 s to draw (up to 90 s measured on a loaded machine).
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

import numpy as np
import pytest
from PIL import Image

from quartercar_mj import params
from quartercar_mj.app.output import write_run
from quartercar_mj.sim import simulate
from quartercar_mj.spec import RoadSpec, RunSpec
from quartercar_mj.viz.rrd import COLORS
from quartercar_mj.viz.viewer import free_ports, web_viewer_url

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"
# Flags for a headless Chromium that stays offline except for 127.0.0.1 and keeps no state.
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    # WebGL2 in software: the web viewer needs it to draw anything.
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
)
WINDOW = (1600, 900)
PAGE_TIMEOUT_S = 150.0
# Pixels in each series colour: a drawn 12 s trace covers a thousand or more, the legend
# dot of the control page none (it shows no recording at all).
MIN_TRACE_PX = 300


def _pixels_like(png: Path, rgb, tol: int = 30) -> int:
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    return int((np.abs(img - np.array(rgb)).max(axis=2) < tol).sum())


def _traces(png: Path) -> dict[str, int]:
    return {name: _pixels_like(png, COLORS[name]) for name in ("z_s_m", "z_u_m")}


def test_web_viewer_url_carries_the_data_source():
    """The page URL holds the gRPC proxy address in its `url` parameter, percent-encoded,
    as in the rerun binary's own "connect at" log line."""
    url = web_viewer_url(9001, 9002)
    assert url == "http://127.0.0.1:9002/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9001%2Fproxy"
    parts = urlsplit(url)
    assert (parts.scheme, parts.hostname, parts.port, parts.path) == ("http", "127.0.0.1", 9002, "/")
    assert parse_qs(parts.query) == {"url": ["rerun+http://127.0.0.1:9001/proxy"]}


def _chromium() -> str:
    """Debian's chromium; ``make sysdeps`` installs it when missing (as root or via sudo)."""
    if not Path(CHROMIUM).is_file():
        done = subprocess.run(["make", "-C", str(ROOT), "sysdeps"], capture_output=True, text=True, timeout=900)
        if not Path(CHROMIUM).is_file():
            tail = (done.stdout + done.stderr).strip().splitlines()[-3:]
            pytest.skip(f"{CHROMIUM} is absent and `make sysdeps` could not install it: {' | '.join(tail)}")
    return CHROMIUM


class Browser:
    """One headless Chromium with a fresh profile, driven over the DevTools protocol."""

    def __init__(self, binary: str, profile: Path) -> None:
        from websockets.sync.client import connect

        (self.port,) = free_ports(1)
        self.proc = subprocess.Popen(
            [
                binary,
                *CHROMIUM_FLAGS,
                f"--user-data-dir={profile}",
                f"--window-size={WINDOW[0]},{WINDOW[1]}",
                "--remote-debugging-address=127.0.0.1",
                f"--remote-debugging-port={self.port}",
                "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        deadline = time.monotonic() + 60
        while True:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{self.port}/json/list", timeout=2) as resp:
                    pages = [t for t in json.load(resp) if t["type"] == "page"]
                break
            except OSError:
                if time.monotonic() > deadline or self.proc.poll() is not None:
                    self.close()
                    raise RuntimeError("chromium's DevTools endpoint did not answer") from None
                time.sleep(0.3)
        self.stack = contextlib.ExitStack()
        self.ws = self.stack.enter_context(connect(pages[0]["webSocketDebuggerUrl"], max_size=None, open_timeout=30))
        self.n = 0

    def call(self, method: str, **params) -> dict:
        self.n += 1
        self.ws.send(json.dumps({"id": self.n, "method": method, "params": params}))
        while True:  # events in between are skipped
            msg = json.loads(self.ws.recv(timeout=60))
            if msg.get("id") == self.n:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})

    def screenshot(self, png: Path) -> Path:
        png.write_bytes(base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"]))
        return png

    def close(self) -> None:
        if getattr(self, "stack", None) is not None:
            self.stack.close()
        self.proc.terminate()
        try:
            self.proc.wait(15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(15)


def _printed_url(log: Path, proc: subprocess.Popen) -> str:
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        for line in log.read_text(errors="replace").splitlines():
            if line.startswith("web viewer: "):
                return line.split()[2]
        assert proc.poll() is None, log.read_text()
        time.sleep(0.2)
    raise AssertionError(f"no URL printed: {log.read_text()}")


@pytest.mark.slow
def test_printed_web_url_shows_the_recording_in_chromium(tmp_path):
    """The printed URL opens the run's plots; the bare page (the old URL) the welcome screen."""
    browser_bin = _chromium()
    result = simulate(RunSpec(vehicle=params.vehicle("light"), road=RoadSpec("curb"), speed_mps=10.0))
    out = write_run(result, tmp_path / "run")
    log = tmp_path / "view.log"
    with open(log, "w") as f:
        view = subprocess.Popen(
            [sys.executable, "-m", "quartercar_mj", "view", str(out), "--web"],
            env={**os.environ, "PYTHONPATH": str(ROOT)},
            stdout=f,
            stderr=subprocess.STDOUT,
        )
    profile = Path(tempfile.mkdtemp(prefix="chromium-", dir=tmp_path))
    try:
        url = _printed_url(log, view)
        assert parse_qs(urlsplit(url).query)["url"][0].startswith("rerun+http://127.0.0.1:")
        browser = Browser(browser_bin, profile)
        try:
            browser.call("Page.enable")
            # Control first (a fresh profile, nothing loaded yet): the page without its data
            # source, as `view --web` printed it before, shows the welcome screen.
            parts = urlsplit(url)
            browser.call("Page.navigate", url=f"{parts.scheme}://{parts.netloc}/")
            time.sleep(20)
            welcome = _traces(browser.screenshot(tmp_path / "welcome.png"))
            assert max(welcome.values()) < MIN_TRACE_PX, welcome

            browser.call("Page.navigate", url=url)
            deadline, shot, n = time.monotonic() + PAGE_TIMEOUT_S, tmp_path / "web.png", {}
            while time.monotonic() < deadline:
                time.sleep(5)
                n = _traces(browser.screenshot(shot))
                if min(n.values()) > MIN_TRACE_PX:
                    break
            assert min(n.values()) > MIN_TRACE_PX, (n, shot)
        finally:
            browser.close()
    finally:
        view.terminate()
        view.wait(20)
        shutil.rmtree(profile, ignore_errors=True)
