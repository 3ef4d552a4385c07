"""Whether the running environment holds the exact versions of the checkout's lock file.

``make run`` and ``make test`` install ``requirements.lock`` (every dependency pinned,
hash-checked, one universal resolution with environment markers); ``make lock``
regenerates it. A run's numbers are byte-identical on one machine only with the same
libraries, so ``quartercar env`` and ``run.json`` say whether this environment is the
locked one. An installed wheel carries no lock: then there is nothing to compare.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

LOCK_NAME = "requirements.lock"
# The checkout's root: the lock sits next to the package folder.
DEFAULT_LOCK = Path(__file__).resolve().parent.parent / LOCK_NAME
_PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;\\]+)\s*(?:;\s*([^\\]+?))?\s*\\?\s*$")


def _normalize(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


@dataclass(frozen=True)
class Pin:
    """One locked requirement that applies to this interpreter and platform."""

    name: str
    version: str


def read_lock(path: str | Path = DEFAULT_LOCK) -> list[Pin]:
    """The pins of a ``uv pip compile`` / ``pip-compile`` lock whose markers hold here.

    Parameters
    ----------
    path : path
        The lock file.

    Returns
    -------
    list of Pin
        In file order; a package pinned twice under exclusive markers appears once.

    Raises
    ------
    OSError
        The file cannot be read.
    """
    from packaging.markers import Marker

    pins = []
    for line in Path(path).read_text().splitlines():
        m = _PIN.match(line)
        if m is None:
            continue
        name, version, marker = m.groups()
        if marker and not Marker(marker).evaluate():
            continue
        pins.append(Pin(_normalize(name), version))
    return pins


@dataclass(frozen=True)
class LockStatus:
    """The running environment against the lock.

    Attributes
    ----------
    lock : str
        The lock file's path, or empty when there is none.
    differing : tuple of (name, installed, locked)
        Packages whose installed version is not the locked one ("not installed" when
        missing).
    pins : int
        How many pins apply here.
    """

    lock: str
    differing: tuple[tuple[str, str, str], ...]
    pins: int

    @property
    def matches(self) -> bool:
        """A lock exists and every pin that applies here is installed at its version."""
        return bool(self.lock) and not self.differing

    def line(self) -> str:
        """One line for ``quartercar env`` and ``run.json``."""
        if not self.lock:
            return f"no {LOCK_NAME} (an installed package, not a checkout): versions not compared"
        if self.matches:
            return f"matches {LOCK_NAME} ({self.pins} packages)"
        shown = ", ".join(f"{n} {have} (lock {want})" for n, have, want in self.differing[:5])
        more = f" and {len(self.differing) - 5} more" if len(self.differing) > 5 else ""
        return f"differs from {LOCK_NAME} in {len(self.differing)} of {self.pins} packages: {shown}{more}"


def lock_status(path: str | Path | None = None) -> LockStatus:
    """Compare the installed distributions with the lock (``path`` default: the checkout's).

    Parameters
    ----------
    path : path, optional
        A lock file; default :data:`DEFAULT_LOCK`, absent in an installed wheel.

    Returns
    -------
    LockStatus
    """
    lock = Path(path) if path is not None else DEFAULT_LOCK
    if path is None and not lock.is_file():
        return LockStatus("", (), 0)
    pins = read_lock(lock)
    differing = []
    for pin in pins:
        try:
            have = metadata.version(pin.name)
        except metadata.PackageNotFoundError:
            have = "not installed"
        if have != pin.version:
            differing.append((pin.name, have, pin.version))
    return LockStatus(str(lock), tuple(differing), len(pins))


@functools.lru_cache(maxsize=1)
def lock_line() -> str:
    """:meth:`LockStatus.line` of the checkout's lock, computed once a process."""
    return lock_status().line()
