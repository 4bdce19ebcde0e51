"""The whole run: detect, track, condense and, where the data carries truth, evaluate and report.

:func:`run_pipeline` calls the same library function of each stage that its command calls, with
the same configurations, and writes the same files into one run folder:

```
RUN_DIR/cameras.parquet  detections.parquet  tracks.parquet  signs.parquet   always
RUN_DIR/sightings.parquet                        unless sightings_threshold is None
RUN_DIR/metrics.json  matches.parquet  report.html                           with truth
```

so ``signhunter run`` and the shell pipeline
``signhunter detect | signhunter track | signhunter condense | signhunter evaluate`` give the same
metrics. Detection resumes from its parts folder inside RUN_DIR when a run is interrupted.
``cameras.parquet`` is the survey's camera path, one row per frame (a ``frames`` table): where
the survey looked, which ``changes`` needs to tell a removed sign from one never passed
(docs/changes.md, "Coverage"); the detections alone know only the frames where something was
detected. ``sightings.parquet`` is every box down to ``sightings_threshold`` (0.1) from the same
detection pass (:mod:`signhunter.detect.sightings`): what ``changes`` asks before it calls a sign
of another survey removed or added (docs/changes.md, "Seen again").
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from signhunter.condense.config import CondenseConfig
from signhunter.detect.config import DEFAULT_SIGHTINGS_THRESHOLD, DetectConfig
from signhunter.engines import EngineConfig
from signhunter.evaluate.config import EvaluateConfig
from signhunter.report.config import ReportConfig
from signhunter.track.config import TrackConfig

if TYPE_CHECKING:
    from signhunter.condense.stage import CondenseSummary

# progress(stage, done, total, info): one display for the whole run
Progress = Callable[[str, int, int, str], None]


@dataclass(frozen=True)
class RunConfig:
    """Every stage's configuration; each default is its stage's own."""

    detect: DetectConfig = field(default_factory=DetectConfig)
    track: TrackConfig = field(default_factory=TrackConfig)
    condense: CondenseConfig = field(default_factory=CondenseConfig)
    evaluate: EvaluateConfig = field(default_factory=EvaluateConfig)
    report: ReportConfig = field(default_factory=ReportConfig)
    detector_dir: str | None = None  # None: the shipped detector
    engine: EngineConfig = field(default_factory=EngineConfig)  # where the stages run
    # every box down to this is kept in sightings.parquet (None: no sightings table)
    sightings_threshold: float | None = DEFAULT_SIGHTINGS_THRESHOLD


@dataclass
class RunSummary:
    """What a run did, for the closing summary."""

    run_dir: Path
    segments: int = 0
    frames: int = 0
    detections: int = 0
    sightings: int = 0  # boxes down to the sightings threshold (0: none written)
    tracks: int = 0
    signs: int = 0
    skipped_images: list[tuple[str, str]] = field(default_factory=list)
    problems: int = 0
    metrics: dict | None = None
    seconds: dict[str, float] = field(default_factory=dict)
    files: list[str] = field(default_factory=list)
    removed: list[str] = field(default_factory=list)  # an earlier run's files this one replaced
    condense: CondenseSummary | None = None  # what condense dropped, the cues it could not read


# what a run writes only where the data carries truth; an earlier run's are removed otherwise
TRUTH_FILES = ("metrics.json", "matches.parquet", "report.html")


def run_pipeline(
    paths: Sequence[str | Path],
    run_dir: str | Path,
    config: RunConfig | None = None,
    progress: Progress | None = None,
) -> RunSummary:
    """Run every stage on the segments under ``paths`` and write the run folder ``run_dir``
    (one run at a time: a second one into the same folder is refused, :mod:`signhunter.locks`)."""
    from signhunter.errors import output_error
    from signhunter.locks import output_lock
    from signhunter.tables import check_output

    run_dir = Path(run_dir)
    check_output(run_dir, folder=True)  # a file, or a folder not ours to write: before any work
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise output_error(err, run_dir) from None
    from signhunter.engines import make_engine

    config = config or RunConfig()
    with output_lock(run_dir), make_engine(config.engine).session():
        return _run(paths, run_dir, config, progress)


def _run(paths, run_dir: Path, config: RunConfig, progress: Progress | None) -> RunSummary:
    from signhunter.changes.coverage import CAMERAS_FILE
    from signhunter.detect.parts import remove_work_dir
    from signhunter.detect.sightings import (
        SIGHTINGS_FILE,
        detect_config_for_sightings,
        split_sightings,
    )
    from signhunter.detect.weights import model_info
    from signhunter.engines import make_engine
    from signhunter.errors import InputError
    from signhunter.evaluate.inventory import truth_inventory_of
    from signhunter.evaluate.metrics import metrics_json
    from signhunter.evaluate.stage import evaluate
    from signhunter.io.segments import find_segments, read_survey, refuse_box_only
    from signhunter.report.data import load_run
    from signhunter.report.html import build_report
    from signhunter.schema import FRAMES
    from signhunter.tables import atomic_write_text, write_table

    report = progress or (lambda stage, done, total, info: None)
    summary = RunSummary(run_dir=run_dir)
    clock = time.perf_counter

    # --- read: segments, frames and (when present) the annotated truth
    sources = find_segments(paths)
    refuse_box_only(  # before any work: track and condense need camera positions
        sources,
        ", and run maps signs from geotagged frames: detect --boxes-only finds boxes without them",
    )
    model_info(config.detector_dir)  # a bad model folder fails before any work
    detect_config = config.detect
    if config.sightings_threshold is not None:  # a bad threshold, too: one pass at the lower
        detect_config = detect_config_for_sightings(config.detect, config.sightings_threshold)
    runner = make_engine(config.engine)  # local, or a Ray cluster (signhunter.engines)
    survey = read_survey(sources)
    summary.segments, summary.frames = len(survey.segments), len(survey.frames)
    summary.problems = len(survey.problems)
    if len(survey.frames) == 0:
        raise InputError("no usable frame in any segment", ", ".join(map(str, paths)))
    Path(run_dir).mkdir(parents=True, exist_ok=True)
    cameras = survey.frames[list(FRAMES.names)]
    summary.files.append(write_table(cameras, Path(run_dir) / CAMERAS_FILE, "frames"))

    # an earlier run's sightings describe other boxes: gone before this run detects anew
    stale = run_dir / SIGHTINGS_FILE
    if config.sightings_threshold is None and stale.is_file():
        stale.unlink()
        summary.removed.append(str(stale))

    # --- detect (resumable: finished parts survive an interrupted run)
    t0 = clock()
    work = run_dir / ".detections.parquet.parts"
    detected = runner.detect_survey(
        survey,
        config.detector_dir,
        detect_config,
        work_dir=work,
        progress=lambda done, total, info="": report("detect", done, total, info),
    )
    if config.sightings_threshold is not None:
        detected, seen = split_sightings(
            detected, config.detect.score_threshold, config.sightings_threshold
        )
        summary.sightings = len(seen.table)
        summary.files.append(seen.write(run_dir / SIGHTINGS_FILE))
    detections, meta = detected.table, detected.metadata
    summary.detections, summary.skipped_images = len(detections), detected.summary.skipped
    summary.files.append(detected.write(run_dir / "detections.parquet"))
    remove_work_dir(work)
    summary.seconds["detect"] = clock() - t0

    # --- track
    t0 = clock()
    tracked = runner.track(
        detections,
        config.track,
        progress=lambda d, t, info="": report("track", d, t, info),
        source=str(run_dir / "detections.parquet"),
        upstream=meta,
    )
    summary.tracks = int(tracked.summary.tracks)
    summary.files.append(tracked.write(run_dir / "tracks.parquet"))
    summary.seconds["track"] = clock() - t0

    # --- condense
    t0 = clock()
    condensed = runner.condense(
        tracked.table,
        config.condense,
        progress=lambda d, t, info="": report("condense", d, t, info),
        source=str(run_dir / "tracks.parquet"),
        upstream=tracked.metadata,
    )
    summary.signs = len(condensed.table)
    summary.condense = condensed.summary
    summary.files.append(condensed.write(run_dir / "signs.parquet"))
    summary.seconds["condense"] = clock() - t0

    # --- evaluate and report, where the data carries truth
    if len(survey.annotations):
        t0 = clock()
        evaluated = evaluate(
            condensed.table,
            survey.annotations,
            config.evaluate,
            [s.name for s in survey.segments],
            source=str(run_dir / "signs.parquet"),
            truth_inventory=truth_inventory_of(paths),
        )
        metrics = evaluated.summary
        metrics["truth"] = ", ".join(map(str, paths))
        atomic_write_text(run_dir / "metrics.json", metrics_json(metrics))
        summary.files.append(str(run_dir / "metrics.json"))
        summary.files.append(evaluated.write(run_dir / "matches.parquet"))
        summary.metrics = metrics
        summary.seconds["evaluate"] = clock() - t0
        t0 = clock()
        report("report", 0, 1, "")
        page = build_report(load_run(run_dir, config.report), config.report)
        atomic_write_text(run_dir / "report.html", page)
        summary.files.append(str(run_dir / "report.html"))
        report("report", 1, 1, "")
        summary.seconds["report"] = clock() - t0
    # an earlier run into this folder on data with truth left its scores: they are not this
    # run's, and `report` would show them beside the new signs
    written = {Path(f).name for f in summary.files}
    for name in TRUTH_FILES:
        stale = run_dir / name
        if name not in written and stale.is_file():
            stale.unlink()
            summary.removed.append(str(stale))
    return summary
