"""Static study figures (matplotlib PNG) from results rows and stored trajectories.

Rows are the plain dicts of :func:`quartercar_mj.studies.table.study_rows` (labels, flattened
spec, metrics); trajectories are dicts of named columns. Nothing here runs a
simulation.
"""

from __future__ import annotations

import textwrap
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

# Normalized metrics panel set of the report's algorithm figures, with axis labels.
NORMALIZED_PANELS: tuple[tuple[str, str], ...] = (
    ("norm_response", "normalized response\n1 - J/J_open [-]"),
    ("norm_actuator", "normalized actuator\nF_rms / F_rms,LQR R=1 [-]"),
    ("norm_effectiveness", "normalized effectiveness\nresponse / actuator [-]"),
    ("wk_rms_zdd_s_mps2", "ISO 2631-1 Wk RMS\nchassis acc. [m/s²]"),
)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    _pyplot().close(fig)
    return path


def band(xs: np.ndarray, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Median and 10-90 % band of ``ys`` at each distinct ``x`` (repeats: seeds).

    Returns (x, median, p10, p90), each of shape (n_distinct,); NaN where no value is finite.
    """
    ux = np.unique(xs)
    stats = np.full((3, len(ux)), np.nan)
    for i, x in enumerate(ux):
        v = ys[(xs == x) & np.isfinite(ys)]
        if v.size:
            stats[:, i] = np.percentile(v, [50.0, 10.0, 90.0])
    return ux, stats[0], stats[1], stats[2]


def series(
    rows: Iterable[Mapping[str, Any]], metric: str, by: str = "label", x: str = "speed_mps"
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Rows grouped by ``by`` as sorted (x, metric) arrays, in first-seen order."""
    out: dict[str, list[tuple[float, float]]] = {}
    for row in rows:
        value = row.get(metric)
        out.setdefault(str(row[by]), []).append((float(row[x]), float("nan") if value is None else float(value)))
    return {k: tuple(np.array(c) for c in zip(*sorted(v))) for k, v in out.items()}


# Below this the normalized response/effectiveness axes turn logarithmic: a law far worse
# than open loop (e.g. -45) would otherwise flatten the region where the algorithms differ.
NORMALIZED_LINEAR_BELOW = -2.0


def _symlog_if_wide(ax, threshold: float) -> None:
    """Switch the y axis to symlog (linear within +-1) when data fall below ``threshold``."""
    lo, _ = ax.get_ylim()
    if lo < threshold:
        ax.set_yscale("symlog", linthresh=1.0)
        ax.text(0.01, 0.97, "symlog axis: linear within ±1", transform=ax.transAxes, fontsize=6, color="0.35", va="top")


def normalized_vs_speed(
    rows: Sequence[Mapping[str, Any]],
    path: str | Path,
    title: str,
    panels: Sequence[tuple[str, str]] = NORMALIZED_PANELS,
    by: str = "label",
    skip: Sequence[str] = ("passive",),
) -> Path:
    """The report's algorithm-comparison figure: normalized metrics against speed.

    Parameters
    ----------
    rows : sequence of dict
        Runs of one vehicle and road.
    path : str or Path
        PNG to write.
    title : str
    panels : sequence of (metric, axis label)
    by : str
        Row field naming a line (default the variant label).
    skip : sequence of str
        Lines left out (the passive car is the baseline: response 0, actuator 0).
    """
    plt = _pyplot()
    fig, axes = plt.subplots(len(panels), 1, figsize=(7.5, 2.2 * len(panels) + 0.6), sharex=True)
    axes = np.atleast_1d(axes)
    names = list(dict.fromkeys(str(r[by]) for r in rows))
    colors = {n: f"C{i % 10}" for i, n in enumerate(names)}
    for ax, (metric, label) in zip(axes, panels):
        drawn = 0
        for name, (xs, ys) in series(rows, metric, by).items():
            if name in skip and metric.startswith("norm_"):
                continue
            if len(np.unique(xs)) < len(xs):  # several seeds per speed: median and 10-90 % band
                xs, ys, lo, hi = band(xs, ys)
                ax.fill_between(xs, lo, hi, color=colors[name], alpha=0.2, lw=0)
            ax.plot(xs, ys, marker=".", ms=4, lw=1.2, label=name, color=colors[name], ls="--" if name in skip else "-")
            drawn += int(np.isfinite(np.asarray(ys, float)).any())
        if not drawn:  # every run failed or diverged: an empty panel that says so
            ax.text(0.5, 0.5, "no finite values (failed or diverged runs)", transform=ax.transAxes, ha="center")
            ax.set_ylabel(label, fontsize=8)
            continue
        if metric == "norm_response":
            ax.axhline(0.0, color="k", lw=0.6)
        if metric in ("norm_response", "norm_effectiveness"):
            _symlog_if_wide(ax, NORMALIZED_LINEAR_BELOW)
        ax.set_ylabel(label, fontsize=8)
        ax.set_xscale("log")
        ax.grid(True, which="both", alpha=0.3)
    axes[-1].set_xlabel("vehicle speed [m/s]  (sine road: excitation frequency [Hz])")
    axes[-1].legend(fontsize=7, ncol=3, loc="best")
    fig.suptitle(textwrap.fill(title, 90), fontsize=9)
    # Fixed margins for the fixed panel stack: tight_layout measured every tick label of
    # the log axes once more, about 40 % of the figure's time in a full reproduce.
    height_in = fig.get_size_inches()[1]
    fig.subplots_adjust(left=0.12, right=0.98, top=1.0 - 0.45 / height_in, bottom=0.45 / height_in, hspace=0.12)
    return _save(fig, path)


def time_history(
    traj: Mapping[str, np.ndarray],
    path: str | Path,
    title: str,
    window_s: tuple[float, float] | None = None,
    marks_s: Sequence[float] = (),
    passive: Mapping[str, np.ndarray] | None = None,
    spans_s: Sequence[tuple[float, float]] = (),
) -> Path:
    """Road and body heights, chassis acceleration and actuator force against time.

    Parameters
    ----------
    traj : mapping of column to ndarray
        A stored trajectory (``t_s``, ``road_m``, ``z_s_m``, ``z_u_m``, ``zdd_s_mps2``,
        ``force_cmd_N``, ``force_N``).
    window_s : (float, float), optional
        Time range shown [s] (a close-up).
    marks_s : sequence of float
        Times drawn as vertical lines (e.g. the tire reaching the curb).
    passive : mapping, optional
        The open-loop run at the same speed, drawn dashed for comparison.
    spans_s : sequence of (float, float)
        Time ranges [s] shaded on every panel (e.g. identifications, :func:`phase_spans`).
    """
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 7.0), sharex=True)
    t = traj["t_s"]
    sel = slice(None) if window_s is None else (t >= window_s[0]) & (t <= window_s[1])
    ax = axes[0]
    ax.plot(t[sel], traj["road_m"][sel], color="0.5", lw=1.0, label="road z_r")
    ax.plot(t[sel], traj["z_s_m"][sel], lw=1.2, label="chassis z_s")
    ax.plot(t[sel], traj["z_u_m"][sel], lw=1.0, label="hub z_u")
    if passive is not None:
        tp = passive["t_s"]
        ps = slice(None) if window_s is None else (tp >= window_s[0]) & (tp <= window_s[1])
        ax.plot(tp[ps], passive["z_s_m"][ps], "--", lw=1.0, label="chassis z_s, passive")
    ax.set_ylabel("height [m]")
    ax.legend(fontsize=7, ncol=2)
    axes[1].plot(t[sel], traj["zdd_s_mps2"][sel], lw=1.0, label="active")
    if passive is not None:
        axes[1].plot(tp[ps], passive["zdd_s_mps2"][ps], "--", lw=1.0, label="passive")
        axes[1].legend(fontsize=7)
    axes[1].set_ylabel("chassis acc. [m/s²]")
    axes[2].plot(t[sel], traj["force_cmd_N"][sel] / 1e3, lw=1.2, label="command")
    axes[2].plot(t[sel], traj["force_N"][sel] / 1e3, lw=0.8, ls=":", label="applied (saturated)")
    axes[2].set_ylabel("actuator force [kN]")
    axes[2].set_xlabel("time [s]")
    axes[2].legend(fontsize=7)
    for a in axes:
        a.grid(True, alpha=0.3)
        for m in marks_s:
            a.axvline(m, color="k", lw=0.6, ls="--")
        for lo, hi in spans_s:
            a.axvspan(lo, hi, color="0.5", alpha=0.2, lw=0)
    fig.suptitle(textwrap.fill(title, 90), fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def phase_spans(
    traj: Mapping[str, np.ndarray], column: str = "ctrl.phase", value: float = 0.0
) -> list[tuple[float, float]]:
    """The time ranges [s] over which a trajectory's ``column`` equals ``value``
    (default: a GPC's identifications, ``ctrl.phase`` 0), each from its first tick to the
    tick after its last (or the last tick); empty without the column."""
    if column not in traj:
        return []
    t = np.asarray(traj["t_s"], float)
    on = np.asarray(traj[column], float) == value
    edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
    return [(float(t[a]), float(t[min(b, len(t) - 1)])) for a, b in zip(edges[::2], edges[1::2])]


def metric_vs_parameter(
    points: Mapping[str, tuple[Sequence[float], Sequence[float]]],
    path: str | Path,
    title: str,
    xlabel: str,
    ylabel: str,
    xlog: bool = False,
) -> Path:
    """Lines of a summary metric against a study parameter (e.g. preview horizon)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.0))
    for name, (xs, ys) in points.items():
        ax.plot(xs, ys, marker="o", ms=4, label=name)
    if xlog:
        ax.set_xscale("symlog", linthresh=1.0)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


# Verdict colours of the verdict matrix (claims x profiles).
VERDICT_COLOURS = {
    "reproduced": "#2e7d32",
    "partly": "#f9a825",
    "not reproduced": "#c62828",
    "not evaluated": "#9e9e9e",
}


def verdict_matrix(
    claims: Sequence[str],
    profiles: Sequence[str],
    verdicts: Mapping[tuple[str, str], str],
    path: str | Path,
    title: str,
    marks: Mapping[tuple[str, str], str] | None = None,
) -> Path:
    """A claims x profiles grid coloured by verdict, with an optional short mark per cell (thin, grid).

    Parameters
    ----------
    verdicts : mapping
        ``(claim, profile)`` to one of the keys of :data:`VERDICT_COLOURS`.
    marks : mapping, optional
        ``(claim, profile)`` to text written in the cell.
    """
    from matplotlib.colors import to_rgb
    from matplotlib.patches import Patch

    plt = _pyplot()
    img = np.array([[to_rgb(VERDICT_COLOURS[verdicts[(c, p)]]) for p in profiles] for c in claims])
    fig, ax = plt.subplots(figsize=(1.6 + 1.3 * len(profiles), 0.9 + 0.32 * len(claims)))
    ax.imshow(img, aspect="auto")
    ax.set_xticks(range(len(profiles)), profiles, rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(len(claims)), claims, fontsize=8)
    for i, c in enumerate(claims):
        for j, p in enumerate(profiles):
            text = (marks or {}).get((c, p), "")
            if text:
                ax.text(j, i, text, ha="center", va="center", fontsize=7, color="white")
    ax.set_xticks(np.arange(len(profiles) + 1) - 0.5, minor=True)
    ax.set_yticks(np.arange(len(claims) + 1) - 0.5, minor=True)
    ax.grid(which="minor", color="white", linewidth=1.5)
    ax.tick_params(which="minor", length=0)
    ax.legend(
        handles=[Patch(color=col, label=v) for v, col in VERDICT_COLOURS.items()],
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        fontsize=8,
    )
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def tire_input(
    panels: Sequence[tuple[str, Mapping[str, Mapping[str, np.ndarray]]]],
    path: str | Path,
    title: str,
    corner_gain: float,
) -> Path:
    """The curb input each tire passes on: its equivalent road against the step in time
    (left) and its gain over the step against frequency (right), one row per speed.

    Parameters
    ----------
    panels : sequence of (row title, {tire: history})
        Each history as :func:`quartercar_mj.tire_input.input_history` returns it.
    path : str or Path
        PNG to write.
    title : str
    corner_gain : float
        The -3 dB line drawn on the gain panels.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(len(panels), 2, figsize=(11, 3.4 * len(panels)), squeeze=False)
    for (name, tires), (ax_t, ax_f) in zip(panels, axes):
        first = next(iter(tires.values()))
        ax_t.plot(first["t_rel_s"], 1000 * first["z_step_m"], color="0.6", lw=3, label="step (road under the hub)")
        for i, (tire, h) in enumerate(tires.items()):
            color = f"C{i % 10}"
            ax_t.plot(h["t_rel_s"], 1000 * h["z_eff_m"], color=color, lw=1.4, marker=".", ms=3, label=tire)
            ax_f.plot(h["f_Hz"], h["gain"], color=color, lw=1.4, label=tire)
        touch = float(first["touch_s"])
        if np.isfinite(touch):
            ax_t.axvline(touch, color="k", ls=":", lw=1, label="rigid wheel touches the edge (-L/v)")
        span = max(0.25, 4 * abs(touch) if np.isfinite(touch) else 0.25)
        ax_t.set_xlim(-span, span)
        ax_t.set_xlabel("time from the hub passing the edge [s]")
        ax_t.set_ylabel("equivalent road z_eff [mm]")
        ax_t.set_title(f"{name}: input in time", fontsize=9)
        ax_t.legend(fontsize=7)
        ax_f.axhline(corner_gain, color="k", ls="--", lw=1, label="-3 dB")
        ax_f.set_ylim(0.0, max(1.2, float(np.nanmax([np.nanmax(h["gain"]) for h in tires.values()])) * 1.05))
        ax_f.set_xlim(0.0, float(first["f_Hz"][-1]))
        ax_f.set_xlabel("frequency [Hz] (to the control rate's Nyquist frequency)")
        ax_f.set_ylabel("gain |Z_eff| / |Z_step| [-]")
        ax_f.set_title(f"{name}: gain over the step", fontsize=9)
        ax_f.legend(fontsize=7)
        for ax in (ax_t, ax_f):
            ax.grid(True, alpha=0.3)
    fig.suptitle("\n".join(textwrap.wrap(title, 110)), fontsize=10)
    fig.tight_layout()
    return _save(fig, Path(path))


def road_profiles(
    profiles: Sequence[tuple[str, np.ndarray, np.ndarray]],
    path: str | Path,
    title: str,
) -> Path:
    """Road height against distance, one panel per road.

    Parameters
    ----------
    profiles : sequence of (label, distance [m], height [m])
        The panels, top to bottom; the arrays of one panel have the same shape.
    path : path
        PNG written.
    title : str
        Figure title.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(len(profiles), 1, figsize=(7.0, 2.2 * len(profiles) + 0.6), squeeze=False)
    for ax, (label, x, z) in zip(axes[:, 0], profiles):
        ax.plot(x, z * 1e3, lw=0.8)
        ax.set_ylabel("height [mm]")
        ax.set_title(label, fontsize=9)
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("distance [m]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)
