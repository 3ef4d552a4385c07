"""From the results store to the report's figures and claim-by-claim verdicts.

Every verdict is computed from the stored numbers with the criterion printed beside
it. A control law is called *valid* at a speed where its normalized response is
positive (it lowers the report's objective below the open-loop car's), which is how
the report uses the word.

Each claim is one function registered with :func:`claim`; it returns an
:class:`Outcome`: the verdict, the numbers, and its *margin*, the distance of the
closest elementary comparison from its threshold (relative to the threshold, or in
units of ``J_open`` where the threshold is a normalized response of 0). A verdict with
a margin below :data:`THIN` is shown as thin. :func:`evaluate_claims` also evaluates
every claim on the even and on the odd speeds of each study: a claim whose verdict
changes is reported as grid-sensitive, with the numbers of both.

Road realizations: where the rows hold the Perryman 3 stand-in at several seeds (the
companion studies of :func:`~quartercar_mj.reproduction.studies.realized_name`), every claim
is evaluated once per realization, on the rows with that one seed of the stand-in
(:func:`realization_rows`); a claim whose outcome differs between realizations reads the
stand-in, and shows the verdict most realizations give, the fraction of realizations that
give it with a 95 % Wilson interval, and the evidence of the first realization that gives it.
The claims themselves know nothing of realizations.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from ..fmt import number
from ..studies.grid import COMMAND_ONSET_FRACTION, CURB_PREDROP_MARGIN_S, CURB_SETTLING_BAND
from ..tire_input import CORNER_GAIN
from .studies import (
    ALGORITHMS,
    MULTISINE_LABEL,
    REIDENTIFY_AT_S,
    REIDENTIFY_SCORE_FROM_S,
    REIDENTIFY_SETTLE_S,
    TIME_HISTORY_SPEED_MPS,
    TIRE_CURB,
    TIRE_CURB_TIRES,
    TIRE_SENSOR,
    WEIGHTS_R,
    base_name,
)
from .wording import fill, value

Rows = Sequence[Mapping[str, Any]]

REPRODUCED, PARTLY, NOT, UNTESTED = "reproduced", "partly", "not reproduced", "not evaluated"
VERDICTS = (REPRODUCED, PARTLY, NOT, UNTESTED)
# A verdict whose closest comparison lies within this (relative) distance of its threshold is thin.
THIN = 0.10

Half = Literal["even", "odd"]


@dataclass(frozen=True)
class Claim:
    """One claim of the report with its test and verdict.

    Attributes
    ----------
    margin : float
        Distance of the closest elementary comparison from its threshold (NaN when not
        evaluated); ``margin_of`` names that comparison.
    halves : tuple of (verdict, evidence)
        The claim evaluated on the even and on the odd speeds of every study (empty
        when not checked).
    flips_at : str
        The threshold at which the closest comparison, and so the verdict, would flip:
        the word of :data:`~quartercar_mj.reproduction.wording.WORDS` and the reading
        that puts the comparison on its edge, or ``threshold X`` for a comparison with a
        fixed threshold (a normalized response against 0); empty when not evaluated.
    realizations : tuple of (seed, verdict)
        The verdict on each road realization of the Perryman 3 stand-in (empty when the
        claim does not read it or the rows hold one realization).
    seed : int or None
        The realization whose evidence, margin and halves are shown (None: the claim does
        not depend on the realization).
    """

    id: str
    section: str
    text: str
    figures: tuple[str, ...]
    criterion: str
    verdict: str
    evidence: str
    margin: float = math.nan
    margin_of: str = ""
    halves: tuple[tuple[str, str], ...] = ()
    flips_at: str = ""
    realizations: tuple[tuple[int, str], ...] = ()
    seed: int | None = None

    @property
    def holds(self) -> tuple[int, int]:
        """(realizations whose verdict is :attr:`verdict`, realizations); (0, 0) when the claim
        does not read the road realizations."""
        return sum(v == self.verdict for _, v in self.realizations), len(self.realizations)

    @property
    def holds_ci95(self) -> tuple[float, float]:
        """95 % Wilson interval of the fraction of realizations whose verdict is :attr:`verdict`
        (NaN without realizations)."""
        k, n = self.holds
        if n == 0:
            return math.nan, math.nan
        from scipy.stats import binomtest

        ci = binomtest(k, n).proportion_ci(0.95, method="wilson")
        return float(ci.low), float(ci.high)

    @property
    def thin(self) -> bool:
        """The verdict lies within :data:`THIN` of a threshold."""
        return self.verdict != UNTESTED and math.isfinite(self.margin) and self.margin < THIN

    @property
    def grid_sensitive(self) -> bool:
        """The verdict changes when the speed grid is cut to its even or odd speeds.

        A half on which the claim cannot be evaluated (no speed where its criterion looks)
        is no change.
        """
        return self.verdict != UNTESTED and any(v not in (self.verdict, UNTESTED) for v, _ in self.halves)


@dataclass
class Margins:
    """Collects a criterion's elementary comparisons and keeps the closest to its threshold."""

    closest: float = math.inf
    what: str = ""
    flips: str = ""

    def add(self, name: str, value: float, threshold: float, word: str = "", flip: float | None = None) -> None:
        """Record ``value`` compared with ``threshold``.

        The distance is ``|value - threshold| / |threshold|``, or ``|value|`` for a threshold
        of 0 (a normalized response, in units of ``J_open``). NaN values are skipped.
        ``word`` names the entry of :data:`~quartercar_mj.reproduction.wording.WORDS` the
        threshold comes from and ``flip`` the word's reading at which ``value`` would meet
        its threshold (default ``value``: the threshold is the word's reading itself).
        """
        if not math.isfinite(value):
            return
        d = abs(value - threshold) / abs(threshold) if threshold != 0 else abs(value)
        if d < self.closest:
            at = value if flip is None else flip
            self.closest, self.what = d, f"{name} {_fmt(value)} vs {_fmt(threshold)}"
            self.flips = f"{word} = {_fmt(at)}" if word else f"threshold {_fmt(at)}"


@dataclass(frozen=True)
class Outcome:
    """What a criterion returns: the verdict, the numbers and the margins of its comparisons."""

    verdict: str
    evidence: str
    margins: Margins = field(default_factory=Margins)


def pick(rows: Rows, study: str, **eq: Any) -> list[Mapping[str, Any]]:
    """Rows of ``study`` whose fields equal ``eq`` (``vehicle``/``road`` are shorthands)."""
    alias = {"vehicle": "vehicle.name", "road": "road.kind"}
    return [r for r in rows if r["study"] == study and all(r.get(alias.get(k, k)) == v for k, v in eq.items())]


def curve(rows: Rows, label: str, metric: str) -> tuple[np.ndarray, np.ndarray]:
    """(speeds, metric) of one label, sorted by speed.

    A row without the metric (a run that diverged) gives NaN rather than being dropped,
    so curves of different labels over the same grid stay aligned speed by speed.
    """
    pts = sorted((float(r["speed_mps"]), float(r.get(metric, math.nan))) for r in rows if r["label"] == label)
    if not pts:
        return np.zeros(0), np.zeros(0)
    s, v = zip(*pts)
    return np.array(s), np.array(v)


def med(x: np.ndarray) -> float:
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else float("nan")


def labels(rows: Rows) -> list[str]:
    return list(dict.fromkeys(r["label"] for r in rows))


def refused(rows: Rows) -> list[str]:
    """Labels whose every run was refused (their identification data cannot support the
    model, ``status`` ``refused: ...``): no law, so no evidence either way."""
    return [
        lab
        for lab in labels(rows)
        if all(str(r.get("status", "ok")).startswith("refused") for r in rows if r["label"] == lab)
    ]


def _fmt(x: float) -> str:
    return number(x, digits=3, missing="nan")


def _fraction_verdict(fracs: Sequence[float], m: Margins, full: str = "holds", part: str = "partly-holds") -> str:
    """Reproduced if every fraction reaches word ``full``'s reading, partly if their mean reaches ``part``'s or
    one reaches ``full``'s."""
    if not fracs or any(not math.isfinite(f) for f in fracs):
        return UNTESTED
    full_at, part_at = value(full), value(part)
    for f in fracs:
        m.add("fraction", f, full_at, full)
    if all(f >= full_at for f in fracs):
        return REPRODUCED
    m.add("mean fraction", float(np.mean(fracs)), part_at, part)
    if np.mean(fracs) >= part_at or any(f >= full_at for f in fracs):
        return PARTLY
    return NOT


def _count_verdict(ok: int, total: int) -> str:
    if total == 0:
        return UNTESTED
    return REPRODUCED if ok == total else PARTLY if ok > 0 else NOT


# --- the claim registry ------------------------------------------------------------------

# Studies the claims read.
ALG = "6.1-algorithms"
TIME_HISTORIES = "6.1-time-histories"
PREVIEW = "6.2-preview-horizon"
ID_IMPLICIT = "6.3-identification-gpc-implicit"
ID_EXPLICIT = "6.3-identification-gpc-explicit"
REID = "6.3-reidentification"
WEIGHTS = "6.4-control-weights"
STATE_CONV = "ext-state-convention"


@dataclass(frozen=True)
class Context:
    """What a claim's criterion reads: the results rows and the vehicles' modes.

    Attributes
    ----------
    rows : sequence of dict
        Results rows of :func:`~quartercar_mj.reproduction.studies.report_studies`.
    modes : mapping
        Vehicle name to (body, wheel-hop) natural frequency [Hz] of the model.
    vehicles : tuple of str
        Vehicles of the section 6.1 study, in order of appearance.
    """

    rows: Rows
    modes: Mapping[str, tuple[float, float]]
    vehicles: tuple[str, ...]


Criterion = Callable[[Context], Outcome]


@dataclass(frozen=True)
class ClaimDef:
    """A registered claim: what the report says, the test, and the function that applies it.

    ``needs`` are the labels of ``study`` the criterion reads; without them the claim is
    not evaluated.
    """

    id: str
    section: str
    text: str
    figures: tuple[str, ...]
    criterion: str
    study: str
    needs: tuple[str, ...]
    evaluate: Criterion


REGISTRY: list[ClaimDef] = []


def claim(
    cid: str,
    *,
    section: str,
    text: str,
    figures: Sequence[str],
    criterion: str,
    study: str,
    needs: Sequence[str],
) -> Callable[[Criterion], Criterion]:
    """Register the decorated criterion as claim ``cid`` (claims are evaluated in registration order).

    Parameters
    ----------
    cid : str
        Claim id (``"C1"``); unique.
    section, text, figures, criterion : str, str, sequence of str, str
        The report's section, what it says, the figures that test it and the criterion in words.
    study : str
        The study whose rows the criterion reads.
    needs : sequence of str
        Labels of ``study`` that must be present for the claim to be evaluated.
    """

    def register(fn: Criterion) -> Criterion:
        if any(c.id == cid for c in REGISTRY):
            raise ValueError(f"claim {cid} registered twice")
        REGISTRY.append(ClaimDef(cid, section, text, tuple(figures), criterion, study, tuple(needs), fn))
        return fn

    return register


def _missing(rows: Rows, study: str, needed: Sequence[str]) -> str | None:
    sel = pick(rows, study)
    have = set(labels(sel))
    lack = [n for n in needed if n not in have]
    if lack:
        return f"runs missing for {', '.join(lack)} (controller not in this build?)"
    # A needed variant whose every run was refused gave no law: nothing to compare it by.
    out = [n for n in needed if n in set(refused(sel))]
    return f"identification refused for {', '.join(out)} (data cannot support the model)" if out else None


def half_grid(rows: Rows, half: Half) -> list[Mapping[str, Any]]:
    """The rows at the even (0th, 2nd, ...) or odd speeds of each study's sorted speed grid.

    A study run at a single speed (the time histories) is kept whole.
    """
    grids: dict[str, list[float]] = {}
    for r in rows:
        grids.setdefault(r["study"], []).append(float(r["speed_mps"]))
    keep = {}
    for study, speeds in grids.items():
        grid = sorted(set(speeds))
        keep[study] = set(grid) if len(grid) < 2 else set(grid[half == "odd" :: 2])
    return [r for r in rows if float(r["speed_mps"]) in keep[r["study"]]]


def _evaluate(c: ClaimDef, ctx: Context) -> Outcome:
    why = _missing(ctx.rows, c.study, c.needs)
    return Outcome(UNTESTED, why) if why is not None else c.evaluate(ctx)


def _context(rows: Rows, modes: Mapping[str, tuple[float, float]]) -> Context:
    return Context(rows, modes, tuple(dict.fromkeys(r["vehicle.name"] for r in pick(rows, ALG))))


def join_realizations(rows: Rows) -> list[Mapping[str, Any]]:
    """``rows`` with the rows of each realization study (``"6.1-algorithms.realizations"``)
    under the study they repeat: every seed of a grid point in one study (the figures draw
    their median and 10-90 % band)."""
    return [r if base_name(r["study"]) == r["study"] else {**r, "study": base_name(r["study"])} for r in rows]


def realization_rows(rows: Rows) -> dict[int, list[Mapping[str, Any]]]:
    """Road realization seed -> the rows as one realization of the Perryman 3 stand-in.

    Rows of a realization study (``"6.1-algorithms.realizations"``) join the study they
    repeat; in each realization's rows, that study's Perryman 3 runs are the ones of that
    seed only, every other row is kept. Empty when ``rows`` hold no realization study (one
    realization: the rows as they are).
    """
    realized = {base_name(r["study"]) for r in rows if base_name(r["study"]) != r["study"]}
    if not realized:
        return {}
    merged = join_realizations(rows)

    def seeded(r: Mapping[str, Any]) -> bool:
        return r["study"] in realized and r["road.kind"] == "perryman3"

    seeds = sorted({int(r["seed"]) for r in merged if seeded(r)})
    return {s: [r for r in merged if not seeded(r) or int(r["seed"]) == s] for s in seeds}


def _modal(verdicts: Sequence[str], first: str) -> str:
    """The verdict most realizations give (a tie: the first realization's if tied, else the
    better one in :data:`VERDICTS` order)."""
    counts = {v: verdicts.count(v) for v in VERDICTS}
    return max(VERDICTS, key=lambda v: (counts[v], v == first, -VERDICTS.index(v)))


def evaluate_claims(
    rows: Rows, vehicles_modes: Mapping[str, tuple[float, float]], check_grid: bool = True
) -> list[Claim]:
    """All claims of the report (sections 5.2, 6 and 7), each with a verdict from ``rows``.

    Parameters
    ----------
    rows : sequence of dict
        Results rows of :func:`~quartercar_mj.reproduction.studies.report_studies`, with
        or without its road realizations (:func:`realization_rows`).
    vehicles_modes : mapping
        Vehicle name to (body, wheel-hop) natural frequency [Hz] of the model.
    check_grid : bool
        Also evaluate every claim on the even and on the odd speeds (:func:`half_grid`).

    Returns
    -------
    list of Claim
        One per registered claim, in registration order.
    """
    by_seed = realization_rows(rows) or {0: list(rows)}
    seeds = list(by_seed)
    ctxs = {s: _context(by_seed[s], vehicles_modes) for s in seeds}
    halves_of: dict[int, list[Context]] = {}

    def halves(seed: int) -> list[Context]:
        if check_grid and seed not in halves_of:
            halves_of[seed] = [_context(half_grid(by_seed[seed], h), vehicles_modes) for h in ("even", "odd")]
        return halves_of.get(seed, [])

    claims = []
    for c in REGISTRY:
        outs = {s: _evaluate(c, ctxs[s]) for s in seeds}
        first = outs[seeds[0]]
        # An outcome the same on every realization: the claim does not read the stand-in.
        varies = any((o.verdict, o.evidence) != (first.verdict, first.evidence) for o in outs.values())
        verdict = _modal([o.verdict for o in outs.values()], first.verdict) if varies else first.verdict
        seed = next(s for s in seeds if outs[s].verdict == verdict)
        out = outs[seed]
        m = out.margins
        claims.append(
            Claim(
                c.id,
                c.section,
                c.text,
                c.figures,
                fill(c.criterion),
                out.verdict,
                out.evidence,
                m.closest if out.verdict != UNTESTED and math.isfinite(m.closest) else math.nan,
                m.what,
                tuple((o.verdict, o.evidence) for o in (_evaluate(c, h) for h in halves(seed))),
                m.flips if out.verdict != UNTESTED and math.isfinite(m.closest) else "",
                tuple((s, o.verdict) for s, o in outs.items()) if varies else (),
                seed if varies else None,
            )
        )
    return claims


# --- the claims --------------------------------------------------------------------------


@claim(
    "C1",
    section="6.1",
    text="Sine road: where the control laws are valid, both GPC algorithms show higher performance.",
    figures=("fig05", "fig06"),
    criterion="at speeds where both GPC forms have normalized response > 0, both exceed LQR and LQR "
    "with preview; reproduced if at >= {holds} of those speeds ('holds') for both vehicles, partly if >= "
    "{partly_holds} on average "
    "or one vehicle; a vehicle with no such speed is not evaluable (the claim says nothing there) and leaves "
    "at most partly",
    study=ALG,
    needs=ALGORITHMS,
)
def c1(ctx: Context) -> Outcome:
    fracs, ev, m, unevaluable = [], [], Margins(), []
    for veh in ctx.vehicles:
        sel = pick(ctx.rows, ALG, vehicle=veh, road="sine")
        s, gi = curve(sel, "gpc-implicit", "norm_response")
        _, ge = curve(sel, "gpc-explicit", "norm_response")
        _, lq = curve(sel, "lqr", "norm_response")
        _, lp = curve(sel, "lqr-preview", "norm_response")
        valid = (gi > 0) & (ge > 0)
        better = np.minimum(gi, ge) > np.maximum(lq, lp)
        if not valid.any():
            unevaluable.append(veh)
            ev.append(f"{veh}: no speed where both GPC forms are valid (not evaluable)")
            continue
        frac = float(np.mean(better[valid]))
        fracs.append(frac)
        ev.append(
            f"{veh}: both GPC valid at {int(valid.sum())}/{len(s)} speeds; both above both LQR forms at "
            f"{int(better[valid].sum())} of them ({_fmt(frac)})"
        )
    if not fracs:
        return Outcome(UNTESTED, "; ".join(ev), m)
    verdict = _fraction_verdict(fracs, m)
    if unevaluable and verdict == REPRODUCED:
        verdict = PARTLY
    return Outcome(verdict, "; ".join(ev), m)


@claim(
    "C2",
    section="6.1",
    text="Sine road: the LQR-based algorithms perform worse than open loop near vehicle resonance.",
    figures=("fig05", "fig06"),
    criterion="normalized response < 0 at some speed within a factor {near} ('near') of the body mode (sine: "
    "1 m/s = 1 Hz) for LQR and LQR with preview on both vehicles (all 4 = reproduced, some = partly)",
    study=ALG,
    needs=("lqr", "lqr-preview"),
)
def c2(ctx: Context) -> Outcome:
    ok, total, ev, m = 0, 0, [], Margins()
    for veh in ctx.vehicles:
        sel = pick(ctx.rows, ALG, vehicle=veh, road="sine")
        body = ctx.modes[veh][0]
        for alg in ("lqr", "lqr-preview"):
            s, resp = curve(sel, alg, "norm_response")
            factor = value("near")
            near = np.abs(np.log(s / body)) <= math.log(factor)  # sine road: 1 m/s = 1 Hz
            if not near.any():
                ev.append(f"{veh} {alg}: no speed within {body:.2f} Hz x/÷ {factor:g} (not evaluable)")
                continue
            worst = float(np.min(resp[near]))
            total += 1
            ok += int(worst < 0)
            m.add(f"{veh} {alg} lowest response", worst, 0.0)
            ev.append(f"{veh} {alg}: lowest response {_fmt(worst)} at {body:.2f} Hz x/÷ {factor:g}")
    verdict = _count_verdict(ok, total)
    if verdict == REPRODUCED and total < 2 * len(ctx.vehicles):
        verdict = PARTLY  # the claim is about both forms on both vehicles
    return Outcome(verdict, "; ".join(ev), m)


@claim(
    "C3",
    section="6.1",
    text="Sine road: knowledge of the disturbance extends the region over which the control laws are "
    "valid (GPC explicit, LQR with preview).",
    figures=("fig05", "fig06"),
    criterion="number of speeds with normalized response > 0: LQR-preview > LQR and GPC-explicit > GPC-implicit, per "
    "vehicle (all 4 pairs = reproduced)",
    study=ALG,
    needs=ALGORITHMS,
)
def c3(ctx: Context) -> Outcome:
    ok, total, ev, m = 0, 0, [], Margins()
    for veh in ctx.vehicles:
        sel = pick(ctx.rows, ALG, vehicle=veh, road="sine")
        for base, informed in (("lqr", "lqr-preview"), ("gpc-implicit", "gpc-explicit")):
            rb, ri = curve(sel, base, "norm_response")[1], curve(sel, informed, "norm_response")[1]
            nb, ni = int(np.sum(rb > 0)), int(np.sum(ri > 0))
            total += 1
            ok += int(ni > nb)
            # In fractions of the grid: one speed more or less is the smallest change.
            m.add(f"{veh} {informed} - {base} valid speeds (fraction of grid)", (ni - nb) / max(len(rb), 1), 0.0)
            ev.append(f"{veh}: {informed} valid at {ni} speeds vs {base} {nb}")
    return Outcome(_count_verdict(ok, total), "; ".join(ev), m)


@claim(
    "C4",
    section="6.1",
    text="Curb: GPC with implicit disturbance performs much worse than open loop (tire-height offset).",
    figures=("fig07", "fig08", "fig09"),
    criterion="median normalized response over speeds < 1 - {much} (J at least {much} x open loop: 'much') "
    "on both vehicles; worse than open loop (< 0) but not by that much = partly",
    study=ALG,
    needs=("gpc-implicit",),
)
def c4(ctx: Context) -> Outcome:
    strong, weak, ev, m = 0, 0, [], Margins()
    much = 1.0 - value("much")  # J >= much x J_open
    for veh in ctx.vehicles:
        md = med(curve(pick(ctx.rows, ALG, vehicle=veh, road="curb"), "gpc-implicit", "norm_response")[1])
        strong += int(md < much)
        weak += int(md < 0)
        m.add(f"{veh} median response", md, much, "much", 1.0 - md)
        if md >= much:
            m.add(f"{veh} median response", md, 0.0)
        ev.append(f"{veh}: median normalized response {_fmt(md)}")
    n = len(ctx.vehicles)
    verdict = REPRODUCED if strong == n else PARTLY if weak > 0 else NOT
    return Outcome(verdict, "; ".join(ev), m)


@claim(
    "C5",
    section="6.1",
    text="Curb: LQR with preview appears worse than open loop but has a much lower settling time.",
    figures=("fig07", "fig08", "fig10"),
    criterion=f"(a) median normalized response < 0 on both vehicles and (b) chassis settling "
    f"time (band {CURB_SETTLING_BAND:.0%} of the curb height) at most the passive car's / {{much}} ('much') at "
    f"{TIME_HISTORY_SPEED_MPS:g} m/s, in a window ending {CURB_PREDROP_MARGIN_S:g} s before the drop; both = "
    "reproduced, one = partly",
    study=TIME_HISTORIES,
    needs=("lqr-preview",),
)
def c5(ctx: Context) -> Outcome:
    ev, m = [], Margins()
    meds = {
        veh: med(curve(pick(ctx.rows, ALG, vehicle=veh, road="curb"), "lqr-preview", "norm_response")[1])
        for veh in ctx.vehicles
    }
    worse = bool(meds) and all(v < 0 for v in meds.values())
    for veh, v in meds.items():
        m.add(f"{veh} median response", v, 0.0)
    ev.append("median normalized response " + ", ".join(f"{k} {_fmt(v)}" for k, v in meds.items()))
    th = pick(ctx.rows, TIME_HISTORIES)
    sp = {r["label"]: r["curb_settling_s"] for r in th}
    # A law that never settled in the window has only a lower bound (the window).
    unsettled = {r["label"] for r in th if r.get("curb_settled") == 0.0}
    ratio = sp.get("lqr-preview", math.nan) / sp.get("passive", math.nan)
    faster = "lqr-preview" not in unsettled and ratio <= 1.0 / value("much")
    if not unsettled:
        m.add("settling ratio lqr-preview / passive", ratio, 1.0 / value("much"), "much", 1.0 / ratio)

    def shown(label):
        return f"{'> ' if label in unsettled else ''}{_fmt(sp.get(label, math.nan))} s"

    ev.append(
        f"settling at {TIME_HISTORY_SPEED_MPS:g} m/s: lqr-preview {shown('lqr-preview')} "
        f"vs passive {shown('passive')}" + (" (> T: not settled when the window closed)" if unsettled else "")
    )
    parts = int(worse) + int(faster)
    return Outcome(REPRODUCED if parts == 2 else PARTLY if parts == 1 else NOT, "; ".join(ev), m)


@claim(
    "C6",
    section="6.1",
    text="Curb: with preview the actuator command begins well ahead of the step.",
    figures=("fig11",),
    criterion="lead of the command onset before the step >= {well_ahead} s ('well ahead') = reproduced, > 0 = partly",
    study=TIME_HISTORIES,
    needs=("lqr-preview",),
)
def c6(ctx: Context) -> Outcome:
    m = Margins()
    lead = {r["label"]: r["curb_command_lead_s"] for r in pick(ctx.rows, TIME_HISTORIES)}.get("lqr-preview", math.nan)
    ahead = value("well-ahead")
    verdict = REPRODUCED if lead >= ahead else PARTLY if lead > 0 else NOT
    m.add("command lead [s]", lead, ahead, "well-ahead")
    return Outcome(
        verdict,
        f"command exceeds {COMMAND_ONSET_FRACTION:.0%} of its peak {_fmt(lead)} s before the tire "
        f"reaches the curb (preview window 20 ticks = 0.20 s)",
        m,
    )


@claim(
    "C7",
    section="6.1",
    text="Curb: vehicle speed is not a major factor in algorithm performance (the point-follower tire "
    "ignores the curb geometry).",
    figures=("fig07", "fig08"),
    criterion="P10-P90 range of the normalized response across speeds "
    "<= {not_major} ('not a major factor') for every algorithm and vehicle (all = reproduced, some = partly)",
    study=ALG,
    needs=ALGORITHMS,
)
def c7(ctx: Context) -> Outcome:
    spreads, ev, m = [], [], Margins()
    for veh in ctx.vehicles:
        sel = pick(ctx.rows, ALG, vehicle=veh, road="curb")
        for alg in ALGORITHMS:
            _, resp = curve(sel, alg, "norm_response")
            resp = resp[np.isfinite(resp)]
            spread = float(np.percentile(resp, 90) - np.percentile(resp, 10)) if resp.size else math.nan
            spreads.append(spread)
            m.add(f"{veh} {alg} P10-P90", spread, value("not-major"), "not-major")
            ev.append(f"{veh} {alg} {_fmt(spread)}")
    ok = sum(s <= value("not-major") for s in spreads)
    return Outcome(
        _count_verdict(ok, len(spreads)), "P10-P90 range of normalized response over speeds: " + ", ".join(ev), m
    )


@claim(
    "C8",
    section="6.1",
    text="Perryman 3: GPC with implicit disturbance responds poorly; LQR, LQR with preview and GPC "
    "explicit perform well.",
    figures=("fig12", "fig13"),
    criterion="median normalized response > 0 for LQR, LQR-preview, "
    "GPC-explicit and GPC-implicit <= 0 or the lowest, per vehicle (both = reproduced)",
    study=ALG,
    needs=ALGORITHMS,
)
def c8(ctx: Context) -> Outcome:
    ok, ev, m = 0, [], Margins()
    for veh in ctx.vehicles:
        sel = pick(ctx.rows, ALG, vehicle=veh, road="perryman3")
        md = {alg: med(curve(sel, alg, "norm_response")[1]) for alg in ALGORITHMS}
        good = all(md[a] > 0 for a in ("lqr", "lqr-preview", "gpc-explicit"))
        others = min(v for a, v in md.items() if a != "gpc-implicit")
        poor = md["gpc-implicit"] <= 0 or md["gpc-implicit"] <= others
        for a in ("lqr", "lqr-preview", "gpc-explicit"):
            m.add(f"{veh} {a} median response", md[a], 0.0)
        m.add(f"{veh} gpc-implicit median response", md["gpc-implicit"], 0.0 if md["gpc-implicit"] <= 0 else others)
        ok += int(good and poor)
        ev.append(f"{veh}: " + ", ".join(f"{a} {_fmt(v)}" for a, v in md.items()))
    return Outcome(_count_verdict(ok, len(ctx.vehicles)), "median normalized response: " + "; ".join(ev), m)


@claim(
    "C9",
    section="6.1",
    text="Perryman 3: the normalized effectiveness appears similar for LQR, LQR with preview and GPC explicit.",
    figures=("fig12", "fig13"),
    criterion="max/min of their median effectiveness <= {similar} ('similar'), per vehicle",
    study=ALG,
    needs=("lqr", "lqr-preview", "gpc-explicit"),
)
def c9(ctx: Context) -> Outcome:
    ok, ev, m = 0, [], Margins()
    for veh in ctx.vehicles:
        sel = pick(ctx.rows, ALG, vehicle=veh, road="perryman3")
        e = {a: med(curve(sel, a, "norm_effectiveness")[1]) for a in ("lqr", "lqr-preview", "gpc-explicit")}
        vals = np.array(list(e.values()))
        ratio = float(vals.max() / vals.min()) if np.all(vals > 0) else math.inf
        ok += int(ratio <= value("similar"))
        m.add(f"{veh} max/min effectiveness", ratio, value("similar"), "similar")
        ev.append(
            f"{veh}: "
            + ", ".join(f"{a} {_fmt(v)}" for a, v in e.items())
            + (f" (max/min {_fmt(ratio)})" if math.isfinite(ratio) else " (not all positive)")
        )
    return Outcome(_count_verdict(ok, len(ctx.vehicles)), "median normalized effectiveness: " + "; ".join(ev), m)


@claim(
    "C10",
    section="6.1",
    text="Perryman 3: the objective function of GPC explicit is relatively flat over the whole speed range.",
    figures=("fig12", "fig13"),
    criterion="the objective J itself, as the sentence says: GPC explicit's max/min of J over speeds at most "
    "{relatively_flat} x the flattest of the other three algorithms' ('relatively flat'), per vehicle (both = "
    "reproduced, one = partly); second line, not scored: the spread (std over speeds) of the normalized response",
    study=ALG,
    needs=ALGORITHMS,
)
def c10(ctx: Context) -> Outcome:
    ok, total, ev, m = 0, 0, [], Margins()
    for veh in ctx.vehicles:
        sel = pick(ctx.rows, ALG, vehicle=veh, road="perryman3")
        js = {a: curve(sel, a, "J")[1] for a in ALGORITHMS}
        resp = {a: curve(sel, a, "norm_response")[1] for a in ALGORITHMS}
        if not all((np.isfinite(j) & (j > 0)).any() for j in js.values()):
            ev.append(f"{veh}: an algorithm has no finite objective on Perryman 3 (not evaluable)")
            continue
        spread = {a: float(np.nanmax(j) / np.nanmin(j)) for a, j in js.items()}
        flattest = min(v for a, v in spread.items() if a != "gpc-explicit")
        limit = value("relatively-flat") * flattest
        total += 1
        ok += int(spread["gpc-explicit"] <= limit)
        m.add(
            f"{veh} gpc-explicit max/min J",
            spread["gpc-explicit"],
            limit,
            "relatively-flat",
            spread["gpc-explicit"] / flattest,
        )
        sd = {a: float(np.nanstd(r)) for a, r in resp.items()}
        ev.append(
            f"{veh}: max/min of J over speeds "
            + ", ".join(f"{a} {_fmt(v)}" for a, v in spread.items())
            + "; std of normalized response "
            + ", ".join(f"{a} {_fmt(v)}" for a, v in sd.items())
        )
    # a vehicle that cannot be evaluated leaves the claim at most partly, as in C1
    verdict = _count_verdict(ok, len(ctx.vehicles)) if total else UNTESTED
    return Outcome(verdict, "; ".join(ev), m)


@claim(
    "C11",
    section="6.2",
    text="Very few preview points give large reductions of the objective; many more do not improve performance.",
    figures=("fig14",),
    criterion="with R(N) the mean normalized response over speeds: R(Nmax) - R(0) > {large_reduction} ('large "
    "reductions'), R({very_few}) - R(0) >= {most} of it ('very few' points give 'most'), and R(Nmax) - R(20) <= "
    "{no_improvement} of it + 0.02 ('do not improve'), per road",
    study=PREVIEW,
    needs=("N=0",),
)
def c11(ctx: Context) -> Outcome:
    ok, ev, m = 0, [], Margins()
    roads = list(dict.fromkeys(r["road.kind"] for r in pick(ctx.rows, PREVIEW)))
    for road in roads:
        sel = pick(ctx.rows, PREVIEW, road=road)
        mean = {
            int(lab[2:]): float(np.nanmean(curve(sel, lab, "norm_response")[1]))
            for lab in labels(sel)
            if lab.startswith("N=")
        }
        ns = sorted(mean)
        g = {n: mean[n] - mean[ns[0]] for n in ns}
        gmax, few = g[ns[-1]], max((n for n in ns if n <= value("very-few")), default=ns[0])
        big = gmax > value("large-reduction")
        early = g[few] >= value("most") * gmax if big else False
        mid = max((n for n in ns if n <= 20), default=ns[0])
        rest = value("no-improvement") * abs(gmax) + 0.02
        flat = (gmax - g[mid]) <= rest
        m.add(f"{road} gain R(Nmax) - R(0)", gmax, value("large-reduction"), "large-reduction")
        if big:
            m.add(f"{road} gain by N={few}", g[few], value("most") * gmax, "most", g[few] / gmax)
        flip = (gmax - g[mid] - 0.02) / abs(gmax) if gmax else math.nan
        m.add(f"{road} gain beyond N={mid}", gmax - g[mid], rest, "no-improvement", flip)
        ok += int(big and early and flat)
        ev.append(f"{road}: mean response " + ", ".join(f"N={n} {_fmt(mean[n])}" for n in ns))
    return Outcome(_count_verdict(ok, len(roads)), "; ".join(ev), m)


def _sine_id_hz(label: str) -> float:
    """The identification frequency [Hz] of an ``"ID sine 10 Hz"`` label."""
    return float(label.split()[2])


def _variant_of(label: str, base: str) -> bool:
    """``label`` is a labelled variant of identification ``base`` (``"BASE (cutoff 0.0001)"``)."""
    return label.startswith(base + " (") and label.endswith(")")


def _broadband(rows: Rows, out: Sequence[str]) -> tuple[list[str], list[str]]:
    """The broadband (not sine) identifications of an identification study's ``rows``.

    Returns
    -------
    tested : list of str
        Labels with a law: the exact fits that were not refused and every labelled variant
        (:func:`_variant_of`) that was not.
    untested : list of str
        Refused labels none of whose variants has a law: no evidence for that disturbance,
        which caps a verdict at partly.
    """
    broad = [lab for lab in labels(rows) if lab != "passive" and not lab.startswith("ID sine")]
    tested = [lab for lab in broad if lab not in out]
    untested = [lab for lab in out if lab in broad and not any(_variant_of(t, lab) for t in tested)]
    return tested, untested


def _fit_note(rows: Rows, label: str) -> str:
    """`` (rank R, condition C)`` of a labelled variant's identification, from its first row."""
    if not label.startswith(MULTISINE_LABEL):
        return ""
    sel = [r for r in rows if r["label"] == label and math.isfinite(float(r.get("id_fit_rank", math.nan)))]
    if not sel:
        return ""
    return f" (fit rank {int(float(sel[0]['id_fit_rank']))}, condition {_fmt(float(sel[0]['id_fit_condition']))})"


@claim(
    "C12",
    section="6.3",
    text="GPC implicit: a sine identification gives control laws valid over a band (~20 Hz) that "
    "shifts with the identification frequency; multi-frequency identifications are not valid over the whole "
    "range.",
    figures=("fig15",),
    criterion="(a) every sine ID has a valid speed, the span of each one's valid speeds (sine road: Hz) is "
    "within a factor {about} ('about') of {range_20Hz} Hz ('a range of 20 Hz'), and in order of ID frequency "
    "their sets of valid speeds "
    "differ and their geometric centres (sine road: Hz) rise strictly from each to the next (identical sets "
    "are no shift; an ID valid nowhere shows no band, and leaving it out would raise the verdict) and (b) "
    "white-noise and multi-sine IDs are invalid (response <= 0) at some speed, each labelled multi-sine "
    "variant (truncated fit at a stated data resolution, higher ARX order) entering as such; both = "
    "reproduced, one = partly; a refused ID is left out and, unless a variant of it has a law, caps the "
    "verdict at partly",
    study=ID_IMPLICIT,
    needs=("ID white noise",),
)
def c12(ctx: Context) -> Outcome:
    sel = pick(ctx.rows, ID_IMPLICIT)
    bands, ev, m, nowhere, widths = [], [], Margins(), [], []
    out = refused(sel)
    for lab in labels(sel):
        if lab == "passive" or lab in out:
            continue
        s, resp = curve(sel, lab, "norm_response")
        valid = s[resp > 0]
        centre = float(np.exp(np.mean(np.log(valid)))) if valid.size else math.nan
        width = float(valid.max() - valid.min()) if valid.size else 0.0
        if lab.startswith("ID sine"):
            if valid.size:
                bands.append((_sine_id_hz(lab), frozenset(valid.tolist()), centre))
                widths.append(width)
            else:
                nowhere.append(lab)
        ev.append(f"{lab}: valid {valid.size}/{len(s)} speeds, centre {_fmt(centre)} Hz, span {_fmt(width)} Hz")
    bands.sort(key=lambda b: b[0])
    band, about = value("range-20Hz"), value("about")
    # The span as a factor of the report's 20 Hz (a single valid speed spans 0 Hz: no band).
    off = [max(w / band, band / w) if w > 0 else math.inf for w in widths]
    wide = bool(off) and all(f <= about for f in off)
    if off:  # (a) asks it of every band: the farthest decides
        far = int(np.argmax(off))
        m.add(f"span {_fmt(widths[far])} Hz vs {band:g} Hz (factor)", off[far], about, "about")
    shifts = len(bands) >= 2 and not nowhere
    for (fa, va, ca), (fb, vb, cb) in zip(bands, bands[1:]):
        moved = va != vb and cb > ca
        shifts = shifts and moved
        if va != vb:  # identical sets are no shift, however close to one
            m.add(f"centre rise {fa:g} -> {fb:g} Hz ID", cb / ca - 1.0, 0.0)
    ev.append(
        f"sine ID spans {'within' if wide else 'not all within'} x/÷ {about:g} of {band:g} Hz; valid bands "
        + ("shift" if shifts else "do not shift")
        + f" with the ID frequency ({len(bands)} sine IDs with a valid speed"
        + (f"; valid nowhere: {', '.join(nowhere)}" if nowhere else "")
        + ")"
    )
    if out:
        ev.append(f"identification refused (data cannot support the model), left out: {', '.join(out)}")
    multi, untested = _broadband(sel, out)
    not_all = True
    lowest = []
    for lab in multi:
        worst = float(np.nanmin(curve(sel, lab, "norm_response")[1]))
        not_all = not_all and worst <= 0
        m.add(f"{lab} lowest response", worst, 0.0)
        lowest.append(f"{lab}{_fit_note(sel, lab)} {_fmt(worst)}")
    ev.append("(b) lowest response: " + ", ".join(lowest))
    parts = int(shifts and wide) + int(not_all)
    verdict = REPRODUCED if parts == 2 else PARTLY if parts == 1 else NOT
    # A refused identification without a tested variant is no evidence for (b): leaving it
    # out must not raise the verdict.
    return Outcome(PARTLY if untested and verdict == REPRODUCED else verdict, "; ".join(ev), m)


@claim(
    "C13",
    section="6.3",
    text="GPC explicit improves with white-noise or composite identification disturbances.",
    figures=("fig16",),
    criterion="mean normalized response over speeds of the broadband IDs (white noise and the multi-sine) above "
    "every sine ID = reproduced, above the sine IDs' average = partly, else not; each labelled multi-sine variant "
    "(truncated fit at a stated data resolution, higher ARX order) is one reading of the multi-sine, judged "
    "with the white noise: every reading reproduced = reproduced, every one not = not reproduced, else partly; a "
    "refused broadband ID none of whose variants has a law caps the verdict at partly",
    study=ID_EXPLICIT,
    needs=("ID white noise", "ID sine 10 Hz"),
)
def c13(ctx: Context) -> Outcome:
    sel = pick(ctx.rows, ID_EXPLICIT)
    m = Margins()
    out = refused(sel)
    mean = {
        lab: float(np.nanmean(curve(sel, lab, "norm_response")[1]))
        for lab in labels(sel)
        if lab not in ("passive", *out)
    }
    tested, untested = _broadband(sel, out)
    sines = [v for k, v in mean.items() if k.startswith("ID sine")]
    best_sine, sine_mean = max(sines), float(np.mean(sines))
    multi = [k for k in tested if k.startswith(MULTISINE_LABEL)]
    others = [k for k in tested if k not in multi]
    readings = {k: others + [k] for k in multi} if multi else {"": others}
    per: dict[str, str] = {}
    for name, labs in readings.items():
        low = min(mean[k] for k in labs)
        per[name] = REPRODUCED if low > best_sine else PARTLY if low > sine_mean else NOT
        m.add(f"{name or 'broadband'}: lowest broadband - best sine mean response", low - best_sine, 0.0)
        if per[name] != REPRODUCED:
            m.add(f"{name or 'broadband'}: lowest broadband - sine average", low - sine_mean, 0.0)
    found = set(per.values())
    verdict = found.pop() if len(found) == 1 else PARTLY
    text = "mean normalized response: " + ", ".join(f"{k}{_fit_note(sel, k)} {_fmt(v)}" for k, v in mean.items())
    if len(readings) > 1:
        text += "; with the white noise, per reading of the multi-sine: " + ", ".join(
            f"{k[len(MULTISINE_LABEL) :].strip() or 'exact fit'} {v}" for k, v in per.items()
        )
    if out:
        text += f"; identification refused (data cannot support the model), left out: {', '.join(out)}"
    if untested:
        # No evidence about the refused disturbance: leaving it out must not raise the verdict.
        verdict = PARTLY if verdict == REPRODUCED else verdict
        text += f" (no tested variant of {', '.join(untested)}: capped at partly)"
    return Outcome(verdict, text, m)


@claim(
    "C14",
    section="6.3",
    text="Closed-loop re-identification at the operating speed makes GPC implicit outperform GPC "
    "explicit on a periodic disturbance.",
    figures=("fig17",),
    criterion="light vehicle, sine road: GPC implicit re-identified in closed loop, in real time, at t = "
    + ", ".join(f"{t:g}" for t in REIDENTIFY_AT_S)
    + " s (each identification's law taking over when it ends); each algorithm scored over the window from "
    f"{REIDENTIFY_SETTLE_S:g} s after the last switch to the end of the run (t >= {REIDENTIFY_SCORE_FROM_S:g} s: "
    "norm_response_window, the whole-run score beside it); normalized response above GPC explicit at >= {holds} "
    "of speeds = reproduced, >= {partly_holds} = partly; a run whose last switch leaves less than that before "
    "the window is not evaluable",
    study=REID,
    needs=("gpc-implicit re-identified", "gpc-explicit"),
)
def c14(ctx: Context) -> Outcome:
    sel = pick(ctx.rows, REID)
    m = Margins()
    s, re = curve(sel, "gpc-implicit re-identified", "norm_response_window")
    _, ex = curve(sel, "gpc-explicit", "norm_response_window")
    if not (np.isfinite(re).any() and np.isfinite(ex).any()):
        return Outcome(
            UNTESTED,
            "no windowed score (norm_response_window) in the rows: the study was run without its scoring window",
            m,
        )
    starts = {float(r["window_from_s"]) for r in sel if math.isfinite(float(r.get("window_from_s", math.nan)))}
    reid = [r for r in sel if r["label"] == "gpc-implicit re-identified"]
    switches = [float(r.get("last_switch_s", math.nan)) for r in reid]
    last = max((t for t in switches if math.isfinite(t)), default=math.nan)
    start = min(starts) if starts else math.nan
    if math.isfinite(last) and not last + REIDENTIFY_SETTLE_S <= start + 1e-9:
        return Outcome(
            UNTESTED,
            f"the last law switch at t = {_fmt(last)} s leaves less than {REIDENTIFY_SETTLE_S:g} s before the scoring "
            f"window (from {_fmt(start)} s)",
            m,
        )
    _, re_all = curve(sel, "gpc-implicit re-identified", "norm_response")
    _, ex_all = curve(sel, "gpc-explicit", "norm_response")
    frac = float(np.mean(re > ex))
    n_ids = sorted({int(float(r.get("reidentifications", 0) or 0)) for r in reid})
    when = (
        f"{'/'.join(map(str, n_ids))} closed-loop identifications, last switch at t = {_fmt(last)} s"
        if math.isfinite(last)
        else "no closed-loop switch (identified before the run)"
    )
    return Outcome(
        _fraction_verdict([frac], m),
        f"{when}; scored from t = {_fmt(start)} s: re-identified GPC implicit above GPC explicit at "
        f"{int(np.sum(re > ex))}/{len(s)} speeds, median responses {_fmt(med(re))} vs {_fmt(med(ex))} "
        f"(per speed {', '.join(f'{v:g} m/s {_fmt(a)}/{_fmt(b)}' for v, a, b in zip(s, re, ex))}); whole run: "
        f"above at {int(np.sum(re_all > ex_all))}/{len(s)}, medians {_fmt(med(re_all))} vs {_fmt(med(ex_all))}",
        m,
    )


@claim(
    "C15",
    section="6.4 / 7",
    text="Normalized by the actuator force, the control weights do not greatly affect an "
    "algorithm's performance: the weights lower the sensor objective at the rate they raise the actuator "
    "objective (where the laws control the system).",
    figures=("fig18", "fig19", "fig20", "fig21"),
    criterion=f"light vehicle, Perryman 3 stand-in, R in {', '.join(f'{r:g}' for r in WEIGHTS_R)}; every weight "
    "variant scored with the same "
    "fixed weights: the sensor objective (the algorithm's outputs and Q, no force term: response "
    "1 - J_sensor/J_open) and the actuator objective (force RMS over LQR R = 1); over speeds where every weight "
    "lowers the sensor objective, max/min across weights of the median sensor response per unit actuator "
    "<= {greatly} ('does not greatly affect'), per algorithm; an algorithm with no such speed cannot control the "
    "system and is left out, as the report says the statement 'is not valid when the control laws are unable to "
    "control the system' (all of the rest = reproduced, some = partly; none left: not evaluated)",
    study=WEIGHTS,
    needs=("lqr R=1",),
)
def c15(ctx: Context) -> Outcome:
    sel = pick(ctx.rows, WEIGHTS)
    ok, total, ev, m = 0, 0, [], Margins()
    for alg in ALGORITHMS:
        labs = [lab for lab in labels(sel) if lab.startswith(f"{alg} R=")]
        if not labs:
            continue
        sensor = np.array([curve(sel, lab, "norm_sensor_response")[1] for lab in labs])
        actuator = np.array([curve(sel, lab, "norm_actuator")[1] for lab in labs])
        valid = np.all(sensor > 0, axis=0)
        objectives = ", ".join(
            f"{lab.split()[-1]} sensor {_fmt(med(sr))} actuator {_fmt(med(ac))}"
            for lab, sr, ac in zip(labs, sensor, actuator)
        )
        if not valid.any():
            ev.append(
                f"{alg}: no speed where every weight lowers the sensor objective (cannot control the system: left "
                f"out); medians {objectives}"
            )
            continue
        total += 1
        meds = [med(sr[valid] / ac[valid]) for sr, ac in zip(sensor, actuator)]
        ratio = (max(meds) / min(meds)) if min(meds) > 0 else math.inf
        ok += int(ratio <= value("greatly"))
        m.add(f"{alg} max/min sensor response per actuator", ratio, value("greatly"), "greatly")
        ev.append(
            f"{alg}: every weight valid at {int(valid.sum())} speeds; median sensor response per actuator "
            + ", ".join(f"{lab.split()[-1]} {_fmt(x)}" for lab, x in zip(labs, meds))
            + f" (max/min {_fmt(ratio)}); medians {objectives}"
        )
    return Outcome(_count_verdict(ok, total), "; ".join(ev), m)


@claim(
    "C16",
    section="7",
    text="Knowledge of the disturbance clearly improves performance: LQR with preview and GPC explicit "
    "outperform the versions without disturbance knowledge.",
    figures=("fig05", "fig06", "fig07", "fig08", "fig12", "fig13"),
    criterion="median normalized response of the informed form above the uninformed one in >= {clearly} of the "
    "(vehicle, road, pair) cases ('clearly') = reproduced, >= {partly_holds} of them = partly",
    study=ALG,
    needs=ALGORITHMS,
)
def c16(ctx: Context) -> Outcome:
    ok, total, ev, m = 0, 0, [], Margins()
    for veh in ctx.vehicles:
        for road in ("sine", "curb", "perryman3"):
            sel = pick(ctx.rows, ALG, vehicle=veh, road=road)
            for base, informed in (("lqr", "lqr-preview"), ("gpc-implicit", "gpc-explicit")):
                mb, mi = med(curve(sel, base, "norm_response")[1]), med(curve(sel, informed, "norm_response")[1])
                total += 1
                ok += int(mi > mb)
                m.add(f"{veh} {road} {informed} - {base} median response", mi - mb, 0.0)
                ev.append(f"{veh} {road} {informed} {_fmt(mi)} vs {base} {_fmt(mb)}")
    frac = ok / total if total else math.nan
    return Outcome(_fraction_verdict([frac], Margins(), full="clearly"), f"{ok}/{total} pairs: " + "; ".join(ev), m)


@claim(
    "C17",
    section="7",
    text="Re-identified periodically, GPC implicit achieves the best performance of all the algorithms.",
    figures=("fig17",),
    criterion="normalized response of re-identified GPC implicit >= every other algorithm at >= {holds} of "
    "speeds = reproduced, >= {partly_holds} = partly",
    study=REID,
    needs=("gpc-implicit re-identified", "lqr", "lqr-preview", "gpc-explicit"),
)
def c17(ctx: Context) -> Outcome:
    sel = pick(ctx.rows, REID)
    m = Margins()
    s, re = curve(sel, "gpc-implicit re-identified", "norm_response")
    others = np.array(
        [
            curve(sel, lab, "norm_response")[1]
            for lab in labels(sel)
            if lab not in ("passive", "gpc-implicit re-identified")
        ]
    )
    best = re >= others.max(axis=0)
    return Outcome(
        _fraction_verdict([float(np.mean(best))], m),
        f"re-identified GPC implicit best of {len(others) + 1} algorithms at {int(best.sum())}/{len(s)} speeds",
        m,
    )


@claim(
    "C18",
    section="6.1",
    text="Tire height above the starting reference skews the objective for a step input (some states "
    "are poor choices for control).",
    figures=("fig-state-convention",),
    criterion="the skew itself: on the curb, the share of the open-loop objective that the tire-height offset "
    "makes, 1 - J_open(relative state) / J_open(absolute state) (the same passive run scored with the LQR "
    "objective on [z_s - z_u, zd_s, z_u - z_r, zd_u] and on [z_s, zd_s, z_u, zd_u]), median over speeds >= "
    "{skews} ('skews') on every vehicle = reproduced, on some = partly; second line, not scored: the ISO Wk RMS "
    "chassis acceleration of LQR designed on each state",
    study=STATE_CONV,
    needs=("lqr absolute", "lqr relative"),
)
def c18(ctx: Context) -> Outcome:
    ok, ev, m = 0, [], Margins()
    vehicles = list(dict.fromkeys(r["vehicle.name"] for r in pick(ctx.rows, STATE_CONV)))
    for veh in vehicles:
        sel = pick(ctx.rows, STATE_CONV, vehicle=veh)
        _, j_abs = curve(sel, "lqr absolute", "J_open")
        _, j_rel = curve(sel, "lqr relative", "J_open")
        share = med(1.0 - j_rel / j_abs)
        ok += int(share >= value("skews"))
        m.add(f"{veh} offset share of J_open", share, value("skews"), "skews")
        comfort = []
        for alg in ("lqr", "lqr-preview"):
            _, ab = curve(sel, f"{alg} absolute", "wk_rms_zdd_s_mps2")
            _, rl = curve(sel, f"{alg} relative", "wk_rms_zdd_s_mps2")
            if ab.size and rl.size:
                comfort.append(f"{alg} relative {_fmt(med(rl))} vs absolute {_fmt(med(ab))}")
        ev.append(
            f"{veh}: the tire-height offset makes {_fmt(share)} of J_open (median over speeds; J_open "
            f"absolute {_fmt(med(j_abs))}, relative {_fmt(med(j_rel))}); median Wk RMS " + ", ".join(comfort) + " m/s²"
        )
    return Outcome(_count_verdict(ok, len(vehicles)), "; ".join(ev), m)


# --- statements no claim above tests (issue 21, part 3) -----------------------------------


@claim(
    "C19",
    section="6.1",
    text='"Also, in the case of LQR with Preview Control, special note must be given to the fact that the '
    "actuator commands begin well ahead of the disturbance, thus reducing accelerations on the vehicle when "
    'encountering the step input, as shown in figure 11."',
    figures=("fig11", "fig07", "fig08"),
    criterion="curb, every vehicle: median over speeds of the peak chassis acceleration of LQR with preview at most "
    "1/{reducing} ('reducing') of the passive car's and of plain LQR's (the law without the early commands); "
    "below both on every vehicle = reproduced, below plain LQR on every vehicle or below the passive car on some = "
    "partly, else not",
    study=ALG,
    needs=("passive", "lqr", "lqr-preview"),
)
def c19(ctx: Context) -> Outcome:
    ev, m = [], Margins()
    below_passive, below_lqr = 0, 0
    at = 1.0 / value("reducing")
    for veh in ctx.vehicles:
        sel = pick(ctx.rows, ALG, vehicle=veh, road="curb")
        peak = {lab: med(curve(sel, lab, "peak_zdd_s_mps2")[1]) for lab in ("passive", "lqr", "lqr-preview")}
        for ref in ("passive", "lqr"):
            ratio = peak["lqr-preview"] / peak[ref]
            ok = ratio <= at
            below_passive += int(ok and ref == "passive")
            below_lqr += int(ok and ref == "lqr")
            m.add(f"{veh} peak acceleration lqr-preview / {ref}", ratio, at, "reducing", 1.0 / ratio)
        ev.append(
            f"{veh}: median peak chassis acceleration lqr-preview {_fmt(peak['lqr-preview'])} vs passive "
            f"{_fmt(peak['passive'])} and lqr {_fmt(peak['lqr'])} m/s²"
        )
    n = len(ctx.vehicles)
    if n == 0:
        return Outcome(UNTESTED, "no vehicle on the curb", m)
    verdict = (
        REPRODUCED if below_passive == n and below_lqr == n else PARTLY if below_lqr == n or below_passive > 0 else NOT
    )
    return Outcome(verdict, "; ".join(ev), m)


def _valid_band(s: np.ndarray, resp: np.ndarray) -> tuple[np.ndarray, float]:
    """Valid speeds and their geometric centre [m/s] (NaN when valid nowhere)."""
    valid = s[resp > 0]
    if not valid.size:
        return valid, math.nan
    # A single valid speed is its own centre (exactly: no log/exp round trip).
    return valid, float(valid[0]) if valid.size == 1 else float(np.exp(np.mean(np.log(valid))))


@claim(
    "C20",
    section="6.3",
    text='"Typically, a given system identification is valid over a small frequency range about the primary '
    'excitation frequency of the disturbance."',
    figures=("fig15", "fig16"),
    criterion="sine road, light vehicle, every sine identification of both GPC forms (sine road: 1 m/s = 1 Hz): the "
    "law is valid (normalized response > 0) at no more than {narrow} of the grid's speeds ('small frequency "
    "range': the reading of 'narrow') and the geometric centre of its valid speeds lies within a factor {about} "
    "('about') of the identification frequency; a law valid nowhere has no range and fails; the fraction of sine "
    "identifications that pass, per form: >= {holds} for both = reproduced, >= {partly_holds} on average or one "
    "form = partly",
    study=ID_IMPLICIT,
    needs=("ID sine 10 Hz",),
)
def c20(ctx: Context) -> Outcome:
    fracs, ev, m = [], [], Margins()
    narrow, about = value("narrow"), value("about")
    for study in (ID_IMPLICIT, ID_EXPLICIT):
        sel = pick(ctx.rows, study)
        sines = [lab for lab in labels(sel) if lab.startswith("ID sine") and lab not in refused(sel)]
        if not sines:
            continue
        passed, parts = 0, []
        for lab in sines:
            f_id = float(lab.removeprefix("ID sine").removesuffix("Hz"))  # the label names it: "ID sine 10 Hz"
            s, resp = curve(sel, lab, "norm_response")
            valid, centre = _valid_band(s, resp)
            share = valid.size / max(len(s), 1)
            off = max(centre / f_id, f_id / centre) if valid.size else math.inf
            ok = 0 < valid.size and share <= narrow and off <= about
            passed += int(ok)
            if valid.size:
                m.add(f"{study[-12:]} {lab} valid share", share, narrow, "narrow")
                m.add(f"{study[-12:]} {lab} centre / ID frequency (factor)", off, about, "about")
            parts.append(
                f"{lab} valid at {valid.size}/{len(s)} speeds"
                + (
                    f" ({_fmt(float(valid.min()))}-{_fmt(float(valid.max()))} m/s, centre {_fmt(centre)} Hz)"
                    if valid.size
                    else ""
                )
                + (" passes" if ok else " fails")
            )
        fracs.append(passed / len(sines))
        ev.append(f"{study.removeprefix('6.3-identification-')}: " + ", ".join(parts))
    if not fracs:
        return Outcome(UNTESTED, "no sine identification with a law", m)
    return Outcome(_fraction_verdict(fracs, m), "; ".join(ev), m)


@claim(
    "C21",
    section="7",
    text='"Though control laws based on GPC with Implicit Disturbance were valid over a very narrow speed range; '
    'the system can be re-identified periodically to achieve the best performance of all of the algorithms."',
    figures=("fig05", "fig06", "fig07", "fig08", "fig12", "fig13"),
    criterion="GPC implicit of the section 6.1 study (the tables' 10 Hz sine identification), every (vehicle, road): "
    "valid (normalized response > 0) at no more than {very_narrow} of the grid's speeds ('very narrow'); "
    "reproduced if that holds in >= {holds} of the cases and the law is valid at some speed somewhere (a range, "
    "not none), partly if in >= {partly_holds} of them, else not (the re-identification half is C17's)",
    study=ALG,
    needs=("gpc-implicit",),
)
def c21(ctx: Context) -> Outcome:
    ev, m = [], Margins()
    narrow = value("very-narrow")
    ok, total, anywhere = 0, 0, 0
    for veh in ctx.vehicles:
        for road in ("sine", "curb", "perryman3"):
            s, resp = curve(pick(ctx.rows, ALG, vehicle=veh, road=road), "gpc-implicit", "norm_response")
            if not s.size:
                continue
            n_valid = int(np.sum(resp > 0))
            share = n_valid / len(s)
            total += 1
            ok += int(share <= narrow)
            anywhere += int(n_valid > 0)
            m.add(f"{veh} {road} valid share", share, narrow, "very-narrow")
            ev.append(f"{veh} {road} valid at {n_valid}/{len(s)}")
    if total == 0:
        return Outcome(UNTESTED, "no GPC implicit runs", m)
    frac = ok / total
    verdict = _fraction_verdict([frac], Margins())
    if verdict == REPRODUCED and not anywhere:
        verdict = PARTLY  # valid nowhere is no range at all
    return Outcome(
        verdict,
        f"{ok}/{total} cases within {narrow:g} of the grid"
        + ("" if anywhere else " (valid at no speed anywhere)")
        + ": "
        + ", ".join(ev),
        m,
    )


def _printed(x: str) -> tuple[float, float]:
    """A number as the report prints it and one unit of its last digit."""
    decimals = len(x.split(".")[1]) if "." in x else 0
    return float(x), 10.0 ** (-decimals)


# Tables 1-2's rows this claim reads, as printed: the modes and the light car's damping note.
TABLE_MODES_TEXT = {"light": ("1.237", "12.15"), "heavy": ("1.055", "10.95")}
TABLE_DAMPING_TEXT = {"light": "0.17"}


@claim(
    "C22",
    section="3 (tables 1-2)",
    text='Table 1: "1 st mode 1.237 Hz chassis natural frequency", "2 nd mode 12.15 Hz tire natural frequency", '
    '"*stiffness and damping chosen to provide damping ratio of 0.17"; table 2: "1 st mode 1.055 Hz chassis '
    'natural frequency", "2 nd mode 10.95 Hz tire natural frequency"',
    figures=("table01", "table02"),
    criterion="each model's damped natural frequencies (|Im lambda| / 2 pi of the passive 2-DOF state matrix) and, "
    "for the light car, the suspension's damping ratio c_s / (2 sqrt(k_s m_s)) (m_s the quarter car's sprung "
    "mass: the footnote's construction) against the tables: within "
    "{as_given} of a unit of the printed last digit ('as given') for every number = reproduced, within {close} "
    "relative ('close') for every number = partly, else not",
    study=ALG,
    needs=("passive",),
)
def c22(ctx: Context) -> Outcome:
    ev, m = [], Margins()
    as_given, close = value("as-given"), value("close")
    exact, near, total = 0, 0, 0
    for veh in ctx.vehicles:
        row = next((r for r in pick(ctx.rows, ALG, vehicle=veh) if r["label"] == "passive"), None)
        if row is None or veh not in ctx.modes or veh not in TABLE_MODES_TEXT:
            ev.append(f"{veh}: no table row (not evaluated)")
            continue
        pairs = [
            (f"{veh} {name} [Hz]", model, text)
            for name, model, text in zip(("body mode", "wheel-hop mode"), ctx.modes[veh], TABLE_MODES_TEXT[veh])
        ]
        params = [
            float(row.get(k, math.nan)) for k in ("vehicle.c_s_Nspm", "vehicle.k_s_Npm", "vehicle.sprung_mass_kg")
        ]
        if veh in TABLE_DAMPING_TEXT and all(math.isfinite(x) for x in params):
            c_s, k_s, m_s = params
            pairs.append((f"{veh} damping ratio", c_s / (2.0 * math.sqrt(k_s * m_s)), TABLE_DAMPING_TEXT[veh]))
        for name, model, text in pairs:
            table, unit = _printed(text)
            digits = abs(model - table) / unit
            rel = abs(model - table) / abs(table)
            total += 1
            exact += int(digits <= as_given)
            near += int(rel <= close)
            m.add(f"{name} off by (last-digit units)", digits, as_given, "as-given")
            if digits > as_given:
                m.add(f"{name} relative distance", rel, close, "close")
            ev.append(f"{name}: model {model:.4g} vs table {text} ({digits:.2g} units of the last digit)")
    if total == 0:
        return Outcome(UNTESTED, "no vehicle with a table row", m)
    verdict = REPRODUCED if exact == total else PARTLY if near == total else NOT
    return Outcome(verdict, "; ".join(ev), m)


@claim(
    "C23",
    section="6.1",
    text='"GPC with Implicit Disturbance performs much worse than the open loop case as shown in figure 9. This is '
    "caused by the fact that the measured value for tire height has a non-zero offset relative to the starting "
    'reference height."',
    figures=("fig-gpc-tire-sensor",),
    criterion="the cause, tested: on the curb, GPC implicit sensing the tire deflection z_u - z_r (no offset from "
    "the start height) instead of the tire height z_u, identified and scored alike (its objective's second output "
    "is the deflection); median normalized response over speeds no longer 'much' worse than open loop "
    "(>= 1 - {much}) and above the tire-height law's on every vehicle = reproduced (the offset was the cause); "
    "above the tire-height law's on every vehicle but still much worse, or on some vehicle = partly; else not",
    study=TIRE_SENSOR,
    needs=("gpc-implicit", "gpc-implicit tire deflection"),
)
def c23(ctx: Context) -> Outcome:
    ev, m = [], Margins()
    much = 1.0 - value("much")
    vehicles = list(dict.fromkeys(r["vehicle.name"] for r in pick(ctx.rows, TIRE_SENSOR)))
    gone, better = 0, 0
    for veh in vehicles:
        sel = pick(ctx.rows, TIRE_SENSOR, vehicle=veh)
        height = med(curve(sel, "gpc-implicit", "norm_response")[1])
        defl = med(curve(sel, "gpc-implicit tire deflection", "norm_response")[1])
        gone += int(defl >= much)
        better += int(defl > height)
        m.add(f"{veh} deflection-sensing median response", defl, much, "much", 1.0 - defl)
        m.add(f"{veh} deflection - height median response", defl - height, 0.0)
        ev.append(f"{veh}: median normalized response sensing deflection {_fmt(defl)} vs tire height {_fmt(height)}")
    n = len(vehicles)
    if n == 0:
        return Outcome(UNTESTED, "no vehicle in the tire-sensor study", m)
    verdict = REPRODUCED if gone == n and better == n else PARTLY if better > 0 else NOT
    return Outcome(verdict, "; ".join(ev), m)


# The contact tires of the tire-curb study, as its rows label them ("passive contact").
CONTACT_LABELS = tuple(f"passive {t}" for t in TIRE_CURB_TIRES if t != "ideal")


@claim(
    "C24",
    section="5.2",
    text='"Note that the input was modeled as a step input to the tire. It does not accurately take the geometry '
    'of a physical tire rolling over curb into account, which would effectively low-pass filter the curb input."',
    figures=("fig-tire-curb",),
    criterion="the curb input the car receives, the equivalent road z_eff = z_u + (F_t - F_static) / k_u (the road "
    "that gives the same tire load through the idealized tire spring), against the step, passive car, over the "
    "rise window: gain G(f) = |DFT(diff z_eff)| / |DFT(diff z_step)|; a run 'effectively' low-pass filters the curb "
    "if |G(0) - 1| <= {effectively}, G falls below -3 dB at a corner f_c below the control rate's Nyquist "
    "frequency, G never exceeds 1 + {effectively} below f_c, and from 2 f_c (an octave above) to the Nyquist "
    "frequency G never exceeds -3 dB by more than a factor 1 + {effectively} (an empty octave band: not shown to "
    "roll off); reproduced if every "
    "(vehicle, speed, contact tire) run does, partly if some do, else not; the corner is compared with the rigid "
    "wheel's geometry (its rise L = sqrt(2 R h - h^2) takes L / v) as f_c L / v",
    study=TIRE_CURB,
    needs=("passive ideal", *CONTACT_LABELS),
)
def c24(ctx: Context) -> Outcome:
    ev, m = [], Margins()
    tol = value("effectively")
    ripple = CORNER_GAIN * (1.0 + tol)
    rows = pick(ctx.rows, TIRE_CURB)
    vehicles = list(dict.fromkeys(r["vehicle.name"] for r in rows))
    ok = total = 0
    for veh in vehicles:
        sel = pick(rows, TIRE_CURB, vehicle=veh)
        ideal = {float(r["speed_mps"]): r for r in sel if r["label"] == "passive ideal"}
        for lab in CONTACT_LABELS:
            cases = []
            for r in sorted((r for r in sel if r["label"] == lab), key=lambda r: float(r["speed_mps"])):
                v = float(r["speed_mps"])
                g0 = float(r.get("curb_input_gain0", math.nan))
                fc = float(r.get("curb_input_corner_Hz", math.nan))
                top = float(r.get("curb_input_max_above_octave", math.nan))
                bottom = float(r.get("curb_input_max_below_corner", math.nan))
                nyq = float(r.get("curb_input_nyquist_Hz", math.nan))
                length = float(r.get("curb_rise_length_m", math.nan))
                if not math.isfinite(g0):
                    continue  # a run that diverged or failed: no input to judge
                total += 1
                passes = (
                    abs(g0 - 1.0) <= tol and bottom <= 1.0 + tol and math.isfinite(fc) and fc < nyq and top <= ripple
                )
                ok += int(passes)
                m.add(f"{veh} {lab} {v:g} m/s |G(0) - 1|", abs(g0 - 1.0), tol, "effectively")
                m.add(
                    f"{veh} {lab} {v:g} m/s largest gain below the corner", bottom, 1.0 + tol, "effectively", bottom - 1
                )
                if math.isfinite(top):
                    m.add(
                        f"{veh} {lab} {v:g} m/s gain an octave above the corner",
                        top,
                        ripple,
                        "effectively",
                        top / CORNER_GAIN - 1,
                    )
                cases.append(
                    f"{v:g} m/s corner {_fmt(fc)} Hz (f_c L/v {_fmt(fc * length / v)}), max gain below it "
                    f"{_fmt(bottom)}, an octave above it {_fmt(top)}{'' if passes else ' (not low-pass)'}"
                )
            peaks = []
            for r in sel:
                base = ideal.get(float(r["speed_mps"]))
                if r["label"] == lab and base is not None:
                    acc = float(r.get("curb_rise_peak_zdd_s_mps2", math.nan))
                    force = float(r.get("curb_rise_peak_tire_force_N", math.nan))
                    acc0 = float(base.get("curb_rise_peak_zdd_s_mps2", math.nan))
                    force0 = float(base.get("curb_rise_peak_tire_force_N", math.nan))
                    peaks.append(f"{float(r['speed_mps']):g} m/s {_fmt(acc / acc0)} / {_fmt(force / force0)}")
            ev.append(f"{veh} {lab}: " + "; ".join(cases))
            ev.append(f"{veh} {lab} / ideal, peak chassis acceleration / tire load at the rise: " + "; ".join(peaks))
    if total == 0:
        return Outcome(UNTESTED, "no contact-tire run on the curb", m)
    ev.insert(0, f"low-pass in {ok} of {total} (vehicle, speed, contact tire) runs")
    return Outcome(_count_verdict(ok, total), "; ".join(ev), m)
