"""Log writers with a bounded time: a full disk is one ``OSError``, never a hang.

The Rerun SDK's file sink can wait forever once a write has failed (measured: a run's
``rec.save`` on a full disk never returned), and its and Foxglove's writers report I/O
failures as ``RuntimeError``. :func:`bounded_write` runs a writer in a daemon thread,
waits at most :data:`LOG_WRITE_TIMEOUT_S` and turns either outcome into an ``OSError``
(``ENOSPC`` when the disk is full), so the command line prints one line and the
partial output is removed.
"""

from __future__ import annotations

import errno
import shutil
import threading
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import rerun.blueprint as rrb

# Longest a log file's writer may take [s]: a 12 s run's run.rrd takes about 0.1 s.
LOG_WRITE_TIMEOUT_S = 60.0
# Below this much free space [bytes] a failed write is reported as a full disk.
_FULL_BYTES = 1 << 20
# Writer threads that did not finish: the process must then end without waiting for them
# (the Rerun SDK's exit handler would wait for its stuck sink forever).
STUCK: list[threading.Thread] = []


def _disk_full(path: Path) -> bool:
    try:
        return shutil.disk_usage(path.parent).free < _FULL_BYTES
    except OSError:
        return False


def bounded_write(write: Callable[[], object], path: str | Path, timeout_s: float | None = None) -> None:
    """Run ``write()`` (which writes ``path``) with a bounded time.

    Raises
    ------
    OSError
        The writer did not finish within ``timeout_s`` (default
        :data:`LOG_WRITE_TIMEOUT_S`), or failed with an ``OSError`` or a library's
        ``RuntimeError``; ``ENOSPC`` when the disk is full.
    """
    p = Path(path)
    if _disk_full(p):  # the common case, found before a writer that may hang is started
        raise OSError(errno.ENOSPC, f"cannot write {p.name}: No space left on device", str(p))
    limit = LOG_WRITE_TIMEOUT_S if timeout_s is None else timeout_s
    failure: list[BaseException] = []

    def target() -> None:
        try:
            write()
        except BaseException as exc:  # handed to the calling thread
            failure.append(exc)

    thread = threading.Thread(target=target, name=f"write {p.name}", daemon=True)
    thread.start()
    thread.join(limit)
    full = _disk_full(p)
    if thread.is_alive():
        STUCK.append(thread)
        reason = "No space left on device" if full else f"the writer did not finish within {limit:g} s"
        raise OSError(errno.ENOSPC if full else errno.ETIMEDOUT, f"cannot write {p.name}: {reason}", str(p))
    if not failure:
        return
    exc = failure[0]
    if isinstance(exc, OSError) or not isinstance(exc, RuntimeError):
        raise exc
    if full:
        raise OSError(errno.ENOSPC, f"cannot write {p.name}: No space left on device", str(p)) from None
    raise OSError(errno.EIO, f"cannot write {p.name}: {' '.join(str(exc).split())}", str(p)) from None


def layout(root: rrb.Container, timeline: str) -> rrb.Blueprint:
    """A recording's default blueprint: ``root`` with the time panel on ``timeline``, paused,
    and the time, blueprint and selection panels collapsed (the views get the window)."""
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        root,
        rrb.TimePanel(timeline=timeline, state="collapsed", play_state="paused"),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        collapse_panels=False,
    )


def write_recording(
    path: str | Path, app_id: str, blueprint: object, name: str, fill: Callable[[object], None]
) -> Path:
    """Write one ``.rrd`` file atomically and within a bounded time.

    A recording of ``app_id`` is saved under a temporary name with its default
    ``blueprint`` and recording ``name``, filled by ``fill(recording_stream)``, flushed and
    disconnected (which writes the RRD footer: without it the file fails verification),
    then renamed to ``path``.

    Raises
    ------
    OSError
        As :func:`bounded_write`.
    """
    import rerun as rr

    from quartercar_mj.atomic import atomic_file

    out = Path(path)

    def write(tmp: Path) -> None:
        rec = rr.RecordingStream(app_id)
        try:
            rec.save(str(tmp), default_blueprint=blueprint)
            rec.send_recording_name(name)
            fill(rec)
            rec.flush(timeout_sec=LOG_WRITE_TIMEOUT_S)
        finally:
            rec.disconnect()

    with atomic_file(out) as tmp:
        bounded_write(lambda: write(tmp), out)
    return out
