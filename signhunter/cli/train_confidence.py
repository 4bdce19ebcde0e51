"""``signhunter train confidence``: the sign-confidence model condense filters with."""

from __future__ import annotations

from pathlib import Path

import typer

from signhunter.cli.common import handle_errors, stderr_console, training_command
from signhunter.condense.config import CondenseConfig

_D = CondenseConfig()


def register_train(train_app: typer.Typer) -> None:
    train_app.command("confidence")(train_confidence_command)


@handle_errors
def train_confidence_command(
    paths: list[Path] = typer.Argument(
        ...,
        help="Tracks tables (from `signhunter track`) of annotated segments no other model "
        "was trained on.",
        show_default=False,
    ),
    out: Path = typer.Option(..., "--out", help="Where to write the model (JSON)."),
    truth: list[Path] = typer.Option(
        [],
        "--truth",
        help="The annotated segments of each tracks table, one per table in order (default: "
        "the segments named in each table's metadata).",
    ),
    radius: float = typer.Option(
        15.0, "--radius", help="A sign within this many metres of a truth sign is true."
    ),
    l2: float = typer.Option(1.0, "--l2", help="Ridge penalty on the standardised weights."),
    method: str = typer.Option(_D.method, "--method", help="The condensing method."),
    stitch_radius: float = typer.Option(
        _D.stitch_radius_m, "--stitch-radius", help="As `condense --stitch-radius`."
    ),
) -> None:
    """Fit the logistic model of a sign's confidence (docs/condense.md) to the signs condensed
    from annotated tracks, each labelled by the evaluation's matching, and choose the
    threshold of best F1 over them."""
    params = dict(locals())
    from dataclasses import replace

    from rich.markup import escape

    from signhunter.cli.evaluate_cmd import load_truth
    from signhunter.condense.confidence import best_threshold, save_confidence
    from signhunter.condense.confidence_fit import labelled_signs, train_confidence
    from signhunter.errors import ConfigError, InputError
    from signhunter.evaluate.config import EvaluateConfig
    from signhunter.io.segments import read_survey
    from signhunter.tables import read_table

    EvaluateConfig(radius_m=radius)  # a radius that is not a positive number fails here
    if not l2 >= 0:
        raise ConfigError(f"--l2 must be >= 0, got {l2}")
    if truth and len(truth) != len(paths):
        raise InputError(
            f"{len(truth)} --truth folder(s) for {len(paths)} tracks table(s): give one per "
            "table, in order, or none",
            ", ".join(map(str, truth)),
        )
    config = replace(_D, method=method, stitch_radius_m=stitch_radius)
    console = stderr_console()
    sets = []
    for i, path in enumerate(paths):
        tracks = read_table(path, "tracks")
        if truth:
            annotations, segments, _ = load_truth(truth[i])
        else:
            roots = (tracks.attrs.get("signhunter", {}) or {}).get("segments") or {}
            if not roots:
                raise InputError("no --truth and no segments in the table's metadata", path)
            survey = read_survey(list(roots.values()))
            annotations, segments = survey.annotations, [s.name for s in survey.segments]
        labelled = labelled_signs(tracks, annotations, config, radius, segments, str(path))
        console.print(
            f"{escape(str(path))}: {len(labelled.is_true)} signs, {labelled.n_true} true, "
            f"{labelled.n_truth} truth signs"
        )
        sets.append(labelled)
    try:
        provenance = {"command": training_command("confidence", paths, params)}
        model = train_confidence(sets, l2=l2, provenance=provenance)
    except ValueError as err:
        raise InputError(str(err), ", ".join(map(str, paths))) from None
    import numpy as np
    import pandas as pd

    features = pd.concat([s.features for s in sets], ignore_index=True)
    is_true = np.concatenate([s.is_true for s in sets])
    n_truth = sum(s.n_truth for s in sets)
    p = model.predict(features)
    _, f1 = best_threshold(p, is_true, n_truth)
    kept = p >= model.threshold
    model.provenance.update(
        {
            "signs": int(len(is_true)),
            "true_signs": int(is_true.sum()),
            "truth_signs": int(n_truth),
            "radius_m": radius,
            "f1_all_signs": _f1(is_true, np.ones_like(kept), n_truth),
            "f1_at_threshold": f1,
            "kept": int(kept.sum()),
        }
    )
    where = save_confidence(model, out)
    console.print(
        f"confidence model from {len(is_true)} signs ({int(is_true.sum())} true, {n_truth} "
        f"truth signs): threshold {model.threshold:.3f}, F1 over these signs "
        f"{model.provenance['f1_all_signs']:.3f} -> {f1:.3f} -> {escape(str(where))}"
    )


def _f1(is_true, kept, n_truth: int) -> float:
    tp = int((is_true & kept).sum())
    fp = int((~is_true & kept).sum())
    denom = 2 * tp + fp + (n_truth - tp)
    return 2 * tp / denom if denom else 0.0
