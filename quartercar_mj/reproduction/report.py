"""The text of REPRODUCTION.md: verdicts, decisions, diagnostics (``quartercar reproduce`` writes it)."""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_file
from ..metrics import J_CUTOFF_HZ, WK_MIN_RATE_HZ
from ..params import vehicle
from ..profiles import CHOICES, LITERAL, Profile, ablation
from ..record import software_versions
from ..registry import GPC_Q_DIAG, GPC_Q_SCALE, LQR_Q_DIAG, LQR_Q_SCALE
from ..studies.grid import (
    COMMAND_ONSET_FRACTION,
    CURB_PREDROP_MARGIN_S,
    CURB_SETTLING_BAND,
    Study,
)
from ..tire_input import RISE_WINDOW_AFTER_S
from .claims import NOT, PARTLY, REPRODUCED, THIN, UNTESTED, Claim, curve, labels, med, pick
from .studies import (
    ALGORITHMS,
    FULL,
    ID_SINE_HZ,
    MULTISINE_CUTOFFS,
    MULTISINE_HIGH_ORDER,
    PREVIEW_HORIZONS,
    QUICK,
    REIDENTIFY_AT_S,
    REIDENTIFY_DURATION_S,
    REIDENTIFY_SCORE_FROM_S,
    REIDENTIFY_SETTLE_S,
    TIME_HISTORY_SPEED_MPS,
    TIRE_CURB_DURATION_S,
    UNSATURATED,
    UNSATURATED_LIMIT_N,
    WEIGHTS_R,
    realizations,
)
from .wording import WORDS

# Figure numbers of the report for the algorithm comparisons (vehicle, road).
ALGORITHM_FIGURES = {
    ("light", "sine"): "fig05",
    ("heavy", "sine"): "fig06",
    ("light", "curb"): "fig07",
    ("heavy", "curb"): "fig08",
    ("light", "perryman3"): "fig12",
    ("heavy", "perryman3"): "fig13",
}
CLAIMS_COLUMNS = (
    "profile",
    "claim",
    "section",
    "verdict",
    "margin",
    "margin_of",
    "flips_at",
    "thin",
    "grid_sensitive",
    "even_speeds",
    "odd_speeds",
    "realizations",
    "holds_in",
    "holds_ci95_low",
    "holds_ci95_high",
    "evidence_seed",
)


def write_claims_csv(verdicts: Mapping[str, Sequence[Claim]], path: str | Path) -> None:
    """Every profile's verdicts as CSV (``claims.csv``): one row per profile and claim.

    Columns :data:`CLAIMS_COLUMNS`; ``margin`` is written with ``repr`` (``nan`` when not
    evaluated), ``flips_at`` the threshold at which the verdict would flip (the vague word of
    :mod:`~quartercar_mj.reproduction.wording` and its reading), ``thin`` and
    ``grid_sensitive`` as 0/1, the even- and odd-speed verdicts empty where the halves were
    not checked. ``realizations``: the Perryman 3 road realizations the claim was evaluated
    over, ``holds_in`` how many give its verdict, with the 95 % Wilson interval of that
    fraction and the seed whose numbers are shown (all empty for a claim that does not read
    the stand-in). The machine-readable twin of REPRODUCTION.md's verdict tables, compared
    exactly (verdicts) and within tolerance (margins) across machines.
    """
    with atomic_file(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(CLAIMS_COLUMNS)
        for profile, claims in verdicts.items():
            for c in claims:
                halves = [v for v, _ in c.halves] or ["", ""]
                margin = repr(float(c.margin)) if math.isfinite(c.margin) else "nan"
                flags = [int(c.thin), int(c.grid_sensitive)]
                k, n = c.holds
                real = [n, k, *(repr(x) for x in c.holds_ci95), c.seed] if n else [""] * 5
                writer.writerow(
                    [profile, c.id, c.section, c.verdict, margin, c.margin_of, c.flips_at, *flags, *halves, *real]
                )


WEIGHT_FIGURES = {"lqr": "fig18", "lqr-preview": "fig19", "gpc-implicit": "fig20", "gpc-explicit": "fig21"}


def _steps(rows: Sequence[Mapping[str, Any]]) -> str:
    """The physics steps the rows' runs took, with their counts (``"5 ms (410 runs), 2.5 ms (12 runs)"``)."""
    count: dict[float, int] = {}
    for r in rows:
        dt = float(r.get("physics_dt_s", math.nan))
        if math.isfinite(dt):
            count[dt] = count.get(dt, 0) + 1
    return ", ".join(f"{dt * 1e3:g} ms ({n} runs)" for dt, n in sorted(count.items(), reverse=True)) or "none stored"


def decisions(quick: bool, rows: Sequence[Mapping[str, Any]] = ()) -> list[str]:
    """Every reconstruction decision the reproduction uses (the report is silent on them).

    ``rows`` (the profile's results rows) give the physics steps the runs took.
    """
    grid = QUICK if quick else FULL
    return [
        "Quarter car: a quarter of the tables' total chassis mass as sprung mass (reproduces the tables' modes to "
        "0.5 %); modes read as damped natural frequencies; gravity off; zero initial conditions.",
        f"Simulation: MuJoCo RK4 at the idealized car's default step, 5 ms where it keeps the car within 1e-3 of "
        f"the continuous-time model, else 2.5 ms (this study: {_steps(rows)}; the report: Simulink ODE5 at 0.01 s); "
        "control and measurement at 10 ms with zero-order hold on the force; 12 s runs at constant speed; sensors "
        "read before the new force is applied.",
        "Roads: sine half-amplitude 0.20 m, wavelength 1 m (1 m/s = 1 Hz); curb 0.10 m rise at 1.0 m, 50 m level, "
        "drop at 51 m (runs below 4.25 m/s never reach the drop); **Perryman 3 is a synthetic stand-in** (seeded "
        "ISO 8608 class D profile): the APG course data are not public, so its numbers cannot match the "
        f"report's figures 12-13 in detail. The claims that read it are evaluated over {realizations(quick)} "
        "road realizations (the runs' seeds 0, 1, ...; the seed also draws a GPC's identification excitation) "
        "of the first profile; its figures show the median and the 10-90 % band over them; the other "
        "profiles run seed 0.",
        f"Objective J: per tick sqrt(y'Qy + u'Ru) with each algorithm's own outputs and weights (its "
        f"describe()['objective']: LQR the state with Q = q diag(1,0,1,1), GPC [z_s, z_u, zdd_s] with Q = q I), "
        f"u the applied (saturated) force, first-order low-pass at {J_CUTOFF_HZ:g} Hz from rest, averaged over the "
        f"run.",
        "Normalized response 1 - J/J_open, J_open the passive run at the same vehicle, road, speed and seed scored "
        "with the same outputs and weights and u = 0. The passive row is scored with the reference LQR's weights "
        "(response 0 by construction).",
        "Normalized actuator: actuator force RMS over that of LQR with the table weights and R = 1 at the same "
        "vehicle, road and speed; the power variant uses mean |F (zd_s - zd_u)|. Normalized effectiveness = "
        "response / actuator (undefined for the passive car).",
        "A control law is *valid* at a speed where its normalized response is > 0.",
        f"Speed grids: section 6.1 {len(grid.algorithms)} log-spaced speeds {grid.algorithms[0]:g}-"
        f"{grid.algorithms[-1]:g} m/s; the other studies {len(grid.others)} speeds over the same range.",
        f"Time histories (figures 9-11): light vehicle on the curb at {TIME_HISTORY_SPEED_MPS:g} m/s. Settling: the "
        f"chassis height stays within {CURB_SETTLING_BAND:.0%} of the curb height of its final value (mean of the "
        f"last 10 % of a window ending {CURB_PREDROP_MARGIN_S:g} s before the drop, which a preview controller "
        f"already acts on). Command onset: |command| first above {COMMAND_ONSET_FRACTION:.0%} of its peak.",
        f"Section 6.2: light vehicle on the sine and the Perryman 3 stand-in, horizons "
        f"{', '.join(str(n) for n in PREVIEW_HORIZONS)} ticks "
        "(the report does not name the road).",
        f"Section 6.3: light vehicle, sine road; identification roads: sine at "
        f"{', '.join(f'{f:g}' for f in ID_SINE_HZ)} Hz, white noise, "
        f"and the 1-5-7-11-17 Hz multi-sine; the other identification settings are the tables' (400 samples, ARX "
        f"order 6), and labelled variants of the multi-sine: the data's directions below id_cutoff = "
        f"{' and '.join(f'{c:g}' for c in MULTISINE_CUTOFFS)} x the largest singular value of the column-scaled "
        f"data matrix dropped (truncated SVD), and ARX order {MULTISINE_HIGH_ORDER}. Figure 17: GPC implicit "
        f"re-identified in closed loop, in real time, by identifications starting at t = "
        f"{', '.join(f'{t:g}' for t in REIDENTIFY_AT_S)} s ({REIDENTIFY_DURATION_S:g} s runs), each law taking over "
        f"when its identification ends; scored from t = {REIDENTIFY_SCORE_FROM_S:g} s ({REIDENTIFY_SETTLE_S:g} s "
        f"after the last switch) to the end, the whole-run score beside it.",
        f"Section 6.4: force weight R in {', '.join(f'{r:g}' for r in WEIGHTS_R)} with the table's state "
        "weights, light vehicle on the Perryman 3 "
        "stand-in (the report does not name the road or the values).",
        "Extensions (beyond the report): GPC with preview in the 6.1 grid; the LQR `relative` state convention "
        "[z_s - z_u, zd_s, z_u - z_r, zd_u] beside the report's `absolute` one on the curb; the passive car on "
        f"the curb on the idealized, the rigid contact and the enveloping tire (section 5.2, claim C24; "
        f"{TIRE_CURB_DURATION_S:g} s runs, the contact tires at MuJoCo's 1 ms step), its curb input read as the "
        f"equivalent road z_u + (F_t - F_static) / k_u from the run's start to {RISE_WINDOW_AFTER_S:g} s after the "
        "edge.",
        f"ISO 2631-1 Wk: analogue filter sections of the standard, bilinear transform at >= {WK_MIN_RATE_HZ:g} Hz "
        "after polyphase upsampling of the 100 Hz signal (within 0.3 % of the ISO table up to 31.5 Hz).",
        "Controller details (LQR from python-control dlqr on the ZOH model; preview gains from the Riccati "
        "solution; GPC from an observer-Markov ARX fit by pseudo-inverse): see README, Reconstruction decisions.",
    ]


def _md_escape(text: str) -> str:
    return text.replace("|", "\\|")


def _margin_cell(c: Claim) -> str:
    if c.verdict == UNTESTED or c.margin != c.margin:
        return "-"
    return f"{c.margin:.2g}" + (" **thin**" if c.thin else "")


def _grid_cell(c: Claim) -> str:
    if not c.halves:
        return "-"
    return " / ".join(v for v, _ in c.halves) + (" **grid-sensitive**" if c.grid_sensitive else "")


def _realizations_cell(c: Claim) -> str:
    k, n = c.holds
    if not n:
        return "-"
    lo, hi = c.holds_ci95
    return f"{k}/{n} ({lo:.2f}-{hi:.2f})"


def realizations_line(c: Claim) -> str | None:
    """The details line of a claim evaluated over road realizations (None if it was not)."""
    k, n = c.holds
    if not n:
        return None
    lo, hi = c.holds_ci95
    counts = {v: sum(x == v for _, x in c.realizations) for v in (REPRODUCED, PARTLY, NOT, UNTESTED)}
    return (
        f"- Road realizations: the verdict holds in {k} of {n} realizations of the Perryman 3 stand-in "
        f"(fraction {k / n:.2f}, 95 % Wilson interval {lo:.2f}-{hi:.2f}); verdicts "
        + ", ".join(f"{v} {x}" for v, x in counts.items() if x)
        + f"; the numbers above are those of seed {c.seed}."
    )


def reproduction_md(
    claims: Sequence[Claim],
    fig_files: Mapping[str, list[str]],
    rows,
    studies: Sequence[Study],
    quick: bool,
    wall_s: float,
    profile: Profile = LITERAL,
) -> str:
    """The text of REPRODUCTION.md up to the profiles' sections (:func:`profiles_md`).

    ``claims``, ``rows`` and ``studies`` are those of ``profile``.
    """
    count = {v: sum(c.verdict == v for c in claims) for v in (REPRODUCED, PARTLY, NOT, UNTESTED)}
    versions = software_versions()
    lines = [
        "# Reproduction of ARL-TR-5524, sections 6 and 7",
        "",
        f"Generated by `quartercar reproduce{' --quick' if quick else ''}` from `store.sqlite` "
        f"({len(rows)} result rows of {len(studies)} studies; this invocation {wall_s:.0f} s wall). "
        f"mujoco {versions.get('mujoco')}, control {versions.get('control')}, numpy {versions.get('numpy')}, "
        f"numba {versions.get('numba')}, python {versions.get('python')}; the environment {versions.get('lock')}.",
        "",
    ]
    lines += [
        f"Reading profile of the figures and the claims in detail: **{profile.name}** ({profile.description}); "
        "every profile's verdicts are in [Verdicts by profile](#verdicts-by-profile).",
        "",
    ]
    if quick:
        lines += [
            "**Quick grid** (3 speeds, fewer variants): the verdicts below are computed on a reduced grid "
            "and are a smoke test of the pipeline; run `quartercar reproduce` for the study's verdicts.",
            "",
        ]
    lines += [
        f"Verdicts: {count[REPRODUCED]} reproduced, {count[PARTLY]} partly, {count[NOT]} not reproduced, "
        f"{count[UNTESTED]} not evaluated; {sum(c.thin for c in claims)} thin (the closest comparison within "
        f"{THIN:.0%} of its threshold), {sum(c.grid_sensitive for c in claims)} grid-sensitive (the verdict "
        "changes on the even or the odd speeds alone). Each verdict follows from the stated criterion and the "
        "numbers; no parameter was tuned towards the report.",
        "",
        "`realizations`: for the claims that read the Perryman 3 stand-in, the number of its road "
        "realizations (seeds) whose verdict is the one shown (the verdict most of them give), with the 95 % "
        "Wilson interval of that fraction.",
        "",
        "| claim | section | the report says | figure | verdict | margin | flips at | even / odd speeds "
        "| realizations |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in claims:
        figs = ", ".join(f"[{f}](figures/{fig_files[f][0]})" if f in fig_files else f for f in c.figures)
        lines.append(
            f"| {c.id} | {c.section} | {_md_escape(c.text)} | {figs} | **{c.verdict}** | {_margin_cell(c)} | "
            f"{_md_escape(c.flips_at) or '-'} | {_grid_cell(c)} | {_realizations_cell(c)} |"
        )
    lines += words_md()
    lines += ["", "## Claims in detail", ""]
    for c in claims:
        lines += [
            f"### {c.id} ({c.section}): {c.verdict}{' (thin)' if c.thin else ''}"
            f"{' (grid-sensitive)' if c.grid_sensitive else ''}",
            "",
            f"> {c.text}",
            "",
            f"- Criterion: {c.criterion}.",
            f"- Numbers: {c.evidence}.",
            f"- Margin: {_margin_cell(c)}" + (f" ({_md_escape(c.margin_of)})." if c.margin_of else "."),
            f"- Flips at: {_md_escape(c.flips_at) or '-'}.",
        ]
        for half, (verdict, evidence) in zip(("even", "odd"), c.halves):
            if verdict != c.verdict:
                lines.append(f"- On the {half} speeds alone: **{verdict}**; numbers: {evidence}.")
        real = realizations_line(c)
        if real is not None:
            lines.append(real)
        lines += [
            "- Figures: "
            + (
                ", ".join(f"`figures/{n}`" for f in c.figures for n in fig_files.get(f, []))
                or "none written (runs missing)"
            ),
            "",
        ]
    lines += ["## Beyond the report", ""]
    gp = [r for r in pick(rows, "6.1-algorithms") if r["beyond_report"]]
    for veh in dict.fromkeys(r["vehicle.name"] for r in gp):
        for road in dict.fromkeys(r["road.kind"] for r in gp):
            sel = pick(rows, "6.1-algorithms", vehicle=veh, road=road)
            parts = [f"{lab} {med(curve(sel, lab, 'norm_response')[1]):.3g}" for lab in labels(sel) if lab != "passive"]
            lines.append(f"- {veh}, {road}: median normalized response " + ", ".join(parts) + ".")
    conv = pick(rows, "ext-state-convention")
    for veh in dict.fromkeys(r["vehicle.name"] for r in conv):
        sel = pick(rows, "ext-state-convention", vehicle=veh)
        parts = [
            f"{lab}: response {med(curve(sel, lab, 'norm_response')[1]):.3g}, Wk RMS "
            f"{med(curve(sel, lab, 'wk_rms_zdd_s_mps2')[1]):.3g} m/s²"
            for lab in labels(sel)
            if lab != "passive"
        ]
        lines.append(
            f"- State convention, {veh} vehicle, curb (medians over speeds): " + "; ".join(parts) + ". "
            "Each convention's J uses its own state, so compare the Wk RMS across conventions."
        )
    lines += diagnostics_md(rows)
    roads = [f"[{fid}](figures/{fig_files[fid][0]})" for fid in ROAD_FIGURES.values() if fid in fig_files]
    if roads:
        lines += [
            "",
            "## Figures 2-4: the roads as used",
            "",
            "The three road profiles as the section 6.1 runs of this profile drive them (the Perryman 3 panel is "
            "the synthetic stand-in, labelled as such): " + ", ".join(roads) + ".",
        ]
    lines += tables_md(rows)
    lines += ["", "## Reconstruction decisions used", ""] + [f"- {d}" for d in decisions(quick, rows)]
    lines += ["", "## Studies", ""]
    for s in studies:
        lines.append(
            f"- `{s.name}`: {s.title}; {len(s.vehicles)} vehicle(s) x {len(s.roads)} road(s) x "
            f"{len(s.speeds_mps)} speeds x "
            + (f"{len(s.seeds)} road realizations (seeds {s.seeds[0]}-{s.seeds[-1]}) x " if s.seeds else "")
            + f"{len(s.variants)} variants = {s.n_runs} runs."
        )
    lines += ["", "## Figures", ""]
    for fid, names in fig_files.items():
        lines += [f"- {fid}: " + ", ".join(f"`figures/{n}`" for n in names)]
    return "\n".join(lines) + "\n"


# The report's road figures (figures 2-4) by road kind.
ROAD_FIGURES = {"sine": "fig02", "curb": "fig03", "perryman3": "fig04"}


def _first(rows: Sequence[Mapping[str, Any]], veh: str, label: str) -> Mapping[str, Any] | None:
    sel = [r for r in pick(rows, "6.1-algorithms", vehicle=veh) if r["label"] == label]
    return sel[0] if sel else None


def _cell_value(r: Mapping[str, Any] | None, key: str) -> str:
    if r is None:
        return "-"
    v = r.get(key, "")
    if isinstance(v, float) and not math.isfinite(v):
        return "-"
    return f"{v:g}" if isinstance(v, float) else (str(v) if v not in ("", None) else "-")


# The tables' identification roads where a spec leaves id_disturbance unset.
TABLE_ID = {"gpc-implicit": "sine", "gpc-explicit": "white"}


def _id_cell(r: Mapping[str, Any], alg: str) -> str:
    if alg not in TABLE_ID:
        return "-"
    given = _cell_value(r, "controller.id_disturbance")
    kind = TABLE_ID[alg] if given == "-" else given
    return f"{kind} {_cell_value(r, 'controller.id_frequency_Hz')} Hz" if kind == "sine" else kind


def tables_md(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The report's tables 1-4 with the values the section 6.1 runs used (read from their rows)."""
    sel = pick(rows, "6.1-algorithms")
    if not sel:
        return []
    out = [
        "",
        "## Tables 1-4 as the runs used them",
        "",
        "Tables 1-2 (vehicles; the quarter car carries a quarter of the table's chassis mass) and the model's "
        "damped modes beside the tables' modal rows:",
        "",
        "| vehicle | m_s [kg] (table total) | m_u [kg] | k_s [N/m] | c_s [N s/m] | k_u [N/m] | c_u [N s/m] | modes "
        "[Hz], model | modes [Hz], table |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for veh in dict.fromkeys(r["vehicle.name"] for r in sel):
        v = vehicle(veh)
        (fb, _), (fw, _) = v.modes()
        out.append(
            f"| {veh} | {v.sprung_mass_kg:g} ({v.total_sprung_mass_kg:g}) | {v.unsprung_mass_kg:g} | {v.k_s_Npm:g} | "
            f"{v.c_s_Nspm:g} | {v.k_u_Npm:g} | {v.c_u_Nspm:g} | {fb:.3f}, {fw:.2f} | "
            f"{v.table_modes_Hz[0]:g}, {v.table_modes_Hz[1]:g} |"
        )
    out += [
        "",
        "Tables 3-4 (tuning, as the 6.1 runs of this profile used it; Q = q diag(pattern)):",
        "",
        "| vehicle | algorithm | q | q pattern | R | preview [ticks] | GPC horizon [ticks] | ARX order | ID samples | "
        "ID disturbance | LQR state | actuator limit [N] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for veh in dict.fromkeys(r["vehicle.name"] for r in sel):
        for alg in ALGORITHMS:
            r = _first(rows, veh, alg)
            if r is None:
                continue
            lqr, gpc = alg in ("lqr", "lqr-preview"), alg.startswith("gpc")
            q, pattern = _cell_value(r, "controller.q"), _cell_value(r, "controller.q_diag")
            if q == "-":  # the table's value for the vehicle
                q = f"{(LQR_Q_SCALE if lqr else GPC_Q_SCALE)[veh]:g}"
            if pattern == "-":
                pattern = " ".join(f"{w:g}" for w in (LQR_Q_DIAG if lqr else GPC_Q_DIAG))
            out.append(
                f"| {veh} | {alg} | {q} | [{pattern}] | "
                f"{_cell_value(r, 'controller.r')} | "
                f"{_cell_value(r, 'controller.preview_samples') if alg == 'lqr-preview' else '-'} | "
                f"{_cell_value(r, 'controller.horizon') if gpc else '-'} | "
                f"{_cell_value(r, 'controller.arx_order') if gpc else '-'} | "
                f"{_cell_value(r, 'controller.id_samples') if gpc else '-'} | "
                f"{_id_cell(r, alg)} | {_cell_value(r, 'controller.state_convention') if lqr else '-'} | "
                f"{_cell_value(r, 'vehicle.actuator_limit_N')} |"
            )
    return out


def words_md() -> list[str]:
    """The vague-word table (:data:`~quartercar_mj.reproduction.wording.WORDS`) the criteria read."""
    out = [
        "",
        "## The report's words as read",
        "",
        "Every threshold of the criteria comes from this table; a word means the same in every claim that uses "
        "it, and `flips at` gives the reading at which a claim's verdict would flip.",
        "",
        "| key | the report's words | reading | unit | meaning | rationale |",
        "|---|---|---|---|---|---|",
    ]
    for w in WORDS.values():
        out.append(
            f"| `{w.key}` | {_md_escape(w.words)} | {w.value:g} | {w.unit} | {_md_escape(w.reading)} | "
            f"{_md_escape(w.rationale)} |"
        )
    return out


def diagnostics_md(rows) -> list[str]:
    """A table of what drives the verdicts: actuator share of J, saturation, ISO comfort.

    ``F_rms/J`` near or above 1 means the force term ``u'Ru`` dominates the objective
    (R = 1 per N^2 against Q ~ 1e8 per m^2), so an algorithm's J mostly measures its own
    actuator effort; saturation time is when the command exceeded the actuator limit.
    """
    sel61 = pick(rows, "6.1-algorithms")
    if not sel61:
        return []
    out = [
        "",
        "## Diagnostics (section 6.1 grid, medians over speeds)",
        "",
        "`F_rms/J` near or above 1: the force term of the objective dominates J (the tables weight the force "
        "with R = 1 per N² against q ~ 1e8 per m², so J largely measures the algorithm's own effort). "
        "`sat`: seconds of the 12 s run with the command beyond the actuator limit. `Wk`: ISO 2631-1 "
        "weighted RMS chassis acceleration [m/s²], comparable across algorithms.",
        "",
        "| vehicle | road | " + " | ".join(lab for lab in labels(sel61) if lab != "passive") + " | passive Wk |",
        "|---|---|" + "---|" * (len(labels(sel61))),
    ]
    for veh in dict.fromkeys(r["vehicle.name"] for r in sel61):
        for road in dict.fromkeys(r["road.kind"] for r in sel61):
            sel = pick(rows, "6.1-algorithms", vehicle=veh, road=road)
            cells = []
            for lab in labels(sel):
                if lab == "passive":
                    continue
                share = med(np.array([r["rms_force_N"] / r["J"] for r in sel if r["label"] == lab and r["J"] > 0]))
                sat = med(curve(sel, lab, "saturation_time_s")[1])
                wk = med(curve(sel, lab, "wk_rms_zdd_s_mps2")[1])
                cells.append(f"F_rms/J {share:.2f}, sat {sat:.1f} s, Wk {wk:.2f}")
            cells.append(f"{med(curve(sel, 'passive', 'wk_rms_zdd_s_mps2')[1]):.2f}")
            out.append(f"| {veh} | {road} | " + " | ".join(cells) + " |")
    return out + unsaturated_md(rows)


def unsaturated_md(rows) -> list[str]:
    """The LQR forms of the 6.1 grid beside the same laws with the actuator limit removed."""
    free = pick(rows, UNSATURATED)
    if not free:
        return []
    forms = [lab for lab in labels(free) if lab != "passive"]
    out = [
        "",
        "### Is saturation the cause? The LQR forms without the actuator limit",
        "",
        f"The `{UNSATURATED}` study reruns each LQR form with an actuator limit of {UNSATURATED_LIMIT_N:.0e} N "
        "(never reached) on the 6.1 grid; medians over speeds of the normalized response (`sat`: saturation "
        "time of the limited run).",
        "",
        "| vehicle | road | " + " | ".join(f"{f} limited | {f} unlimited" for f in forms) + " |",
        "|---|---|" + "---|---|" * len(forms),
    ]
    # Per form, over the (vehicle, road) cases where the limited law saturates: does the limit cost it?
    tally = {f: [0, 0] for f in forms}
    for veh in dict.fromkeys(r["vehicle.name"] for r in free):
        for road in dict.fromkeys(r["road.kind"] for r in free):
            lim = pick(rows, "6.1-algorithms", vehicle=veh, road=road)
            unl = pick(rows, UNSATURATED, vehicle=veh, road=road)
            cells = []
            for f in forms:
                a, b = med(curve(lim, f, "norm_response")[1]), med(curve(unl, f, "norm_response")[1])
                sat = med(curve(lim, f, "saturation_time_s")[1])
                if sat > 0:
                    tally[f][0 if b > a else 1] += 1
                cells += [f"{a:.3g} (sat {sat:.1f} s)", f"{b:.3g}"]
            out.append(f"| {veh} | {road} | " + " | ".join(cells) + " |")
    out.append("")
    for f, (better, other) in tally.items():
        out.append(
            f"- {f}: of the {better + other} (vehicle, road) cases where it saturates (median `sat` > 0), removing "
            f"the limit raises its median response in {better} and leaves it lower or equal in {other}"
            + (": saturation is not what makes it score below open loop." if other and not better else ".")
        )
    return out


_SHORT = {REPRODUCED: "reproduced", PARTLY: "partly", NOT: "not", UNTESTED: "n/e"}


def _cell(c: Claim) -> str:
    marks = [m for m, on in (("thin", c.thin), ("grid", c.grid_sensitive)) if on]
    return _SHORT[c.verdict] + (f" ({', '.join(marks)})" if marks else "")


def _counts(claims: Sequence[Claim]) -> str:
    return " / ".join(str(sum(c.verdict == v for c in claims)) for v in (REPRODUCED, PARTLY, NOT, UNTESTED))


def profiles_md(profiles: Sequence[Profile], verdicts: Mapping[str, Sequence[Claim]]) -> str:
    """REPRODUCTION.md's profile sections: the profiles, every claim's verdict under each, the ablation.

    Parameters
    ----------
    profiles : sequence of Profile
        In the order they ran.
    verdicts : mapping
        Profile name to its claims (:func:`~quartercar_mj.reproduction.claims.evaluate_claims`).
    """
    names = [p.name for p in profiles]
    steps = ablation()
    lines = [
        "",
        "## Reading profiles",
        "",
        "Every choice a profile makes, marked by what supports it: *stated* (the report's words, quoted whole), "
        "*critique* (the report's own critique or remedy) or *convention* (the text is silent; the source named).",
        "",
    ]
    for c in CHOICES:
        lines.append(f"- `{c.field}`:")
        for r in (c.literal, c.other):
            lines.append(f"  - `{r.value!r}` ({r.basis}): {_md_escape(r.summary)}; support: {_md_escape(r.support)}.")
    lines.append("")
    for p in profiles:
        switched = p.switched()
        if p in steps:
            (c,) = switched
            r = c.reading(getattr(p, c.field))
            lines.append(f"- `{p.name}`: `literal` with `{c.field} = {getattr(p, c.field)!r}` ({r.basis}) alone.")
            continue
        taken = ", ".join(f"`{c.field} = {getattr(p, c.field)!r}` ({r.basis})" for c, r in p.readings())
        lines.append(f"- `{p.name}`: {p.description}: {taken}.")
    lines += [
        "",
        "## Verdicts by profile",
        "",
        "thin: the closest comparison within 10 % of its threshold; grid: the verdict changes on the even or "
        "the odd speeds alone; n/e: not evaluated.",
        "",
        "![Verdicts by profile](figures/verdict-matrix.png)",
        "",
        "| claim | " + " | ".join(f"`{n}`" for n in names) + " |",
        "|---|" + "---|" * len(names),
    ]
    by = {n: {c.id: c for c in verdicts[n]} for n in names}
    for cid in by[names[0]]:
        lines.append(f"| {cid} | " + " | ".join(_cell(by[n][cid]) for n in names) + " |")
    lines.append("| reproduced / partly / not / n/e | " + " | ".join(_counts(verdicts[n]) for n in names) + " |")
    single = [p for p in profiles if p in steps]
    if LITERAL.name in by and single:
        lines += [
            "",
            "## Ablation",
            "",
            "Each row starts from `literal` and switches one choice alone; the claims whose verdict it changes.",
            "",
            "| switch | choice | claims flipped (literal -> switched) | reproduced / partly / not / n/e |",
            "|---|---|---|---|",
        ]
        for p in single:
            (c,) = p.switched()
            flips = [
                f"{cid} {by[LITERAL.name][cid].verdict} -> {by[p.name][cid].verdict}"
                for cid in by[p.name]
                if by[p.name][cid].verdict != by[LITERAL.name][cid].verdict
            ]
            lines.append(
                f"| `{c.field} = {c.value!r}` | {_md_escape(c.summary)} | {'; '.join(flips) or 'none'} | "
                f"{_counts(verdicts[p.name])} |"
            )
    return "\n".join(lines) + "\n"


def vehicle_modes(names: Sequence[str]) -> dict[str, tuple[float, float]]:
    """Damped natural frequencies (body, wheel hop) [Hz] of each vehicle's model."""
    out = {}
    for n in names:
        (f_body, _), (f_wheel, _) = vehicle(n).modes()
        out[n] = (f_body, f_wheel)
    return out


__all__ = ["reproduction_md", "profiles_md", "decisions", "diagnostics_md", "tables_md", "vehicle_modes"]
