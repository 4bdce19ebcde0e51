"""``signhunter train label-confidence``: how sure each sign's label is, fitted on annotated
tracks (the model condense writes ``label_confidence`` with)."""

from __future__ import annotations

from pathlib import Path

import typer

from signhunter.cli.common import handle_errors, stderr_console, training_command
from signhunter.cli.options import out_option
from signhunter.cli.train_options import (
    annotated_tracks_argument,
    check_fit_options,
    match_radius_option,
    truth_folders_option,
    truth_of,
)


def register_train(train_app: typer.Typer) -> None:
    train_app.command("label-confidence")(train_label_command)


@handle_errors
def train_label_command(
    paths: list[Path] = annotated_tracks_argument(),
    out: Path = out_option("Where to write the model (JSON)."),
    truth: list[Path] = truth_folders_option(),
    radius: float = match_radius_option(
        "A sign within this many metres of a truth sign is its match."
    ),
    l2: float = typer.Option(1.0, "--l2", help="Ridge penalty on the standardised weights."),
    confidence_model: str | None = typer.Option(
        None,
        "--confidence-model",
        help="The sign-confidence model condense filters with (default: the shipped one).",
    ),
) -> None:
    """Fit the label confidence (docs/condense.md): condense each table as `signhunter
    condense` would, match its signs to the truth, and fit the probability that a true
    positive's label is the truth's code to the vote's share, the detections and their scores."""
    params = dict(locals())
    import pandas as pd
    from rich.markup import escape

    from signhunter.condense.config import CondenseConfig
    from signhunter.condense.label_confidence import (
        fit_label_confidence,
        label_cues,
        save_label_confidence,
    )
    from signhunter.condense.label_fit import label_examples
    from signhunter.errors import InputError
    from signhunter.tables import read_table

    check_fit_options(radius, l2, truth, paths)
    config = CondenseConfig(confidence_model=confidence_model)
    console = stderr_console()
    examples = []
    for i, path in enumerate(paths):
        tracks = read_table(path, "tracks")
        annotations, segments = truth_of(tracks, path, truth[i] if truth else None)
        tp = label_examples(tracks, annotations, config, radius, segments, source=str(path))
        console.print(
            f"{escape(str(path))}: {len(tp)} true positives, {int(tp['right'].sum())} labels right"
        )
        examples.append(tp)
    signs = pd.concat(examples, ignore_index=True)
    right = signs["right"].to_numpy(bool)
    provenance = {
        "command": training_command("label-confidence", paths, params),
        "true_positives": len(right),
        "right": int(right.sum()),
        "radius_m": radius,
    }
    cues = label_cues(signs)
    try:
        model = fit_label_confidence(cues, right, l2, provenance)
    except ValueError as err:
        raise InputError(str(err), ", ".join(map(str, paths))) from None
    where = save_label_confidence(model, out)
    p = model.predict(cues)
    console.print(
        f"label confidence from {len(right)} true positives ({int(right.sum())} labels right): "
        f"mean {p.mean():.3f} against {right.mean():.3f} right, Brier "
        f"{((p - right) ** 2).mean():.4f} (in sample) -> {escape(str(where))}"
    )
