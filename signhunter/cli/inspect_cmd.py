"""``signhunter inspect``: read segments, print what is in them and what is wrong with them."""

from __future__ import annotations

from pathlib import Path

import typer

from signhunter.cli.common import handle_errors, progress, stderr_console
from signhunter.cli.options import (
    every_m_option,
    every_s_option,
    frames_dir_option,
    segment_paths_argument,
    time_offset_option,
    track_option,
)
from signhunter.errors import ConfigError

MAX_LISTED = 20  # bad files named one by one before "and N more"


def register(app: typer.Typer) -> None:
    app.command("inspect")(inspect_command)


@handle_errors
def inspect_command(
    paths: list[Path] = segment_paths_argument(),
    frames: str | None = typer.Option(
        None, "--frames", help="Write the frames table (Parquet) here ('-' for stdout)."
    ),
    annotations: str | None = typer.Option(
        None, "--annotations", help="Write the annotations table (Parquet) here ('-' for stdout)."
    ),
    verify: bool = typer.Option(
        False, "--verify", help="Decode every image fully to find corrupt ones (slower)."
    ),
    strict: bool = typer.Option(False, "--strict", help="Exit 1 when any problem is found."),
    track: Path | None = track_option(),
    frames_dir: Path | None = frames_dir_option(),
    every_s: float | None = every_s_option(),
    every_m: float | None = every_m_option(),
    time_offset: float = time_offset_option(),
) -> None:
    """Check a survey before a long [bold]detect[/]: counts, classes, GPS extent, frame
    spacing and every bad file by name. Optionally write the frames and annotations tables."""
    from signhunter.inspect import summarise
    from signhunter.io.segments import find_segments, read_survey
    from signhunter.tables import write_table

    if frames == "-" and annotations == "-":
        raise ConfigError("--frames and --annotations cannot both write to standard output")
    console = stderr_console()
    from signhunter.cli.frames_cmd import sample_videos

    paths = sample_videos(paths, track, frames_dir, every_s, every_m, time_offset)
    sources = find_segments(paths)  # fails fast, with one line, on a bad path
    with progress(console, transient=True) as bar:
        task = bar.add_task("reading segments", total=len(sources), info="")

        def advance(source, i, total):
            bar.update(task, completed=i, info=source.name)

        survey = read_survey(sources, verify_images=verify, progress=advance)
    summary = summarise(survey)
    render(summary, console)
    for dest, df, kind in (
        (frames, survey.frames, "frames"),
        (annotations, survey.annotations, "annotations"),
    ):
        if dest is not None:
            where = write_table(
                df, dest, kind, metadata={"stage": "inspect", "segments": len(survey.segments)}
            )
            console.print(f"wrote {kind} ({len(df)} rows) to {where}")
    if strict and summary.problems:
        console.print(f"[bold red]--strict: {summary.problems} problem(s)[/]")
        raise typer.Exit(1)


def _pairs(pairs, limit: int | None = None) -> str:
    shown = ", ".join(f"{k} {v}" for k, v in pairs[:limit])
    if limit is not None and len(pairs) > limit:
        shown += f", ... ({len(pairs) - limit} more)"
    return shown or "-"


def render(s, console) -> None:
    """Print a :class:`~signhunter.inspect.SurveySummary` (stderr console)."""
    from rich.markup import escape
    from rich.table import Table

    t = Table.grid(padding=(0, 2))
    t.add_column(style="bold")
    t.add_column()
    t.add_row("segments", f"{s.segments} ({_pairs(s.segment_kinds)})")
    t.add_row(
        "frames", f"{s.frames}" + (f" ({s.frames_skipped} skipped)" if s.frames_skipped else "")
    )
    if s.heading_sources:
        t.add_row("headings", _pairs(s.heading_sources))
    t.add_row(
        "annotations",
        f"{s.annotations}"
        + (f" ({s.objects_skipped} objects skipped)" if s.objects_skipped else ""),
    )
    t.add_row("annotated signs", str(s.signs))
    if s.annotations:
        t.add_row("classes", f"{s.classes}: {escape(_pairs(s.top_classes))}")
        t.add_row("side values", escape(_pairs(s.side_values, 8)))
        t.add_row(
            "assemblies",
            f"{s.assembly_signs} signs in {s.assembly_annotations} "
            f"annotations; {s.prefixed_groups} posts with numeric-prefixed ids",
        )
    if s.extent is not None:
        e = s.extent
        t.add_row(
            "GPS extent",
            f"lat {e.lat_min:.6f} .. {e.lat_max:.6f}, lon {e.lon_min:.6f} .. {e.lon_max:.6f}",
        )
    if s.frames_without_gps:
        t.add_row(
            "positions",
            "no GPS (box-only)"
            if s.frames_without_gps == s.frames
            else f"{s.frames_without_gps} of {s.frames} frames have no GPS (box-only)",
        )
    if s.spacing is not None:
        sp = s.spacing
        t.add_row(
            "frame spacing",
            f"median {sp.median:.1f} m, p5 {sp.p5:.1f}, p95 {sp.p95:.1f}, "
            f"max {sp.max:.1f} ({sp.n} gaps)",
        )
    t.add_row(
        "problems",
        "[green]none[/]"
        if not s.problems
        else f"[yellow]{s.problems}[/]: {escape(_pairs(s.problems_by_kind))}",
    )
    console.print(t)
    for path, message, n in s.bad_files[:MAX_LISTED]:
        more = f" [dim](+{n - 1} more)[/]" if n > 1 else ""
        console.print(f"  [yellow]![/] {escape(path)}: {escape(message)}{more}", soft_wrap=True)
    if len(s.bad_files) > MAX_LISTED:
        console.print(f"  and {len(s.bad_files) - MAX_LISTED} more files")
