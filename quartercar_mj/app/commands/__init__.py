"""The ``quartercar`` subcommands, one module each, in the order ``quartercar --help`` lists them.

Each module offers ``add_parser(subparsers)`` (its options, defaults and help) and
``handle(args) -> int`` (the command; returns the exit status). A module imports only
the standard library and :mod:`quartercar_mj.app.args` at its top: the simulation core,
NumPy, MuJoCo, Matplotlib and Rerun load inside ``handle``, so ``quartercar --help`` and
``quartercar CMD --help`` answer without them. The folders the commands write are
written by the sibling modules ``app/output.py``, ``app/sweep.py``, ``app/compare_tire.py``,
``app/validate_rig.py``, ``app/size_rig.py`` and ``app/reproduce.py``, which import the
core at their top.
"""

from __future__ import annotations

from . import (
    check,
    compare_tire,
    env,
    frequency_response,
    hil,
    random_road,
    reproduce,
    run,
    size_rig,
    sweep,
    trade_off,
    validate_rig,
    view,
)

COMMANDS = (
    run,
    sweep,
    view,
    compare_tire,
    validate_rig,
    size_rig,
    reproduce,
    frequency_response,
    random_road,
    trade_off,
    hil,
    check,
    env,
)
