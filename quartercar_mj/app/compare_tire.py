"""``quartercar compare-tire``: run the comparison, write its table, summary, figures and runs."""

from __future__ import annotations

from pathlib import Path

from ..atomic import atomic_dir
from ..integrity import write_sums
from ..plants.build import build_plant
from ..tire_comparison import (
    TABLE,
    TireComparison,
    curb_events,
    history_windows,
    hub_bound_m,
    run_comparison,
    summary_markdown,
    suspension_stroke_m,
    write_table,
)
from ..viz.comparison import COMPARISON_RRD, write_comparison_rrd
from ..viz.tire import history_figure, metrics_figure
from .output import write_run


def comparison_key(cmp: TireComparison) -> str:
    """The key of a comparison's result: a hash of the keys of its runs, in table order."""
    from ..spec import digest

    return digest([cmp.spec(c, s, t).key() for c in cmp.controllers for s in cmp.speeds_mps for t in cmp.tires])


def write_comparison(
    cmp: TireComparison, out_dir: str | Path, *, log: bool = True, progress: bool = True, force: bool = False
) -> Path:
    """Run the comparison and write every output (see the module docstring) atomically;
    a folder holding another comparison is replaced only with ``force``."""
    plants_info = {}
    for tire in cmp.tires:
        if tire != "ideal":
            info = build_plant(cmp.spec(cmp.controllers[0], cmp.speeds_mps[0], tire)).describe()
            plants_info[tire] = {k: v for k, v in info.items() if k not in ("road", "tire")}
    title = f"{cmp.vehicle.name} vehicle, {cmp.road.kind} road"
    road = cmp.road.build(cmp.seed)
    with atomic_dir(out_dir, "compare-tire", comparison_key(cmp), force) as tmp:

        def on_result(result) -> None:
            s = result.spec
            write_run(result, tmp / "runs" / s.controller.name / f"{s.speed_mps:g}mps-{s.tire}", log=log)

        rows, trajs = run_comparison(cmp, on_result, progress=progress)
        write_table(rows, tmp / "comparison.csv", cmp.vehicle)
        (tmp / "SUMMARY.md").write_text(summary_markdown(cmp, rows, plants_info) + "\n", encoding="utf-8")
        for ctrl in cmp.controllers:
            mine = [r for r in rows if r["controller"] == ctrl.name]
            metrics_figure(
                mine,
                TABLE,
                cmp.tires,
                tmp / f"metrics-{ctrl.name}.png",
                f"{title}, controller {ctrl.name}: metrics by tire model",
                {
                    "peak_susp_travel_m": (suspension_stroke_m(cmp.vehicle), "stroke"),
                    "peak_hub_off_road_m": (hub_bound_m(cmp.vehicle), "hub bound"),
                },
            )
            for s in cmp.speeds_mps:
                history_figure(
                    {t: trajs[(ctrl.name, float(s), t)] for t in cmp.tires},
                    tmp / f"history-{ctrl.name}-{s:g}mps.png",
                    f"{title}, {s:g} m/s, controller {ctrl.name}: idealized vs contact tires",
                    history_windows(road, s, cmp.duration_s),
                    cmp.vehicle.static_tire_load_N,
                    events=curb_events(road, s, cmp.duration_s),
                    stroke_m=suspension_stroke_m(cmp.vehicle),
                )
        if log:
            # The tires side by side in one recording (`quartercar view` of the folder opens it).
            write_comparison_rrd(trajs, tmp / COMPARISON_RRD, f"{title}: idealized vs contact tires", cmp.tires)
        write_sums(tmp)
    return Path(out_dir)
