"""``signhunter report RUN_DIR``: one self-contained HTML page from a run folder's tables."""

from __future__ import annotations

from pathlib import Path

import typer

from signhunter.cli.common import handle_errors, stderr_console
from signhunter.cli.options import required_argument
from signhunter.report.config import ReportConfig

REPORT_FILE = "report.html"


def register(app: typer.Typer) -> None:
    app.command("report")(report_command)


@handle_errors
def report_command(
    run_dir: Path = required_argument(
        "Run folder: signs.parquet and whatever else the stages wrote "
        "(detections, tracks, metrics.json, matches)."
    ),
    output: Path | None = typer.Option(
        None,
        "-o",
        "--output",
        help=f"Where to write the page (default: RUN_DIR/{REPORT_FILE}).",
        show_default=False,
    ),
    frames: int = typer.Option(
        ReportConfig.n_frames, "--frames", help="How many frames to show with their boxes."
    ),
    frame_width: int = typer.Option(
        ReportConfig.frame_width_px, "--frame-width", help="Downscale frames to this width (px)."
    ),
    annotations: Path | None = typer.Option(
        None,
        "--annotations",
        help="Annotations table (Parquet) for truth boxes on the frames "
        "(default: RUN_DIR/annotations.parquet if present).",
        show_default=False,
    ),
    title: str = typer.Option(ReportConfig.title, "--title", help="The page's heading."),
) -> None:
    """Write an HTML report of a run: end-to-end counts, the GPS error distribution, error and
    recall per class, an offline map of predicted and true signs, and a few frames with boxes.
    The page needs no internet (no external scripts, styles, fonts or map tiles)."""
    from signhunter.errors import InputError
    from signhunter.report.data import load_run
    from signhunter.report.html import build_report
    from signhunter.tables import atomic_write_text

    config = ReportConfig(n_frames=frames, frame_width_px=frame_width, title=title)
    dest = output if output is not None else run_dir / REPORT_FILE
    if dest.is_dir():
        raise InputError("is a folder, expected the report's file name", dest)
    console = stderr_console()
    with console.status("building the report"):
        run = load_run(run_dir, config, annotations=annotations)
        page = build_report(run, config)
    atomic_write_text(dest, page)
    size = len(page.encode())
    shown = sum(f.pixels is not None for f in run.frames)
    truth = ""
    if run.matches is not None:
        o = run.matches["outcome"].value_counts()
        truth = f", TP {int(o.get('TP', 0))} FP {int(o.get('FP', 0))} FN {int(o.get('FN', 0))}"
    missing = f"; missing: {', '.join(run.missing)}" if run.missing else ""
    skipped = f"; {len(run.problems)} frame(s) skipped" if run.problems else ""
    console.print(
        f"wrote {dest} ({size / 1024:.0f} KiB): {len(run.signs)} signs in "
        f"{len(run.segments)} segment(s){truth}, {shown} frame(s){missing}{skipped}",
        soft_wrap=True,
        markup=False,
    )
