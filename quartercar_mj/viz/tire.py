"""Figures of ``quartercar compare-tire``: idealized against contact tires.

Inputs are trajectories (dicts of named columns) and table rows; nothing here runs a
simulation.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .figures import _pyplot, _save

TIRE_STYLE = {"ideal": ("k", "-"), "contact": ("C0", "-"), "contact-envelope": ("C3", "--")}
HISTORY_PANELS: tuple[tuple[str, float, str], ...] = (
    ("z_s_m", 1e3, "chassis height z_s [mm]"),
    ("zdd_s_mps2", 1.0, "chassis acc. [m/s²]"),
    ("z_u_m", 1e3, "hub height z_u [mm]"),
    ("tire_force_N", 1e-3, "tire force [kN]"),
    ("force_N", 1e-3, "actuator force [kN]"),
)


def history_figure(
    trajs: Mapping[str, Mapping[str, np.ndarray]],
    path: str | Path,
    title: str,
    window_s: tuple[float, float] | None = None,
    static_load_N: float | None = None,
) -> Path:
    """Chassis height and acceleration, hub height, tire and actuator force, one line per tire.

    Parameters
    ----------
    trajs : mapping of tire name to trajectory columns
        Runs of the same case; the first one's ``road_m`` is drawn under the hub.
    path : str or Path
        PNG to write.
    title : str
    window_s : (float, float), optional
        Time range shown [s].
    static_load_N : float, optional
        Drawn as a dotted line on the tire-force panel [N].
    """
    plt = _pyplot()
    fig, axes = plt.subplots(len(HISTORY_PANELS), 1, figsize=(7.5, 9.5), sharex=True)
    first = None
    for tire, traj in trajs.items():
        t = traj["t_s"]
        sel = slice(None) if window_s is None else (t >= window_s[0]) & (t <= window_s[1])
        first = first or (t[sel], traj["road_m"][sel])
        color, ls = TIRE_STYLE.get(tire, (None, "-"))
        for ax, (col, scale, _) in zip(axes, HISTORY_PANELS):
            ax.plot(t[sel], scale * traj[col][sel], color=color, ls=ls, lw=1.1, label=tire)
        lifted = traj["liftoff"][sel] > 0
        if lifted.any():
            axes[3].plot(t[sel][lifted], np.zeros(np.count_nonzero(lifted)), "|", color=color, ms=8)
    if first is not None:
        axes[2].plot(first[0], 1e3 * first[1], color="0.6", lw=0.8, label="road under hub")
    if static_load_N is not None:
        axes[3].axhline(1e-3 * static_load_N, color="0.6", lw=0.6, ls=":")
    for ax, (_, _, label) in zip(axes, HISTORY_PANELS):
        ax.set_ylabel(label, fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, ncol=3)
    axes[2].legend(fontsize=7, ncol=4)
    axes[-1].set_xlabel("time [s]  (ticks on the tire-force zero line: wheel lifted off)")
    fig.suptitle(textwrap.fill(title, 90), fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def metrics_figure(
    rows: Sequence[Mapping[str, Any]],
    panels: Sequence[tuple[str, str]],
    tires: Sequence[str],
    path: str | Path,
    title: str,
) -> Path:
    """Metrics against speed, one line per tire (rows with ``tire`` and ``speed_mps``)."""
    plt = _pyplot()
    ncol = 2
    nrow = (len(panels) + ncol - 1) // ncol
    fig, axes = plt.subplots(nrow, ncol, figsize=(9.0, 2.6 * nrow + 0.4), sharex=True)
    axes = np.atleast_2d(axes)
    for ax, (key, label) in zip(axes.ravel(), panels):
        for tire in tires:
            pts = sorted((r["speed_mps"], r[key]) for r in rows if r["tire"] == tire)
            if not pts:
                continue
            xs, ys = zip(*pts)
            color, ls = TIRE_STYLE.get(tire, (None, "-"))
            ax.plot(xs, ys, marker="o", ms=4, color=color, ls=ls, label=tire)
            if key == "curb_settling_s":  # not settled when the window closed: a lower bound
                bound = [(r["speed_mps"], r[key]) for r in rows if r["tire"] == tire and r.get("curb_settled") == 0.0]
                if bound:
                    ax.plot(*zip(*bound), ls="", marker="^", ms=9, mfc="none", color=color)
        if key == "curb_settling_s":
            label += "\n(△: not settled, lower bound)"
        ax.set_ylabel(label, fontsize=8)
        ax.set_xscale("log")
        ax.grid(True, which="both", alpha=0.3)
    from matplotlib.ticker import NullFormatter

    speeds = sorted({float(r["speed_mps"]) for r in rows})
    for ax in axes.ravel():
        ax.set_xticks(speeds, [f"{v:g}" for v in speeds])
        ax.xaxis.set_minor_formatter(NullFormatter())
    for ax in axes[-1]:
        ax.set_xlabel("vehicle speed [m/s]")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(textwrap.fill(title, 100), fontsize=9)
    fig.tight_layout()
    return _save(fig, path)
