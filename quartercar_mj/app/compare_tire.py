"""``quartercar compare-tire``: run the comparison, write its table, summary, figures and runs."""

from __future__ import annotations

from pathlib import Path

from ..atomic import atomic_dir
from ..integrity import write_sums
from ..plants.build import build_plant
from ..roads import CurbRoad
from ..tire_comparison import (
    CURB_WINDOW_S,
    TABLE,
    TireComparison,
    run_comparison,
    summary_markdown,
    write_table,
)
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
        write_table(rows, tmp / "comparison.csv")
        (tmp / "SUMMARY.md").write_text(summary_markdown(cmp, rows, plants_info) + "\n")
        for ctrl in cmp.controllers:
            mine = [r for r in rows if r["controller"] == ctrl.name]
            metrics_figure(
                mine,
                TABLE,
                cmp.tires,
                tmp / f"metrics-{ctrl.name}.png",
                f"{title}, controller {ctrl.name}: metrics by tire model",
            )
            for s in cmp.speeds_mps:
                window = None
                if isinstance(road, CurbRoad):  # close-up on the rise
                    t_rise = road.rise_at_m / s
                    window = (max(0.0, t_rise - CURB_WINDOW_S[0]), min(cmp.duration_s, t_rise + CURB_WINDOW_S[1]))
                history_figure(
                    {t: trajs[(ctrl.name, float(s), t)] for t in cmp.tires},
                    tmp / f"history-{ctrl.name}-{s:g}mps.png",
                    f"{title}, {s:g} m/s, controller {ctrl.name}: idealized vs contact tires",
                    window,
                    cmp.vehicle.static_tire_load_N,
                )
        write_sums(tmp)
    return Path(out_dir)
