"""Regenerate every figure in docs/ from the commands that make it.

    .venv/bin/python docs/figures.py [--out logs/docs-figures] [--only NAME ...] [--skip-reproduce]

Each figure is the output of the documented command, copied into docs/; nothing is drawn
here. The full study behind ``fig07-algorithms-light-curb.png`` and ``verdict-matrix.png``
is ``quartercar reproduce`` (a few minutes on 2 cores); ``--skip-reproduce`` leaves those
two as they are. The commands run with the checkout's ``quartercar_mj`` (``python -m``), so
the figures are this checkout's.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent


def quartercar(*args: str) -> None:
    """Run one ``quartercar`` command of the checkout; stop on failure."""
    cmd = [sys.executable, "-m", "quartercar_mj", *args]
    print("$ quartercar " + " ".join(args), flush=True)
    subprocess.run(cmd, cwd=ROOT, check=True)


@dataclass(frozen=True)
class Figure:
    """A figure of docs/ and how it is made: ``make(work_dir) -> the PNG to copy``."""

    name: str
    make: Callable[[Path], Path]
    full_study: bool = False


def _screenshot(work: Path) -> Path:
    run = work / "passive-curb-light"
    quartercar("run", "--vehicle", "light", "--road", "curb", "--speed", "10", "--out", str(run), "--force")
    png = work / "screenshot.png"
    quartercar("view", str(run), "--screenshot", str(png), "--time", "5.22")
    return png


def _rig_screenshot(work: Path) -> Path:
    run = work / "rig-lqr"
    quartercar("run", "--plant", "rig", "--controller", "lqr", "--road", "curb", "--out", str(run), "--force")
    png = work / "rig-screenshot.png"
    quartercar("view", str(run), "--screenshot", str(png), "--time", "1.1")
    return png


def _compare_tire(work: Path) -> Path:
    out = work / "tour-tires"  # the README's quick tour
    quartercar(
        "compare-tire",
        *("--vehicle", "light", "--road", "curb", "--speeds", "5,10", "--controller", "passive,lqr"),
        *("--out", str(out), "--force", "--no-progress"),
    )
    return out / "history-lqr-10mps.png"


def _rig_envelope(work: Path) -> Path:
    out = work / "tour-rig"  # the README's quick tour
    quartercar("validate-rig", "--vehicle", "light", "--out", str(out), "--force", "--no-progress")
    return out / "envelope.png"


def _hil_link_map(work: Path) -> Path:
    out = work / "hil-map"  # docs/hil.md: the report's controllers on the default rig
    quartercar("hil", "map", "--out", str(out), "--force")
    return out / "link-map.png"


def _trade_off(work: Path) -> Path:
    out = work / "trade-off-light-C-20mps"  # docs/bench.md's carpet
    quartercar(
        "trade-off",
        *("--vehicle", "light", "--road-class", "C", "--speed", "20"),
        *("--controller", "passive,lqr,lqr-preview,gpc-explicit,gpc-implicit"),
        *("--points", "7", "--seeds", "4", "--duration", "20"),
        *("--out", str(out), "--force", "--no-progress"),
    )
    return out / "trade-off.png"


def _semi_active(work: Path) -> Path:
    out = work / "semi-active"
    quartercar("sweep", "docs/examples/semi_active.toml", "--out", str(out), "--no-progress")
    return out / "figures" / "semi-active-light-perryman3.png"


def _bode(work: Path) -> Path:
    out = work / "fr-light"  # docs/bench.md's Bode figure: chassis acceleration per metre of road
    quartercar(
        "frequency-response",
        *("--controller", "passive,lqr-preview,skyhook,lqg"),
        *("--out", str(out), "--force"),
    )
    return out / "bode-chassis_acc.png"


def _reproduce(work: Path) -> Path:
    out = work / "reproduce"
    if not (out / "REPRODUCTION.md").is_file():
        quartercar("reproduce", "--out", str(out))
    return out / "figures"


FIGURES = (
    Figure("compare-tire-lqr-10mps.png", _compare_tire),
    Figure("rig-envelope.png", _rig_envelope),
    Figure("screenshot.png", _screenshot),
    Figure("rig-screenshot.png", _rig_screenshot),
    Figure("hil-link-map.png", _hil_link_map),
    Figure("trade-off-light-C-20mps.png", _trade_off),
    Figure("semi-active-light-perryman3.png", _semi_active),
    Figure("bode-chassis-acc-light.png", _bode),
    Figure(
        "fig07-algorithms-light-curb.png",
        lambda work: _reproduce(work) / "fig07-algorithms-light-curb.png",
        full_study=True,
    ),
    Figure("verdict-matrix.png", lambda work: _reproduce(work) / "verdict-matrix.png", full_study=True),
)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=str(ROOT / "logs" / "docs-figures"), help="working folder for the runs")
    p.add_argument("--only", nargs="*", default=None, metavar="NAME", help="figure names to make (default all)")
    p.add_argument("--skip-reproduce", action="store_true", help="leave the full study's figures as they are")
    args = p.parse_args(argv)
    known = {f.name for f in FIGURES}
    if args.only and set(args.only) - known:
        p.error(f"unknown figure(s) {sorted(set(args.only) - known)}; known: {sorted(known)}")
    work = Path(args.out)
    work.mkdir(parents=True, exist_ok=True)
    for fig in FIGURES:
        if (args.only and fig.name not in args.only) or (fig.full_study and args.skip_reproduce):
            continue
        shutil.copyfile(fig.make(work), DOCS / fig.name)
        print(f"docs/{fig.name} written", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
