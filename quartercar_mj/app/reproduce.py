"""``quartercar reproduce``: run the report's studies, then write figures, results and REPRODUCTION.md.

Artifacts in the output directory:

- ``store.sqlite``: every finished run (resumable: an interrupted reproduce continues);
- ``results.csv``: one row per run of every study (spec and metrics), byte-identical
  for the same specs and seeds;
- ``figures/*.png``: the report's figures 5-21 and the extensions;
- ``claims.csv``: every profile's verdicts, margins and even/odd-speed verdicts (the
  machine-readable twin of REPRODUCTION.md's tables);
- ``sweep.rrd``: the studies' metrics against speed for the Rerun viewer;
- ``REPRODUCTION.md``: claim-by-claim verdicts with numbers, written after all the above;
- ``SHA256SUMS``: digests of every artifact but ``store.sqlite``, written last
  (``quartercar check DIR``).
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_dir, atomic_file, locked_study_dir, write_marker
from ..integrity import SUMS_NAME, write_sums
from ..params import vehicle
from ..profiles import Profile, default_profiles, profile
from ..reproduction.claims import Claim, curve, evaluate_claims, join_realizations, labels, pick
from ..reproduction.report import (
    ALGORITHM_FIGURES,
    ROAD_FIGURES,
    WEIGHT_FIGURES,
    profiles_md,
    reproduction_md,
    vehicle_modes,
    write_claims_csv,
)
from ..reproduction.studies import (
    REIDENTIFY_HISTORY_SPEED_MPS,
    REIDENTIFY_SETTLE_S,
    TIME_HISTORY_SPEED_MPS,
    TIRE_CURB,
    TIRE_CURB_HISTORY_MPS,
    base_name,
    report_studies,
)
from ..roads import CurbRoad
from ..spec import RoadSpec
from ..store import Store
from ..studies.execute import StudyOutcome, make_executor, run_studies
from ..studies.grid import SWEEP_RRD_METRICS, Study
from ..studies.table import study_rows, write_results_csv
from ..tire_input import CORNER_GAIN, input_history
from ..viz import figures
from ..viz.sweep import write_sweep_rrd
from .study_dir import check_study_inputs, remove_stale, stale_figures, studies_key

# The controllers whose curb time histories the figures draw (figs. 9-11, against passive).
TIME_HISTORY_LABELS = ("passive", "gpc-implicit", "lqr-preview")


# Figure 17's time history: the re-identified GPC implicit against the passive car.
REIDENTIFIED = "gpc-implicit re-identified"


def _history_speed(rows: Sequence[Mapping[str, Any]]) -> float:
    """The speed [m/s] of the rows nearest figure 17's time history (the one the study keeps)."""
    return min({float(r["speed_mps"]) for r in rows}, key=lambda v: abs(math.log(v / REIDENTIFY_HISTORY_SPEED_MPS)))


def figure_trajectories(rows: Sequence[Mapping[str, Any]], store: Store) -> dict[str, Any]:
    """The stored time-history trajectories :func:`write_figures` draws, by label (absent
    where the store has none); figure 17's under ``"6.3-reidentification: LABEL"``."""
    out = {}
    for study, wanted, prefix in (
        ("6.1-time-histories", TIME_HISTORY_LABELS, ""),
        ("6.3-reidentification", ("passive", REIDENTIFIED), "6.3-reidentification: "),
    ):
        th = pick(rows, study)
        if prefix and th:  # the one speed whose trajectories the study keeps
            th = [r for r in th if float(r["speed_mps"]) == _history_speed(th)]
        for label in wanted:
            sel = [r for r in th if r["label"] == label]
            traj = store.trajectory(sel[0]["key"]) if sel else None
            if traj is not None:
                out[prefix + label] = traj
    # The tire-curb study's kept runs, under "ext-tire-curb: VEHICLE SPEED LABEL".
    for r in pick(rows, TIRE_CURB):
        if float(r["speed_mps"]) in TIRE_CURB_HISTORY_MPS:
            traj = store.trajectory(r["key"])
            if traj is not None:
                out[f"{TIRE_CURB}: {r['vehicle.name']} {float(r['speed_mps']):g} {r['label']}"] = traj
    return out


def tire_curb_panels(
    rows: Sequence[Mapping[str, Any]], trajectories: Mapping[str, Any], veh: str
) -> list[tuple[str, dict[str, dict[str, np.ndarray]]]]:
    """The curb-input figure's rows for vehicle ``veh``: one per kept speed, each tire's
    :func:`~quartercar_mj.tire_input.input_history`."""
    road = RoadSpec("curb").build(0)
    assert isinstance(road, CurbRoad)
    car = vehicle(veh)
    panels = []
    for speed in TIRE_CURB_HISTORY_MPS:
        tires = {}
        for r in pick(rows, TIRE_CURB, vehicle=veh):
            traj = trajectories.get(f"{TIRE_CURB}: {veh} {speed:g} {r['label']}")
            if float(r["speed_mps"]) == speed and traj is not None:
                tires[str(r["tire"])] = input_history(traj, car, road, speed)
        if tires:
            panels.append((f"{veh} vehicle, {speed:g} m/s", tires))
    return panels


# Distance each road figure (figures 2-4) shows [m]: a few sine periods, the curb's rise and drop,
# and the stand-in over the longest run (12 s at 40 m/s).
ROAD_FIGURE_LENGTH_M = {"sine": 5.0, "curb": 60.0, "perryman3": 480.0}


def road_figure_profiles(studies: Sequence[Study]) -> dict[str, tuple[str, np.ndarray, np.ndarray]]:
    """The roads of the section 6.1 study as its runs use them (the profile's options, the study's seed):
    road kind to (label, distance [m], height [m]) for figures 2-4."""
    out: dict[str, tuple[str, np.ndarray, np.ndarray]] = {}
    for st in studies:
        if st.name != "6.1-algorithms":
            continue
        for spec in st.roads:
            length = ROAD_FIGURE_LENGTH_M.get(spec.kind, 100.0)
            x = np.linspace(0.0, length, 4001)
            road = spec.build(st.seed)
            label = {
                "sine": f"Sine: half-amplitude {spec.sine_amplitude_m:g} m, wavelength {spec.sine_wavelength_m:g} m",
                "curb": "Curb: 0.10 m rise at 1.0 m, drop at 51 m",
                "perryman3": f"Perryman 3 STAND-IN (synthetic ISO 8608 class {spec.iso_class}, seed {st.seed}"
                + (f", {spec.highpass_m:g} m high-pass" if spec.highpass_m else "")
                + "): not the APG course, whose data are not public",
            }.get(spec.kind, spec.kind)
            out[spec.kind] = (label, x, np.asarray(road.height_m(x), float))
    return out


def _band_note(rows: Sequence[Mapping[str, Any]]) -> str:
    """A title's note on the road realizations drawn (the figure's median and 10-90 % band)."""
    n = len({r.get("seed") for r in rows if r["road.kind"] == "perryman3"})
    return f" (median and 10-90 % band over {n} road realizations)" if n > 1 else ""


def write_figures(
    rows: Sequence[Mapping[str, Any]],
    trajectories: Mapping[str, Any],
    fig_dir: Path,
    roads: Mapping[str, tuple[str, np.ndarray, np.ndarray]] | None = None,
) -> dict[str, list[str]]:
    """Write every figure the rows, the time-history ``trajectories``
    (:func:`figure_trajectories`) and the ``roads`` (:func:`road_figure_profiles`) support into ``fig_dir``.

    Returns
    -------
    dict
        Figure id (``"fig05"``) to the file names written for it.
    """
    out: dict[str, list[str]] = {}

    def save(fid: str, name: str) -> Path:
        out.setdefault(fid, []).append(name)
        return fig_dir / name

    for kind, (label, x, z) in (roads or {}).items():
        fid = ROAD_FIGURES.get(kind)
        if fid is not None:
            figures.road_profiles([(label, x, z)], save(fid, f"{fid}-road-{kind}.png"), f"Road profile as used: {kind}")
    for (veh, road), fid in ALGORITHM_FIGURES.items():
        sel = pick(rows, "6.1-algorithms", vehicle=veh, road=road)
        if sel:
            figures.normalized_vs_speed(
                sel,
                save(fid, f"{fid}-algorithms-{veh}-{road}.png"),
                f"Comparison of control algorithms: {veh} vehicle, {road} road{_band_note(sel)}",
            )
    passive = trajectories.get("passive")
    t_rise = 1.0 / TIME_HISTORY_SPEED_MPS  # the curb rises at 1.0 m
    for fid, label, window in (
        ("fig09", "gpc-implicit", None),
        ("fig10", "lqr-preview", None),
        ("fig11", "lqr-preview", (t_rise - 0.4, t_rise + 0.6)),
    ):
        traj = trajectories.get(label)
        if traj is not None:
            what = "close-up of the step" if window else "time history"
            figures.time_history(
                traj,
                save(fid, f"{fid}-{label}-curb-light{'-closeup' if window else ''}.png"),
                f"{label}, light vehicle, curb at {TIME_HISTORY_SPEED_MPS:g} m/s: {what} "
                f"(dashed: passive; vertical line: tire reaches the curb)",
                window_s=window,
                marks_s=(t_rise,),
                passive=passive,
            )
    prev = pick(rows, "6.2-preview-horizon")
    summary = {}
    for road in dict.fromkeys(r["road.kind"] for r in prev):
        sel = pick(rows, "6.2-preview-horizon", road=road)
        figures.normalized_vs_speed(
            sel,
            save("fig14", f"fig14-preview-horizon-light-{road}.png"),
            f"Effect of the preview horizon on LQR: light vehicle, {road} road{_band_note(sel)}",
        )
        ns = [lab for lab in labels(sel) if lab.startswith("N=")]
        summary[f"{road} road"] = (
            [int(n[2:]) for n in ns],
            [float(np.nanmean(curve(sel, n, "norm_response")[1])) for n in ns],
        )
    if summary:
        figures.metric_vs_parameter(
            summary,
            save("fig14", "fig14-preview-horizon-summary.png"),
            "LQR with preview: normalized response averaged over speeds (and the Perryman 3 road realizations)",
            "preview horizon [control ticks of 0.01 s]",
            "mean normalized response [-]",
            xlog=True,
        )
    for fid, study, title in (
        ("fig15", "6.3-identification-gpc-implicit", "GPC implicit: identification disturbance"),
        ("fig16", "6.3-identification-gpc-explicit", "GPC explicit: identification disturbance"),
    ):
        sel = pick(rows, study)
        if sel:
            figures.normalized_vs_speed(sel, save(fid, f"{fid}-{study}.png"), f"{title} (light vehicle, sine road)")
    reid = pick(rows, "6.3-reidentification")
    start = next((float(r["window_from_s"]) for r in reid if "window_from_s" in r), float("nan"))
    if reid:
        figures.normalized_vs_speed(
            reid,
            save("fig17", "fig17-6.3-reidentification.png"),
            f"Closed-loop re-identification of GPC implicit (light vehicle, sine road): scored from t = {start:g} s "
            f"({REIDENTIFY_SETTLE_S:g} s after the last identification's switch) and over the whole run",
            panels=(
                ("norm_response_window", f"normalized response\nt >= {start:g} s [-]"),
                ("norm_response", "normalized response\nwhole run [-]"),
            ),
        )
    traj = trajectories.get(f"6.3-reidentification: {REIDENTIFIED}")
    if traj is not None:
        spans = figures.phase_spans(traj)
        figures.time_history(
            traj,
            save("fig17", "fig17-reidentification-time-history.png"),
            f"GPC implicit re-identified in closed loop in real time, light vehicle, sine road at "
            f"{_history_speed(reid):g} m/s: shaded, each closed-loop identification "
            f"({', '.join(f'{a:g}-{b:g} s' for a, b in spans) or 'none'}), its law taking over at the end of the "
            f"shading (the identification before the run is a separate experiment); vertical line: the scoring "
            f"window starts; dashed: passive",
            passive=trajectories.get("6.3-reidentification: passive"),
            spans_s=spans,
            marks_s=(start,) if math.isfinite(start) else (),
        )
    weights = pick(rows, "6.4-control-weights")
    for alg, fid in WEIGHT_FIGURES.items():
        sel = [r for r in weights if r["label"].startswith(f"{alg} R=") or r["label"] == "passive"]
        if len(sel) > len(pick(rows, "6.4-control-weights", label="passive")):
            figures.normalized_vs_speed(
                sel,
                save(fid, f"{fid}-weights-{alg}.png"),
                f"{alg} at various control weights (light vehicle, Perryman 3 stand-in){_band_note(sel)}",
            )
    conv = pick(rows, "ext-state-convention")
    for veh in dict.fromkeys(r["vehicle.name"] for r in conv):
        figures.normalized_vs_speed(
            pick(rows, "ext-state-convention", vehicle=veh),
            save("fig-state-convention", f"ext-state-convention-{veh}-curb.png"),
            f"LQR state convention on the curb, {veh} vehicle (beyond the report)",
        )
    sensed = pick(rows, "ext-gpc-tire-sensor")
    for veh in dict.fromkeys(r["vehicle.name"] for r in sensed):
        figures.normalized_vs_speed(
            pick(rows, "ext-gpc-tire-sensor", vehicle=veh),
            save("fig-gpc-tire-sensor", f"ext-gpc-tire-sensor-{veh}-curb.png"),
            f"GPC implicit sensing tire height or tire deflection on the curb, {veh} vehicle (beyond the report)",
        )
    for veh in dict.fromkeys(r["vehicle.name"] for r in pick(rows, TIRE_CURB)):
        panels = tire_curb_panels(rows, trajectories, veh)
        if panels:
            figures.tire_input(
                panels,
                save("fig-tire-curb", f"ext-tire-curb-{veh}.png"),
                f"Report section 5.2: the curb input each tire passes on to the car, passive {veh} vehicle: the "
                "equivalent road z_eff = z_u + (F_t - F_static)/k_u against the step, and its gain over the step "
                "(beyond the report)",
                CORNER_GAIN,
            )
    return out


def _artifact_process() -> cf.ProcessPoolExecutor:
    """A worker process for an artifact written beside this process's (forked where the
    platform forks safely: no imports to repeat)."""
    method = "fork" if sys.platform.startswith("linux") else "spawn"
    return cf.ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context(method))


def _series(row: Mapping[str, Any], first: str) -> str:
    """The sweep.rrd series of a row: the first profile's under the study's name, others prefixed."""
    prefix = "" if row["profile"] == first else f"{row['profile']} / "
    return f"{prefix}{row['study']}: {row['label']}"


def write_verdict_matrix(verdicts: Mapping[str, Sequence[Claim]], path: Path) -> Path:
    """The claims x profiles figure of :func:`reproduce` (thin and grid-sensitive cells marked)."""
    names = list(verdicts)
    claims = [c.id for c in verdicts[names[0]]]
    cells = {(c.id, n): c for n in names for c in verdicts[n]}
    return figures.verdict_matrix(
        claims,
        names,
        {k: c.verdict for k, c in cells.items()},
        path,
        "Verdicts by reading profile (t: thin margin, g: grid-sensitive)",
        marks={k: ("t" if c.thin else "") + ("g" if c.grid_sensitive else "") for k, c in cells.items()},
    )


def reproduce(
    out_dir: str | Path,
    *,
    quick: bool = False,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    on_outcome: Callable[[StudyOutcome], None] | None = None,
    timings: dict[str, float] | None = None,
    profiles: Sequence[str | Profile] | None = None,
    force: bool = False,
    realize: bool = True,
) -> dict[str, Path]:
    """Run every report study (resuming from ``out_dir/store.sqlite``) and write the artifacts.

    Parameters
    ----------
    timings : dict, optional
        Filled with the wall time [s] of the phases ``simulate`` and ``artifacts``.
    profiles : sequence of str or Profile, optional
        Reading profiles to run (:mod:`quartercar_mj.profiles`); default every named profile
        and the ablation's single switches. The first one's rows make the figures and the
        claims in detail; ``results.csv`` has a ``profile`` column.
    realize : bool
        Run the first profile's Perryman 3 studies over the road realizations
        (:func:`~quartercar_mj.reproduction.studies.realizations`); False: seed 0 alone,
        as every other profile (the benchmark's study without them).
    force : bool
        Reuse a folder whose marker records other studies (other profiles, or quick vs
        full): its store is kept (shared runs are not rerun), its tables are rewritten.

    Raises
    ------
    InputError
        An unknown profile name (before anything runs).

    Returns
    -------
    dict
        Artifact name to path.
    """
    t0 = time.perf_counter()

    def say(message: str) -> None:
        # The phases around the progress bar, so no stretch of a long run is silent.
        if progress:
            print(f"reproduce: {message} ({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)

    profs = [p if isinstance(p, Profile) else profile(p) for p in (profiles or default_profiles())]
    profs = list({p.name: p for p in profs}.values())
    # The road realizations under the first profile only (the figures' and the detailed
    # claims'): twenty realizations of every profile would take 7.8 times the physics steps.
    studies_of = {p.name: report_studies(quick, p, realize=realize and i == 0) for i, p in enumerate(profs)}
    studies = [s for p in profs for s in studies_of[p.name]]
    check_study_inputs(studies)
    key = studies_key(studies)
    with locked_study_dir(out_dir, "reproduce", key, force) as out:
        md_path = out / "REPRODUCTION.md"
        with Store(out / "store.sqlite") as store:
            # Only now that the store is validated: a stale report must not look like this run's.
            own = stale_figures(out)
            remove_stale(out, (md_path.name, SUMS_NAME))
            # The folder now holds these studies (--force'd ones too); the earlier figures stay its own.
            write_marker(out, "reproduce", key, files=own)
            # After the input checks (a bad input stays one line on stderr).
            n_runs = sum(st.n_runs for st in studies)
            say(f"{n_runs} runs in {len(studies)} studies; checking the store for the ones done")
            with make_executor(scheduler, workers) as executor:
                outcome = run_studies(studies, store, executor, progress)
            say("the runs are stored; tabulating, scoring the claims and drawing the figures")
            if on_outcome is not None:
                on_outcome(outcome)
            t_sim = time.perf_counter()
            first_name = profs[0].name

            def profile_rows(name: str) -> list[dict[str, Any]]:
                return [{"profile": name, **row} for s in studies_of[name] for row in study_rows(s, store)]

            rows_of = {first_name: profile_rows(first_name)}
            first = rows_of[first_name]
            joined = join_realizations(first)
            trajectories = figure_trajectories(first, store)
            with atomic_dir(out / "figures") as tmp:
                # The figures (matplotlib) in a child process from here on, while this one
                # tabulates the other profiles, scores the claims and writes sweep.rrd (Rerun):
                # the two cores share the artifacts phase.
                with _artifact_process() as pool:
                    roads = road_figure_profiles(studies_of[first_name])
                    figures_job = pool.submit(write_figures, joined, trajectories, tmp, roads)
                    for p in profs[1:]:
                        rows_of[p.name] = profile_rows(p.name)
                    rows = [r for p in profs for r in rows_of[p.name]]
                    write_results_csv(rows, out / "results.csv")
                    modes = vehicle_modes(["light", "heavy"])
                    verdicts = {p.name: evaluate_claims(rows_of[p.name], modes) for p in profs}
                    write_claims_csv(verdicts, out / "claims.csv")
                    write_sweep_rrd(
                        # Seed 0 only: a series is one curve over speed.
                        [{**r, "series": _series(r, first_name)} for r in rows if base_name(r["study"]) == r["study"]],
                        out / "sweep.rrd",
                        metrics=SWEEP_RRD_METRICS,
                        by="series",
                        title="reproduce",
                    )
                    write_verdict_matrix(verdicts, tmp / "verdict-matrix.png")
                    fig_files = figures_job.result()
                fig_files["verdict-matrix"] = ["verdict-matrix.png"]
                # Recorded before the new figures/ replaces the old one: a kill in between leaves both listed.
                write_marker(out, "reproduce", key, files=[*own, *(f"figures/{n}" for n in sorted(os.listdir(tmp)))])
        claims = verdicts[profs[0].name]
        text = reproduction_md(
            claims, fig_files, first, studies_of[profs[0].name], quick, time.perf_counter() - t0, profile=profs[0]
        )
        text += profiles_md(profs, verdicts)
        say("writing REPRODUCTION.md and SHA256SUMS")
        with atomic_file(md_path) as tmp_md:
            tmp_md.write_text(text, encoding="utf-8")
        write_sums(out, exclude=("store.sqlite",))
        if timings is not None:
            timings.update(simulate=t_sim - t0, artifacts=time.perf_counter() - t_sim)
        return {
            "store": out / "store.sqlite",
            "results": out / "results.csv",
            "claims": out / "claims.csv",
            "figures": out / "figures",
            "recording": out / "sweep.rrd",
            "reproduction": md_path,
            "checksums": out / SUMS_NAME,
        }
