"""The trade-off carpet figure (``quartercar trade-off``): comfort against working space and road holding."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .figures import _pyplot, _save

PANELS = (
    ("susp_travel", "RMS suspension travel [m]"),
    ("tire_load", "RMS dynamic tire load [N]"),
)


def carpet(rows: Sequence[Mapping], path: Path, title: str) -> Path:
    """Two panels, Wk RMS chassis acceleration against RMS suspension travel and against RMS
    dynamic tire load: one colour per controller, MuJoCo points with their 95 % intervals
    (hollow where the actuator saturated), the covariance values as a line through crosses.

    Parameters
    ----------
    rows : sequence of mapping
        :data:`quartercar_mj.tradeoff.ROW_FIELDS` rows.
    path : Path
        The PNG written.
    title : str
    """
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, sharey=True, figsize=(11, 4.8))
    names = list(dict.fromkeys(r["controller"] for r in rows))
    for i, name in enumerate(names):
        color = f"C{i}"
        for source in ("mujoco", "covariance"):
            sel = sorted(
                (r for r in rows if r["controller"] == name and r["source"] == source), key=lambda r: r["value"]
            )
            if not sel:
                continue
            y = np.array([r["chassis_acc_wk_rms"] for r in sel], float)
            for ax, (q, _) in zip(axes, PANELS, strict=True):
                x = np.array([r[f"{q}_rms"] for r in sel], float)
                if source == "covariance":
                    ax.plot(x, y, "-x", color=color, lw=1, ms=5, label=f"{name} (covariance)")
                    continue
                xerr = np.abs(np.array([[r[f"{q}_low_95"], r[f"{q}_high_95"]] for r in sel], float).T - x)
                yerr = np.abs(
                    np.array([[r["chassis_acc_wk_low_95"], r["chassis_acc_wk_high_95"]] for r in sel], float).T - y
                )
                ax.errorbar(x, y, xerr=xerr, yerr=yerr, fmt="none", ecolor=color, alpha=0.35, lw=0.8)
                sat = np.array([r["saturated"] == "yes" for r in sel])
                ax.plot(x[~sat], y[~sat], "o", color=color, ms=5, label=f"{name} (MuJoCo, 95 % interval)")
                if sat.any():
                    ax.plot(x[sat], y[sat], "o", mfc="none", mec=color, ms=7, label=f"{name} (MuJoCo, saturated)")
                # The first point of the sweep (its lowest value) labelled: the direction of the carpet.
                if np.isfinite(x[0]) and np.isfinite(y[0]):
                    ax.annotate(
                        f"{sel[0]['parameter']}={sel[0]['value']:g}",
                        (x[0], y[0]),
                        textcoords="offset points",
                        xytext=(4, 4),
                        fontsize=7,
                        color=color,
                    )
    for ax, (_, label) in zip(axes, PANELS, strict=True):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("Wk RMS chassis acceleration [m/s^2]")
    axes[1].legend(fontsize=7, loc="best")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)
