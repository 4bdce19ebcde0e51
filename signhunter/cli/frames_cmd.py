"""``signhunter frames``: a video and its GPS track in, a folder of geotagged frames out.

The folder (``images/`` + ``frames.parquet``) is a frames-table segment that every command
reads. :func:`sample_videos` is the same step inside ``detect``, ``inspect`` and ``run``: a
video among their paths becomes its frames folder, sampled once and then reused.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import typer

from signhunter.cli.common import handle_errors, progress, stderr_console
from signhunter.cli.options import (
    every_m_option,
    every_s_option,
    required_argument,
    time_offset_option,
    track_option,
)


def register(app: typer.Typer) -> None:
    app.command("frames")(frames_command)


@handle_errors
def frames_command(
    video: Path = required_argument("The video (MP4, MOV, MKV, AVI) of a drive."),
    track: Path | None = track_option(),
    output: Path | None = typer.Option(
        None,
        "-o",
        "--output",
        help="Folder to write (images/ and frames.parquet); default: VIDEO.frames/ beside the "
        "video, the folder detect, inspect and run reuse.",
    ),
    every_s: float | None = every_s_option(),
    every_m: float | None = every_m_option(),
    time_offset: float = time_offset_option(),
    image_format: str = typer.Option(
        "jpeg",
        "--frame-format",
        help="jpeg (quality 95) or png: the decoded pixels kept exactly, in larger files.",
    ),
) -> None:
    """Sample a video into geotagged frames: every second (or every few metres) a JPEG placed
    on its GPS track (GPX, NMEA or CSV) by time, and frames.parquet beside them.

    The folder is a frames-table segment: signhunter detect/inspect/run read it. A stretch
    where the vehicle stands still gives one frame; frames outside the track's time span are
    skipped. A video cut off mid-file keeps its frames up to the cut and exits 1.
    """
    from signhunter.errors import InputError
    from signhunter.io.video_sidecar import default_folder, resolve_track, sample_to_folder

    console = stderr_console()
    sampling = replace(sampling_of(every_s, every_m, time_offset), image_format=image_format)
    track_path = resolve_track(video, track)
    folder = default_folder(video) if output is None else output
    result = _with_bar(
        console, video, lambda cb: sample_to_folder(video, track_path, folder, sampling, cb)
    )
    report(console, result, sampling)
    if result.cut:
        raise InputError(result.cut, video)


def sampling_of(every_s: float | None, every_m: float | None, time_offset: float):
    """The :class:`~signhunter.io.video.Sampling` of the shared video options."""
    from signhunter.errors import ConfigError
    from signhunter.io.video import Sampling

    if every_s is not None and every_m is not None:
        raise ConfigError("give --every-s or --every-m, not both")
    return Sampling(
        every_s=1.0 if every_s is None else every_s, every_m=every_m, time_offset_s=time_offset
    )


def _with_bar(console, video: Path, work):
    with progress(console, transient=True) as bar:
        task = bar.add_task(f"decoding {video.name}", total=None, info="")

        def advance(done: int, total: int, info: str) -> None:
            bar.update(task, completed=done, total=total, info=info)

        return work(advance)


def report(console, result, sampling) -> None:
    """The summary of one video's frames: decoded, sampled, kept and why the rest were not."""
    from rich.markup import escape

    name = escape(Path(result.video).name)
    where = escape(str(result.out))
    if result.reused:
        console.print(
            f"{name}: {result.written} frames reused from {where} (video, track and sampling "
            "unchanged)"
        )
    else:
        console.print(
            f"{name}: {result.decoded} frames decoded, {result.sampled} sampled "
            f"({sampling.describe()}), {result.written} kept -> {where}; skipped: "
            f"{result.no_fix} no GPS fix at that time, {result.stationary} stationary, "
            f"{result.corrupt_packets} corrupt packets"
        )
        console.print(f"  [dim]clock: {escape(result.alignment)}[/]")
    if result.track_skipped:
        skipped = ", ".join(f"{n} {why}" for why, n in result.track_skipped)
        console.print(
            f"  [yellow]track[/] {escape(str(result.track))}: skipped {escape(skipped)}",
            soft_wrap=True,
        )


def sample_videos(paths, track, frames_dir, every_s, every_m, time_offset) -> list[Path]:
    """``paths`` with each video among them replaced by its frames folder (sampled now, or
    reused when its signature matches). ``track`` / ``frames_dir`` belong to the one video
    given; without ``--track`` a video's track is the one of its stem beside it."""
    from signhunter.errors import ConfigError
    from signhunter.io.segments import VIDEO_SUFFIXES
    from signhunter.io.video_sidecar import video_frames

    paths = [Path(p) for p in paths]
    videos = [p for p in paths if p.is_file() and p.suffix.lower() in VIDEO_SUFFIXES]
    if not videos:
        for flag, value in (("--track", track), ("--frames-dir", frames_dir)):
            if value is not None:
                raise ConfigError(f"{flag} given, but no video among the paths")
        return paths
    if len(videos) > 1 and (track is not None or frames_dir is not None):
        raise ConfigError(
            "--track and --frames-dir belong to one video: with several, put each one's "
            "track beside it (VIDEO.gpx / .nmea / .csv) and leave --frames-dir out"
        )
    sampling = sampling_of(every_s, every_m, time_offset)
    console = stderr_console()
    folders = {}
    for v in videos:
        folder, result = _with_bar(
            console, v, lambda cb, v=v: video_frames(v, track, frames_dir, sampling, cb)
        )
        report(console, result, sampling)
        if result.cut:
            from rich.markup import escape

            console.print(f"[yellow]warning:[/] {escape(str(v))}: {escape(result.cut)}")
        folders[v] = folder
    return [folders.get(p, p) for p in paths]
