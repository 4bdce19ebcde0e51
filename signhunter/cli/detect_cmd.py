"""``signhunter detect``: segments in, the ``detections`` table out (GPS-RetinaNet)."""

from __future__ import annotations

import time
from contextlib import nullcontext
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
    offsets_option,
    precision_option,
    runtime_option,
    score_threshold_option,
    segment_paths_argument,
    stage_dir_option,
    threads_option,
    time_offset_option,
    track_option,
    transform_option,
    workers_option,
)
from signhunter.detect.config import DEFAULT_SIGHTINGS_THRESHOLD, DetectConfig
from signhunter.locks import output_lock

MAX_LISTED = 10
_ADDRESS, _ACTORS, _ACTOR_DEVICE, _ACTOR_THREADS = engine_options()
_D = DetectConfig()


def register(app: typer.Typer) -> None:
    app.command("detect")(detect_command)


def work_dir_for(out: str) -> Path | None:
    """The resume folder beside the output (none when writing to standard output)."""
    if out == "-":
        return None
    p = Path(out)
    return p.parent / f".{p.name}.parts"


@handle_errors
def detect_command(
    paths: list[str] = segment_paths_argument(
        " With --boxes-only also photographs without GPS (a box-only set)."
    ),
    output: str | None = typer.Option(
        None, "-o", "--output", help="Detections table (Parquet); standard output when piped."
    ),
    model_dir: Path | None = detector_option(),
    score_threshold: float = score_threshold_option(_D.score_threshold),
    sightings: str | None = typer.Option(
        None,
        "--sightings",
        help="Also write every box down to --sightings-threshold to this table (Parquet), from "
        "the same pass: what changes asks of this survey (run writes it as sightings.parquet).",
    ),
    sightings_threshold: float = typer.Option(
        DEFAULT_SIGHTINGS_THRESHOLD,
        "--sightings-threshold",
        help="The least det_score x sign_score of a box in the --sightings table.",
    ),
    transform: str = transform_option(_D.transform),
    offsets: str = offsets_option(_D.offsets),
    batch_size: int = typer.Option(_D.batch_size, "--batch-size", help="Frames per forward pass."),
    workers: int = workers_option(_D.num_workers),
    chunk: int = typer.Option(
        _D.chunk_frames, "--chunk", help="Frames per resumable part (an interrupted run continues)."
    ),
    device: str = device_option(_D.device),
    threads: int | None = threads_option(None),
    resume: bool = typer.Option(
        True,
        "--resume/--no-resume",
        help="Reuse the parts of an interrupted run with the same input.",
    ),
    boxes_only: bool = typer.Option(
        False,
        "--boxes-only",
        help="Boxes, classes and scores only, with null offsets and positions: for photographs "
        "without GPS (COCO, YOLO, VOC, GTSDB sets, plain photos).",
    ),
    runtime: str = runtime_option(_D.runtime),
    precision: str = precision_option(_D.precision),
    camera: Path | None = camera_option(),
    hfov: float | None = hfov_option(),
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
    """Detect traffic signs in every frame: box, class, score, camera-frame offset and GPS."""
    from rich.markup import escape

    from signhunter.detect.parts import remove_work_dir
    from signhunter.detect.sightings import detect_config_for_sightings, split_sightings
    from signhunter.detect.weights import model_info
    from signhunter.engines import make_engine
    from signhunter.errors import ConfigError, InputError
    from signhunter.io.segments import find_segments, read_survey, refuse_box_only
    from signhunter.tables import STDIO, resolve_output

    console = stderr_console()
    out = resolve_output(output, "detections")
    shared = (score_threshold, transform, offsets, workers, device, threads, runtime, camera, hfov)
    config = detect_config(
        *shared,
        batch_size=batch_size,
        precision=precision,
        chunk_frames=chunk,
        boxes_only=boxes_only,
    )
    if sightings is None and sightings_threshold != DEFAULT_SIGHTINGS_THRESHOLD:
        raise ConfigError("--sightings-threshold names no table: give --sightings FILE too")
    if sightings is not None:  # one pass at the lower cut; a bad threshold fails first
        if sightings == STDIO:
            raise ConfigError("--sightings needs a file: standard output carries the detections")
        if out != STDIO and Path(sightings).resolve() == Path(out).resolve():
            raise ConfigError(f"--sightings {sightings} is the detections' own output (-o)")
        sightings = resolve_output(sightings, "sightings")
        pass_config = detect_config_for_sightings(config, sightings_threshold)
    runner = make_engine(engine_config(engine, address, actors, actor_device, actor_threads))
    if camera is not None:
        from signhunter.detect.camera import read_camera_file

        read_camera_file(camera)  # a bad camera file is named before any work
    set_torch_threads(threads)
    from signhunter.cli.frames_cmd import sample_videos

    paths = staged_inputs(paths, stage_dir, console)  # URIs copied in first
    paths = sample_videos(paths, track, frames_dir, every_s, every_m, time_offset)
    sources = find_segments(paths)
    if not boxes_only:
        refuse_box_only(sources, ": give --boxes-only to detect boxes without positions")
    model_info(model_dir)  # a bad model folder fails before any work
    survey = read_survey(sources, keep_unplaced=boxes_only)
    empty = [p for p in survey.problems if p.kind == "empty-segment"]
    for p in empty:
        console.print(f"[yellow]skipped segment[/] {escape(p.path)}: {escape(p.message)}")
    if len(survey.frames) == 0:
        raise InputError("no usable frame in any segment", ", ".join(str(p) for p in paths))
    work = work_dir_for(out)

    def exported(path):
        console.print(f"exported the dense part for --runtime {config.runtime} -> {path} (once)")

    with output_lock(out) if work is not None else nullcontext():
        if work is not None and not resume:
            remove_work_dir(work)
        t0 = time.perf_counter()
        with progress(console) as bar:
            task = bar.add_task("detecting", total=len(survey.frames), info="")
            result = runner.detect_survey(
                survey,
                model_dir,
                config if sightings is None else pass_config,
                work_dir=work,
                progress=lambda d, t, info="": bar.update(task, completed=d, info=info),
                on_export=exported,
            )
        seconds = time.perf_counter() - t0
        if sightings is not None:
            result, seen = split_sightings(result, config.score_threshold, sightings_threshold)
            console.print(f"{len(seen.table)} sightings -> {seen.write(sightings)}")
        where = result.write(out)
        if work is not None:
            remove_work_dir(work)
    _summary(console, result.summary, boxes_only, seconds, where)


def _summary(console, result, boxes_only, seconds, where) -> None:
    from rich.markup import escape

    skipped = result.skipped
    rate = result.frames / seconds if seconds > 0 else float("inf")
    console.print(
        f"{result.frames} frames, {result.detections} detections "
        + (
            "(boxes only: no offsets, no positions), "
            if boxes_only
            else f"({result.offsets} offsets; {result.camera or 'trained camera'}), "
        )
        + f"{len(skipped)} skipped images, {seconds:.1f} s ({rate:.2f} frames/s"
        + (
            f"; {result.reused_chunks} parts reused from an interrupted run"
            if result.reused_chunks
            else ""
        )
        + f") -> {where}"
    )
    for path, reason in skipped[:MAX_LISTED]:
        console.print(f"  [yellow]skipped[/] {escape(path)}: {escape(reason)}", soft_wrap=True)
    if len(skipped) > MAX_LISTED:
        console.print(f"  and {len(skipped) - MAX_LISTED} more (see signhunter inspect)")
