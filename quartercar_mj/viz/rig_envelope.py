"""The shaker envelope figure: displacement, velocity and acceleration against frequency, as
shaker makers draw it, with each road's and drive's demand on it.

Reads numbers the rig wing computed (:class:`quartercar_mj.rig.drive.ShakerEnvelope`,
:func:`quartercar_mj.rig.drive.band_amplitudes`); draws, never simulates.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .figures import _pyplot, _save


def envelope_figure(env, demands: Sequence[tuple[str, np.ndarray, np.ndarray, bool]], path: str | Path) -> Path:
    """Write the envelope figure.

    Parameters
    ----------
    env : ShakerEnvelope
        The shaker loaded by the carried vehicle (its :meth:`amplitude_m` is the line).
    demands : sequence of (label, f_Hz, amplitude_m, is_drive)
        Third-octave equivalent sine amplitudes of each literal road (``is_drive`` False,
        dashed) and each drive (solid) [Hz], [m].
    path : path
        PNG file.

    Returns
    -------
    Path
    """
    plt = _pyplot()
    f = np.logspace(-1, np.log10(200.0), 400)
    amp = env.amplitude_m(f)
    w = 2 * np.pi * f
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), sharex=True)
    quantities = (
        ("displacement amplitude [m]", 0),
        ("velocity amplitude [m/s]", 1),
        ("acceleration amplitude [m/s²]", 2),
    )
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    labels = list(dict.fromkeys(label for label, *_ in demands))
    for ax, (ylabel, power) in zip(axes, quantities):
        ax.fill_between(f, amp * w**power, 1e-9, color="0.85", label="shaker envelope")
        ax.plot(f, amp * w**power, color="k", lw=1.5)
        for label, fd, ad, is_drive in demands:
            keep = ad > 0
            color = colors[labels.index(label) % len(colors)]
            ax.plot(
                fd[keep],
                ad[keep] * (2 * np.pi * fd[keep]) ** power,
                "-" if is_drive else "--",
                marker="o" if is_drive else None,
                ms=3,
                color=color,
                label=f"{label} ({'drive' if is_drive else 'road'})",
            )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
        peak = max(
            [float(np.max(amp * w**power))]
            + [float(np.max(a * (2 * np.pi * fd) ** power)) for _, fd, a, _ in demands if a.size]
        )
        ax.set_ylim(peak * 1e-5, peak * 3)
    axes[0].legend(fontsize=7, loc="lower left")
    fig.suptitle(
        "Shaker envelope (stroke, velocity, acceleration and force with the payload) and each road's and drive's "
        "third-octave demand"
    )
    fig.tight_layout()
    return _save(fig, Path(path))


__all__ = ["envelope_figure"]
