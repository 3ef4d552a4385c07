"""The bench's trade-off carpet (docs/bench.md) from Python: a sweep of the passive damping
and of an LQR-with-preview force weight, every point MuJoCo runs in a resumable SQLite
store, the covariance value beside each.

    .venv/bin/python docs/examples/bench_trade_off.py

``quartercar trade-off`` is the same with a figure, ``SUMMARY.md`` and a process pool; here
the runs go through the study machinery on a one-thread executor, small enough for seconds.
"""

from __future__ import annotations

import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from quartercar_mj.params import vehicle
from quartercar_mj.store import Store
from quartercar_mj.studies.execute import run_studies
from quartercar_mj.tradeoff import TradeOff, WeightSweep, default_sweep, table


def main(points: int = 3, duration_s: float = 8.0) -> None:
    veh = vehicle("light")
    trade = TradeOff(
        veh,
        "C",
        20.0,
        (default_sweep("passive", veh), WeightSweep("lqr-preview", "r", 0.1, 100.0)),
        points=points,
        seeds=(0, 1),
        duration_s=duration_s,
        settle_s=3.0,
    )
    with tempfile.TemporaryDirectory() as tmp, Store(Path(tmp) / "store.sqlite") as store:
        roads = trade.road_files(tmp)
        with ThreadPoolExecutor(1) as executor:
            print(run_studies(trade.studies(roads), store, executor, progress=False).summary())
            # Again: every run is found in the store, none runs twice.
            print(run_studies(trade.studies(roads), store, executor, progress=False).summary())
        rows = table(trade, roads, store)
    print(
        f"{'controller':12s} {'parameter':17s} {'value':>8s} {'source':10s} {'Wk acc.':>8s} {'travel':>8s} {'tire':>6s}"
    )
    for r in rows:
        print(
            f"{r['controller']:12s} {r['parameter']:17s} {r['value']:8.4g} {r['source']:10s} "
            f"{r['chassis_acc_wk_rms']:8.4g} {r['susp_travel_rms']:8.4g} {r['tire_load_rms']:6.0f}"
        )


if __name__ == "__main__":
    main()
