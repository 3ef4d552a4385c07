"""``quartercar reproduce --quick`` end to end: every artifact, normalizations, resume, determinism."""

import csv
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from platform_env import narrowed_env

from quartercar_mj.app import cli
from quartercar_mj.integrity import verify_sums
from quartercar_mj.profiles import CHOICES, default_profiles
from quartercar_mj.reproduction.claims import REPRODUCED, evaluate_claims, realization_rows
from quartercar_mj.reproduction.report import ALGORITHM_FIGURES, vehicle_modes
from quartercar_mj.reproduction.studies import REALIZED_STUDIES, realizations, realized_name, report_studies
from quartercar_mj.studies.compare import compare_files, read_table

# The quick study runs every reading profile (about 4 min on an idle 2-core machine); on a
# loaded one its setup needs more than the suite's 600 s default.
QUICK_TIMEOUT = pytest.mark.timeout(1800)
ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).parent / "data"


def read_rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@QUICK_TIMEOUT
def test_quick_reproduce_writes_every_artifact(quick_out):
    studies = report_studies(quick=True)
    # The first profile's Perryman 3 studies also run over the road realizations.
    realized = report_studies(quick=True, realize=True)
    rows = read_rows(quick_out / "results.csv")
    names = [p.name for p in default_profiles()]
    n_runs = [sum(s.n_runs for s in (realized if i == 0 else studies)) for i in range(len(names))]
    assert [r["profile"] for r in rows] == [n for n, k in zip(names, n_runs) for _ in range(k)]
    assert {r["study"] for r in rows} == {s.name for s in realized}
    figs = {p.name for p in (quick_out / "figures").iterdir()}
    for (veh, road), fid in ALGORITHM_FIGURES.items():
        assert f"{fid}-algorithms-{veh}-{road}.png" in figs
    assert {
        "fig10-lqr-preview-curb-light.png",
        "fig11-lqr-preview-curb-light-closeup.png",
        "fig14-preview-horizon-summary.png",
        "fig18-weights-lqr.png",
    } <= figs
    assert all((quick_out / "figures" / f).stat().st_size > 10_000 for f in figs)
    assert (quick_out / "sweep.rrd").stat().st_size > 0 and (quick_out / "store.sqlite").exists()
    md = (quick_out / "REPRODUCTION.md").read_text()
    for i in range(1, 25):
        assert re.search(
            rf"^\| C{i} \| .* \| \*\*(reproduced|partly|not reproduced|not evaluated)\*\*( \| [^|]+){{3}} \| "
            r"(-|\d+/\d+ \(\d\.\d\d-\d\.\d\d\)) \|$",
            md,
            re.M,
        )
    assert "## Reconstruction decisions used" in md and "synthetic stand-in" in md
    # Figures 2-4 (the roads as used) and tables 1-4 with the runs' values; the steps the runs took.
    assert {"fig02-road-sine.png", "fig03-road-curb.png", "fig04-road-perryman3.png"} <= figs
    assert (
        "## Tables 1-4 as the runs used them" in md
        and "| light | gpc-explicit | 100000 | [1 1 1] | 1 | - | 6 | 6 |" in md
    )
    assert "RK4 at 1 ms" not in md and re.search(r"this study: 5 ms \(\d+ runs\)", md)
    assert "(1.0,)" not in md
    # Every profile's verdicts side by side, the ablation and the verdict matrix.
    table = md[md.index("## Verdicts by profile") :]
    assert "| claim | " + " | ".join(f"`{n}`" for n in names) + " |" in table
    for i in range(1, 25):
        assert re.search(rf"^\| C{i} \|( (reproduced|partly|not|n/e)( \([a-z, ]+\))? \|){{{len(names)}}}$", table, re.M)
    ablation = md[md.index("## Ablation") :]
    assert all(f"`{c.field} = {c.value!r}`" in ablation for c in CHOICES)
    assert "verdict-matrix.png" in figs and "(figures/verdict-matrix.png)" in md
    # Every figure the report links exists.
    for name in re.findall(r"\(figures/([^)]+)\)", md):
        assert name in figs
    # claims.csv: every profile's 24 verdicts; the first profile's are REPRODUCTION.md's table.
    claims = read_rows(quick_out / "claims.csv")
    assert [(c["profile"], c["claim"]) for c in claims] == [(n, f"C{i}") for n in names for i in range(1, 25)]
    for c in claims[:24]:
        assert re.search(rf"^\| {c['claim']} \| {re.escape(c['section'])} \| .*\| \*\*{c['verdict']}\*\* \|", md, re.M)
    # The claims on the stand-in over its 3 quick realizations (the first profile's), no other.
    over = {c["claim"] for c in claims[:18] if c["realizations"]}
    assert {"C8", "C9", "C10", "C11", "C15"} <= over and not over & {"C1", "C5", "C12", "C14", "C18"}
    assert all(c["realizations"] == "3" for c in claims[:18] if c["claim"] in over)
    assert not any(c["realizations"] for c in claims[18:])
    # SHA256SUMS, written last, covers every artifact but the resumable store.
    listed = {c.name for c in verify_sums(quick_out) if c.ok}
    assert listed == {"quartercar-output.json", "results.csv", "claims.csv", "sweep.rrd", "REPRODUCTION.md"} | {
        f"figures/{f}" for f in figs
    }


@QUICK_TIMEOUT
def test_normalizations_on_the_report_grid(quick_out):
    """Passive gives response 0; LQR with R = 1 (the reference) gives actuator 1."""
    rows = read_rows(quick_out / "results.csv")
    passive = [r for r in rows if r["label"] == "passive"]
    lqr = [r for r in rows if r["study"] == "6.1-algorithms" and r["label"] == "lqr"]
    assert passive and all(float(r["norm_response"]) == 0.0 for r in passive)
    assert lqr and all(float(r["norm_actuator"]) == 1.0 for r in lqr)
    assert all(float(r["J_open"]) > 0 for r in lqr)


@QUICK_TIMEOUT
def test_quick_results_match_the_stored_copy(quick_out):
    """``tests/data/reproduce-quick-results.csv`` and ``reproduce-quick-claims.csv`` were written
    by ``reproduce --quick`` on a 2-core AMD EPYC machine (AVX2, no AVX-512). A change that moves code must not move a
    verdict nor a number beyond the cross-machine tolerance (``studies/compare.py``); a change
    meant to move numbers replaces both copies and says why in its commit."""
    results = compare_files(DATA / "reproduce-quick-results.csv", quick_out / "results.csv")
    assert results.equal, results.summary()
    claims = compare_files(DATA / "reproduce-quick-claims.csv", quick_out / "claims.csv")
    assert claims.equal, claims.summary()
    # The verdict columns are text: compared exactly, whatever the tolerance.
    assert [r[:4] for r in read_table(quick_out / "claims.csv")] == [
        r[:4] for r in read_table(DATA / "reproduce-quick-claims.csv")
    ]


def _reproduce_in_subprocess(out: Path, env: dict[str, str]) -> None:
    cmd = [sys.executable, "-m", "quartercar_mj", "reproduce", "--quick", "--out", str(out), "--no-progress"]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-2000:]


@QUICK_TIMEOUT
def test_quick_results_hold_with_the_cpu_dispatch_narrowed(quick_out, tmp_path):
    """A second ``reproduce --quick`` with OpenBLAS, numpy and Numba on other kernels
    (``tests/platform_env.py``): the rounding moves as on another machine, the verdicts must
    not, the numbers only within the tolerance. Catches a platform-fragile change on the
    developer's own machine."""
    out = tmp_path / "narrowed"
    _reproduce_in_subprocess(out, narrowed_env())
    for name in ("results.csv", "claims.csv"):
        comparison = compare_files(quick_out / name, out / name)
        assert comparison.equal, f"{name}: {comparison.summary()}"
        print(f"{name} with the dispatch narrowed: {comparison.summary()}")
    assert [r[:4] for r in read_table(out / "claims.csv")] == [r[:4] for r in read_table(quick_out / "claims.csv")]


@QUICK_TIMEOUT
def test_quick_results_are_byte_identical_run_to_run(quick_out, tmp_path):
    """Same machine, same environment, a fresh store: the same bytes."""
    out = tmp_path / "again"
    _reproduce_in_subprocess(out, dict(os.environ))
    for name in ("results.csv", "claims.csv"):
        assert (out / name).read_bytes() == (quick_out / name).read_bytes(), name


@QUICK_TIMEOUT
def test_reproduce_resumes_and_is_deterministic(quick_out, tmp_path):
    """A second run finds every case in the store and rewrites an identical results table
    (in a copy of the folder: ``quick_out`` is shared, read only)."""
    before = (quick_out / "results.csv").read_bytes()
    again = tmp_path / "quick"
    shutil.copytree(quick_out, again)
    assert cli.main(["reproduce", "--quick", "--out", str(again), "--no-progress"]) == 0
    assert (again / "results.csv").read_bytes() == before


def test_claims_follow_the_numbers():
    """The preview-lead claim (C6) turns on the stored lead time, nothing else."""

    def rows(lead):
        return [
            {
                "study": "6.1-time-histories",
                "label": "lqr-preview",
                "vehicle.name": "light",
                "road.kind": "curb",
                "speed_mps": 10.0,
                "curb_command_lead_s": lead,
                "curb_settling_s": 1.0,
                "norm_response": -0.1,
            },
            {
                "study": "6.1-time-histories",
                "label": "passive",
                "vehicle.name": "light",
                "road.kind": "curb",
                "speed_mps": 10.0,
                "curb_command_lead_s": 0.0,
                "curb_settling_s": 3.0,
                "norm_response": 0.0,
            },
        ]

    modes = {"light": (1.24, 12.2), "heavy": (1.06, 10.95)}
    c6 = {c.id: c for c in evaluate_claims(rows(0.2), modes)}["C6"]
    assert c6.verdict == REPRODUCED and "0.2 s before" in c6.evidence
    assert {c.id: c for c in evaluate_claims(rows(0.0), modes)}["C6"].verdict == "not reproduced"


def test_settling_claim_uses_only_settled_times():
    """C5 (b): a settling time that is only the window's length (curb_settled = 0) cannot
    count as faster; a passive car that never settled is a lower bound, shown as ``> T``."""

    def rows(preview_settled, passive_settled):
        # (a) fails: on the speed sweep preview does better than open loop on both vehicles.
        sweep = [
            {
                "study": "6.1-algorithms",
                "label": "lqr-preview",
                "vehicle.name": veh,
                "road.kind": "curb",
                "speed_mps": 10.0,
                "norm_response": 0.2,
            }
            for veh in ("light", "heavy")
        ]
        return sweep + [
            {
                "study": "6.1-time-histories",
                "label": "lqr-preview",
                "vehicle.name": "light",
                "road.kind": "curb",
                "speed_mps": 10.0,
                "curb_command_lead_s": 0.0,
                "curb_settling_s": 1.0,
                "curb_settled": preview_settled,
                "norm_response": 0.1,
            },
            {
                "study": "6.1-time-histories",
                "label": "passive",
                "vehicle.name": "light",
                "road.kind": "curb",
                "speed_mps": 10.0,
                "curb_command_lead_s": 0.0,
                "curb_settling_s": 3.0,
                "curb_settled": passive_settled,
                "norm_response": 0.0,
            },
        ]

    modes = {"light": (1.24, 12.2), "heavy": (1.06, 10.95)}

    def c5(*flags):
        return {c.id: c for c in evaluate_claims(rows(*flags), modes)}["C5"]

    assert c5(1.0, 1.0).verdict == "partly"  # (b) holds, (a) does not (response > 0)
    assert c5(0.0, 1.0).verdict == "not reproduced" and "lqr-preview > 1 s" in c5(0.0, 1.0).evidence
    lower_bound = c5(1.0, 0.0)
    assert lower_bound.verdict == "partly" and "passive > 3 s" in lower_bound.evidence


def preview_rows(response_of_n):
    """Synthetic 6.2 rows: the same normalized response at two speeds for each horizon."""
    return [
        {
            "study": "6.2-preview-horizon",
            "label": f"N={n}",
            "vehicle.name": "light",
            "road.kind": "sine",
            "speed_mps": s,
            "norm_response": response_of_n(n),
        }
        for n in (0, 5, 10, 20, 50, 100)
        for s in (1.0, 5.0)
    ]


def test_preview_claim_needs_early_saturation():
    """C11: a response that saturates by N = 10 reproduces the claim; one still growing to N = 100 does not."""
    modes = {"light": (1.24, 12.2), "heavy": (1.06, 10.95)}
    saturating = {c.id: c for c in evaluate_claims(preview_rows(lambda n: 0.5 * min(n, 10) / 10), modes)}["C11"]
    growing = {c.id: c for c in evaluate_claims(preview_rows(lambda n: 0.5 * n / 100), modes)}["C11"]
    assert saturating.verdict == REPRODUCED
    assert growing.verdict == "not reproduced"


def test_curves_stay_aligned_when_a_run_diverged():
    """A diverged run's row has no metrics: it reads as NaN at its speed, not as a shorter curve."""
    from quartercar_mj.reproduction.claims import curve

    rows = [{"label": "a", "speed_mps": s, "norm_response": 0.1 * s} for s in (1.0, 2.0, 3.0)]
    rows[1] = {"label": "a", "speed_mps": 2.0, "status": "unstable"}
    speeds, values = curve(rows, "a", "norm_response")
    np.testing.assert_array_equal(speeds, [1.0, 2.0, 3.0])
    assert values[0] == pytest.approx(0.1) and np.isnan(values[1]) and values[2] == pytest.approx(0.3)


def test_claims_are_registered_once_in_order():
    """Each claim is one registered criterion; ``evaluate_claims`` returns them in the registry's order."""
    from quartercar_mj.reproduction.claims import REGISTRY, claim

    assert [c.id for c in REGISTRY] == [f"C{i}" for i in range(1, 25)]
    modes = {"light": (1.24, 12.2), "heavy": (1.06, 10.95)}
    assert [c.id for c in evaluate_claims([], modes)] == [c.id for c in REGISTRY]
    with pytest.raises(ValueError, match="C1 registered twice"):
        claim("C1", section="", text="", figures=(), criterion="", study="", needs=())(lambda ctx: ("", ""))


MODES = {"light": (1.24, 12.2), "heavy": (1.06, 10.95)}


def by_id(rows, check_grid=False):
    return {c.id: c for c in evaluate_claims(rows, MODES, check_grid=check_grid)}


def row(study, label, speed, **metrics):
    return {"study": study, "label": label, "vehicle.name": "light", "road.kind": "sine", "speed_mps": speed, **metrics}


def id_rows(valid_speeds_of, speeds=(1.0, 2.0, 4.0, 8.0, 16.0)):
    """6.3 implicit rows: each sine ID valid (response 0.2) at its speeds, else -0.2; broadband IDs invalid at some."""
    out = []
    for hz, valid in valid_speeds_of.items():
        out += [
            row("6.3-identification-gpc-implicit", f"ID sine {hz:g} Hz", s, norm_response=0.2 if s in valid else -0.2)
            for s in speeds
        ]
    for lab in ("ID white noise", "ID multi-sine 1-5-7-11-17 Hz"):
        out += [row("6.3-identification-gpc-implicit", lab, s, norm_response=0.1 if s < 8 else -0.1) for s in speeds]
    return out


def test_refused_identifications_are_left_out_not_counted():
    """A variant whose identification was refused (status ``refused: ...``, no metrics) is no
    evidence: C13 and C12 leave it out, name it, and cap the verdict at partly (leaving it out
    must not raise a verdict), rather than average a NaN or call it invalid."""
    refused = [
        {**row(study, "ID multi-sine 1-5-7-11-17 Hz", s), "status": "refused: effective condition number 5e8"}
        for study in ("6.3-identification-gpc-explicit", "6.3-identification-gpc-implicit")
        for s in (1.0, 2.0, 4.0, 8.0, 16.0)
    ]
    explicit = [
        row("6.3-identification-gpc-explicit", lab, s, norm_response=v)
        for lab, v in (("ID sine 10 Hz", 0.1), ("ID white noise", 0.3))
        for s in (1.0, 2.0, 4.0, 8.0, 16.0)
    ]
    implicit = [r for r in id_rows({2.0: {1.0, 2.0}, 5.0: {2.0, 4.0}}) if not r["label"].startswith("ID multi")]
    claims = by_id(explicit + implicit + refused)
    # White noise alone beats the sines; the refused multi-sine cannot make that "reproduced".
    assert claims["C13"].verdict == "partly" and "left out: ID multi-sine" in claims["C13"].evidence
    assert "left out: ID multi-sine" in claims["C12"].evidence


def test_a_refused_needed_variant_leaves_the_claim_not_evaluated():
    """C13 compares the broadband IDs with the sine IDs; with the white noise (which it needs) and the
    multi-sine both refused there is no broadband law at all: not evaluated, naming it (it raised
    ValueError on an empty comparison before)."""
    refused = [
        {**row("6.3-identification-gpc-explicit", lab, s), "status": "refused: effective condition number 5e8"}
        for lab in ("ID white noise", "ID multi-sine 1-5-7-11-17 Hz")
        for s in (1.0, 2.0, 4.0)
    ]
    sines = [row("6.3-identification-gpc-explicit", "ID sine 10 Hz", s, norm_response=0.1) for s in (1.0, 2.0, 4.0)]
    c13 = by_id(sines + refused)["C13"]
    assert c13.verdict == "not evaluated" and "identification refused for ID white noise" in c13.evidence


def test_c12_identical_valid_sets_are_no_shift():
    """Three IDs valid at the same speeds and a fourth higher used to pass as a shift (rising centres).
    Every band here spans 15-30 Hz, about the report's 20 Hz."""
    grid = (1.0, 5.0, 10.0, 20.0, 40.0, 80.0)
    same = id_rows({2.0: {5.0, 20.0}, 5.0: {5.0, 20.0}, 10.0: {5.0, 20.0}, 20.0: {20.0, 40.0}}, grid)
    c12 = by_id(same)["C12"]
    assert c12.verdict == "partly" and "do not shift" in c12.evidence  # (b) holds, (a) does not
    rising = id_rows({2.0: {1.0, 20.0}, 5.0: {5.0, 20.0}, 10.0: {10.0, 20.0, 40.0}, 20.0: {20.0, 40.0}}, grid)
    assert by_id(rising)["C12"].verdict == REPRODUCED
    falling = id_rows({2.0: {20.0, 40.0}, 5.0: {10.0, 20.0, 40.0}, 10.0: {5.0, 20.0}, 20.0: {1.0, 20.0}}, grid)
    assert by_id(falling)["C12"].verdict == "partly"


def weight_rows(sensor_of, actuator_of, effectiveness=1.0):
    """6.4 rows: per (algorithm, R) a sensor response and a normalized actuator at three speeds."""
    return [
        row(
            "6.4-control-weights",
            f"{alg} R={r:g}",
            s,
            norm_sensor_response=sensor_of(alg, r),
            norm_actuator=actuator_of(alg, r),
            norm_effectiveness=effectiveness * r,  # the old, own-R metric: far apart across weights
        )
        for alg in ("lqr", "lqr-preview", "gpc-implicit", "gpc-explicit")
        for r in (1.0, 10.0)
        for s in (1.0, 5.0, 20.0)
    ]


def test_c15_scores_every_weight_with_fixed_weights():
    """Sensor response in proportion to the actuator at every weight reproduces the claim, whatever
    each variant's own-R effectiveness says."""
    rows = weight_rows(lambda a, r: 0.4 / r, lambda a, r: 2.0 / r)
    c15 = by_id(rows)["C15"]
    assert c15.verdict == REPRODUCED and "sensor" in c15.evidence and "actuator" in c15.evidence


def test_c15_leaves_out_a_law_that_cannot_control_the_system():
    """Section 6.4: the statement "is not valid when the control laws are unable to control the system".
    GPC implicit never lowers the sensor objective under every weight: it is left out, neither for nor
    against; the others decide, and with every law left out there is nothing to evaluate."""
    rows = weight_rows(lambda a, r: -0.1 if a == "gpc-implicit" else 0.4 / r, lambda a, r: 2.0 / r)
    c15 = by_id(rows)["C15"]
    assert c15.verdict == REPRODUCED and "gpc-implicit: no speed" in c15.evidence and "left out" in c15.evidence
    worse = weight_rows(lambda a, r: -0.1 if a == "gpc-implicit" else (0.4 if r == 1 else 0.01), lambda a, r: 2.0 / r)
    assert by_id(worse)["C15"].verdict == "not reproduced"
    none = weight_rows(lambda a, r: -0.1, lambda a, r: 2.0 / r)
    assert by_id(none)["C15"].verdict == "not evaluated"


def sine_rows(vehicle_responses):
    """6.1 sine rows: per vehicle, algorithm -> responses at speeds 1, 5, 20 m/s."""
    return [
        {**row("6.1-algorithms", alg, s, norm_response=v), "vehicle.name": veh}
        for veh, by_alg in vehicle_responses.items()
        for alg, values in by_alg.items()
        for s, v in zip((1.0, 5.0, 20.0), values)
    ]


def test_c1_vehicle_without_valid_speed_is_not_evaluable():
    good = {
        "gpc-implicit": (0.5, 0.5, 0.5),
        "gpc-explicit": (0.6, 0.6, 0.6),
        "lqr": (0.1,) * 3,
        "lqr-preview": (0.2,) * 3,
    }
    none_valid = {**good, "gpc-implicit": (-0.5, -0.5, -0.5)}
    c1 = by_id(sine_rows({"light": good, "heavy": none_valid}))["C1"]
    assert c1.verdict == "partly" and "heavy: no speed where both GPC forms are valid (not evaluable)" in c1.evidence
    assert by_id(sine_rows({"light": good, "heavy": good}))["C1"].verdict == REPRODUCED
    assert by_id(sine_rows({"light": none_valid, "heavy": none_valid}))["C1"].verdict == "not evaluated"


def test_c10_vehicle_without_a_perryman3_response_is_not_evaluable():
    """C10 compares the flatness over speeds (max/min) of the four algorithms' objective J on Perryman 3;
    a vehicle where one algorithm has no finite J cannot be compared (not evaluable, at most partly)."""
    flat = {"gpc-explicit": (3.0, 3.3, 3.6), "gpc-implicit": (1.0, 5.0, 20.0), "lqr": (1.0, 4.0, 2.0)}
    flat["lqr-preview"] = (1.0, 5.0, 9.0)
    missing = {**flat, "lqr": (math.nan,) * 3}

    def rows(by_vehicle):
        return [
            {**r, "road.kind": "perryman3", "J": r["norm_response"], "norm_response": 0.1}
            for r in sine_rows(by_vehicle)
        ]

    c10 = by_id(rows({"light": flat, "heavy": flat}))["C10"]
    assert c10.verdict == REPRODUCED and c10.flips_at == "relatively-flat = 0.3"  # 1.2 against lqr's 4
    c10 = by_id(rows({"light": flat, "heavy": missing}))["C10"]
    assert c10.verdict == "partly" and "heavy: an algorithm has no finite objective" in c10.evidence
    assert by_id(rows({"light": missing, "heavy": missing}))["C10"].verdict == "not evaluated"


def test_a_verdict_near_its_threshold_is_thin():
    """C6 turns on the lead time against 0.05 s: 0.052 s reproduces it, thinly; 0.2 s does not make it thin."""
    th = [row("6.1-time-histories", "lqr-preview", 10.0, curb_command_lead_s=0.052, curb_settling_s=1.0)]
    c6 = by_id(th)["C6"]
    assert c6.verdict == REPRODUCED and c6.thin and c6.margin == pytest.approx(0.04)
    th[0]["curb_command_lead_s"] = 0.2
    assert not by_id(th)["C6"].thin


def test_grid_halves_flag_a_claim_that_flips():
    """C14 at four speeds: the re-identified law wins at the two even speeds only, so the verdict (0.5: partly)
    is 'reproduced' on the even and 'not reproduced' on the odd half: grid-sensitive."""
    speeds = (1.0, 2.0, 4.0, 8.0)
    # C14 reads the score after the last law switch (norm_response_window).
    rows = [row("6.3-reidentification", "gpc-explicit", s, norm_response_window=0.0) for s in speeds]
    rows += [
        row("6.3-reidentification", "gpc-implicit re-identified", s, norm_response_window=0.1 if i % 2 == 0 else -0.1)
        for i, s in enumerate(speeds)
    ]
    c14 = by_id(rows, check_grid=True)["C14"]
    assert c14.verdict == "partly" and [v for v, _ in c14.halves] == [REPRODUCED, "not reproduced"]
    assert c14.grid_sensitive


def test_reproduce_profile_option(tmp_path, capsys):
    """``--profile`` names are checked before anything runs: an unknown one is bad input (exit 2)."""
    assert (
        cli.main(["reproduce", "--quick", "--profile", "literal", "--profile", "nope", "--out", str(tmp_path / "x")])
        == 2
    )
    assert "quartercar: error: unknown profile 'nope'" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


FULL_CLAIM_INPUTS = Path(__file__).parent / "data" / "reproduce-full-claim-inputs.csv.gz"
TEXT_COLUMNS = ("profile", "study", "label", "vehicle.name", "road.kind", "status")


def full_study_rows():
    """The columns the claims read, for the profiles literal and reader, from the store of a full
    ``quartercar reproduce`` (the rows ``study_rows`` gives; extracted by the commit that added
    the file)."""
    import gzip

    with gzip.open(FULL_CLAIM_INPUTS, "rt", newline="") as fh:
        rows = list(csv.DictReader(fh))
    return [{k: (v if k in TEXT_COLUMNS else float(v) if v else math.nan) for k, v in r.items()} for r in rows]


@pytest.mark.parametrize("profile", ["literal", "reader"])
def test_verdicts_on_half_grids_of_the_full_study(profile):
    """Cut to its even or its odd speeds, the full study gives every claim the same verdict, or the
    claim is reported grid-sensitive with the half's own numbers. The halves are cut here, from the
    stored rows, independently of ``half_grid``; C12, which used to turn from partly to reproduced on
    the even speeds (identical valid sets counted as a shift, an ID valid nowhere left out), holds
    its verdict."""
    rows = [r for r in full_study_rows() if r["profile"] == profile]
    modes = vehicle_modes(["light", "heavy"])
    full = {c.id: c for c in evaluate_claims(rows, modes)}
    for parity in (0, 1):
        kept = []
        for study in dict.fromkeys(r["study"] for r in rows):
            sel = [r for r in rows if r["study"] == study]
            grid = sorted({r["speed_mps"] for r in sel})
            keep = set(grid) if len(grid) < 2 else set(grid[parity::2])
            kept += [r for r in sel if r["speed_mps"] in keep]
        half = {c.id: c for c in evaluate_claims(kept, modes, check_grid=False)}
        for cid, c in full.items():
            assert c.halves[parity] == (half[cid].verdict, half[cid].evidence)
            if half[cid].verdict not in (c.verdict, "not evaluated"):
                assert c.grid_sensitive
    assert full["C12"].verdict == full["C12"].halves[0][0] == full["C12"].halves[1][0]


def realized_p3_rows(flat_by_seed):
    """6.1 Perryman 3 rows of both vehicles: seed 0 in the study, seeds 1 .. in its realization
    study (as ``report_studies(realize=True)`` names them); ``flat_by_seed[s]``: whether GPC
    explicit is the flattest of the four at seed ``s`` (C10)."""
    # Objectives J over the speeds 1, 5, 20 m/s (C10 compares their max/min): GPC explicit's is
    # flat (max/min 1) against the others' 3-4, or 100 on a rough seed.
    flat = {"gpc-explicit": (2.0, 2.0, 2.0), "gpc-implicit": (1.0, 4.0, 2.0), "lqr": (1.0, 2.0, 3.0)}
    flat["lqr-preview"] = (2.0, 1.0, 3.0)
    rough = {**flat, "gpc-explicit": (1.0, 10.0, 100.0)}
    out = []
    for seed, is_flat in enumerate(flat_by_seed):
        study = "6.1-algorithms" if seed == 0 else realized_name("6.1-algorithms")
        by = flat if is_flat else rough
        out += [
            {**r, "J": r["norm_response"], "study": study, "road.kind": "perryman3", "seed": seed}
            for r in sine_rows({"light": by, "heavy": by})
        ]
    return out


def wilson(k, n, z=1.959963984540054):
    """The Wilson score interval (Wilson 1927, JASA 22(158)), written out."""
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return centre - half, centre + half


def test_realization_rows_give_each_seed_of_the_stand_in_alone():
    """Every realization keeps the rows that do not read the stand-in and only its own seed's
    Perryman 3 rows, under the study's own name."""
    rows = realized_p3_rows([True, True, False]) + [{**r, "seed": 0} for r in sine_rows({"light": {"lqr": (1, 2, 3)}})]
    by_seed = realization_rows(rows)
    assert list(by_seed) == [0, 1, 2]
    for seed, sel in by_seed.items():
        assert {r["study"] for r in sel} == {"6.1-algorithms"}
        assert {r["seed"] for r in sel if r["road.kind"] == "perryman3"} == {seed}
        assert sum(r["road.kind"] == "sine" for r in sel) == 3
    assert realization_rows(sine_rows({"light": {"lqr": (1, 2, 3)}})) == {}


def test_a_claim_reading_the_stand_in_is_scored_over_its_realizations():
    """C10 holds on seeds 0, 1, 3 and fails on seed 2: the verdict most realizations give, with the
    fraction 3/4 and its Wilson interval; a claim whose outcome is the same on every realization
    (C1: no sine rows) carries no realizations."""
    claims = by_id(realized_p3_rows([True, True, False, True]))
    c10 = claims["C10"]
    assert c10.verdict == REPRODUCED and c10.seed == 0
    assert [v for _, v in c10.realizations] == [REPRODUCED, REPRODUCED, "not reproduced", REPRODUCED]
    assert c10.holds == (3, 4)
    assert np.allclose(c10.holds_ci95, wilson(3, 4))
    assert claims["C1"].realizations == () and claims["C1"].seed is None
    assert math.isnan(claims["C1"].holds_ci95[0])
    # Most realizations failing: the verdict is theirs, its numbers those of the first that fails.
    c10 = by_id(realized_p3_rows([True, False, False]))["C10"]
    assert c10.verdict == "not reproduced" and c10.seed == 1 and c10.holds == (2, 3)


def test_realization_studies_repeat_only_the_stand_in():
    """``realize=True`` adds, for each Perryman 3 study the claims read, its Perryman 3 grid at
    seeds 1 .. N-1 without the variants beyond the report; the other studies are unchanged."""
    plain = report_studies(quick=True)
    real = report_studies(quick=True, realize=True)
    assert real[: len(plain)] == plain
    extra = real[len(plain) :]
    assert [s.name for s in extra] == [realized_name(n) for n in REALIZED_STUDIES]
    for s in extra:
        assert [r.kind for r in s.roads] == ["perryman3"]
        assert s.seeds == tuple(range(1, realizations(quick=True)))
        assert not any(v.beyond_report for v in s.variants)
    assert realizations(quick=False) >= 20 and realizations(quick=True) == 3
