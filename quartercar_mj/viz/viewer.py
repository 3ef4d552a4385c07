"""Opening logs in the Rerun viewer: interactively (``quartercar view``) or headless for screenshots.

Both call the native ``rerun`` binary from the rerun-sdk wheel directly (not the Python
wrapper), so terminating the process we started ends the viewer itself. Servers bind to
127.0.0.1 only: the binary otherwise listens on all interfaces.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from quartercar_mj.errors import InputError

from .validate import rerun_binary

LOOPBACK = "127.0.0.1"
# Recordings `view` opens from a directory, in order of preference.
RECORDING_NAMES = ("run.rrd", "sweep.rrd", "comparison.rrd")
STARTUP_TIMEOUT_S = 30.0
STOP_TIMEOUT_S = 10.0
# A headless session (start, load, screenshots) longer than this is killed: the viewer's
# gRPC calls have no deadline of their own, so a stuck renderer would otherwise hang us.
SESSION_TIMEOUT_S = 180.0
# The headless viewer's log filter. Rerun 0.41 shows every INFO/WARN log line of the viewer
# (gRPC address, "Software rasterizer detected", ...) as a toast over the top-right corner
# for 4 s of *frames*, which in a headless session can outlast the screenshot; there is no
# command-line or blueprint switch for its `show_notification_toasts` option. With only
# errors logged, no toast appears unless something really failed.
HEADLESS_RUST_LOG = "error"
# Wait after the discarded first screenshot, so its frames expire the start-up toasts [s].
TOAST_CLEAR_S = 1.0


def free_ports(n: int) -> list[int]:
    """``n`` distinct TCP ports on 127.0.0.1 that are free right now."""
    with contextlib.ExitStack() as stack:
        socks = [stack.enter_context(socket.socket()) for _ in range(n)]
        for s in socks:  # all bound at once, so the ports differ
            s.bind((LOOPBACK, 0))
        return [int(s.getsockname()[1]) for s in socks]


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free right now."""
    return free_ports(1)[0]


def recordings_in(path: str | Path) -> list[Path]:
    """The files ``quartercar view PATH`` opens.

    A file (``.rrd``, ``.mcap``) is opened as is; a directory opens its ``run.rrd``,
    ``sweep.rrd`` or ``comparison.rrd`` (a tire comparison's tires side by side);
    otherwise every ``*/run.rrd`` one level down, except in hidden folders (unfinished,
    interrupted writes).

    Raises
    ------
    InputError
        Missing path, unsupported file type, or a directory without recordings.
    """
    p = Path(path)
    if p.is_file():
        if p.suffix.lower() not in (".rrd", ".mcap"):
            raise InputError(f"{str(p)!r} is not a .rrd or .mcap file")
        return [p]
    if not p.is_dir():
        raise InputError(f"{str(p)!r} does not exist")
    found = [p / n for n in RECORDING_NAMES if (p / n).is_file()]
    # Dot folders are unfinished writes (output.atomic_dir's ".<name>.partial-*"): never open them.
    found = found or sorted(f for f in p.glob("*/run.rrd") if not f.parent.name.startswith("."))
    if not found:
        raise InputError(f"{str(p)!r} holds no run.rrd, sweep.rrd or comparison.rrd")
    return found


def viewer_command(
    files: Sequence[Path], web: bool = False, port: int | None = None, web_port: int | None = None
) -> list[str]:
    """Command line of the rerun binary that opens ``files``.

    Parameters
    ----------
    files : sequence of Path
    web : bool
        Serve the web viewer (HTTP on ``web_port``, gRPC on ``port``) on 127.0.0.1
        instead of opening a native window.
    port, web_port : int, optional
        Ports; free ones are picked when omitted.
    """
    spare = free_ports(2)
    port = port or next(p for p in spare if p != web_port)
    cmd = [str(rerun_binary())]
    if web:
        cmd += [
            "--web-viewer",
            "--bind",
            LOOPBACK,
            "--port",
            str(port),
            "--web-viewer-port",
            str(web_port or next(p for p in spare if p != port)),
        ]
    else:
        cmd += ["--bind", LOOPBACK, "--port", str(port)]
    return cmd + [str(Path(f).resolve()) for f in files]


def web_viewer_url(port: int, web_port: int) -> str:
    """The web viewer page that opens the recordings served on gRPC ``port``.

    Rerun's web page takes its data source only from the ``url`` query parameter (the
    percent-encoded ``rerun+http://…/proxy`` address, as in the binary's own log line);
    without it the page opens on the welcome screen.
    """
    from urllib.parse import quote

    proxy = f"rerun+http://{LOOPBACK}:{port}/proxy"
    return f"http://{LOOPBACK}:{web_port}/?url={quote(proxy, safe='')}"


# Linux prctl option: a signal the kernel sends a process when its parent dies.
_PR_SET_PDEATHSIG = 1


def die_with_parent() -> Callable[[], None] | None:
    """A ``preexec_fn`` for :class:`subprocess.Popen` after which the kernel kills the child
    (SIGKILL) when this process dies, however it dies (SIGKILL included): a viewer never
    outlives the command that started it and keeps its port. None where ``prctl`` is missing.

    libc is loaded here, in the parent: the function runs in the child between fork and
    exec, where loading a library is not safe.
    """
    if not sys.platform.startswith("linux"):
        return None
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    parent = os.getpid()

    def arm() -> None:
        prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        if os.getppid() != parent:  # the parent died before the signal was armed
            os._exit(1)

    return arm


def _panic_line(log_path: Path | None) -> str:
    """The viewer's panic or error message from its log, if it left one."""
    if log_path is None or not Path(log_path).is_file():
        return ""
    for line in Path(log_path).read_text(errors="replace").splitlines():
        if "panicked at" in line or line.startswith("Error:"):
            return ": " + line.strip()
    return ""


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(STOP_TIMEOUT_S)


def check_port_free(port: int, option: str) -> None:
    """Refuse a port on 127.0.0.1 that another program listens on, before the viewer starts
    (it would print its URL, then fail with a multi-line error).

    Raises
    ------
    InputError
        Naming the option and the port.
    """
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((LOOPBACK, port))
        except OSError as exc:
            raise InputError(
                f"{option} {port}: cannot listen on {LOOPBACK}:{port}: {exc.strerror or exc}; choose another port"
            ) from None


def view(path: str | Path, web: bool = False, port: int | None = None, web_port: int | None = None) -> int:
    """Open a run's or study's recording in the Rerun viewer and wait until it closes.

    Parameters
    ----------
    path : path
        A run or study directory, or a ``.rrd``/``.mcap`` file (see :func:`recordings_in`).
    web : bool
        Serve the web viewer on 127.0.0.1 (open the printed URL in a browser).
    port, web_port : int, optional

    Returns
    -------
    int
        The viewer's exit status.
    """
    files = recordings_in(path)
    if (
        not web
        and sys.platform.startswith("linux")
        and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    ):
        raise InputError(
            "no display to open the viewer on (DISPLAY and WAYLAND_DISPLAY are unset); use --web, or --screenshot PNG"
        )
    for option, value in (("--port", port), ("--web-viewer-port", web_port if web else None)):
        if value is not None:
            check_port_free(value, option)
    if web and port is not None and port == web_port:
        raise InputError(f"--port and --web-viewer-port are both {port}; give two different ports")
    # Both ports are known before the start: the printed URL names the gRPC one too.
    spare = [p for p in free_ports(3) if p not in (port, web_port)]
    port = port or spare.pop(0)
    web_port = web_port or spare.pop(0)
    cmd = viewer_command(files, web=web, port=port, web_port=web_port)
    check_viewer_tmpdir()
    if web:
        print(f"web viewer: {web_viewer_url(port, web_port)}  (Ctrl-C to stop)", flush=True)
    # BROWSER=true keeps the binary from launching a browser on a headless machine.
    env = {"BROWSER": "true"} if web else {}
    proc = subprocess.Popen(cmd, env={**os.environ, **env}, preexec_fn=die_with_parent())

    def _terminate(signum, frame):  # a SIGTERM to us must also end the viewer
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return proc.wait()
    except KeyboardInterrupt:
        return 130
    finally:
        _stop(proc)
        signal.signal(signal.SIGTERM, previous)


class ViewerEnvironmentError(OSError):
    """The machine cannot run the viewer as configured (a ``TMPDIR`` that is no writable
    folder): an environment failure (the command line's exit status 1), not a bug."""


def check_viewer_tmpdir() -> None:
    """Refuse a ``TMPDIR`` the viewer cannot use, before it starts.

    The viewer keeps its data in ``$TMPDIR`` (``/tmp`` when unset) and panics on one that
    is not a writable folder (exit status 102, "failed to build internal catalog: Not a
    directory"); Python's ``tempfile`` quietly falls back to ``/tmp`` instead.

    Raises
    ------
    ViewerEnvironmentError
        ``TMPDIR`` is set, non-empty and not a writable, searchable directory.
    """
    tmpdir = os.environ.get("TMPDIR", "")
    if not tmpdir:
        return
    if not os.path.isdir(tmpdir):
        why = "does not exist" if not os.path.lexists(tmpdir) else "is not a directory"
    elif not os.access(tmpdir, os.W_OK | os.X_OK):
        why = "is not writable"
    else:
        return
    raise ViewerEnvironmentError(
        f"TMPDIR={tmpdir!r} {why}: the Rerun viewer keeps its data there; unset TMPDIR or point it at a writable folder"
    )


@contextlib.contextmanager
def headless_viewer(window: tuple[int, int] = (1600, 900), log_path: Path | None = None) -> Iterator[object]:
    """A native headless viewer on 127.0.0.1 with a connected ``ViewerClient``.

    Needs a Vulkan driver (on Debian the software one: ``mesa-vulkan-drivers``,
    ``libvulkan1``; ``make sysdeps``). The viewer process is terminated on exit.

    Raises
    ------
    ViewerEnvironmentError
        ``TMPDIR`` is no writable folder (:func:`check_viewer_tmpdir`).
    RuntimeError
        The viewer exited, did not answer within :data:`STARTUP_TIMEOUT_S`, or the
        session outlasted :data:`SESSION_TIMEOUT_S` (the viewer is then killed).
    """
    from rerun.experimental import ViewerClient

    check_viewer_tmpdir()
    port = free_port()
    log = open(log_path, "w") if log_path else subprocess.DEVNULL
    # --renderer vulkan: wgpu then never probes GL/EGL, so the Vulkan packages suffice.
    proc = subprocess.Popen(
        [
            str(rerun_binary()),
            "--headless",
            "--renderer",
            "vulkan",
            "--bind",
            LOOPBACK,
            "--port",
            str(port),
            "--window-size",
            f"{window[0]}x{window[1]}",
            "--hide-welcome-screen",
        ],
        stdout=log,
        stderr=subprocess.STDOUT,
        env={**os.environ, "RUST_LOG": HEADLESS_RUST_LOG},
        preexec_fn=die_with_parent(),
    )
    killed = threading.Event()

    def _watchdog() -> None:
        killed.set()
        proc.kill()

    timer = threading.Timer(SESSION_TIMEOUT_S, _watchdog)
    timer.daemon = True
    timer.start()
    try:
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        while True:
            if proc.poll() is not None:
                raise RuntimeError(
                    f"headless rerun viewer exited with status {proc.returncode} "
                    f"(no Vulkan driver? run `make sysdeps`){_panic_line(log_path)}"
                )
            try:
                client = ViewerClient.connect(f"rerun+http://{LOOPBACK}:{port}/proxy")
                client.get_state()
                break
            except Exception:  # not listening yet
                if time.monotonic() > deadline:
                    raise RuntimeError(f"headless rerun viewer did not answer within {STARTUP_TIMEOUT_S:g} s") from None
                time.sleep(0.2)
        yield client
    except Exception as exc:
        if killed.is_set():
            raise RuntimeError(f"headless rerun viewer session exceeded {SESSION_TIMEOUT_S:g} s; killed") from exc
        raise
    finally:
        timer.cancel()
        _stop(proc)
        if log_path:
            log.close()


def screenshots(
    rrd: str | Path,
    out_dir: str | Path,
    time_s: float | None = None,
    window: tuple[int, int] = (1600, 900),
    settle_s: float = 1.0,
) -> dict[str, Path]:
    """PNG screenshots of a recording in the headless viewer: the whole window and each view.

    Parameters
    ----------
    rrd : path
        Recording to open (its default blueprint decides the layout).
    out_dir : path
        Where ``viewer.png`` and ``view-<name>.png`` go.
    time_s : float, optional
        Put the ``sim_time`` cursor here (paused) before the shot.
    window : (int, int)
        Viewer size [px].
    settle_s : float
        Wait after loading, so the plots finish drawing [s].

    Returns
    -------
    dict of str to Path
        ``"viewer"`` and one entry per painted view (views in unselected tabs have none).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with headless_viewer(window, log_path=out / "viewer.log") as client:
        client.open(str(Path(rrd).resolve()))
        if time_s is not None:
            client.set_time("sim_time", duration=float(time_s), play_state="paused")
        time.sleep(settle_s)
        # The viewer's start-up notification toasts (e.g. "Listening for gRPC connections")
        # expire with rendered frames, not wall time: a discarded first shot renders them
        # away (measured: present in the first shot after 1 s, gone in every shot from 2.5 s).
        client.take_screenshot()
        time.sleep(TOAST_CLEAR_S)
        shots = {"viewer": out / "viewer.png"}
        shots["viewer"].write_bytes(client.take_screenshot())
        for v in client.get_state().views:
            try:
                png = client.take_screenshot(v.view_id)
            except ConnectionError:  # a view in a tab that is not selected is not painted
                continue
            name = re.sub(r"[^a-z0-9]+", "-", v.name.lower()).strip("-")
            shots[v.name] = out / f"view-{name}.png"
            shots[v.name].write_bytes(png)
    return shots


def save_screenshot(
    rrd: str | Path, png: str | Path, time_s: float | None = None, window: tuple[int, int] = (1600, 900)
) -> Path:
    """Screenshot of a recording's whole viewer window, saved to ``png`` (atomically).

    See :func:`screenshots`; the per-view images are not kept.
    """
    import tempfile

    from quartercar_mj.atomic import atomic_file

    with tempfile.TemporaryDirectory() as tmp, atomic_file(png) as out:
        shots = screenshots(rrd, tmp, time_s=time_s, window=window)
        out.write_bytes(shots["viewer"].read_bytes())
    return Path(png)
