"""The report's vague words, each with the one numeric reading every claim that uses it applies.

The claims of :mod:`quartercar_mj.reproduction.claims` read their thresholds from
:data:`WORDS` when they are evaluated, never from a number of their own: a word means
the same in every claim, and changing an entry moves every claim that uses it. Each
entry gives its rationale; the values were fixed from the text and the measurement's
resolution, never from the verdicts they give.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Unit = Literal["factor", "fraction", "J_open", "s", "Hz", "ticks", "digits"]


@dataclass(frozen=True)
class Word:
    """One vague word of the report and its numeric reading.

    Attributes
    ----------
    key : str
        Name the claims' criteria use (``{much}`` in a criterion's text).
    words : str
        The report's words.
    value : float
        The reading, in ``unit``.
    unit : {"factor", "fraction", "J_open", "s", "Hz", "ticks", "digits"}
        ``factor``: a ratio of two positive quantities; ``fraction``: of the claim's cases
        (speeds, pairs); ``J_open``: in units of the open-loop objective (normalized
        response); ``s``, ``Hz``, ``ticks``: as named; ``digits``: units of a printed number's last digit.
    reading : str
        What the value means, in words.
    rationale : str
        Why this value.
    """

    key: str
    words: str
    value: float
    unit: Unit
    reading: str
    rationale: str


WORDS: dict[str, Word] = {
    w.key: w
    for w in (
        Word(
            "much",
            '"much worse than the open loop case" (6.1, curb), "a much lower settling time" (6.1)',
            1.5,
            "factor",
            "one quantity at least this factor from the other: J >= 1.5 J_open, settling time <= passive / 1.5",
            "a 50 % change is what a figure plotted on the report's scale shows as a large gap; the same factor "
            "for both sentences on the curb, where the project first read 'much lower' as 'less than half' and "
            "'much worse' as 1.5 x",
        ),
        Word(
            "greatly",
            '"does not greatly affect the performance" (6.4)',
            1.5,
            "factor",
            "max/min across the weights of the normalized performance at most this factor",
            "the same reading as 'much' (a factor 1.5), of which 'greatly' is the synonym",
        ),
        Word(
            "similar",
            '"the Normalized Effectiveness appears similar for these three algorithms" (6.1)',
            1.5,
            "factor",
            "max/min of the compared values at most this factor",
            "values within the factor the report calls 'much' of each other are not 'much' apart",
        ),
        Word(
            "near",
            '"near vehicle resonance" (6.1)',
            1.5,
            "factor",
            "a frequency within this factor of the body mode (sine road: 1 m/s = 1 Hz)",
            "the half-power band of the light car's body mode (damping ratio about 0.3) spans about x/÷ 1.4; "
            "1.5 takes the next grid speed",
        ),
        Word(
            "well-ahead",
            '"the actuator commands begin well ahead of the disturbance" (6.1)',
            0.05,
            "s",
            "the command's onset at least this long before the tire reaches the step",
            "5 control ticks of 0.01 s: a lead no filter delay or single-tick offset explains",
        ),
        Word(
            "not-major",
            '"vehicle speed is not a major factor in the algorithm performance" (6.1)',
            0.25,
            "J_open",
            "P10-P90 range of the normalized response over speeds at most this",
            "a quarter of the open-loop objective is less than the gaps between algorithms the figures show",
        ),
        Word(
            "relatively-flat",
            '"the objective function for GPC with Explicit Disturbance is relatively flat over the entire '
            'frequency range" (6.1)',
            1.0,
            "factor",
            "GPC explicit's max/min of J over speeds at most this factor times the flattest other algorithm's "
            "('relatively': compared with the other algorithms)",
            "'relatively' compares with the other three algorithms of the same figure: flatter than each of them",
        ),
        Word(
            "very-few",
            '"Very few preview points are required to achieve large reductions" (6.2)',
            10.0,
            "ticks",
            "most of the gain (see 'most') reached by a horizon of at most this many preview points",
            "10 points is a tenth of the 100 the report's figure 14 spans and half the tables' 20",
        ),
        Word(
            "large-reduction",
            '"large reductions in the objective function" (6.2)',
            0.05,
            "J_open",
            "gain of the mean normalized response from N = 0 to the longest horizon at least this",
            "5 % of the open-loop objective, well above the run-to-run resolution (bit-identical runs) and "
            "the grid's scatter",
        ),
        Word(
            "most",
            "the share of the gain 'very few' points must give (6.2)",
            0.8,
            "fraction",
            "at least this fraction of the total gain",
            "four fifths: the remaining fifth is what 'do not improve' may still add",
        ),
        Word(
            "no-improvement",
            '"large numbers of preview points do not improve the performance" (6.2)',
            0.1,
            "fraction",
            "gain beyond 20 points at most this fraction of the total gain (plus 0.02 J_open of grid scatter)",
            "a tenth of the gain is below what the report's figure resolves",
        ),
        Word(
            "range-20Hz",
            '"control laws that are valid over a range of 20 Hz" (6.3)',
            20.0,
            "Hz",
            "span of each sine identification's valid speeds (sine road: Hz), read within 'about' of it",
            "the report's number",
        ),
        Word(
            "about",
            "the tolerance on a number the report gives in round figures ('a range of 20 Hz')",
            2.0,
            "factor",
            "a measured value within this factor of the report's number",
            "a round number read to its leading digit; the log speed grid steps by x1.4 (full) to x4 (quick), so "
            "a span is measured no closer than one step",
        ),
        Word(
            "skews",
            '"tire height above the starting reference point skews the objective function for a step input" (6.1)',
            0.5,
            "fraction",
            "the tire-height offset accounts for at least this share of the open-loop objective on the curb "
            "(the absolute state's J_open less the relative state's, over the absolute state's)",
            "a term that makes up most of the objective decides what its optimum does",
        ),
        Word(
            "reducing",
            '"the actuator commands begin well ahead of the disturbance, thus reducing accelerations on the '
            'vehicle when encountering the step input" (6.1)',
            1.0,
            "factor",
            "the peak chassis acceleration at the step at most 1/this of the car it is compared with (1: any "
            "reduction)",
            "the report names no size: any reduction is a reduction; the peak is the acceleration 'when "
            "encountering the step'",
        ),
        Word(
            "narrow",
            '"a given system identification is valid over a small frequency range about the primary excitation '
            'frequency of the disturbance" (6.3)',
            0.5,
            "fraction",
            "a law is valid at no more than this fraction of the speeds of its grid (log-spaced over 0.25-40 m/s; "
            "sine road: Hz)",
            "half the tested range: a law valid over most of it is valid broadly, not over a small range",
        ),
        Word(
            "very-narrow",
            '"control laws based on GPC with Implicit Disturbance were valid over a very narrow speed range" (7)',
            0.25,
            "fraction",
            "valid at no more than this fraction of the grid's speeds (a quarter of 0.25-40 m/s in log: a factor "
            "of about 3.6 in speed)",
            "half of 'narrow': 'very' narrows it by the step the report's own words take",
        ),
        Word(
            "as-given",
            "a number the report prints to a stated number of digits (tables 1-2: 1.237 Hz, 12.15 Hz, 0.17)",
            0.5,
            "digits",
            "the model's value within this many units of the table value's last printed digit (0.5: the same "
            "number when rounded as the table rounds it)",
            "a printed number stands for every value that rounds to it",
        ),
        Word(
            "close",
            "a number of the report that the model does not give to its printed digits",
            0.01,
            "fraction",
            "the model's value within this relative distance of the table's: partly",
            "1 %: below what any figure of the report resolves, above a rounding of the table's parameters",
        ),
        Word(
            "effectively",
            '"which would effectively low-pass filter the curb input" (5.2)',
            0.1,
            "fraction",
            "the tire's input acts as a low-pass filter of the step: its gain over the step at zero frequency "
            "within this fraction of 1 and below its -3 dB corner never above 1 by more than it, and from an "
            "octave above the corner on never back above -3 dB by more than this fraction (0.8 dB)",
            "a filter that passes the step's level and whose gain an octave above the corner stays under its "
            "-3 dB line (a first-order filter is at -7 dB there) to within 0.8 dB, what a Bode plot read by eye "
            "does not tell apart, is a low-pass",
        ),
        Word(
            "holds",
            "a claim over many cases (speeds, pairs): it holds",
            0.7,
            "fraction",
            "the claim's comparison holds in at least this fraction of its cases: reproduced",
            "the report's curves are read by eye; 7 in 10 allows a few grid points against it",
        ),
        Word(
            "partly-holds",
            "a claim over many cases: it holds in part",
            0.4,
            "fraction",
            "at least this fraction of its cases (on average): partly",
            "below 'holds' but not the exception",
        ),
        Word(
            "clearly",
            '"Knowledge of the disturbance clearly shows an improvement" (7)',
            0.99,
            "fraction",
            "in every (vehicle, road, pair) case: reproduced (at least 0.6 of them: partly)",
            "'clearly' admits no exception",
        ),
    )
}


def value(key: str) -> float:
    """The reading of word ``key`` (looked up when a claim is evaluated)."""
    return WORDS[key].value


def values() -> dict[str, float]:
    """Every word's reading by key, with ``-`` in keys as ``_`` (for ``str.format_map``)."""
    return {k.replace("-", "_"): w.value for k, w in WORDS.items()}


def fill(text: str) -> str:
    """``text`` with every ``{key}`` (``-`` as ``_``) replaced by the word's current reading."""
    return text.format_map({k: f"{v:g}" for k, v in values().items()})


__all__ = ["Word", "WORDS", "value", "values", "fill"]
