"""``signhunter train range``: the size prior of a detector's offsets (``range.json``)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import typer

from signhunter.cli.common import handle_errors, stderr_console, training_command
from signhunter.cli.options import out_option, required_argument
from signhunter.detect.ranging import RangeConfig

_R = RangeConfig()


def register_train(train_app: typer.Typer) -> None:
    train_app.command("range")(train_range_command)


@handle_errors
def train_range_command(
    paths: list[Path] = required_argument(
        "Annotated segments (ARTS v2 / synthetic) whose true sign positions fit K and f."
    ),
    out: Path = out_option("The detector's model folder (range.json goes in)."),
    detections: Path | None = typer.Option(
        None,
        "--detections",
        help="Detections of annotated segments the detector was not trained on, made with "
        "`detect --offsets network`: measures the network's range error and the box height "
        "error the fusion weighs by (else the defaults).",
    ),
    min_score: float = typer.Option(
        0.4,
        "--min-score",
        help="Measure on the --detections that detect keeps at this threshold (det_score x "
        "sign_score of a two-stage model, else score).",
    ),
    truth: list[Path] = typer.Option(
        [], "--truth", help="The segments of --detections (default: their table's metadata)."
    ),
    min_count: int = typer.Option(_R.min_count, "--min-count", help="Annotations a class needs."),
    transform: str = typer.Option("spherical", "--transform", help="spherical or geodesic."),
) -> None:
    """Fit the pinhole size prior (K = box height x range per class, the focal length) from the
    annotations' true positions, and write range.json into the model folder."""
    params = dict(locals())
    from rich.markup import escape

    from signhunter.detect import ranging
    from signhunter.detect.stage import sign_here_score
    from signhunter.detect.weights import read_info
    from signhunter.errors import InputError
    from signhunter.io.segments import read_survey
    from signhunter.tables import read_table

    console = stderr_console()
    read_info(out)  # a detector's folder, or a one-line error
    survey = read_survey(paths)
    if len(survey.annotations) == 0:
        raise InputError("no annotations to fit the size prior from", ", ".join(map(str, paths)))
    cfg = replace(_R, min_count=min_count).validate()
    model = ranging.fit_range_model(survey.annotations, cfg, transform)
    noise = None
    if detections is not None:
        dets = read_table(detections, "detections")
        meta = dets.attrs.get("signhunter", {})
        used = meta.get("offsets", "network")
        if used != "network":
            raise InputError(
                f"made with {used} offsets; the network's error is measured on "
                "`detect --offsets network`",
                detections,
            )
        dets = dets[sign_here_score(dets) >= min_score]
        roots = truth or [Path(p) for p in (meta.get("segments") or {}).values()]
        if not roots:
            raise InputError("no --truth and no segments in the table's metadata", detections)
        ann = read_survey(roots).annotations
        noise = ranging.measure_range_noise(dets, ann, transform)
        model = replace(
            model,
            config=replace(
                model.config,
                rel_sigma_network=noise.rel_sigma_network,
                rel_sigma_height=noise.rel_sigma_height,
                height_bias=noise.height_bias,
            ).validate(),
        )
    provenance = {"command": training_command("range", paths, params)}
    if noise is not None:
        provenance["noise"] = {
            "n": noise.n,
            "rel_sigma_network": noise.rel_sigma_network,
            "rel_sigma_height": noise.rel_sigma_height,
            "height_bias": noise.height_bias,
        }
    path = ranging.save_range_model(model, out, provenance)
    own = len(model.k)
    console.print(
        f"size prior from {sum(model.counts.values())} annotations: K for {own} classes "
        f"(others {model.k_default:.0f} px m), focal {model.focal_px:.0f} px"
    )
    if noise is not None:
        console.print(
            f"measured on {noise.n} detections: network range error "
            f"{100 * noise.rel_sigma_network:.1f} %, box height error "
            f"{100 * noise.rel_sigma_height:.1f} % (bias {100 * noise.height_bias:+.1f} %)"
        )
    console.print(f"range model -> {escape(str(path))}")
