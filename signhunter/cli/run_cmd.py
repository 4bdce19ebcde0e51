"""``signhunter run``: every stage in one go, into one run folder."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import typer

from signhunter.cli.common import (
    handle_errors,
    progress,
    set_torch_threads,
    staged_inputs,
    stderr_console,
)
from signhunter.cli.options import (
    camera_option,
    condense_method_option,
    detect_config,
    detector_option,
    device_option,
    engine_config,
    engine_option,
    engine_options,
    every_m_option,
    every_s_option,
    frames_dir_option,
    hfov_option,
    high_score_option,
    offsets_option,
    precision_option,
    radius_option,
    runtime_option,
    score_threshold_option,
    segment_paths_argument,
    sign_filter_option,
    similarity_model_option,
    stage_dir_option,
    threads_option,
    time_offset_option,
    track_option,
    tracker_option,
    transform_option,
    workers_option,
)
from signhunter.pipeline import RunConfig

_D = RunConfig()
_ADDRESS, _ACTORS, _ACTOR_DEVICE, _ACTOR_THREADS = engine_options()


def register(app: typer.Typer) -> None:
    app.command("run")(run_command)


@handle_errors
def run_command(
    paths: list[str] = segment_paths_argument(),
    output: Path = typer.Option(
        ..., "-o", "--output", help="Run folder to write (created if missing).", show_default=False
    ),
    model: Path | None = detector_option(),
    similarity: Path | None = similarity_model_option("--similarity-model"),
    tracker: str = tracker_option(_D.track.method, "--tracker"),
    high_score: float = high_score_option(_D.track.high_score),
    method: str = condense_method_option(_D.condense.method, "--method"),
    sign_filter: str = sign_filter_option(
        _D.condense.sign_filter,
        "--sign-filter",
        help="Which signs to keep: confidence (learned), count or none (as `condense`).",
    ),
    radius: float = radius_option(_D.evaluate.radius_m),
    score_threshold: float = score_threshold_option(_D.detect.score_threshold),
    sightings_threshold: float = typer.Option(
        _D.sightings_threshold,
        "--sightings-threshold",
        help="Keep every box down to this det_score x sign_score in sightings.parquet, from "
        "the same detection pass: what changes asks of a survey before it calls a sign of "
        "another removed or added (0: none).",
    ),
    transform: str = transform_option(_D.detect.transform),
    offsets: str = offsets_option(_D.detect.offsets),
    workers: int = workers_option(_D.detect.num_workers),
    runtime: str = runtime_option(_D.detect.runtime),
    precision: str = precision_option(_D.detect.precision),
    camera: Path | None = camera_option(),
    hfov: float | None = hfov_option(),
    device: str = device_option(_D.detect.device),
    threads: int | None = threads_option(None),
    track: Path | None = track_option(),
    frames_dir: Path | None = frames_dir_option(),
    every_s: float | None = every_s_option(),
    every_m: float | None = every_m_option(),
    time_offset: float = time_offset_option(),
    engine: str = engine_option(),
    address: str | None = _ADDRESS,
    actors: int | None = _ACTORS,
    actor_device: str = _ACTOR_DEVICE,
    actor_threads: int = _ACTOR_THREADS,
    stage_dir: Path | None = stage_dir_option(),
) -> None:
    """Detect, track, condense and, where the data carries truth, evaluate and report.

    RUN_DIR gets detections.parquet, tracks.parquet and signs.parquet, and with truth
    metrics.json, matches.parquet and report.html: the same files, and the same metrics, as the
    shell pipeline of the single commands; and cameras.parquet, every frame's camera pose, and
    sightings.parquet, every box down to --sightings-threshold, for the coverage and evidence
    tests of changes.

    A folder of yearly surveys of the same roads (OUT/2012/..., OUT/2013/..., as synth --years
    writes) runs each year into RUN_DIR/<year>/ and writes the changes from each year to the
    next into the later year's folder (changes.parquet; changes.json with the world's truth).
    """
    from signhunter.cli.evaluate_cmd import render
    from signhunter.evaluate.config import EvaluateConfig
    from signhunter.pipeline import run_pipeline

    shared = (score_threshold, transform, offsets, workers, device, threads, runtime, camera, hfov)
    config = RunConfig(
        detect=detect_config(*shared, precision=precision),
        track=replace(
            _D.track,
            method=tracker,
            model_dir=None if similarity is None else str(similarity),
            high_score=high_score,
        ),
        condense=replace(_D.condense, method=method, sign_filter=sign_filter),
        evaluate=EvaluateConfig(radius_m=radius, match_class=_D.evaluate.match_class),
        detector_dir=None if model is None else str(model),
        engine=engine_config(engine, address, actors, actor_device, actor_threads),
        sightings_threshold=sightings_threshold or None,
    )
    set_torch_threads(threads)
    from signhunter.changes.years import survey_years
    from signhunter.cli.frames_cmd import sample_videos

    console = stderr_console()
    paths = staged_inputs(paths, stage_dir, console)  # URIs copied in first
    paths = sample_videos(paths, track, frames_dir, every_s, every_m, time_offset)
    years = survey_years(paths)  # a folder of yearly surveys: each year, then their changes
    with progress(console) as bar:
        tasks: dict[str, int] = {}

        def update(stage: str, done: int, total: int, info: str) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(stage, total=max(total, 1), info="")
            bar.update(tasks[stage], completed=done, total=max(total, 1), info=info)

        if years:
            from signhunter.changes.years import run_years

            multi = run_years(years, output, config, progress=update)
        else:
            summary = run_pipeline(paths, output, config, progress=update)
    from signhunter.condense.stage import summary_note

    if years:
        from signhunter.cli.changes_cmd import render_years

        return render_years(multi, console)
    if summary.metrics is not None:
        render(summary.metrics, console)
    secs = ", ".join(f"{k} {v:.1f} s" for k, v in summary.seconds.items())
    console.print(
        f"{summary.segments} segment(s), {summary.frames} frames -> {summary.detections} "
        f"detections -> {summary.tracks} tracks -> {summary.signs} signs ({secs})"
    )
    if summary.condense is not None and (note := summary_note(summary.condense)):
        console.print(f"condense: {note.removeprefix('; ')}", soft_wrap=True)
    if summary.skipped_images:
        console.print(
            f"[yellow]{len(summary.skipped_images)} image(s) skipped[/], first: "
            f"{summary.skipped_images[0][0]}: {summary.skipped_images[0][1]}"
        )
    if summary.problems:
        console.print(
            f"[yellow]{summary.problems} problem(s) reading the segments[/] "
            "(signhunter inspect lists them)"
        )
    if summary.removed:
        names = ", ".join(Path(p).name for p in summary.removed)
        console.print(f"removed an earlier run's {names} (not this run's: {_why(summary)})")
    where = output / "report.html" if summary.metrics is not None else output
    console.print(f"run folder: {output}" + (f"; report: {where}" if summary.metrics else ""))


def _why(summary) -> str:
    """Why a run removed an earlier run's files from its folder."""
    from signhunter.pipeline import TRUTH_FILES

    names = {Path(p).name for p in summary.removed}
    why = []
    if names & set(TRUTH_FILES):
        why.append("no truth in these data to score")
    if names - set(TRUTH_FILES):
        why.append("no sightings asked for")
    return "; ".join(why)
