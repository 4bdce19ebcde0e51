"""``signhunter run`` over several yearly surveys of the same roads (a ``synth --years`` folder).

A folder holding two or more year folders (``OUT/2012/seg_000``, ``OUT/2013/seg_000``, ...:
:func:`survey_years`) is a multi-year survey. :func:`run_years` runs every year as the one-year
run does (:func:`signhunter.pipeline.run_pipeline`, into ``RUN_DIR/<year>/``), then pairs each
year with the one before it (:func:`signhunter.changes.stage.detect_changes`)::

    RUN_DIR/2012/   detections, tracks, signs (+ metrics, matches, report with truth)
    RUN_DIR/2013/   the same, and changes.parquet: the changes from 2012 to 2013
                    (+ changes.json, its scores, where OUT/truth/signs.parquet is there)

and rebuilds that year's report (where it has one) so its map shows the changes.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from signhunter.changes.config import ChangesConfig
from signhunter.errors import InputError

_YEAR = re.compile(r"^\d{4}$")
CHANGES_FILE = "changes.parquet"
SCORES_FILE = "changes.json"


def survey_years(paths: Sequence[str | Path]) -> list[tuple[int, Path]] | None:
    """``[(year, folder), ...]`` in year order when ``paths`` is one folder holding two or
    more year folders (four-digit names); None otherwise (a one-year survey, run as before)."""
    if len(paths) != 1 or not Path(paths[0]).is_dir():
        return None
    root = Path(paths[0])
    years = sorted((int(p.name), p) for p in root.iterdir() if p.is_dir() and _YEAR.match(p.name))
    return years if len(years) >= 2 else None


def check_years(years: list[tuple[int, Path]]) -> None:
    """Refuse, before any work, a year folder that holds no segment or no frame."""
    from signhunter.io.segments import find_segments, read_survey

    for year, folder in years:
        try:
            sources = find_segments([folder])
        except InputError as err:
            raise InputError(
                f"the {year} survey holds no segment ({err.message})", folder
            ) from None
        if not len(read_survey(sources).frames):
            raise InputError(f"the {year} survey holds no frame", folder)


@dataclass
class YearsSummary:
    """Each year's run summary and each year pair's changes (and scores, with truth)."""

    run_dir: Path
    runs: dict[int, object] = field(default_factory=dict)  # year -> RunSummary
    changes: dict[tuple[int, int], object] = field(default_factory=dict)  # -> ChangesSummary
    scores: dict[tuple[int, int], dict] = field(default_factory=dict)
    files: list[str] = field(default_factory=list)


def run_years(
    years: list[tuple[int, Path]],
    run_dir: str | Path,
    config=None,
    changes_config: ChangesConfig | None = None,
    progress=None,
    truth: str | Path | None = None,
) -> YearsSummary:
    """Run every year into ``run_dir/<year>/`` and write the changes of each consecutive pair
    (module docstring). ``truth``: the world's ``truth/signs.parquet`` to score the changes
    against (default: ``<root>/truth/signs.parquet`` where it exists); ``progress`` as
    :func:`~signhunter.pipeline.run_pipeline`'s, its stage names prefixed by the year."""
    from signhunter.changes.coverage import surveys_in
    from signhunter.changes.scoring import score_changes
    from signhunter.changes.stage import detect_changes
    from signhunter.changes.truth import ViewGeometry, read_truth_poses, read_truth_signs
    from signhunter.evaluate.metrics import metrics_json
    from signhunter.pipeline import RunConfig, run_pipeline
    from signhunter.tables import atomic_write_text, read_table

    config = config or RunConfig()
    changes_config = changes_config or ChangesConfig()
    run_dir = Path(run_dir)
    check_years(years)
    if truth is None:
        candidate = years[0][1].parent / "truth" / "signs.parquet"
        truth = candidate if candidate.is_file() else None
    truth_signs = read_truth_signs(truth) if truth is not None else None  # bad truth: first
    poses = read_truth_poses(truth) if truth is not None else None
    geometry = ViewGeometry.of_world(truth) if truth is not None else None
    report = progress or (lambda stage, done, total, info: None)
    summary = YearsSummary(run_dir=run_dir)
    for year, folder in years:

        def step(stage, done, total, info, _y=year):
            report(f"{_y} {stage}", done, total, info)

        summary.runs[year] = run_pipeline([folder], run_dir / str(year), config, progress=step)
        summary.files += summary.runs[year].files
    for (y0, _), (y1, _) in zip(years, years[1:], strict=False):
        old_path = run_dir / str(y0) / "signs.parquet"
        new_path = run_dir / str(y1) / "signs.parquet"
        result = detect_changes(
            read_table(old_path, "signs"),
            read_table(new_path, "signs"),
            changes_config,
            old_source=str(old_path),
            new_source=str(new_path),
            **surveys_in(run_dir / str(y0), run_dir / str(y1)),
        )
        result.summary.old_year, result.summary.new_year = y0, y1
        result.metadata.update(old_year=y0, new_year=y1)
        summary.changes[(y0, y1)] = result.summary
        summary.files.append(result.write(run_dir / str(y1) / CHANGES_FILE))
        if truth_signs is not None:
            scores = score_changes(
                result.table, truth_signs, y0, y1, config.evaluate.radius_m, poses, geometry
            )
            scores["truth"] = str(truth)
            summary.scores[(y0, y1)] = scores
            atomic_write_text(run_dir / str(y1) / SCORES_FILE, metrics_json(scores))
            summary.files.append(str(run_dir / str(y1) / SCORES_FILE))
        _rebuild_report(run_dir / str(y1), config)
    return summary


def _rebuild_report(year_dir: Path, config) -> None:
    """Build the year's report again, now that its folder holds the changes (only where the run
    wrote one: a run without truth has none)."""
    page = year_dir / "report.html"
    if not page.is_file():
        return
    from signhunter.report.data import load_run
    from signhunter.report.html import build_report
    from signhunter.tables import atomic_write_text

    atomic_write_text(page, build_report(load_run(year_dir, config.report), config.report))
