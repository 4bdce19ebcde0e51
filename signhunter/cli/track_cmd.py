"""``signhunter track``: the ``detections`` table in, the ``tracks`` table out."""

from __future__ import annotations

from pathlib import Path

import typer

from signhunter.cli.common import handle_errors, progress, stderr_console
from signhunter.cli.options import high_score_option, similarity_model_option, tracker_option
from signhunter.track.config import TrackConfig

_D = TrackConfig()


def register(app: typer.Typer) -> None:
    @app.command("track")
    @handle_errors
    def track_command(
        detections: str = typer.Argument(
            "-", help="The detections table (Parquet); '-' or nothing reads standard input."
        ),
        output: Path | None = typer.Option(
            None, "-o", "--output", help="The tracks table to write (default: stdout when piped)."
        ),
        data: Path | None = typer.Option(
            None,
            "--data",
            help="Folder holding the segments' images (when the metadata does not say).",
        ),
        method: str = tracker_option(_D.method, "--method"),
        model: Path | None = similarity_model_option("--model"),
        cutoff: float = typer.Option(
            _D.cutoff, "--cutoff", help="Pairs costing more are split (paper: 0.7)."
        ),
        max_gap: int = typer.Option(
            _D.max_gap,
            "--max-gap",
            help="Frames a track may be missed and still continue (0: the paper's tracker).",
        ),
        assemblies: bool = typer.Option(
            _D.assemblies,
            "--assemblies/--no-assemblies",
            help="Keep the signs of one post in the order they stood in earlier frames.",
        ),
        stitch_radius: float = typer.Option(
            _D.stitch_radius_m,
            "--stitch-radius",
            help="Join a sign's track pieces whose positions lie this close, in metres (0: off).",
        ),
        stitch_gap: int = typer.Option(
            _D.stitch_gap, "--stitch-gap", help="Most frames between two pieces that are joined."
        ),
        motion_weight: float = typer.Option(
            _D.motion_weight,
            "--motion-weight",
            help="How much a box moved by the image's own motion and landing on a box lowers "
            "that pair's cost (0: off).",
        ),
        motion_support: int = typer.Option(
            _D.motion_support,
            "--motion-support",
            help="Fewest boxes that must agree on the image's motion before it is used.",
        ),
        parallax_gate: bool = typer.Option(
            _D.parallax_gate,
            "--parallax-gate/--no-parallax-gate",
            help="Refuse a pair whose change of direction a sign standing still cannot show "
            "from the two camera positions.",
        ),
        high_score: float = high_score_option(_D.high_score),
        low_cutoff: float = typer.Option(
            _D.low_cutoff, "--low-cutoff", help="The cutoff of the low detections' pairing."
        ),
        low_backward: bool = typer.Option(
            _D.low_backward,
            "--low-backward/--no-low-backward",
            help="Also carry a track's start back through the low detections before it.",
        ),
    ):
        """Join detections of the same sign across frames (similarity network + Hungarian)."""
        from signhunter.tables import read_table, resolve_output
        from signhunter.track.stage import track

        console = stderr_console()
        dest = resolve_output(output, "tracks table")
        config = TrackConfig(
            method=method,
            cutoff=cutoff,
            max_gap=max_gap,
            assemblies=assemblies,
            stitch_radius_m=stitch_radius,
            stitch_gap=stitch_gap,
            motion_weight=motion_weight,
            motion_support=motion_support,
            parallax_gate=parallax_gate,
            high_score=high_score,
            low_cutoff=low_cutoff,
            low_backward=low_backward,
            model_dir=None if model is None else str(model),
        )
        df = read_table(detections, "detections")
        name = "<stdin>" if detections == "-" else detections
        with progress(console, transient=True) as bar:
            task = bar.add_task("track", total=max(len(df), 1), info="")
            result = track(
                df,
                config,
                progress=lambda d, t, info="": bar.update(task, completed=d, total=t, info=info),
                source=name,
                data=data,
            )
        where = result.write(dest)
        summary = result.summary
        console.print(
            f"{summary.detections} detections -> {summary.tracks} tracks "
            f"({summary.segments} segments, {summary.frames} frames, method {summary.method}, "
            f"{summary.detections_per_second:.0f} detections/s, {summary.stitched} "
            f"piece{'' if summary.stitched == 1 else 's'} joined) -> {where}"
        )
        if summary.low_unpaired:
            console.print(
                f"{summary.low_unpaired} low detection(s) under {config.high_score} joined no "
                "track: left out"
            )
        if summary.single_frame_segments:
            console.print(f"{summary.single_frame_segments} segment(s) with a single frame")
        if summary.skipped_images:
            console.print(
                f"[yellow]{len(summary.skipped_images)} image(s) unreadable, zero crops "
                f"used for their detections; first: {summary.skipped_images[0]}[/]"
            )
