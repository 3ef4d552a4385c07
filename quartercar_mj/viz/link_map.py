"""The link figure: each controller's normalized objective ``J / J_open`` against an
injected latency and against a loss rate (:func:`quartercar_mj.hil.study.link_map`'s
points); draws, never simulates."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .figures import _pyplot, _save


def link_map_figure(points: Sequence, control_dt_s: float, title: str, path: str | Path) -> Path:
    """Write the figure: ``J / J_open`` (log scale) against latency [ticks] and loss rate.

    Parameters
    ----------
    points : sequence of LinkPoint
    control_dt_s : float
        Control period [s] (the latency axis also in ms).
    title : str
    path : path
        PNG file.

    Returns
    -------
    Path
    """
    plt = _pyplot()
    fig, (ax_l, ax_p) = plt.subplots(1, 2, figsize=(12, 4.6), sharey=True)
    names = list(dict.fromkeys(p.controller for p in points))
    finite = [p.ratio for p in points if np.isfinite(p.ratio)]
    top = max(finite) * 3 if finite else 10.0
    for i, name in enumerate(names):
        color = f"C{i}"
        mine = [p for p in points if p.controller == name]
        for ax, pts, x_of in (
            (ax_l, [p for p in mine if p.loss_rate == 0], lambda p: p.latency_ticks),
            (ax_p, [p for p in mine if p.latency_ticks == 0], lambda p: p.loss_rate),
        ):
            pts = sorted(pts, key=x_of)
            x = np.array([x_of(p) for p in pts], float)
            y = np.array([p.ratio for p in pts], float)
            ax.plot(x, y, "o-", color=color, label=name if ax is ax_l else None)
            bad = ~np.isfinite(y)
            if bad.any():  # a diverged run or no design: a cross at the top of the axis
                ax.plot(x[bad], np.full(bad.sum(), top), "x", color=color, ms=9, mew=2)
    ax_l.set_yscale("log")
    ax_l.set_xlabel(f"injected latency [control ticks of {1e3 * control_dt_s:g} ms]")
    ax_p.set_xlabel("command loss rate (last force held)")
    ax_l.set_ylabel("J / J_open (passive = 1; x: diverged or no design)")
    for ax in (ax_l, ax_p):
        ax.axhline(1.0, color="0.5", lw=0.8, ls=":")
        ax.grid(True, which="both", alpha=0.3)
    ax_l.legend(fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


__all__ = ["link_map_figure"]
