"""Controllers that kill the process running them: lost-worker tests of the study executor.

Used by name (``fault_laws:kill_once``) with ``tests/data`` on the path, as a user's own
controller would be.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

from quartercar_mj.controllers import Passive, controller_factory


@controller_factory
def kill_once(*, vehicle, control_dt_s: float, flag: str) -> Passive:
    """SIGKILL the calling process the first time (``flag`` does not exist yet), then be passive."""
    path = Path(flag)
    if not path.exists():
        path.write_text(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return Passive()


@controller_factory
def kill_always(*, vehicle, control_dt_s: float) -> Passive:
    """SIGKILL the calling process every time."""
    os.kill(os.getpid(), signal.SIGKILL)
    return Passive()


@controller_factory
def slow(*, vehicle, control_dt_s: float, seconds: float) -> Passive:
    """Passive after ``seconds`` of sleep: a study that is still running when it is signalled."""
    time.sleep(seconds)
    return Passive()
