"""Bode figures of the closed-loop transmissibilities (``quartercar frequency-response``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .figures import _pyplot, _save

UNITS = {
    "chassis_acc": "chassis acceleration [1/s^2 per m]",
    "chassis_acc_wk": "Wk-weighted chassis acc. [1/s^2 per m]",
    "susp_travel": "suspension travel [m/m]",
    "tire_load": "dynamic tire load [N/m]",
}


def bode(rows: Sequence[Mapping], output: str, path: Path, marks: Sequence[tuple[float, float, str]] = ()) -> Path:
    """Magnitude and phase of ``output`` per controller: analytic lines, measured dots;
    ``marks`` (frequency [Hz], value, label) drawn as crosses (the invariant points)."""
    plt = _pyplot()
    fig, (ax_m, ax_p) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    names = sorted({r["controller"] for r in rows if r["output"] == output})
    for i, name in enumerate(names):
        color = f"C{i}"
        for source, style in (("analytic", "-"), ("measured", "o")):
            sel = [r for r in rows if r["controller"] == name and r["output"] == output and r["source"] == source]
            if not sel:
                continue
            f = np.array([r["frequency_Hz"] for r in sel])
            order = np.argsort(f)
            mag = np.array([r["magnitude"] for r in sel])[order]
            ph = np.array([r["phase_deg"] for r in sel])[order]
            label = f"{name} ({source})"
            ax_m.loglog(f[order], mag, style, color=color, label=label, ms=4, mfc="none")
            ax_p.semilogx(f[order], ph, style, color=color, ms=4, mfc="none")
    for f, v, label in marks:
        ax_m.plot([f], [v], "kx", ms=10, mew=2)
        ax_m.annotate(label, (f, v), textcoords="offset points", xytext=(5, 5), fontsize=8)
    ax_m.set_ylabel(UNITS.get(output, output))
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [Hz]")
    ax_m.grid(True, which="both", alpha=0.3)
    ax_p.grid(True, which="both", alpha=0.3)
    ax_m.legend(fontsize=7)
    ax_m.set_title(f"closed-loop transmissibility from road height: {output}")
    return _save(fig, path)
