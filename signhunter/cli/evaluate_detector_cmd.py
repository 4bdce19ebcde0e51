"""``signhunter evaluate-detector``: mAP@0.5 and GPS error of a detections table."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from signhunter.cli.common import handle_errors, stderr_console
from signhunter.cli.options import metrics_output_option, required_argument


def register(app: typer.Typer) -> None:
    app.command("evaluate-detector")(evaluate_detector_command)


@handle_errors
def evaluate_detector_command(
    detections: str = required_argument("Detections table ('-' for standard input)."),
    paths: list[Path] = typer.Argument(
        ...,
        help="The segments with their annotations (truth): ARTS v2 / synthetic, or box-only "
        "sets (GTSDB, COCO, YOLO, VOC).",
    ),
    output: str | None = metrics_output_option(),
    cut: float | None = typer.Option(
        None,
        "--cut",
        help="Score cut for recall and precision (default: detect's --score-threshold default; "
        "the table should be detected lower, e.g. 0.05, for AP).",
    ),
) -> None:
    """Score detections against the annotations: mAP@0.5 per class and overall (pycocotools),
    class-agnostic AP@0.5 overall and per size (under 32 px, 32-96, over 96), recall and
    precision at the cut, and the GPS error in metres of the true detections (where the truth
    has positions)."""
    from signhunter.detect.evaluation import evaluate_detections
    from signhunter.io.segments import read_survey
    from signhunter.tables import STDIO, atomic_write_text, read_table, resolve_output

    console = stderr_console()
    out = resolve_output(output, "metrics")
    dets = read_table(detections, "detections")
    survey = read_survey(paths)
    frames = survey.frames
    metrics = evaluate_detections(dets, survey.annotations, frames, cut)
    text = json.dumps(metrics, indent=2) + "\n"
    if out == STDIO:
        typer.echo(text, nl=False)
    else:
        atomic_write_text(Path(out), text)
    g = metrics["gps_error"]
    med = "-" if g["median_m"] is None else f"{g['median_m']:.2f} m"
    console.print(
        f"{metrics['n_frames']} frames, {metrics['n_detections']} detections, "
        f"{metrics['n_truth']} truth boxes: mAP@0.5 {metrics['map50']:.3f}, "
        f"median GPS error {med} over {g['n']} true detections"
        + ("" if out == STDIO else f" -> {out}")
    )
    a = metrics["agnostic"]

    def fmt(v):
        return "-" if v is None else f"{v:.3f}"

    sizes = ", ".join(f"{k} {fmt(v['ap50'])} ({v['n_truth']})" for k, v in a["by_size"].items())
    console.print(
        f"class-agnostic AP@0.5 {a['ap50']:.3f} (by size: {sizes}); at cut {a['cut']:g}: "
        f"recall {fmt(a['recall'])}, precision {fmt(a['precision'])} ({a['true_kept']} of "
        f"{a['n_kept']} kept boxes true)"
    )
