"""Figure 17's re-identification scored over its window (C14), and the multi-sine identification
variants that can be tested (C12 (b), C13): synthetic stores, the window metric, the study."""

import math

import numpy as np
import pytest
from scipy import signal

from quartercar_mj.errors import InputError
from quartercar_mj.metrics import objective_J
from quartercar_mj.profiles import LITERAL
from quartercar_mj.reproduction.claims import REPRODUCED, evaluate_claims
from quartercar_mj.reproduction.studies import (
    MULTISINE_LABEL,
    REIDENTIFY_AT_S,
    REIDENTIFY_SCORE_FROM_S,
    report_studies,
)
from quartercar_mj.spec import ControllerSpec, RunSpec
from quartercar_mj.studies.grid import Study
from quartercar_mj.viz.figures import phase_spans

MODES = {"light": (1.24, 12.2), "heavy": (1.06, 10.95)}
REID = "6.3-reidentification"
SPEEDS = (1.0, 2.0, 5.0, 10.0, 20.0)


def by_id(rows):
    return {c.id: c for c in evaluate_claims(rows, MODES, check_grid=False)}


def row(study, label, speed, **metrics):
    return {"study": study, "label": label, "vehicle.name": "light", "road.kind": "sine", "speed_mps": speed, **metrics}


def reid_rows(window_re, whole_re, last_switch_s=10.0, window_from_s=11.0):
    """A literal-profile re-identification store: GPC explicit at 0.2 (window) and 0.2 (whole run) at
    every speed; the re-identified GPC implicit at ``window_re`` / ``whole_re`` (per speed)."""
    out = []
    for i, s in enumerate(SPEEDS):
        common = {"window_from_s": window_from_s}
        out.append(row(REID, "passive", s, norm_response=0.0))
        out.append(row(REID, "gpc-explicit", s, norm_response=0.2, norm_response_window=0.2, **common))
        out.append(
            row(
                REID,
                "gpc-implicit re-identified",
                s,
                norm_response=whole_re[i],
                norm_response_window=window_re[i],
                reidentifications=2.0,
                last_switch_s=last_switch_s,
                **common,
            )
        )
    return out


def test_literal_study_reidentifies_repeatedly_and_scores_after_the_last_switch():
    """Under ``literal`` the re-identified GPC implicit identifies in closed loop more than once
    (figure 17: "multiple system identifications"), and the study's window starts 1 s after the
    last identification ends (start + id_samples control ticks)."""
    (study,) = [s for s in report_studies(quick=True, profile=LITERAL) if s.name == REID]
    (reid,) = [v.controller for v in study.variants if v.label == "gpc-implicit re-identified"]
    assert reid.reidentify_at_s == REIDENTIFY_AT_S and len(reid.reidentify_at_s) >= 2
    ends = [t + reid.id_samples * RunSpec.control_dt_s for t in reid.reidentify_at_s]
    assert all(end <= nxt for end, nxt in zip(ends, reid.reidentify_at_s[1:]))  # one at a time
    assert study.score_from_s == pytest.approx(ends[-1] + 1.0) == REIDENTIFY_SCORE_FROM_S
    assert study.score_from_s < study.duration_s


def test_c14_under_literal_is_decided_by_the_window_not_the_whole_run():
    """C14 on a synthetic literal store: the re-identified law above GPC explicit at 4 of 5 speeds
    after its last switch reproduces the claim although the whole run (old law and excitation
    included) is below at every speed; the evidence gives both scores and the window."""
    c14 = by_id(reid_rows([0.3, 0.3, 0.3, 0.3, 0.1], [-0.5] * 5))["C14"]
    assert c14.verdict == REPRODUCED
    assert "2 closed-loop identifications, last switch at t = 10 s" in c14.evidence
    assert "scored from t = 11 s" in c14.evidence and "above GPC explicit at 4/5 speeds" in c14.evidence
    assert "whole run: above at 0/5" in c14.evidence
    assert c14.margin == pytest.approx((0.8 - 0.7) / 0.7)
    # The same whole-run numbers with the window below: the window decides.
    assert by_id(reid_rows([0.1] * 5, [0.5] * 5))["C14"].verdict == "not reproduced"
    assert by_id(reid_rows([0.3, 0.3, 0.1, 0.1, 0.1], [0.5] * 5))["C14"].verdict == "partly"


def test_c14_is_not_evaluable_without_its_window():
    """A last switch less than the settling second before the window, or rows without the windowed
    score (a store from before it), leave C14 not evaluated, saying why."""
    late = by_id(reid_rows([0.3] * 5, [0.3] * 5, last_switch_s=10.5))["C14"]
    assert late.verdict == "not evaluated" and "leaves less than 1 s" in late.evidence
    rows = [{k: v for k, v in r.items() if k != "norm_response_window"} for r in reid_rows([0.3] * 5, [0.3] * 5)]
    bare = by_id(rows)["C14"]
    assert bare.verdict == "not evaluated" and "norm_response_window" in bare.evidence


def explicit_rows(broadband):
    """6.3 explicit rows: a 10 Hz sine ID at 0.1 and a 5 Hz one at 0.0, the broadband IDs at the
    given (label: mean response or None = refused) values."""
    out = [
        row("6.3-identification-gpc-explicit", lab, s, norm_response=v)
        for lab, v in (("ID sine 10 Hz", 0.1), ("ID sine 5 Hz", 0.0))
        for s in SPEEDS
    ]
    for lab, v in broadband.items():
        for s in SPEEDS:
            if v is None:
                out.append({**row("6.3-identification-gpc-explicit", lab, s), "status": "refused: condition 6.6e8"})
            else:
                out.append(
                    row(
                        "6.3-identification-gpc-explicit",
                        lab,
                        s,
                        norm_response=v,
                        id_fit_rank=18.0,
                        id_fit_condition=4.16e3,
                    )
                )
    return out


def test_c13_tested_multisine_variants_enter_as_such():
    """The refused exact multi-sine fit caps C13 at partly only while no variant of it has a law;
    a truncated fit (labelled, with its rank and condition number in the evidence) enters the
    comparison like any broadband identification, for or against the claim."""
    exact_only = by_id(explicit_rows({"ID white noise": 0.3, MULTISINE_LABEL: None}))["C13"]
    assert exact_only.verdict == "partly" and "no tested variant of " + MULTISINE_LABEL in exact_only.evidence
    cut = f"{MULTISINE_LABEL} (cutoff 0.0001)"
    good = by_id(explicit_rows({"ID white noise": 0.3, MULTISINE_LABEL: None, cut: 0.25}))["C13"]
    assert good.verdict == REPRODUCED
    assert (
        f"{cut} (fit rank 18, condition 4.16e+03) 0.25" in good.evidence
        and "left out: " + MULTISINE_LABEL in good.evidence
    )
    poor = by_id(explicit_rows({"ID white noise": 0.3, MULTISINE_LABEL: None, cut: 0.06}))["C13"]
    assert poor.verdict == "partly"  # above the sines' average (0.05), below the best sine (0.1)
    worse = by_id(explicit_rows({"ID white noise": 0.3, MULTISINE_LABEL: None, cut: -0.2}))["C13"]
    assert worse.verdict == "not reproduced"


def test_c13_readings_of_the_multisine_that_disagree_leave_it_partly():
    """Each multi-sine variant is one reading of "composite", judged with the white noise: the
    truncated fit above every sine ID and the higher-order fit below their average is partly,
    with each reading's verdict in the evidence; both readings above, reproduced."""
    cut, high = f"{MULTISINE_LABEL} (cutoff 0.0001)", f"{MULTISINE_LABEL} (order 16)"
    split = by_id(explicit_rows({"ID white noise": 0.3, MULTISINE_LABEL: None, cut: 0.25, high: -3.0}))["C13"]
    assert split.verdict == "partly"
    assert "per reading of the multi-sine: (cutoff 0.0001) reproduced, (order 16) not reproduced" in split.evidence
    both = by_id(explicit_rows({"ID white noise": 0.3, MULTISINE_LABEL: None, cut: 0.25, high: 0.2}))["C13"]
    assert both.verdict == REPRODUCED


def implicit_rows(variant_response):
    """6.3 implicit rows: sine IDs whose valid bands rise (part (a) holds), white noise invalid at
    16 m/s, the exact multi-sine refused and a truncated variant with ``variant_response(speed)``."""
    out = []
    # Valid bands spanning 15-30 Hz (within C12's 'about' 20 Hz) whose centres rise with the ID frequency.
    grid = (1.0, 5.0, 10.0, 20.0, 40.0, 80.0)
    sets = {2.0: {1.0, 5.0, 10.0, 20.0}, 5.0: {5.0, 10.0, 20.0}, 10.0: {10.0, 20.0, 40.0}, 20.0: {20.0, 40.0}}
    for hz, valid in sets.items():
        out += [
            row("6.3-identification-gpc-implicit", f"ID sine {hz:g} Hz", s, norm_response=0.2 if s in valid else -0.2)
            for s in grid
        ]
    out += [
        row("6.3-identification-gpc-implicit", "ID white noise", s, norm_response=0.1 if s < 20 else -0.1) for s in grid
    ]
    out += [
        {**row("6.3-identification-gpc-implicit", MULTISINE_LABEL, s), "status": "refused: condition 3e11"}
        for s in grid
    ]
    out += [
        row(
            "6.3-identification-gpc-implicit",
            f"{MULTISINE_LABEL} (cutoff 0.0001)",
            s,
            norm_response=variant_response(s),
        )
        for s in grid
    ]
    return out


def test_c12b_takes_the_multisine_variant_as_evidence():
    """C12 (b): a truncated multi-sine law invalid at 20 Hz (20 m/s) is evidence that the multi-frequency
    identification is not valid over the whole range, so the refused exact fit no longer caps the
    verdict; one valid everywhere fails (b)."""
    invalid_at_20 = by_id(implicit_rows(lambda s: -0.3 if s >= 20 else 0.1))["C12"]
    assert invalid_at_20.verdict == REPRODUCED
    assert f"{MULTISINE_LABEL} (cutoff 0.0001) -0.3" in invalid_at_20.evidence
    assert by_id(implicit_rows(lambda s: 0.1))["C12"].verdict == "partly"


def test_windowed_objective_is_the_tail_of_the_filtered_series():
    """``objective_J(from_s=t)``: the same first-order 1 Hz low-pass from rest over the whole run
    (scipy's Butterworth of order 1, written out here), averaged over the ticks at or after t."""
    dt = 0.01
    t = np.arange(0, 6, dt)
    traj = {"t_s": t, "z_s_m": np.where(t < 3, 1.0, 0.1), "force_N": np.zeros_like(t)}
    obj = {"outputs": ["z_s_m"], "Q": [[1.0]], "R": [[0.0]]}
    b, a = signal.butter(1, 1.0, fs=1 / dt)
    y = signal.lfilter(b, a, np.abs(traj["z_s_m"]))
    assert objective_J(traj, obj, dt, from_s=4.0) == pytest.approx(np.mean(y[t >= 4.0 - 1e-9]), rel=1e-12)
    assert objective_J(traj, obj, dt, from_s=0.0) == objective_J(traj, obj, dt)
    # Past the old level's decay, the window sees the new level only.
    assert objective_J(traj, obj, dt, from_s=5.0) == pytest.approx(0.1, rel=1e-2)


def test_identification_spans_from_the_phase_column():
    t = np.arange(0, 1.0, 0.1)
    phase = np.array([1, 0, 0, 1, 1, 0, 0, 0, 1, 0], float)
    spans = phase_spans({"t_s": t, "ctrl.phase": phase})
    assert [(round(a, 6), round(b, 6)) for a, b in spans] == [(0.1, 0.3), (0.5, 0.8), (0.9, 0.9)]
    assert phase_spans({"t_s": t}) == []


def test_study_window_must_lie_inside_the_run():
    from quartercar_mj.params import vehicle
    from quartercar_mj.spec import RoadSpec
    from quartercar_mj.studies.grid import Variant

    kw = dict(vehicles=(vehicle("light"),), roads=(RoadSpec("sine"),), speeds_mps=(5.0,))
    variants = (Variant("g", ControllerSpec(name="gpc-implicit")),)
    with pytest.raises(InputError, match=r"score_from_s=12.0 must be a time \[s\] in \[0, duration_s=12\)"):
        Study("w", "w", variants=variants, score_from_s=12.0, **kw)
    assert Study("w", "w", variants=variants, score_from_s=11.0, **kw).groups()[0].score_from_s == 11.0


@pytest.mark.slow  # builds a plant and runs three 4 s runs (~10 s on 2 loaded cores)
def test_study_records_the_window_and_the_switches():
    """A re-identified run's record holds the window score of the study (the same J over the
    window, the passive run's over the same window) and when its law switched."""
    from quartercar_mj.params import vehicle
    from quartercar_mj.spec import RoadSpec
    from quartercar_mj.studies.execute import run_groups
    from quartercar_mj.studies.grid import Variant

    ctrl = ControllerSpec(name="gpc-implicit", reidentify_at_s=(1.0,), id_samples=100)
    study = Study(
        "w",
        "w",
        (vehicle("light"),),
        (RoadSpec("sine"),),
        (5.0,),
        (Variant("reid", ctrl),),
        duration_s=4.0,
        score_from_s=3.0,
        keep=(("light", "sine", 5.0),),
        reference=None,
    )
    records = {r["spec"]["controller"]["name"]: r for r in run_groups(study.groups())}
    m = records["gpc-implicit"]["metrics"]
    assert m["window_from_s"] == 3.0 and m["reidentifications"] == 1.0
    assert m["last_switch_s"] == pytest.approx(2.0)  # 100 ticks of 0.01 s from t = 1 s
    assert m["norm_response_window"] == pytest.approx(1 - m["J_window"] / m["J_open_window"])
    assert math.isfinite(m["id_fit_rank"]) and m["id_fit_condition"] >= 1.0
    traj = records["gpc-implicit"]["trajectory"]
    objective = records["gpc-implicit"]["controller"]["objective"]
    assert m["J_window"] == pytest.approx(objective_J(traj, objective, 0.01, from_s=3.0), rel=1e-12)
    assert phase_spans(traj) == [(pytest.approx(1.0), pytest.approx(2.0))]
