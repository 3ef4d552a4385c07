"""A user's controller behind a guard: its failures are its own, named, in one line.

Every controller object from outside the package comes in through
:func:`quartercar_mj.registry.as_controller`, which puts it behind :class:`Guarded`. Each
member the simulator calls is called through the guard: an exception raised by the
user's code, ``sys.exit()`` inside it or a runaway recursion becomes one
:class:`~quartercar_mj.errors.ControllerError` naming the controller, the member, the tick
and the exception (``quartercar run`` prints it with exit status 2; a study stores the
case as failed with that message and goes on). What it returns is checked where it
enters: ``internals()`` a mapping of column-safe names to numbers, ``describe()`` a
mapping, ``preview_samples`` an integer the run can sample. Ctrl-C (``KeyboardInterrupt``)
and ``MemoryError`` pass through: they are the user's and the machine's, not the law's.

The built-in controllers are not guarded: an exception of theirs is a bug of the package
(the command line's "internal error").
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from numbers import Real
from typing import Any

from .controllers import Controller, IdentificationRequest, LinearLaw, Observation
from .errors import ControllerError
from .spec import MAX_CONTROLLER_SIZE

# A name of controllers' internals: it becomes the column ``ctrl.NAME`` of trajectory.csv,
# run.rrd and run.mcap, so it is kept to what needs no quoting anywhere.
INTERNAL_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.]{0,63}")
MAX_PREVIEW_SAMPLES = MAX_CONTROLLER_SIZE["preview_samples"]


def failure(who: str, member: str, exc: BaseException) -> ControllerError:
    """The one-line error of ``member`` of controller ``who`` having raised ``exc``."""
    if isinstance(exc, SystemExit):
        what = f"called sys.exit({exc.code!r})"
    elif isinstance(exc, RecursionError):
        what = "recursed without end (RecursionError)"
    else:
        text = " ".join(str(exc).split())
        what = f"raised {type(exc).__name__}" + (f": {text}" if text else "")
    return ControllerError(f"controller '{who}': {member} {what}")


@contextmanager
def user_code(who: str, member: str) -> Iterator[None]:
    """Run the user's code of controller ``who`` (its ``member``, for the message) under the guard.

    Raises
    ------
    ControllerError
        The code raised (or called ``sys.exit()``); a ``ControllerError`` of an inner guard
        passes as it is.
    """
    try:
        yield
    except (KeyboardInterrupt, MemoryError, ControllerError):
        raise
    except (Exception, SystemExit) as exc:
        raise failure(who, member, exc) from None


class Guarded(Controller):
    """A user's controller with every member called through :func:`user_code`.

    Parameters
    ----------
    inner : Controller
        The user's controller (already :func:`~quartercar_mj.controllers.conform` ed).
    control_dt_s : float, optional
        Control period [s], to name the tick of a failing call (else only its time).
    source : str, optional
        The name the controller was asked by (``module:callable``), named in messages
        beside the object's own name where they differ.
    """

    def __init__(self, inner: Controller, control_dt_s: float | None = None, source: str | None = None) -> None:
        self.inner = inner
        self._dt = control_dt_s
        self._names: set[str] = set()
        with user_code(source or self._who_raw(), "name"):
            name = inner.name
        self.name = name if isinstance(name, str) else repr(name)
        # Who failed, for the messages: the object's name and what it was asked by.
        self._who = self.name if source in (None, self.name) else f"{self.name}' of '{source}"

    def _who_raw(self) -> str:
        try:
            name = self.inner.name
        except Exception:
            return type(self.inner).__name__
        return name if isinstance(name, str) else repr(name)

    def _at(self, obs: Observation) -> str:
        t = getattr(obs, "t_s", math.nan)
        tick = f"tick {round(t / self._dt)}, " if self._dt and math.isfinite(t) else ""
        return f"__call__ at {tick}t={t:.3f} s"

    def __call__(self, obs: Observation) -> float:
        try:
            return self.inner(obs)
        except (KeyboardInterrupt, MemoryError, ControllerError):
            raise
        except (Exception, SystemExit) as exc:
            raise failure(self._who, self._at(obs), exc) from None

    @property
    def preview_samples(self) -> int:  # type: ignore[override]
        with user_code(self._who, "preview_samples"):
            n = self.inner.preview_samples
        if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n <= MAX_PREVIEW_SAMPLES:
            raise ControllerError(
                f"controller '{self._who}': preview_samples={n!r} must be an integer from 0 to "
                f"{MAX_PREVIEW_SAMPLES} (the road is sampled that many ticks ahead at every tick)"
            )
        return n

    @property
    def identification_request(self) -> IdentificationRequest | None:  # type: ignore[override]
        with user_code(self._who, "identification_request"):
            req = self.inner.identification_request
        if req is not None and not isinstance(req, IdentificationRequest):
            raise ControllerError(
                f"controller '{self._who}': identification_request={req!r} must be None or an IdentificationRequest"
            )
        return req

    def reset(self) -> None:
        with user_code(self._who, "reset()"):
            self.inner.reset()

    def internals(self) -> Mapping[str, float]:
        with user_code(self._who, "internals()"):
            out = self.inner.internals()
            items = list(out.items()) if isinstance(out, Mapping) else None
        if items is None:
            raise ControllerError(
                f"controller '{self._who}': internals() returned {type(out).__name__}, not a mapping of name to number"
            )
        values: dict[str, float] = {}
        for key, value in items:
            if key not in self._names:
                if not isinstance(key, str) or not INTERNAL_NAME.fullmatch(key):
                    raise ControllerError(
                        f"controller '{self._who}': internals() name {key!r} must be letters, digits, '_' or '.' "
                        "(not starting with a digit or '.', at most 64; it becomes a column name)"
                    )
                self._names.add(key)
            if isinstance(value, bool) or not isinstance(value, Real):
                raise ControllerError(f"controller '{self._who}': internals() value {key}={value!r} is not a number")
            values[key] = float(value)
        return values

    def describe(self) -> dict[str, Any]:
        with user_code(self._who, "describe()"):
            out = self.inner.describe()
            info = dict(out) if isinstance(out, Mapping) else None
        if info is None:
            raise ControllerError(f"controller '{self._who}': describe() returned {type(out).__name__}, not a mapping")
        return info

    def linear_law(self) -> LinearLaw | None:
        with user_code(self._who, "linear_law()"):
            law = self.inner.linear_law()
        if law is not None and not isinstance(law, LinearLaw):
            raise ControllerError(f"controller '{self._who}': linear_law() returned {law!r}, not None or a LinearLaw")
        return law

    def begin_identification(self, seed: int) -> None:
        with user_code(self._who, "begin_identification()"):
            self.inner.begin_identification(seed)

    def finish_identification(self) -> None:
        with user_code(self._who, "finish_identification()"):
            self.inner.finish_identification()

    def __repr__(self) -> str:
        return repr(self.inner)


def is_builtin(obj: object) -> bool:
    """Whether ``obj`` is one of the package's own controllers (not guarded)."""
    cls = type(obj)
    return cls.__module__.startswith("quartercar_mj.") and cls.__name__ != "_Conformed"


__all__ = ["Guarded", "INTERNAL_NAME", "MAX_PREVIEW_SAMPLES", "failure", "is_builtin", "user_code"]
