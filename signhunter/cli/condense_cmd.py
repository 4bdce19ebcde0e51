"""``signhunter condense``: one geolocated sign per track (tracks table in, signs table out)."""

from __future__ import annotations

import typer

from signhunter.cli.common import handle_errors, progress, stderr_console
from signhunter.cli.options import (
    condense_method_option,
    sign_filter_option,
    stdin_table_argument,
    table_output_option,
)
from signhunter.condense.config import CondenseConfig

_D = CondenseConfig()  # the defaults, declared once in the config


def register(app: typer.Typer) -> None:
    app.command("condense")(condense_command)


@handle_errors
def condense_command(
    tracks: str = stdin_table_argument("tracks"),
    output: str | None = table_output_option("signs"),
    method: str = condense_method_option(_D.method, "--method", "-m"),
    d0: float = typer.Option(
        _D.weight_d0_m, "--d0", help="Distance scale (m) of the weights: score / (1 + r/d0)^2."
    ),
    min_angle: float = typer.Option(
        _D.min_angle_deg,
        "--min-angle",
        help="Rays spreading less than this (degrees) fall back to the weighted average.",
    ),
    max_range: float = typer.Option(
        _D.max_range_m,
        "--max-range",
        help="A triangulated sign farther than this (m) from every camera falls back.",
    ),
    stitch_radius: float = typer.Option(
        _D.stitch_radius_m,
        "--stitch-radius",
        help="Tracks whose signs are this close (m) and that never share a frame (labels of "
        "one MUTCD series), or whose boxes overlap in every shared frame, are one sign (0: off).",
    ),
    stitch_series: bool = typer.Option(
        _D.stitch_series,
        "--stitch-series/--stitch-same-label",
        help="Stitch tracks whose labels are of one MUTCD series (D10-1 and D10-2), or only "
        "those of one label.",
    ),
    stitch_overlap: float = typer.Option(
        _D.stitch_overlap_iou,
        "--stitch-overlap",
        help="Tracks whose boxes overlap by this IoU in every frame they share are one sign "
        "boxed twice (0: tracks that share a frame are never stitched).",
    ),
    stitch_max: float = typer.Option(
        _D.stitch_max_m,
        "--stitch-max",
        help="Tracks farther apart than --stitch-radius but within this (m) are stitched by "
        "the same rules when their positions agree within their own errors (--stitch-gate).",
    ),
    stitch_gate: float = typer.Option(
        _D.stitch_gate,
        "--stitch-gate",
        help="The most Mahalanobis d^2 of two tracks' positions under their summed ray-model "
        "covariances for a join beyond --stitch-radius (a tuned threshold; 0: off).",
    ),
    sign_filter: str = sign_filter_option(
        _D.sign_filter,
        "--sign-filter",
        help="Which signs to keep: confidence (the learned sign confidence at least "
        "--min-confidence), count (--min-detections / --single-min-score) or none (one sign "
        "per track, the paper).",
    ),
    confidence_model: str | None = typer.Option(
        _D.confidence_model,
        "--confidence-model",
        help="The sign-confidence model (JSON, from `signhunter train confidence`); default: "
        "the shipped one.",
    ),
    label_model: str | None = typer.Option(
        _D.label_model,
        "--label-model",
        help="The label-confidence model (JSON, from `signhunter train label-confidence`); "
        "default: the shipped one.",
    ),
    min_confidence: float | None = typer.Option(
        _D.min_confidence,
        "--min-confidence",
        help="Keep signs of at least this confidence (default: the model's own threshold).",
    ),
    min_detections: int = typer.Option(
        _D.min_detections,
        "--min-detections",
        help="With --sign-filter count: drop a sign of fewer detections unless its mean score "
        "reaches --single-min-score.",
    ),
    single_min_score: float = typer.Option(
        _D.single_min_score,
        "--single-min-score",
        help="The mean score that keeps a sign of fewer than --min-detections detections.",
    ),
) -> None:
    """Condense each track into one geolocated sign.

    Methods: [bold]foi[/] (the last frame), [bold]weighted[/] (weighted average, the default),
    [bold]triangulation[/] (least-squares bearing rays) or [bold]mrf[/] (Krylov et al. 2018).
    Triangulation and MRF fall back to the weighted average where the geometry cannot decide;
    the fallback column says why.
    """
    from signhunter.condense.stage import condense, summary_note
    from signhunter.tables import read_table, resolve_output

    config = CondenseConfig(
        method=method,
        weight_d0_m=d0,
        min_angle_deg=min_angle,
        max_range_m=max_range,
        stitch_radius_m=stitch_radius,
        stitch_series=stitch_series,
        stitch_overlap_iou=stitch_overlap,
        stitch_max_m=stitch_max,
        stitch_gate=stitch_gate,
        sign_filter=sign_filter,
        confidence_model=confidence_model,
        label_model=label_model,
        min_confidence=min_confidence,
        min_detections=min_detections,
        single_min_score=single_min_score,
    )
    dest = resolve_output(output, "signs table")
    console = stderr_console()
    source = "<stdin>" if tracks == "-" else tracks
    df = read_table(tracks, "tracks")
    with progress(console, transient=True) as bar:
        task = bar.add_task(f"condense ({method})", total=None, info="")
        result = condense(
            df,
            config,
            progress=lambda d, t, info="": bar.update(task, completed=d, total=t),
            source=source,
        )
    where = result.write(dest)
    s = result.summary
    note = summary_note(s)
    console.print(
        f"condense: {s.detections} detections in {s.tracks} tracks -> {s.kept} signs "
        f"(method {s.method}{note}) -> {where}",
        soft_wrap=True,
    )
