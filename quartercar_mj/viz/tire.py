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
    ("susp_defl_m", 1e3, "susp. travel z_s - z_u [mm]"),
    ("z_u_m", 1e3, "hub height z_u [mm]"),
    ("tire_force_N", 1e-3, "tire force [kN]"),
    ("force_N", 1e-3, "actuator force [kN]"),
)
TRAVEL_PANEL, HUB_PANEL, TIRE_PANEL = 2, 3, 4


def history_figure(
    trajs: Mapping[str, Mapping[str, np.ndarray]],
    path: str | Path,
    title: str,
    windows_s: Sequence[tuple[float, float]] | tuple[float, float] | None = None,
    static_load_N: float | None = None,
    *,
    events: Sequence[tuple[str, float]] = (),
    stroke_m: float | None = None,
) -> Path:
    """Chassis height and acceleration, suspension travel, hub height, tire and actuator
    force, one line per tire; one column of panels per time window.

    Parameters
    ----------
    trajs : mapping of tire name to trajectory columns
        Runs of the same case; the first one's ``road_m`` is drawn under the hub.
    path : str or Path
        PNG to write.
    title : str
    windows_s : list of (float, float), or one (float, float), optional
        Time ranges shown [s], one column each (default: the whole run).
    static_load_N : float, optional
        Drawn as a dotted line on the tire-force panel [N].
    events : list of (str, float)
        Marked as labelled vertical lines on every panel (e.g. the curb's rise and drop) [s].
    stroke_m : float, optional
        The suspension stroke, drawn as ±limits on the travel panel [m].
    """
    plt = _pyplot()
    if windows_s is None:
        windows = [None]
    elif len(windows_s) == 2 and not isinstance(windows_s[0], Sequence):
        windows = [tuple(windows_s)]
    else:
        windows = list(windows_s)
    ncol = len(windows)
    widths = [1.0 if w is None else max(w[1] - w[0], 1e-9) for w in windows]
    fig, axes = plt.subplots(
        len(HISTORY_PANELS),
        ncol,
        figsize=(7.5 if ncol == 1 else 11.0, 11.0),
        sharey="row",
        squeeze=False,
        gridspec_kw={"width_ratios": widths},
    )
    for j, window in enumerate(windows):
        col_axes = axes[:, j]
        first = None
        for tire, traj in trajs.items():
            t = traj["t_s"]
            sel = slice(None) if window is None else (t >= window[0]) & (t <= window[1])
            first = first or (t[sel], traj["road_m"][sel])
            color, ls = TIRE_STYLE.get(tire, (None, "-"))
            for ax, (col, scale, _) in zip(col_axes, HISTORY_PANELS):
                ax.plot(t[sel], scale * traj[col][sel], color=color, ls=ls, lw=1.1, label=tire)
            lifted = traj["liftoff"][sel] > 0
            if lifted.any():
                col_axes[TIRE_PANEL].plot(t[sel][lifted], np.zeros(np.count_nonzero(lifted)), "|", color=color, ms=8)
        if first is not None:
            col_axes[HUB_PANEL].plot(first[0], 1e3 * first[1], color="0.6", lw=0.8, label="road under hub")
        if static_load_N is not None:
            col_axes[TIRE_PANEL].axhline(1e-3 * static_load_N, color="0.6", lw=0.6, ls=":")
        if stroke_m is not None and np.isfinite(stroke_m):
            for sign in (1, -1):
                col_axes[TRAVEL_PANEL].axhline(
                    sign * 1e3 * stroke_m, color="C1", lw=0.8, ls="--", label="stroke" if sign > 0 else None
                )
        for name, t_ev in events:
            if window is not None and not window[0] <= t_ev <= window[1]:
                continue
            for ax in col_axes:
                ax.axvline(t_ev, color="C2", lw=0.8, ls="-.", gid=f"event-{name}")
            col_axes[0].annotate(
                f"{name} {t_ev:.3g} s",
                (t_ev, 1.0),
                xycoords=("data", "axes fraction"),
                xytext=(2, -10),
                textcoords="offset points",
                fontsize=7,
                color="C2",
            )
        if window is not None:
            col_axes[-1].set_xlim(*window)
        for ax in col_axes:
            ax.grid(True, alpha=0.3)
        col_axes[-1].set_xlabel("time [s]", fontsize=8)
    for ax, (_, _, label) in zip(axes[:, 0], HISTORY_PANELS):
        ax.set_ylabel(label, fontsize=8)
    legend: dict[str, Any] = {}
    for ax in axes[(0, TRAVEL_PANEL, HUB_PANEL), 0]:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            legend.setdefault(label, handle)
    fig.legend(
        list(legend.values()), list(legend.keys()), loc="upper center", ncol=6, fontsize=7, bbox_to_anchor=(0.5, 0.955)
    )
    fig.suptitle(
        textwrap.fill(title, 110)
        + "\n(ticks on the tire-force zero line: wheel lifted off, or the idealized tire in tension)",
        fontsize=9,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.935))
    return _save(fig, path)


def metrics_figure(
    rows: Sequence[Mapping[str, Any]],
    panels: Sequence[tuple[str, str]],
    tires: Sequence[str],
    path: str | Path,
    title: str,
    limits: Mapping[str, tuple[float, str]] | None = None,
) -> Path:
    """Metrics against speed, one line per tire (rows with ``tire`` and ``speed_mps``).

    ``limits`` maps a panel's key to a bound drawn as a dashed line with its label (e.g.
    the suspension stroke on the travel panel).
    """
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
            color, ls = TIRE_STYLE.get(tire, (None, "-"))
            if key == "curb_settling_s":
                # Settled times joined by lines (broken at the bounds); lower bounds (not settled
                # when the window closed) as open triangles, never joined to the times.
                mine = sorted((r["speed_mps"], r[key], r.get("curb_settled")) for r in rows if r["tire"] == tire)
                xs = [x for x, _, _ in mine]
                settled = [y if ok == 1.0 else np.nan for _, y, ok in mine]
                bound = [(x, y) for x, y, ok in mine if ok == 0.0]
                ax.plot(xs, settled, marker="o", ms=4, color=color, ls=ls, label=tire, gid=f"settled-{tire}")
                if bound:
                    ax.plot(*zip(*bound), ls="none", marker="^", ms=9, mfc="none", color=color, gid=f"bound-{tire}")
                continue
            xs, ys = zip(*pts)
            ax.plot(xs, ys, marker="o", ms=4, color=color, ls=ls, label=tire)
        if limits and key in limits and np.isfinite(limits[key][0]):
            ax.axhline(limits[key][0], color="C1", lw=0.9, ls="--", gid=f"limit-{key}")
            ax.annotate(
                limits[key][1], (0.01, limits[key][0]), xycoords=("axes fraction", "data"), fontsize=7, color="C1"
            )
        if key == "curb_settling_s":
            label += "\n(●: settled; △: not settled, lower bound)"
        ax.set_ylabel(label, fontsize=8)
        ax.set_xscale("log")
        ax.grid(True, which="both", alpha=0.3)
    for k, ax in enumerate(axes.ravel()[len(panels) :], start=len(panels)):
        ax.set_visible(False)
        axes.ravel()[k - ncol].xaxis.set_tick_params(labelbottom=True)
        axes.ravel()[k - ncol].set_xlabel("vehicle speed [m/s]")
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
