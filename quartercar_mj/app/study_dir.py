"""A study's output folder (``sweep``, ``reproduce``): what is checked before anything in it changes."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

from ..studies.execute import StudyOutcome
from ..studies.grid import Study


def check_study_inputs(studies: Sequence[Study]) -> None:
    """Read every input file the studies name (road CSVs) once, before the output folder is touched.

    Raises
    ------
    InputError
        A missing, unreadable, oversized or malformed input file.
    """
    for study in studies:
        for road in study.roads:
            if road.kind == "csv":
                road.build(study.seed)


def studies_key(studies: Sequence[Study]) -> str:
    """The key of the studies' result (a hash of their definitions and of the road CSVs
    they name), recorded in the folder's marker: another study is not resumed into it silently."""
    import dataclasses

    from ..integrity import sha256_of
    from ..spec import digest

    inputs = sorted(
        {str(r.csv_path): sha256_of(r.csv_path) for s in studies for r in s.roads if r.kind == "csv"}.items()
    )
    plain = [dataclasses.asdict(s) for s in studies]
    for p in plain:
        if p["tires"] == ("ideal",):  # the tires came later: a study on the idealized tire keeps its key
            del p["tires"]
    return digest(plain, inputs)


def remove_stale(out: Path, names: Iterable[str]) -> None:
    """Delete a study folder's artifacts of an earlier run (they are rewritten at the end).

    Called only after every input and the results store have been validated.
    """
    for name in names:
        (out / name).unlink(missing_ok=True)


def stale_figures(out: Path) -> list[str]:
    """The earlier figures (``figures/NAME.png``) a study folder's manifest or marker lists
    and that are still there: they stay the folder's own (:func:`~quartercar_mj.atomic.write_marker`'s
    ``files``) once the manifest is deleted, until the new figures replace them."""
    from ..atomic import listed_outputs

    return sorted(f for f in listed_outputs(out) if f.startswith("figures/") and (out / f).is_file())


def report_outcome(outcomes: Iterable[StudyOutcome]) -> int:
    """Print the study's done / failed / skipped counts; exit status 1 if a case failed."""
    status = 0
    for outcome in outcomes:
        print(outcome.summary())
        for case in outcome.failed:
            print(f"  FAILED {case}")
        status = max(status, 1 if outcome.runs_failed else 0)
    return status
