"""A tire comparison's Rerun recording (``comparison.rrd``): the tires side by side.

``quartercar compare-tire`` runs every controller at every speed on each tire model; each
run keeps its own ``run.rrd`` (under ``runs/``), but the question the comparison asks is
how the tires differ on the same case. This recording puts them on the same plots: one tab
per controller and speed, in it one plot per signal with one line per tire (idealized,
contact, contact-envelope, in that order and colour throughout), on the ``sim_time``
timeline of the runs. Entities: ``/compare/<controller>/<speed>mps/<signal>/<tire>``.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from .bounded import layout, write_recording
from .rrd import PALETTE, TIMELINE

APP_ID = "quartercar_mj_comparison"
COMPARISON_RRD = "comparison.rrd"
# (entity segment, plot title, how the signal is read off a trajectory)
SIGNALS: tuple[tuple[str, str, str], ...] = (
    ("chassis_height", "Chassis height z_s [m]", "z_s_m"),
    ("chassis_acceleration", "Chassis acceleration [m/s²]", "zdd_s_mps2"),
    ("suspension_travel", "Suspension travel z_s - z_u [m]", "susp_defl_m"),
    ("hub_height", "Hub height z_u [m]", "z_u_m"),
    ("tire_force", "Tire force [N]", "tire_force_N"),
    ("actuator_force", "Actuator force [N]", "force_N"),
)


def _segment(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text)


def _case(controller: str, speed_mps: float) -> str:
    return f"/compare/{_segment(controller)}/{speed_mps:g}mps"


def comparison_blueprint(cases: Sequence[tuple[str, float]]) -> rrb.Blueprint:
    """One tab per (controller, speed) case, one plot per signal of :data:`SIGNALS`."""
    tabs = [
        rrb.Vertical(
            *(
                rrb.TimeSeriesView(origin=f"{_case(c, v)}/{seg}", name=f"{title}: {c}, {v:g} m/s")
                for seg, title, _ in SIGNALS
            ),
            name=f"{c}, {v:g} m/s",
        )
        for c, v in cases
    ]
    return layout(rrb.Tabs(*tabs), TIMELINE)


def write_comparison_rrd(
    trajectories: Mapping[tuple[str, float, str], Mapping[str, np.ndarray]],
    path: str | Path,
    title: str,
    tires: Sequence[str],
) -> Path:
    """Write ``comparison.rrd``: every case's signals, the tires side by side (atomically).

    Parameters
    ----------
    trajectories : mapping
        ``(controller, speed_mps, tire) -> trajectory`` (named columns, ``t_s`` [s] and the
        columns of :data:`SIGNALS`), as :func:`quartercar_mj.tire_comparison.run_comparison`
        returns them.
    path : path
        The file to write.
    title : str
        The recording's name, e.g. ``"light vehicle, curb road: idealized vs contact tires"``.
    tires : sequence of str
        The tire models in legend order (one colour each).

    Returns
    -------
    Path
    """
    cases = list(dict.fromkeys((c, float(v)) for c, v, _ in trajectories))
    colors = {t: PALETTE[i % len(PALETTE)] for i, t in enumerate(tires)}

    def fill(rec: rr.RecordingStream) -> None:
        for (controller, speed, tire), traj in trajectories.items():
            time = rr.TimeColumn(TIMELINE, duration=np.asarray(traj["t_s"], float))
            for seg, _, column in SIGNALS:
                entity = f"{_case(controller, speed)}/{seg}/{_segment(tire)}"
                rec.log(entity, rr.SeriesLines(colors=[colors[tire]], names=[tire]), static=True)
                rec.send_columns(
                    entity, indexes=[time], columns=rr.Scalars.columns(scalars=np.asarray(traj[column], float))
                )

    return write_recording(path, APP_ID, comparison_blueprint(cases), title, fill)
